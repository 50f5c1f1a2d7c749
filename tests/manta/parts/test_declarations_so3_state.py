"""SO(3) part state, the module the seed's `State` docstring points to ("See
tests/test_so3_state"; the test layout puts it beside State's module): a part declares `State(init, manifold=SO3Manifold(from_frame=...,
to_frame=...))`, integrates it with `manifold.boxplus(q, w dt)`, the framework keeps it unit
norm, and the EKF/LQR linearization gives it a 3-dim tangent. Checked against closed forms."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from manta import EKF, Craft, Sim, World
from manta.control._model import linearize
from manta.ir import CraftFrame, SO3Manifold, WorldFrame, Wrench
from manta.ir.values import quat_mul
from manta.parts import Mass, Parameter, Part, PartUpdate, State

SO3 = SO3Manifold(from_frame=CraftFrame, to_frame=WorldFrame)
DT = 0.01


class Strapdown(Part):
    """An attitude integrated from a body rate: q <- q [+] w dt each tick. `rate` is the
    body rate (rad/s); None integrates the craft's own angular velocity (a strapdown)."""

    q = State((1.0, 0.0, 0.0, 0.0), manifold=SO3, description="attitude estimate")
    rate = Parameter(None)

    def update(self, ctx):
        w = ctx.angular_velocity.sx if self.rate is None else ca.DM(self.rate)
        return PartUpdate(Wrench.zero(CraftFrame),
                          new_state={"q": SO3.boxplus(self.q, w * ctx.dt)})


def _world(part, **craft):
    w = World()
    c = w.add(Craft("c", **craft))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.2, 0.3)))
    c.add(part)
    return w


