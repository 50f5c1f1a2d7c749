"""Mass roll-up and the Newton-Euler equations of a craft about its origin.

Unknowns are the generalized accelerations: the inertial acceleration of the craft origin in
craft coordinates `a_B`, and the body angular acceleration `alpha`. About a non-centroidal
origin O with first moment `mc = m c` (craft frame):

    F = m a_B - [mc]x alpha + w x (w x mc)
    tau_O = [mc]x a_B + I_O alpha + w x (I_O w)

so `M [a_B; alpha] = rhs` with the 6x6 spatial inertia M. A craft with joints gets the same
system with one more row and column per joint (`manta.dynamics.articulated`), solved in the
graph by `ldl_solve`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np


def skew(v: Any) -> Any:
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]),
                      ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


@dataclass
class MassProperties:
    """Total mass m, first moment mc (= m * COM, craft frame) and inertia I_O about the origin."""

    mass: Any
    first_moment: Any
    inertia: Any

    @classmethod
    def zero(cls) -> "MassProperties":
        return cls(ca.SX(0), ca.SX.zeros(3, 1), ca.SX.zeros(3, 3))

    def add_body(self, m: Any, r: Any, moi_diag: Any) -> None:
        """Add a body of mass m, diagonal inertia `moi_diag` about its own COM, at offset r."""
        self.add_inertia(m, r, ca.diag(moi_diag))

    def add_inertia(self, m: Any, r: Any, inertia: Any) -> None:
        """Add a body of mass m at offset r with a full 3x3 inertia about its own COM (craft
        coordinates: a Mass on a rotor, its inertia turned by the joints)."""
        r = ca.SX(r) if not isinstance(r, ca.SX) else r
        self.mass = self.mass + m
        self.first_moment = self.first_moment + m * r
        self.inertia = (self.inertia + inertia
                        + m * (ca.dot(r, r) * ca.SX.eye(3) - ca.mtimes(r, r.T)))

    def about_com(self) -> Any:
        c = self.first_moment / self.mass
        return self.inertia - self.mass * (ca.dot(c, c) * ca.SX.eye(3) - ca.mtimes(c, c.T))


@dataclass
class GeneralizedSystem:
    """M qdd = rhs for one craft: the 6 rigid-body rows first, joint rows appended."""

    M: Any
    rhs: Any
    extra: list = field(default_factory=list)

    def solve(self) -> Any:
        if self.M.is_constant():
            Minv = np.linalg.inv(np.array(ca.evalf(self.M)))
            return ca.mtimes(ca.SX(Minv), self.rhs)
        return ldl_solve(self.M, self.rhs)


def ldl_solve(M: Any, b: Any) -> Any:
    """x with M x = b for a symmetric positive-definite symbolic M (a mass matrix), by an
    unpivoted L D L^T factorization in the graph: about a quarter of the operations of a
    general symbolic solve (QR) at the 8 x 8 or 9 x 9 of a craft with joints."""
    n = M.shape[0]
    L: list[list[Any]] = [[None] * n for _ in range(n)]
    D: list[Any] = [None] * n
    for j in range(n):
        D[j] = M[j, j] - sum((L[j][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum((L[i][k] * L[j][k] * D[k] for k in range(j)), ca.SX(0))
                       ) / D[j]
    y: list[Any] = [None] * n
    for i in range(n):
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x: list[Any] = [None] * n
    for i in reversed(range(n)):
        x[i] = y[i] / D[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return ca.vertcat(*x)


def rigid_body_system(mp: MassProperties, omega: Any, force: Any, torque: Any
                      ) -> GeneralizedSystem:
    """The 6x6 Newton-Euler system about the craft origin (all craft-frame quantities)."""
    m, mc, I = mp.mass, mp.first_moment, mp.inertia
    S = skew(mc)
    M = ca.vertcat(ca.horzcat(m * ca.SX.eye(3), -S), ca.horzcat(S, I))
    rhs = ca.vertcat(force - ca.cross(omega, ca.cross(omega, mc)),
                     torque - ca.cross(omega, ca.mtimes(I, omega)))
    return GeneralizedSystem(M, rhs)


def check_mass_properties(craft: str, mass: float, inertia_com: np.ndarray) -> None:
    """Refuse a massless craft or one whose inertia about its COM is singular."""
    if not np.isfinite(mass) or mass <= 0:
        raise ValueError(
            f"Craft {craft!r}: total mass is {mass} kg, so its motion is undefined. Add a Mass "
            f"part, e.g. craft.add(Mass('body', mass=1.5, moi=(0.03, 0.03, 0.05))).")
    eig = np.linalg.eigvalsh(0.5 * (inertia_com + inertia_com.T))
    if eig.min() <= 1e-12 * max(1.0, eig.max()):
        raise ValueError(
            f"Craft {craft!r}: the rolled-up inertia about the centre of mass is singular "
            f"(principal moments {np.round(eig, 12).tolist()} kg m^2), e.g. a lone point mass or "
            f"masses on one line. Give a Mass a moi=(Ixx, Iyy, Izz).")
