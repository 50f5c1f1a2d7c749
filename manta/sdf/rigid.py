"""Links rolled up into one rigid body, and that body as manta Mass parts.

`combine` sums mass, centre of mass and inertia (parallel axis: I = sum I_i + m_i (|d_i|^2 E -
d_i d_i^T), d_i from the common centre of mass). manta's `Mass` carries a diagonal inertia in
the body axes, so `as_masses` realises a tensor with products of inertia exactly: three pairs
of point masses along its principal axes u_k, each pair (mu at +-a_k u_k) adding
mu a_k^2 (E - u_k u_k^T); w_k = mu a_k^2 = (l_i + l_j - l_k) / 2 >= 0 (the triangle
inequality of the principal moments l) gives eigenvalues sum(w) - w_k = l_k.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: products of inertia below this fraction of the largest moment are dropped (`as_masses`
#: says by how much): PX4's iris gets 1e-3 from its GPS puck, the plane 1e-6
PRODUCT_TOLERANCE = 1e-2


@dataclass(frozen=True)
class RigidBody:
    mass: float
    com: np.ndarray          # body frame, m
    inertia: np.ndarray      # about the COM, body axes, kg m^2


def combine(bodies: list[tuple[float, np.ndarray, np.ndarray]]) -> RigidBody:
    """One body from (mass, com, inertia about its com) triples, all in the same frame."""
    M = float(sum(m for m, _, _ in bodies))
    if M <= 0.0:
        raise ValueError("combine: no mass to roll up")
    c = np.sum([m * np.asarray(p, float) for m, p, _ in bodies], axis=0) / M
    I = np.zeros((3, 3))
    for m, p, Ii in bodies:
        d = np.asarray(p, float) - c
        I += np.asarray(Ii, float) + m * (d @ d * np.eye(3) - np.outer(d, d))
    return RigidBody(M, c, 0.5 * (I + I.T))


def largest_product(I: np.ndarray) -> float:
    """The largest |product of inertia| relative to the largest moment."""
    off = I - np.diag(np.diag(I))
    return float(np.max(np.abs(off)) / max(np.max(np.abs(np.diag(I))), 1e-30))


def is_diagonal(I: np.ndarray, tolerance: float = PRODUCT_TOLERANCE) -> bool:
    return largest_product(I) <= tolerance


def as_masses(body: RigidBody, *, tolerance: float = PRODUCT_TOLERANCE
              ) -> list[tuple[float, np.ndarray, tuple[float, float, float]]]:
    """(mass, position, diagonal moi) of Mass parts whose sum is `body`: one Mass when the
    products of inertia are within `tolerance` of the largest moment (they are dropped), else
    a central Mass and three point-mass pairs along the principal axes, exactly (see the
    module docstring)."""
    I = body.inertia
    if is_diagonal(I, tolerance):
        return [(body.mass, body.com, (float(I[0, 0]), float(I[1, 1]), float(I[2, 2])))]
    lam, U = np.linalg.eigh(I)
    w = 0.5 * (lam.sum() - 2 * lam)          # (l_i + l_j - l_k) / 2
    w = np.maximum(w, 0.0)
    out = [(body.mass / 4, body.com, (0.0, 0.0, 0.0))]
    mu = body.mass / 4                          # each pair
    for k in range(3):
        a = float(np.sqrt(w[k] / mu)) if w[k] > 0 else 0.0
        for sign in (1.0, -1.0):
            out.append((mu / 2, body.com + sign * a * U[:, k], (0.0, 0.0, 0.0)))
    return out


def inertia_of(masses: list[tuple[float, np.ndarray, tuple[float, float, float]]]) -> RigidBody:
    """The rigid body a list of (mass, position, diagonal moi) makes (the inverse check)."""
    return combine([(m, p, np.diag(moi)) for m, p, moi in masses])
