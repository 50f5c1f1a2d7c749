"""Rigid-body dynamics against closed forms."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.ir.values import quat_to_matrix
from manta.parts import Mass, Thruster


def _world(*, g=(0.0, 0.0, -9.81), masses=(("body", 2.0, (0.1, 0.2, 0.3), (0, 0, 0)),),
           **craft) -> World:
    w = World()
    if g is not None:
        w.add(GravityField(g=g))
    c = w.add(Craft("c", **craft))
    for name, m, moi, r in masses:
        c.add(Mass(name, mass=m, moi=moi, transform=r))
    return w


def test_free_fall_matches_closed_form():
    sim = Sim(_world(), 0.01)
    traj = sim.run(1.0)
    t = traj.t
    z = traj["c.position"][:, 2]
    assert np.max(np.abs(z - (-0.5 * 9.81 * t ** 2))) < 1e-9
    assert np.max(np.abs(traj["c.velocity"][:, 2] + 9.81 * t)) < 1e-9


def test_projectile_matches_closed_form():
    v0 = np.array([3.0, -1.0, 5.0])
    sim = Sim(_world(velocity=tuple(v0), position=(1.0, 2.0, 3.0)), 0.005)
    traj = sim.run(1.0)
    t = traj.t[:, None]
    expect = np.array([1.0, 2.0, 3.0]) + v0 * t + 0.5 * np.array([0, 0, -9.81]) * t ** 2
    assert np.max(np.abs(traj["c.position"] - expect)) < 1e-9


def test_semi_implicit_euler_free_fall_is_first_order():
    sim = Sim(_world(), 0.01, integrator="euler")
    traj = sim.run(1.0)
    z = traj["c.position"][-1, 2]
    # semi-implicit Euler: z_n = -g dt^2 n (n + 1) / 2
    assert z == pytest.approx(-9.81 * 0.01 ** 2 * 100 * 101 / 2, rel=1e-12)


def _torque_free(omega, moi=(1.0, 2.0, 3.0)):
    return _world(g=None, masses=(("body", 1.0, moi, (0, 0, 0)),), angular_velocity=omega)


def _angular_momentum_world(traj, moi):
    I = np.diag(moi)
    L = []
    for q, w in zip(traj["c.attitude"], traj["c.angular_velocity"]):
        L.append(quat_to_matrix(q) @ (I @ w))
    return np.array(L)


def test_torque_free_body_conserves_momentum_and_energy():
    moi = (1.0, 2.0, 3.0)
    sim = Sim(_torque_free((0.3, 1.0, -0.5), moi), 0.001)
    traj = sim.run(20.0)
    L = _angular_momentum_world(traj, moi)
    rel = np.linalg.norm(L - L[0], axis=1).max() / np.linalg.norm(L[0])
    w = traj["c.angular_velocity"]
    E = 0.5 * np.einsum("ij,j,ij->i", w, np.array(moi), w)
    assert rel < 1e-6
    assert np.abs(E - E[0]).max() / E[0] < 1e-6
    assert np.allclose(np.linalg.norm(traj["c.attitude"], axis=1), 1.0, atol=1e-12)


def test_intermediate_axis_flips():
    """Dzhanibekov: spin about the intermediate axis with a tiny perturbation flips over."""
    sim = Sim(_torque_free((1e-3, 5.0, 1e-3)), 0.002)
    traj = sim.run(20.0)
    wy = traj["c.angular_velocity"][:, 1]
    assert wy.min() < -4.5 and wy.max() > 4.5   # it flips (and back)
    wx_wz = traj["c.angular_velocity"][:, [0, 2]]
    assert np.abs(wx_wz).max() > 1.0            # through the unstable excursion


def test_offset_masses_roll_up_through_angular_acceleration():
    """A pure couple on a free body gives alpha = I_com^-1 tau, wherever the origin sits."""
    masses = (("a", 1.0, (0.01, 0.02, 0.03), (0.5, 0.0, 0.2)),
              ("b", 3.0, (0.05, 0.01, 0.02), (-0.1, 0.3, 0.0)))
    w = _world(g=None, masses=masses)
    c = w.craft("c")
    tau = np.array([0.2, -0.1, 0.05])
    c.add(Thruster("couple", torque=tuple(tau)))
    dt = 1e-4
    sim = Sim(w, dt)
    sim.step({"c.couple.throttle": 1.0})
    alpha = sim.state["c.angular_velocity"] / dt
    # closed form: parallel-axis roll-up about the COM
    m = np.array([1.0, 3.0])
    r = np.array([[0.5, 0.0, 0.2], [-0.1, 0.3, 0.0]])
    com = (m[:, None] * r).sum(0) / m.sum()
    I = np.zeros((3, 3))
    for mi, ri, moi in zip(m, r, [(0.01, 0.02, 0.03), (0.05, 0.01, 0.02)]):
        d = ri - com
        I += np.diag(moi) + mi * (d @ d * np.eye(3) - np.outer(d, d))
    assert np.allclose(alpha, np.linalg.solve(I, tau), rtol=1e-3)
    # and the COM stays put under a pure couple
    x = sim.state["c.position"]
    com_world = x + quat_to_matrix(sim.state["c.attitude"]) @ com
    assert np.allclose(com_world, com, atol=1e-10)


def test_massless_craft_is_refused():
    w = World()
    c = w.add(Craft("ghost"))
    c.add(Thruster("t", force=(0, 0, 1)))
    with pytest.raises(ValueError, match=r"Craft 'ghost': total mass is 0.*Add a Mass"):
        Sim(w, 0.01)


def test_point_mass_alone_is_refused():
    w = _world(masses=(("dot", 1.0, (0, 0, 0), (0, 0, 0)),))
    with pytest.raises(ValueError, match=r"Craft 'c'.*singular.*moi=\(Ixx, Iyy, Izz\)"):
        Sim(w, 0.01)
