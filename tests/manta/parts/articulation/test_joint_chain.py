"""A free-floating chain of a revolute, a prismatic and a revolute joint (tilted axes,
offsets, every joint moving): with nothing external acting and no damping, linear momentum,
angular momentum and kinetic energy are conserved. The momenta and the energy are computed
here by independent forward kinematics (Rodrigues, finite-difference joint Jacobians), so this
checks the mass matrix and every velocity-product term of the coupled equations."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.ir.values import quat_to_matrix
from manta.parts import Mass, PrismaticJoint, RevoluteJoint

A1 = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
A2 = np.array([1.0, 0.0, 0.2]) / np.linalg.norm([1.0, 0.0, 0.2])
A3 = np.array([0.0, 1.0, 0.0])
T1, T_LINK, T2 = np.array([0.2, 0.1, 0.0]), np.array([0.3, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])
T_SLIDER, T3, T_TIP = np.array([0.0, 0.05, 0.0]), np.array([0.0, 0.1, 0.0]), np.array([0.1, 0, 0.05])
BODIES = {"body": (5.0, (0.3, 0.4, 0.5)), "link": (1.0, (0.01, 0.02, 0.03)),
          "slider": (0.5, (0.001, 0.002, 0.003)), "tip": (0.3, (0.002, 0.001, 0.0015))}


def _world() -> World:
    w = World()
    c = w.add(Craft("c", velocity=(0.1, -0.2, 0.05), angular_velocity=(0.3, -0.2, 0.5)))
    c.add(Mass("body", mass=BODIES["body"][0], moi=BODIES["body"][1]))
    j1 = c.add(RevoluteJoint("j1", axis=tuple(A1), transform=tuple(T1), angle=0.4, rate=1.5))
    j1.add(Mass("link", mass=BODIES["link"][0], moi=BODIES["link"][1], transform=tuple(T_LINK)))
    j2 = j1.add(PrismaticJoint("j2", axis=tuple(A2), transform=tuple(T2), displacement=0.05,
                               rate=0.3))
    j2.add(Mass("slider", mass=BODIES["slider"][0], moi=BODIES["slider"][1],
                transform=tuple(T_SLIDER)))
    j3 = j2.add(RevoluteJoint("j3", axis=tuple(A3), transform=tuple(T3), angle=-0.7, rate=-2.0))
    j3.add(Mass("tip", mass=BODIES["tip"][0], moi=BODIES["tip"][1], transform=tuple(T_TIP)))
    return w


def _rod(a, t):
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def _fk(q):
    """{body: (R part->craft, r craft)} at joint coordinates q = (q1, d2, q3)."""
    q1, d2, q3 = q
    R1 = _rod(A1, q1)
    o2 = T1 + R1 @ T2 + R1 @ A2 * d2
    R3 = R1 @ _rod(A3, q3)
    r3 = o2 + R1 @ T3
    return {"body": (np.eye(3), np.zeros(3)), "link": (R1, T1 + R1 @ T_LINK),
            "slider": (R1, o2 + R1 @ T_SLIDER), "tip": (R3, r3 + R3 @ T_TIP)}


def _invariants(s):
    """(linear momentum, angular momentum about the world origin, kinetic energy)."""
    q = np.array([s["c.j1.angle"], s["c.j2.displacement"], s["c.j3.angle"]], dtype=float)
    qd = np.array([s["c.j1.rate"], s["c.j2.rate"], s["c.j3.rate"]], dtype=float)
    h = 1e-6
    plus, minus = _fk(q + h * qd), _fk(q - h * qd)   # d/dt by central differences along qd
    Rc = quat_to_matrix(s["c.attitude"])
    p, v, w = s["c.position"], s["c.velocity"], s["c.angular_velocity"]
    P, H, E = np.zeros(3), np.zeros(3), 0.0
    for name, (R, r) in _fk(q).items():
        m, moi = BODIES[name]
        r_dot = (plus[name][1] - minus[name][1]) / (2 * h)
        R_dot = (plus[name][0] - minus[name][0]) / (2 * h)
        S = R_dot @ R.T
        w_rel = np.array([S[2, 1], S[0, 2], S[1, 0]])
        V = v + Rc @ (np.cross(w, r) + r_dot)
        W = Rc @ (w + w_rel)
        Rw = Rc @ R
        I = Rw @ np.diag(moi) @ Rw.T
        P += m * V
        H += m * np.cross(p + Rc @ r, V) + I @ W
        E += 0.5 * m * V @ V + 0.5 * W @ I @ W
    return P, H, E


@pytest.mark.parametrize("integrator,dt,tol", [("rk4", 1e-3, 1e-8), ("euler", 2e-4, 5e-3)])
def test_free_chain_conserves_momentum_and_energy(integrator, dt, tol):
    sim = Sim(_world(), dt, integrator=integrator)
    P0, H0, E0 = _invariants(sim.state)
    sim.run(2.0)
    P1, H1, E1 = _invariants(sim.state)
    assert abs(float(sim.state["c.j3.angle"]) + 0.7) > 0.5  # it did move
    assert np.linalg.norm(P1 - P0) < max(tol, 1e-9) * np.linalg.norm(P0)
    assert np.linalg.norm(H1 - H0) < max(tol, 1e-9) * np.linalg.norm(H0)
    assert abs(E1 - E0) < tol * E0
