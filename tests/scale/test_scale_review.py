"""Regressions from review: BatchSim records applied inputs, refuses bad resets and parameter
changes atomically, keeps its own held outputs, and takes 64-bit seeds."""
from __future__ import annotations

import numpy as np
import pytest

import quadrotor as q
from manta import Sim


def _throttle(t):
    return {"quad.m1.throttle": round(t / 0.004) * 0.1}


def test_recorded_inputs_are_the_applied_ones_as_in_sim():
    w = q.build()
    s = Sim(w, 0.004, seed=0)
    b = Sim(w, 0.004, batch=2, seed=0, backend="vm")
    ts = s.run(0.02, inputs=lambda t, out: _throttle(t))
    tb = b.run(0.02, inputs=lambda t, out: _throttle(t))
    assert np.array_equal(tb["quad.m1.throttle"][0], ts["quad.m1.throttle"])
    s2 = Sim(w, 0.004, seed=0)
    b2 = Sim(w, 0.004, batch=2, seed=0, backend="vm")
    d = {"quad.m1.throttle": 0.7}
    assert np.array_equal(b2.run(0.02, inputs=d)["quad.m1.throttle"][0],
                          s2.run(0.02, inputs=d)["quad.m1.throttle"])


def test_refused_reset_and_set_parameters_change_nothing():
    b = Sim(q.build(), 0.004, batch=3, seed=0, backend="vm", parameters=["quad.body.mass"])
    for _ in range(5):
        b.step(q.throttles(0.72))
    before, n = b.state, b.n
    with pytest.raises(ValueError):
        b.reset({"quad.position": (0.0, 1.0)})
    with pytest.raises(ValueError):
        b.set_parameters({"quad.body.mass": [9.0, 9.0]})          # N - 1 values
    with pytest.raises(KeyError):
        b.set_parameters({"quad.body.mass": 9.0, "nope": 1.0})
    assert b.n == n and all(np.array_equal(b.state[k], v) for k, v in before.items())
    assert np.all(b.parameters["quad.body.mass"] == 1.5)


def test_editing_returned_outputs_does_not_change_held_values():
    b = Sim(q.build(), 0.004, batch=2, seed=1, backend="vm")
    y = b.step(q.throttles(0.72))
    held = y["quad.gps.position"].copy()
    y["quad.gps.position"][...] = 999.0
    assert np.array_equal(b.step()["quad.gps.position"], held)


def test_64_bit_seed_matches_the_unbatched_sim():
    b = Sim(q.build(), 0.004, batch=2, seed=2**63 + 1, backend="vm")
    s = Sim(q.build(), 0.004, seed=2**63 + 2)
    assert np.array_equal(b.step()["quad.imu.gyro"][1], s.step()["quad.imu.gyro"])


def test_replay_uses_the_campaigns_integrator_noise_and_only_dispersed_columns():
    from manta.campaign import monte_carlo, normal

    def build():
        w = q.build()
        w.craft("quad").position = (0.0, 0.0, 5.0)
        return w

    metrics = {"quad.position": lambda tr: tr["quad.position"][:, -1, 2],
               "gps_sd": lambda tr: tr["quad.gps.position"][:, :, 0].std(axis=1)}
    res = monte_carlo(build, runs=3, duration=0.2, dt=0.004, client="serial", seed=4,
                      integrator="euler", noise=False, inputs=q.throttles(0.7),
                      dispersions={"quad.body.mass": normal(1.5, 0.05)}, metrics=metrics)
    for k in range(3):
        tr = res.replay(k)
        assert tr["quad.position"][0, 2] == 5.0                 # not the metric column
        assert tr["quad.position"][-1, 2] == pytest.approx(res["quad.position"][k], abs=1e-12)
        assert tr["quad.gps.position"][:, 0].std() == pytest.approx(res["gps_sd"][k], abs=1e-12)


def test_a_constant_dispersion_is_explained():
    from manta.campaign import monte_carlo
    with pytest.raises(ValueError, match="must give 2 finite values"):
        monte_carlo(q.build, runs=2, duration=0.01, dt=0.004, client="serial",
                    dispersions={"quad.body.mass": 1.5})
