"""Tether: two crafts in free space conserve linear momentum and the line only ever pulls them
together; a craft hanging from a world anchor settles at the stretch m g / k; a slack line
exerts nothing; the validation errors."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, Tether, World
from manta.ir.values import quat_to_matrix
from manta.parts import Mass, TetherEndpoint

MA, MB = 2.0, 1.0
END_A, END_B = (0.1, 0.2, 0.0), (-0.1, 0.0, 0.1)


def _pair(*, length=3.5, damping=1.0, vb=(0.5, 0.1, 0.0)) -> tuple[World, Tether]:
    w = World()
    a = w.add(Craft("a", velocity=(-1.0, 0.0, 0.0)))
    a.add(Mass("body", mass=MA, moi=(0.05, 0.06, 0.07)))
    ea = a.add(TetherEndpoint("end", transform=END_A))
    b = w.add(Craft("b", position=(3.0, 0.0, 0.0), velocity=vb))
    b.add(Mass("body", mass=MB, moi=(0.03, 0.02, 0.04)))
    eb = b.add(TetherEndpoint("end", transform=END_B))
    tether = w.add(Tether(ea, eb, length=length, stiffness=100.0, damping=damping))
    return w, tether


def _end(traj, craft, r):
    R = np.array([quat_to_matrix(q) for q in traj[f"{craft}.attitude"]])
    return traj[f"{craft}.position"] + R @ np.asarray(r)


def test_tethered_crafts_conserve_momentum_and_are_only_pulled():
    w, tether = _pair()
    traj = Sim(w, 1e-3).run(6.0)
    va, vb = traj["a.velocity"], traj["b.velocity"]
    P = MA * va + MB * vb
    assert np.max(np.abs(P - P[0])) < 1e-10 * np.linalg.norm(P[0])
    # every change of a's velocity points along the line towards b's end (a pull, not a push)
    n = _end(traj, "b", END_B) - _end(traj, "a", END_A)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    dv = np.diff(va, axis=0)
    along = np.einsum("ij,ij->i", dv, 0.5 * (n[1:] + n[:-1]))
    assert along.min() > -1e-12
    assert along.max() > 1e-3  # the line did go taut and pull
    across = np.linalg.norm(dv - along[:, None] * 0.5 * (n[1:] + n[:-1]), axis=1)
    assert np.max(across) < 1e-3 * along.max()
    # the attachments sit off the centres: the pull also spun the crafts
    assert np.linalg.norm(traj["a.angular_velocity"][-1]) > 1e-3


def test_slack_tether_exerts_nothing():
    w, _ = _pair(length=10.0)
    traj = Sim(w, 1e-3).run(1.0)
    assert np.allclose(traj["a.velocity"], [-1.0, 0.0, 0.0], atol=1e-15)
    assert np.allclose(traj["b.velocity"], [0.5, 0.1, 0.0], atol=1e-15)


def test_tension_is_smooth_and_never_negative():
    _, tether = _pair()
    e = np.linspace(-0.1, 0.1, 2001)
    T = np.array([float(tether.tension(x, -5.0 * np.sign(x))) for x in e])
    assert T.min() >= 0.0
    assert float(tether.tension(0.05, 0.0)) == pytest.approx(100.0 * 0.05, rel=1e-5)
    assert float(tether.tension(0.05, 0.2)) == pytest.approx(100.0 * 0.05 + 0.2, rel=1e-5)
    assert float(tether.tension(-0.05, 0.0)) < 1e-12


def test_craft_hanging_from_an_anchor_settles_at_mg_over_k():
    m, k, L = 2.0, 200.0, 2.0
    w = World()
    w.add(GravityField(g=(0.0, 0.0, -9.81)))
    c = w.add(Craft("rov", position=(0.0, 0.0, -L)))
    c.add(Mass("hull", mass=m, moi=(0.1, 0.1, 0.1)))
    end = c.add(TetherEndpoint("eye", transform=(0.0, 0.0, 0.2)))
    w.add(Tether((0.0, 0.0, 0.2), end, length=L, stiffness=k, damping=20.0))
    sim = Sim(w, 2e-3)
    sim.run(8.0)
    assert sim.state["rov.position"][2] == pytest.approx(-L - m * 9.81 / k, abs=1e-7)


def test_tether_validation_collects_every_problem():
    end = TetherEndpoint("e")
    with pytest.raises(ValueError) as e:
        Tether(end, "pole", length=-1.0, stiffness=0.0, damping=-2.0)
    msg = str(e.value)
    for part in ("b must be a TetherEndpoint part or a world anchor (x, y, z), got 'pole'",
                 "length must be a finite number > 0, got -1.0",
                 "stiffness must be a finite number > 0, got 0.0",
                 "damping must be a finite number >= 0, got -2.0"):
        assert part in msg
    with pytest.raises(ValueError, match="both ends are world anchors"):
        Tether((0, 0, 0), (1, 0, 0), length=1.0, stiffness=1.0)


def test_tether_endpoint_must_ride_a_craft_of_the_world():
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("m", mass=1.0, moi=(0.1, 0.1, 0.1)))
    loose = TetherEndpoint("loose")
    w.add(Tether(loose, (0, 0, 0), length=1.0, stiffness=10.0))
    with pytest.raises(ValueError, match="TetherEndpoint 'loose' is not on any craft"):
        w.compile(1e-3)


def test_tether_on_a_rotor_drives_the_joint():
    """An endpoint 0.5 m out on a rotor (axis z) of a very heavy craft, the line taut towards
    an anchor along +y: the tension T exerts 0.5 T about the axis, so rate' = 0.5 T / I_z."""
    from manta.parts import RevoluteJoint
    heavy, I_z, k, stretch = 1e9, 0.01, 100.0, 0.2
    w = World()
    c = w.add(Craft("crane"))
    c.add(Mass("base", mass=heavy, moi=(heavy, heavy, heavy)))
    j = c.add(RevoluteJoint("wheel", axis=(0, 0, 1)))
    j.add(Mass("rotor", mass=1.0, moi=(0.01, 0.01, I_z)))
    eye = j.add(TetherEndpoint("eye", transform=(0.5, 0.0, 0.0)))
    w.add(Tether(eye, (0.5, 2.0 + stretch, 0.0), length=2.0, stiffness=k))
    dt = 1e-5
    sim = Sim(w, dt)
    sim.step()
    assert float(sim.state["crane.wheel.rate"]) == pytest.approx(0.5 * k * stretch / I_z * dt,
                                                                 rel=1e-4)
