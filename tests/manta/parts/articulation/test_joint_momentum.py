"""Momentum exchange through joints: a reaction wheel spun up by torque_cmd on a free-floating
body conserves the total angular momentum (1e-6 relative) and turns the body the other way; a
boom swung by its joint moves the body while the system's centre of mass stays put.

The momenta are computed here from the state with independent kinematics (Rodrigues).
"""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.ir.values import quat_to_matrix
from manta.parts import Mass, RevoluteJoint

BODY_M, BODY_MOI = 20.0, (2.0, 3.0, 4.0)
BODY_AT = (0.05, -0.02, 0.03)


def _rot(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _wheel_world(axis, moi, at) -> World:
    w = World()
    sat = w.add(Craft("sat", velocity=(0.3, -0.1, 0.2), angular_velocity=(0.1, -0.05, 0.2)))
    sat.add(Mass("body", mass=BODY_M, moi=BODY_MOI, transform=BODY_AT))
    j = sat.add(RevoluteJoint("wheel", axis=axis, transform=at, mode="saturating",
                              stall_torque=0.05, torque_cmd=0.02, rate=1.0))
    j.add(Mass("rotor", mass=1.5, moi=moi))
    return w


def _momenta(s: dict, axis, moi, at) -> tuple[np.ndarray, np.ndarray]:
    """(linear, angular about the world origin) momentum of body + rotor, world frame."""
    R = quat_to_matrix(s["sat.attitude"])
    p, v, w = s["sat.position"], s["sat.velocity"], s["sat.angular_velocity"]
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    P = np.zeros(3)
    H = np.zeros(3)
    bodies = ((BODY_M, np.diag(BODY_MOI), np.asarray(BODY_AT), np.eye(3), w),
              (1.5, np.diag(moi), np.asarray(at), _rot(a, float(s["sat.wheel.angle"])),
               w + a * float(s["sat.wheel.rate"])))
    for m, I, r, Rrel, W in bodies:
        pos = p + R @ r
        vel = v + R @ np.cross(w, r)
        Rw = R @ Rrel
        P += m * vel
        H += m * np.cross(pos, vel) + Rw @ I @ Rw.T @ (R @ W)
    return P, H


@pytest.mark.parametrize("axis,moi,at", [
    ((0.0, 0.0, 1.0), (0.01, 0.01, 0.02), (0.0, 0.0, 0.0)),           # symmetric wheel, on z
    ((1.0, 1.0, 0.5), (0.015, 0.015, 0.015), (0.2, -0.1, 0.05)),      # tilted, off-centre
    ((1.0, 1.0, 0.5), (0.01, 0.02, 0.03), (0.2, -0.1, 0.05)),         # and lopsided
])
def test_reaction_wheel_conserves_angular_momentum(axis, moi, at):
    sim = Sim(_wheel_world(axis, moi, at), 2e-3)
    P0, H0 = _momenta(sim.state, axis, moi, at)
    sim.run(4.0, record=["sat.wheel.rate"])
    P1, H1 = _momenta(sim.state, axis, moi, at)
    assert np.linalg.norm(H1 - H0) / np.linalg.norm(H0) < 1e-6
    assert np.linalg.norm(P1 - P0) / np.linalg.norm(P0) < 1e-9
    assert float(sim.state["sat.wheel.rate"]) > 1.0 + 0.02 * 4.0 / 0.03  # it did spin up


def test_spinning_up_a_wheel_turns_the_body_the_other_way():
    w = World()
    sat = w.add(Craft("sat"))
    sat.add(Mass("body", mass=10.0, moi=(1.0, 1.0, 2.0)))
    j = sat.add(RevoluteJoint("wheel", axis=(0, 0, 1), mode="saturating", torque_cmd=0.1))
    j.add(Mass("rotor", mass=1.0, moi=(0.01, 0.01, 0.02)))
    sim = Sim(w, 1e-3)
    sim.run(2.0)
    wz = sim.state["sat.angular_velocity"][2]
    # I_body wz + I_wheel (wz + rate) = 0 and I_wheel (wz' + rate') = tau
    assert wz == pytest.approx(-0.1 * 2.0 / 2.0, rel=1e-9)
    assert float(sim.state["sat.wheel.rate"]) == pytest.approx(0.1 * 2.0 * (1 / 0.02 + 1 / 2.0),
                                                               rel=1e-9)


def test_swinging_boom_moves_the_body_not_the_centre_of_mass():
    L, hinge_at, m_boom = 0.6, np.array([0.3, 0.0, 0.0]), 2.0
    w = World()
    c = w.add(Craft("rov"))
    c.add(Mass("hull", mass=5.0, moi=(0.2, 0.3, 0.4)))
    j = c.add(RevoluteJoint("boom", axis=(0, 0, 1), transform=tuple(hinge_at),
                            mode="saturating", stall_torque=2.0, torque_cmd=0.5))
    j.add(Mass("tip", mass=m_boom, moi=(0.001, 0.001, 0.001), transform=(L, 0.0, 0.0)))
    sim = Sim(w, 1e-3)

    def com(s):
        R = quat_to_matrix(s["rov.attitude"])
        tip = hinge_at + _rot((0, 0, 1), float(s["rov.boom.angle"])) @ np.array([L, 0, 0])
        return (5.0 * s["rov.position"] + m_boom * (s["rov.position"] + R @ tip)) / (5.0 + m_boom)

    c0 = com(sim.state)
    sim.run(1.5)
    assert float(sim.state["rov.boom.angle"]) > 0.5
    assert np.linalg.norm(sim.state["rov.position"]) > 0.05   # the body moved...
    assert np.linalg.norm(com(sim.state) - c0) < 1e-9          # ...its system COM did not
