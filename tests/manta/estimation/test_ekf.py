"""EKF on the example quadrotor (IMU + 10 Hz GPS + magnetometer): consistency over Monte-Carlo
runs (NEES, NIS inside their 95% chi-square bounds), attitude and bias convergence, rate
gating, measurement functions, compiled kernels, and clear errors on bad input."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

import quadrotor as quadmodel
from est_worlds import ALTITUDE, DT, double_integrator, draw_truth, p0, quad_world
from manta import Sim
from manta.estimation import EKF

RUNS, STEPS = 16, 300  # seeded: the statistics below are deterministic


@pytest.fixture(scope="module")
def world():
    return quad_world()


@pytest.fixture(scope="module")
def ekf(world):
    return EKF(world, DT, P0=p0(), backend="vm")


@pytest.fixture(scope="module")
def monte_carlo(world, ekf):
    """RUNS hover flights (open-loop hover throttle), truth drawn from N(x0, P0)."""
    u = quadmodel.throttles(quadmodel.hover_throttle())
    rng = np.random.default_rng(7)
    nees = np.zeros((RUNS, STEPS))
    nis: dict[str, list[float]] = {}
    att_err = np.zeros((RUNS, STEPS + 1))
    for run in range(RUNS):
        ekf.reset()
        sim = Sim(world, DT, seed=100 + run)
        sim.reset(draw_truth(ekf.tick, ekf.covariance, rng))
        att = ekf.layout["quad.attitude"].index
        att_err[run, 0] = np.linalg.norm(ekf.error(sim.state)[att])
        for k in range(STEPS):
            y = sim.step(u)
            for name, inn in ekf.step(u, y).items():
                nis.setdefault(name, []).append(inn.nis)
            nees[run, k] = ekf.nees(sim.state)
            att_err[run, k + 1] = np.linalg.norm(ekf.error(sim.state)[att])
    return nees, nis, att_err, ekf.layout


def test_average_nees_inside_95_percent_bounds(monte_carlo):
    nees, _, _, layout = monte_carlo
    n = layout.size
    lo, hi = chi2.ppf([0.025, 0.975], RUNS * n) / RUNS
    avg = nees.mean(axis=0)          # run-averaged NEES at each tick, chi2(RUNS n) / RUNS
    # its time average has at most a single tick's spread, so the per-tick band bounds it
    assert lo <= avg.mean() <= hi, (avg.mean(), lo, hi)


def test_average_nis_inside_95_percent_bounds(monte_carlo):
    _, nis, _, _ = monte_carlo
    assert set(nis) == {"quad.imu.accel", "quad.imu.gyro", "quad.mag.B", "quad.gps.position"}
    for name, values in nis.items():
        v = np.asarray(values)
        lo, hi = chi2.ppf([0.025, 0.975], v.size * 3) / v.size
        assert lo <= v.mean() <= hi, (name, v.mean(), lo, hi)


def test_attitude_error_converges(monte_carlo):
    _, _, att_err, _ = monte_carlo
    start, end = att_err[:, 0].mean(), att_err[:, -20:].mean()
    assert start > 0.02, start
    # the rotation about the magnetic field shows only through GPS-derived tilt: slower.
    # Over seed sets 100.., 200.., 300.., 400.. of the 0.2.0 stream end / start is 0.27-0.37
    # (16 runs); the former 0.35 held for seeds 100.. of the 0.1 stream.
    assert end < 0.4 * start, (start, end)
    assert np.degrees(att_err[:, -1]).max() < 2.0


def test_biases_converge_to_the_truth(world):
    """Random-walk IMU biases are states: from a 10 s hover the filter finds them."""
    ekf = EKF(world, DT, P0=p0(), backend="vm")
    sim = Sim(world, DT, seed=5)
    truth = {"quad.imu.gyro_bias": [0.004, -0.006, 0.005],
             "quad.imu.accel_bias": [0.05, -0.04, 0.06]}
    sim.reset(truth)
    u = quadmodel.throttles(quadmodel.hover_throttle())
    for _ in range(1000):
        ekf.step(u, sim.step(u))
    P = ekf.covariance
    for name, b0 in truth.items():
        err = ekf.state[name] - sim.state[name]
        sl = ekf.layout[name].index
        std = np.sqrt(np.diag(P[sl, sl]))
        assert np.all(np.abs(err) < 3 * std), (name, err, std)
        # Where the filter claims a bias to 10 % of its size it is within 25 %; the yaw-rate
        # bias stays weakly observable in a hover (std ~ 30 % of it), so 3 sigma is its bound.
        # (The flat 25 % bound on every component held for seed 5's stream before 0.2.0 only.)
        known = std < 0.1 * np.abs(b0)
        assert known.all() if name.endswith("accel_bias") else known.any(), (name, std)
        assert np.all(np.abs(err)[known] < 0.25 * np.abs(np.asarray(b0))[known]), (name, err, b0)


@pytest.mark.parametrize("rate", [10.0, 1.0])
def test_a_rated_fix_is_folded_in_once_per_window(rate):
    world = quad_world()
    world.craft("quad").part("gps").rate = rate
    ekf = EKF(world, DT, P0=p0(), backend="vm")
    sim = Sim(world, DT, seed=3)
    u = quadmodel.throttles(quadmodel.hover_throttle())
    folded = []
    for _ in range(250):
        y = sim.step(u)
        if "quad.gps.position" in ekf.step(u, y):
            folded.append(ekf.n)
        assert ("quad.gps.position" in sim.fresh) == (folded[-1:] == [ekf.n])
    period = int(round(1.0 / (rate * DT)))
    assert folded == list(range(period, 251, period))


def test_update_by_function_with_R(world):
    ekf = EKF(world, DT, P0=p0(), backend="vm")
    before = ekf.covariance[2, 2]
    inn = ekf.update(lambda s: s["quad.position"][2], [ALTITUDE + 0.1], R=0.01)
    assert inn.dof == 1 and inn.residual[0] == pytest.approx(0.1)
    assert inn.nis == pytest.approx(0.01 / (before + 0.01))
    assert ekf.covariance[2, 2] == pytest.approx(before * 0.01 / (before + 0.01))
    assert ekf.state["quad.position"][2] == pytest.approx(ALTITUDE + 0.1 * before /
                                                          (before + 0.01))


def test_update_by_name_takes_R_from_the_noise_declaration(world):
    ekf = EKF(world, DT, P0=p0(), backend="vm")
    inn = ekf.update("quad.gps.position", [0.0, 0.0, 0.0])
    P = p0()["quad.position"]
    np.testing.assert_allclose(inn.S, (P + 0.3 ** 2) * np.eye(3), rtol=1e-9)
    assert ekf.innovation is inn and ekf.nis == inn.nis
    assert list(ekf.layout.names) == list(ekf.tick.state.names)
    assert ekf.covariance.shape == (18, 18) and ekf.layout["quad.attitude"].size == 3


def test_compiled_kernels_match_the_vm(world):
    vm = EKF(world, DT, P0=p0(), backend="vm")
    c = EKF(world, DT, P0=p0(), backend="c")
    u = quadmodel.throttles(0.73)
    for f in (vm, c):
        f.predict(u)
        f.update("quad.gps.position", [0.1, -0.2, 0.3])
    np.testing.assert_allclose(c.covariance, vm.covariance, rtol=1e-10, atol=1e-14)
    for k, v in vm.state.items():
        np.testing.assert_allclose(c.state[k], v, rtol=1e-10, atol=1e-14)


def test_bad_measurements_are_clear_errors(world):
    ekf = EKF(world, DT, P0=p0(), backend="vm")
    with pytest.raises(ValueError, match="takes 3 number"):
        ekf.update("quad.gps.position", [1.0, 2.0])
    with pytest.raises(ValueError, match="singular"):
        ekf.update("quad.gps.position", [1.0, 2.0, 3.0], R=np.diag([1.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match="3x3"):
        ekf.update("quad.gps.position", [1.0, 2.0, 3.0], R=np.eye(2))
    with pytest.raises(KeyError, match="Did you mean"):
        ekf.update("quad.gps.positon", [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="pass R="):
        ekf.update(lambda s: s["quad.position"], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="does not depend on the state"):
        ekf.update(lambda s: 1.0, [0.0], R=1.0)
    with pytest.raises(ValueError, match=r"P0\['quad.attitude'\]"):
        EKF(world, DT, P0={"quad.attitude": np.eye(4)}, backend="vm")


def test_a_noise_free_sensor_asks_for_R_or_a_sigma():
    world = double_integrator()
    ekf = EKF(world, DT, backend="vm")
    with pytest.raises(ValueError, match=r"position_noise_sigma = 0.*R="):
        ekf.update("box.gps.position", [0.0, 0.0, 0.0])
    inn = ekf.update("box.gps.position", [0.0, 0.0, 0.0], R=1e-4)
    assert inn.nis == pytest.approx(0.0)


def test_process_noise_is_the_bias_random_walk_closed_form(world):
    """From P = 0 one predict gives the bias blocks dt * sigma^2 (Q = G Sigma G', G = sqrt(dt)
    for a random-walk driver) and nothing else: no other channel reaches the state."""
    ekf = EKF(world, DT, P0=0.0, backend="vm")
    ekf.predict(quadmodel.throttles(quadmodel.hover_throttle()))
    P, L = ekf.covariance, ekf.layout
    for name, sigma in (("quad.imu.gyro_bias", 1e-4), ("quad.imu.accel_bias", 1e-3)):
        sl = L[name].index
        np.testing.assert_allclose(P[sl, sl], DT * sigma ** 2 * np.eye(3), rtol=1e-12)
        P[sl, sl] = 0.0
    np.testing.assert_allclose(P, 0.0, atol=1e-30)


def test_predict_propagates_tilt_into_velocity(world):
    """A hovering quad tilted by a small roll error accelerates sideways at g * roll: the
    tangent-space A couples attitude to velocity by g dt (right perturbation, body axes)."""
    ekf = EKF(world, DT, P0={k: 0.0 for k in p0()} | {"quad.attitude": [1e-4, 0.0, 0.0]},
              backend="vm")
    ekf.predict(quadmodel.throttles(quadmodel.hover_throttle()))
    P, L = ekf.covariance, ekf.layout
    vy, roll = L["quad.velocity"].offset + 1, L["quad.attitude"].offset
    assert P[vy, roll] / P[roll, roll] == pytest.approx(-quadmodel.G * DT, rel=1e-3)


def test_without_a_compiler_the_filter_runs_on_the_vm(world, monkeypatch):
    import manta.runtime.backend
    monkeypatch.setattr(manta.runtime.backend, "compiler", lambda: None)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        ekf = EKF(world, DT, P0=p0(), backend="c")
    ekf.predict(quadmodel.throttles(0.7))
    assert np.all(np.isfinite(ekf.covariance))
    with pytest.raises(ValueError, match="unknown backend"):
        EKF(world, DT, backend="gpu")


def test_set_R_and_an_explicit_R_take_effect_every_time(world):
    ekf = EKF(world, DT, P0=p0(), backend="vm")
    P = p0()["quad.position"]
    z = np.zeros(3)
    assert ekf.update("quad.gps.position", z).S[0, 0] == pytest.approx(P + 0.09)
    ekf.reset()
    ekf.set_R("quad.gps.position", 4.0)
    assert ekf.update("quad.gps.position", z).S[0, 0] == pytest.approx(P + 4.0)
    R = np.eye(3)
    ekf.reset()
    assert ekf.update("quad.gps.position", z, R=R).S[0, 0] == pytest.approx(P + 1.0)
    R *= 2.0  # changed in place: the next update sees it
    ekf.reset()
    assert ekf.update("quad.gps.position", z, R=R).S[0, 0] == pytest.approx(P + 2.0)
    ekf.reset()
    assert ekf.update("quad.gps.position", z).S[0, 0] == pytest.approx(P + 4.0)


def test_fused_step_matches_the_sequential_one(world):
    seq = EKF(world, DT, P0=p0(), backend="vm")
    fus = EKF(world, DT, P0=p0(), backend="vm", fused=True)
    sim = Sim(world, DT, seed=9)
    u = quadmodel.throttles(quadmodel.hover_throttle())
    for _ in range(12):  # crosses a GPS window: two kernels
        y = sim.step(u)
        a, b = seq.step(u, y), fus.step(u, y)
        assert list(a) == list(b)
        for k in a:
            assert b[k].nis == pytest.approx(a[k].nis, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(fus.covariance, seq.covariance, rtol=1e-9, atol=1e-18)
    for k, v in seq.state.items():
        np.testing.assert_allclose(fus.state[k], v, rtol=1e-12, atol=1e-15)
    assert len(fus._fused) == 2