def _about(axis, angle):
    """The unit quaternion of a rotation by `angle` about the unit `axis`."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def _matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def test_an_so3_state_is_a_4_number_slot_with_a_3_dim_tangent():
    tick = _world(Strapdown("g", rate=(0.0, 0.0, 1.0))).compile(DT)
    slot = tick.state["c.g.q"]
    assert (slot.size, slot.tangent_size) == (4, 3)
    assert slot.kind.is_rotation and slot.kind == SO3
    assert (slot.kind.from_frame, slot.kind.to_frame) == (CraftFrame, WorldFrame)
    assert slot.default.tolist() == [1.0, 0.0, 0.0, 0.0]
    assert tick.state.tangent_size == tick.state.size - 2     # the craft's and the part's SO3


def test_boxplus_at_a_constant_rate_follows_the_closed_form():
    # q_n = q_0 exp(w n dt): a rotation by |w| n dt about w, from the start q_0
    w = np.array([0.3, -0.4, 1.2])
    q0 = _about((1.0, 1.0, 0.0), 0.7)
    sim = Sim(_world(Strapdown("g", rate=tuple(w), q=tuple(q0))), DT, noise=False)
    sim.run(5.0)
    t = sim.t
    expected = np.asarray(quat_mul(q0, _about(w, np.linalg.norm(w) * t)), dtype=float).ravel()
    assert np.allclose(sim.state["c.g.q"], expected, rtol=0, atol=1e-12)


def test_a_strapdown_tracks_a_torque_free_spin_about_a_principal_axis():
    # A spin about the principal z axis stays one: attitude = rotation by W t about z.
    W = 2.0
    sim = Sim(_world(Strapdown("g"), angular_velocity=(0.0, 0.0, W)), DT, noise=False)
    sim.run(3.0)
    expected = _about((0.0, 0.0, 1.0), W * sim.t)
    assert np.allclose(sim.state["c.g.q"], expected, atol=1e-12)
    assert np.allclose(sim.state["c.attitude"], expected, atol=1e-9)        # the rigid body, RK4


class Drifting(Part):
    """A first-order quaternion update, q + dt/2 q (0, w): its norm grows every tick unless
    the framework normalises it."""

    q = State((1.0, 0.0, 0.0, 0.0), manifold=SO3)

    def update(self, ctx):
        w = ca.vertcat(0.0, 0.8, -0.5, 1.1)
        return PartUpdate(Wrench.zero(CraftFrame),
                          new_state={"q": self.q + 0.5 * ctx.dt * quat_mul(self.q, w)})


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_the_framework_keeps_it_unit_norm(integrator):
    dt, n = 0.05, 400
    sim = Sim(_world(Drifting("d")), dt, integrator=integrator, noise=False)
    sim.run(n * dt)
    assert abs(np.linalg.norm(sim.state["c.d.q"]) - 1.0) < 1e-12
    # the same update in numpy, normalised after every tick, is what the framework computes;
    # left alone its norm would have grown by sqrt(1 + (dt |w| / 2)^2) per tick
    w = np.array([0.0, 0.8, -0.5, 1.1])
    q = raw = np.array([1.0, 0.0, 0.0, 0.0])
    for _ in range(n):
        q = q + 0.5 * dt * np.asarray(quat_mul(q, w), dtype=float).ravel()
        q = q / np.linalg.norm(q)
        raw = raw + 0.5 * dt * np.asarray(quat_mul(raw, w), dtype=float).ravel()
    assert np.allclose(sim.state["c.d.q"], q, atol=1e-12)
    assert np.linalg.norm(raw) > 1.2


def test_a_non_unit_start_is_normalised_and_a_zero_one_refused():
    w = _world(Strapdown("g", rate=(0.0, 0.0, 0.0), q=(2.0, 0.0, 0.0, 0.0)))
    assert w.craft("c").initial_state()["c.g.q"].tolist() == [2.0, 0.0, 0.0, 0.0]
    sim = Sim(w, DT, noise=False)
    assert sim.state["c.g.q"].tolist() == [1.0, 0.0, 0.0, 0.0]
    sim.reset({"c.g.q": (0.0, 0.0, 3.0, 4.0)})
    assert np.allclose(sim.state["c.g.q"], [0.0, 0.0, 0.6, 0.8], atol=1e-15)
    with pytest.raises(ValueError, match="c.g.q"):
        sim.reset({"c.g.q": (0.0, 0.0, 0.0, 0.0)})


def test_the_linearization_gives_it_a_3_dim_tangent_with_the_exact_jacobian():
    # q' = q exp(w dt); a right perturbation q exp(d) maps to q' exp(R(exp(w dt))^T d), so the
    # tangent Jacobian block is R(exp(w dt))^T (3 x 3), for any q.
    w = np.array([0.5, -1.0, 2.0])
    tick = _world(Strapdown("g", rate=tuple(w), q=tuple(_about((0, 1, 0), 0.4)))).compile(DT)
    x0, u0 = tick.state.defaults(), tick.inputs.defaults()
    _, A, _ = linearize(tick, x0, u0)
    n = tick.state.tangent_size
    assert A.shape == (n, n)
    block = tick.state.tangent_slices()["c.g.q"]
    R = _matrix(_about(w, np.linalg.norm(w) * DT))
    assert np.allclose(A[block, block], R.T, atol=1e-12)
    others = [i for i in range(n) if i not in range(block.start, block.stop)]
    assert np.allclose(A[block][:, others], 0.0)          # nothing else drives it


def test_the_ekf_carries_it_on_its_tangent_space():
    # P' = A P A^T with the q block of A = R^T (above): an anisotropic P0 block turns with it
    w = np.array([0.0, 0.0, 10.0])
    P0 = np.diag([1e-2, 4e-2, 9e-2])
    ekf = EKF(_world(Strapdown("g", rate=tuple(w))), DT, P0={"c.g.q": P0}, backend="vm")
    sl = ekf.layout["c.g.q"]
    assert sl.size == 3 and ekf.covariance.shape == (ekf.layout.size, ekf.layout.size)
    ekf.predict()
    R = _matrix(_about(w, np.linalg.norm(w) * DT))
    assert np.allclose(ekf.covariance[sl.index, sl.index], R.T @ P0 @ R, atol=1e-15)
    assert not np.allclose(R.T @ P0 @ R, P0, atol=1e-4)
    assert abs(np.linalg.norm(ekf.state["c.g.q"]) - 1.0) < 1e-12


def test_the_declaration_is_validated():
    with pytest.raises(NotImplementedError, match="pass an explicit SO3Manifold"):
        State((1, 0, 0, 0), manifold="SO3")
    with pytest.raises(ValueError, match="from_frame and to_frame must both be specified"):
        State((1, 0, 0, 0), manifold=SO3Manifold(to_frame=WorldFrame))
    with pytest.raises(ValueError, match=r"State\(SO3Manifold\): init must be length-4"):
        State((1, 0, 0), manifold=SO3)
    with pytest.raises(ValueError, match=r"Strapdown\('g'\): state 'q' takes 4 finite"):
        Strapdown("g", q=(1.0, 0.0, 0.0))
