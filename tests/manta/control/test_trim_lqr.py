"""trim and LQR against closed forms: the hover throttle, the double integrator's Riccati
solution, and the nonlinear quadrotor caught from a 20 degree tilt."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import quadrotor as quadmodel
from est_worlds import ALTITUDE, DT, ROTOR_INPUTS, double_integrator, quad_world
from manta import Sim
from manta.control import LQRController, closed_loop, lqr, trim

QUAD_Q = {"quad.position": 1.0, "quad.velocity": 1.0, "quad.attitude": 10.0,
          "quad.angular_velocity": 1.0}


@pytest.fixture(scope="module")
def world():
    return quad_world(noise=False)


@pytest.fixture(scope="module")
def hover(world):
    return trim(world, inputs=ROTOR_INPUTS)


def test_trim_finds_the_hover_throttle(hover):
    for name in ROTOR_INPUTS:
        assert abs(float(hover[name]) - quadmodel.hover_throttle()) < 1e-6
    assert hover.residual < 1e-9
    np.testing.assert_allclose(hover.state["quad.velocity"], 0.0, atol=1e-12)


def test_trim_with_a_free_state(world):
    """Freeing the angular velocity as well still lands on hover (minimum-norm steps)."""
    t = trim(world, inputs=ROTOR_INPUTS, free=["quad.angular_velocity"])
    assert abs(float(t["quad.m1.throttle"]) - quadmodel.hover_throttle()) < 1e-6
    np.testing.assert_allclose(t.state["quad.angular_velocity"], 0.0, atol=1e-9)


def test_trim_bad_inputs(world):
    with pytest.raises(ValueError, match="'quad.m9.throttle' is not an input"):
        trim(world, inputs=["quad.m9.throttle"])
    with pytest.raises(ValueError, match="no equilibrium"):
        trim(world, inputs=["quad.m1.throttle"])  # one rotor alone cannot hover


def test_lqr_matches_the_double_integrator_riccati_solution():
    m, dt = 2.0, 0.05
    world = double_integrator(mass=m)
    res = lqr(world, {}, {}, Q={"box.position": 1.0, "box.velocity": 1.0}, R=1.0, dt=dt,
              states=["box.position", "box.velocity"])
    # per axis: x'' = u / m, exact under RK4 for a constant input
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[dt * dt / (2 * m)], [dt / m]])
    P = scipy.linalg.solve_discrete_are(A, B, np.eye(2), np.eye(1))
    K = np.linalg.solve(np.eye(1) + B.T @ P @ B, B.T @ P @ A)
    np.testing.assert_allclose(res.A, np.kron(A, np.eye(3))[np.ix_(_perm(), _perm())],
                               atol=1e-12)
    for axis in range(3):
        np.testing.assert_allclose(res.K[axis, [axis, 3 + axis]], K[0], rtol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(res.eigenvalues)),
                               np.sort(np.repeat(np.abs(np.linalg.eigvals(A - B @ K)), 3)),
                               rtol=1e-9)
    # and the continuous limit: K -> [1, sqrt(2 sqrt(m) ... )] of x'' = u/m, Q = I, R = 1
    fine = lqr(world, {}, {}, Q={"box.position": 1.0, "box.velocity": 1.0}, R=1.0, dt=1e-3,
               states=["box.position", "box.velocity"])
    kc = [1.0, math.sqrt(2 * m + 1)]  # CARE: k1 = 1, k2 = sqrt(2 m k1 + 1)
    np.testing.assert_allclose(fine.K[0, [0, 3]], kc, rtol=5e-3)


def _perm():
    return list(range(6))


def test_lqr_returns_gain_and_eigenvalues(world, hover):
    K, eig = lqr(world, hover.state, hover, QUAD_Q, 1.0, dt=DT)
    assert K.shape == (4, 12)  # random-walk biases are left out by default
    assert np.all(np.abs(eig) < 1.0)


def test_closing_the_loop_catches_a_20_degree_tilt(world, hover):
    res = lqr(world, hover.state, hover, QUAD_Q, 1.0, dt=DT)
    a = math.radians(20.0)
    sim = Sim(world, DT)
    sim.reset({"quad.attitude": [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0]})
    traj = closed_loop(sim, res, 6.0, limits=(0.0, 1.0))
    assert traj["quad.position"][0, 2] == ALTITUDE
    q = traj["quad.attitude"]
    tilt = np.degrees(2 * np.arcsin(np.clip(np.linalg.norm(q[:, 1:3], axis=1), 0, 1)))
    assert tilt[0] == pytest.approx(20.0)
    assert tilt[-1] < 0.1
    assert np.linalg.norm(traj["quad.position"][-1] - [0.0, 0.0, ALTITUDE]) < 0.05
    assert np.linalg.norm(traj["quad.velocity"][-1]) < 0.05


def test_lqr_bad_inputs(world, hover):
    with pytest.raises(KeyError, match="quad.positon"):
        lqr(world, hover.state, hover, {"quad.positon": 1.0}, 1.0)
    with pytest.raises(ValueError, match="positive definite"):
        lqr(world, hover.state, hover, QUAD_Q, np.diag([1.0, 1.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match="not reachable"):  # no thruster makes a torque
        lqr(double_integrator(), {}, {}, 1.0, 1.0, states=["box.angular_velocity"])
    with pytest.warns(RuntimeWarning, match="not an equilibrium"):
        lqr(world, hover.state, {k: 0.9 for k in ROTOR_INPUTS}, QUAD_Q, 1.0)
    ctrl = LQRController(lqr(world, hover.state, hover, QUAD_Q, 1.0), limits=(0, 1))
    u = ctrl(hover.state)
    assert float(u["quad.m1.throttle"]) == pytest.approx(quadmodel.hover_throttle())


def test_trim_takes_the_worlds_initial_state_dict(world):
    t = trim(world, inputs=ROTOR_INPUTS, state=world.initial_state())
    assert abs(float(t["quad.m1.throttle"]) - quadmodel.hover_throttle()) < 1e-6
    with pytest.raises(KeyError, match="quad.positon"):
        trim(world, inputs=ROTOR_INPUTS, state={"quad.positon": [0, 0, 1]})
