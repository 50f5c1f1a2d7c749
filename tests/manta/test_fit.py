"""Fit: mass and drag recovered to 1% from noisy flight logs with honest standard errors (the
truth inside 3 sigma across seeds), several records at once, and clear errors."""
from __future__ import annotations

import pytest

import identify_quadrotor as iq
from est_worlds import DT
from manta import Sim
from manta.fit import Fit

PARAMS = ("quad.body.mass", "quad.airframe.cd_area")
SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def world():
    return iq.build()


@pytest.fixture(scope="module")
def logs(world):
    return {seed: iq.fly(world, seed=seed, duration=8.0) for seed in SEEDS}


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_fit_recovers_mass_and_drag(world, logs, seed, tmp_path):
    res = iq.identify(logs[seed], world=world, parameters=PARAMS, progress=False)
    truth = iq.truth()
    assert res.success, res.message
    assert 0.8 < res.chi2_dof < 1.2, res.chi2_dof
    for name in PARAMS:
        est, se = res.estimates[name], res.stderr[name]
        assert abs(est - truth[name]) < 0.01 * truth[name], (name, est, truth[name])
        assert abs(est - truth[name]) < 3 * se, (name, est, se, truth[name])
        assert se < 0.005 * truth[name], (name, se)  # informative, not inflated
    path = res.plot(tmp_path / "residuals.png")
    assert path.stat().st_size > 10_000
    assert set(res.residuals) == {"quad.imu.accel", "quad.imu.gyro", "quad.mag.B",
                                  "quad.gps.position"}
    t, r = res.residuals["quad.gps.position"][0]
    assert len(t) == 80 and r.shape == (80, 3)  # each 10 Hz fix counted once


def test_fit_on_several_records(world):
    logs = [iq.fly(world, seed=s, duration=2.0) for s in (11, 12)]
    fit = Fit(world, parameters=["quad.body.mass"], dt=DT, segment=1.0)
    res = fit.run(logs, guess={"quad.body.mass": 1.7}, progress=False)
    assert abs(res.estimates["quad.body.mass"] - 1.5) < 3 * res.stderr["quad.body.mass"]
    assert len(res.residuals["quad.imu.accel"]) == 2


def test_bad_fit_inputs_are_clear_errors(world):
    with pytest.raises(ValueError, match="no parameter 'mas'"):
        Fit(world, parameters=["quad.body.mas"], dt=DT)
    with pytest.raises(ValueError, match="not promotable"):
        Fit(world, parameters=["quad.gps.rate"], dt=DT)
    with pytest.raises(ValueError, match="at least one"):
        Fit(world, parameters=[], dt=DT)
    fit = Fit(world, parameters=["quad.body.mass"], dt=DT)
    short = Sim(world, 0.02).run(0.2)
    with pytest.raises(ValueError, match="dt=0.02"):
        fit.run(short)
    with pytest.raises(KeyError, match="not fitted parameters"):
        fit.run(Sim(world, DT).run(0.2), guess={"quad.body.moi": [1, 1, 1]})
    with pytest.raises(KeyError, match="lacks the inputs"):
        fit.run(Sim(world, DT).run(0.2, record=["quad.imu.accel"]))


def test_fit_from_inputs_and_outputs_alone(world):
    """A log without states: the shooting nodes start from a rollout of the inputs."""
    log = iq.fly(world, seed=4, duration=4.0)
    log.states = {}
    fit = Fit(world, parameters=list(PARAMS), dt=DT)
    res = fit.run(log, guess={"quad.body.mass": 1.3, "quad.airframe.cd_area": 0.06},
                  progress=False)
    for name in PARAMS:
        err = res.estimates[name] - iq.truth()[name]
        assert abs(err) < 3 * res.stderr[name], (name, res.estimates[name], res.stderr[name])


def test_fit_respects_bounds(world):
    log = iq.fly(world, seed=5, duration=2.0)
    fit = Fit(world, parameters=["quad.body.mass"], dt=DT, bounds={"quad.body.mass": (1.0, 2.0)})
    res = fit.run(log, guess={"quad.body.mass": 2.5}, progress=False)  # starts on the bound
    assert 1.0 <= res.estimates["quad.body.mass"] <= 2.0
    assert abs(res.estimates["quad.body.mass"] - 1.5) < 3 * res.stderr["quad.body.mass"]
    with pytest.raises(ValueError, match="lo < hi"):
        Fit(world, parameters=["quad.body.mass"], dt=DT, bounds={"quad.body.mass": (2, 1)})


def test_fit_finds_values_other_than_the_declared_ones(world):
    """The log is flown with promoted parameters changed in the Sim; the fit starts from the
    declared values and must move to the flown ones."""
    flown = {"quad.body.mass": 1.65, "quad.airframe.cd_area": 0.04}
    log = iq.fly(world, seed=6, duration=6.0, parameters=flown)
    res = Fit(world, parameters=list(PARAMS), dt=DT).run(log, progress=False)
    for name, v in flown.items():
        assert abs(res.estimates[name] - v) < 3 * res.stderr[name], (name, res.estimates[name])
        assert abs(res.estimates[name] - v) < 0.01 * v


def test_fit_outputs_need_a_noise_sigma():
    from est_worlds import double_integrator
    world = double_integrator()
    log = Sim(world, DT).run(0.1)
    with pytest.raises(ValueError, match=r"Fit\('box.gps.position'\).*position_noise_sigma = 0"):
        Fit(world, parameters=["box.body.mass"], dt=DT, outputs=["box.gps.position"]).run(log)
    with pytest.raises(ValueError, match="no output to fit"):
        Fit(world, parameters=["box.body.mass"], dt=DT).run(log)
