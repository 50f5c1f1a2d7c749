"""Everything a user sets between runs is a parameter with a start: `simulate_fmu(...,
start_values=...)` changing the mass and the thrust, the noise sigmas and the random-walk
biases' initial values changes the result exactly as Sim does with the same values
(co-simulation bit for bit, model exchange within its solver's tolerance)."""
from __future__ import annotations

import numpy as np
import pytest

from fmu_helpers import QUAD_DT

import fmpy  # the FMI peer of these tests (a dependency of manta)
from fmpy import read_model_description

CHANGED = {"quad.body.mass": 1.3, "quad.m1.force_quadratic[3]": 6.5,
           "quad.m2.force_quadratic[3]": 6.0}


def _thr(quad_module):
    hv = quad_module.hover_throttle()
    return {f"quad.m{i}.throttle": hv * 1.05 for i in range(1, 5)}


def _sim(quad_module, steps, changed):
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=False, parameters="all")
    values = {}
    for k, v in changed.items():
        name, _, idx = k.partition("[")
        if idx:
            vec = np.array(sim.parameters[name], dtype=float)
            vec[int(idx[:-1]) - 1] = v
            values[name] = vec
        else:
            values[name] = v
    sim.reset(_thr(quad_module))
    sim.set_parameters(values)
    for _ in range(steps):
        sim.step()
    return np.array(sim.state_vector)[:3]


def test_every_promoted_parameter_and_start_is_a_parameter_with_a_start(quad_fmu):
    md = read_model_description(str(quad_fmu))
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    assert all(v.start is not None for v in params)
    tunable = {v.name for v in params if v.variability == "tunable"}
    assert set(CHANGED) <= tunable
    assert {"quad.position_start[1]", "noise_seed", "noise_enabled"} <= {v.name for v in params}


def test_cs_start_values_change_the_run_as_sim_does(quad_fmu, quad_module):
    steps = 250
    want = _sim(quad_module, steps, CHANGED)
    base = _sim(quad_module, steps, {})
    names = ["quad.position[1]", "quad.position[2]", "quad.position[3]"]
    r = fmpy.simulate_fmu(str(quad_fmu), stop_time=steps * QUAD_DT, output=names,
                          start_values=dict(_thr(quad_module), noise_enabled=False, **CHANGED))
    got = np.array([r[n][-1] for n in names])
    assert np.abs(want - base).max() > 0.1       # the change matters
    np.testing.assert_array_equal(got, want)     # the same graph: bit for bit


def test_me_start_values_change_the_run_as_sim_does(quad_fmu, quad_module):
    steps = 250
    want = _sim(quad_module, steps, CHANGED)
    names = ["quad.position[1]", "quad.position[2]", "quad.position[3]"]
    r = fmpy.simulate_fmu(str(quad_fmu), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=1e-12, stop_time=steps * QUAD_DT, output=names,
                          output_interval=0.1,
                          start_values=dict(_thr(quad_module), noise_enabled=False, **CHANGED))
    got = np.array([r[n][-1] for n in names])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-8)


# the IMU's sigmas as its keywords (IMU(accel_noise_sigma=..., gyro_bias_sigma=...)) and an
# initial bias: the FMU's `<channel>_sigma[i]` and `<bias>_start[i]` parameters
SIGMAS = {"accel_noise_sigma": 0.2, "gyro_bias_sigma": 0.02}
BIAS = np.array([0.0, 0.05, -0.02])
NOISY = {**{f"quad.imu.{k}[{i}]": v for k, v in SIGMAS.items() for i in (1, 2, 3)},
         **{f"quad.imu.accel_bias_start[{i + 1}]": float(b) for i, b in enumerate(BIAS)}}
IMU_OUT = [f"quad.imu.{s}[{i}]" for s in ("accel", "gyro") for i in (1, 2, 3)]
BIAS_STATE = [f"quad.imu.{s}_bias[{i}]" for s in ("accel", "gyro") for i in (1, 2, 3)]


def _noisy_sim(quad_module, steps, seed, sigmas, bias):
    """Sim of a world whose IMU has `sigmas` (its keywords), started with accel bias `bias`:
    the IMU outputs after each tick and the biases at the end."""
    import manta
    world = quad_module.build()
    imu = next(p for c in world.crafts for p in c.parts() if p.name == "imu")
    for k, v in sigmas.items():
        setattr(imu, k, v)
    sim = manta.Sim(world, QUAD_DT, seed=seed, parameters="all")
    sim.reset({**_thr(quad_module), "quad.imu.accel_bias": bias})
    rows = []
    for _ in range(steps):
        y = sim.step()
        rows.append(np.concatenate([y["quad.imu.accel"], y["quad.imu.gyro"]]))
    x = sim.state
    return np.array(rows), np.concatenate([x["quad.imu.accel_bias"], x["quad.imu.gyro_bias"]])


def test_noise_sigmas_are_tunable_parameters_with_the_ticks_sigmas(quad_fmu, quad_module):
    md = read_model_description(str(quad_fmu))
    by = {v.name: v for v in md.modelVariables}
    tick = quad_module.build().compile(QUAD_DT, parameters="all")
    sigmas = tick.noise.component_sigmas()
    names = [n for n in by if n.endswith("_sigma[1]") or "_sigma[" in n]
    assert len(names) == tick.noise.size
    for name in names:
        v = by[name]
        assert (v.causality, v.variability, v.initial) == ("parameter", "tunable", "exact")
    assert float(by["quad.imu.accel_noise_sigma[2]"].start) == 0.03
    assert float(by["quad.imu.gyro_bias_sigma[3]"].start) == 1e-4
    assert float(by["quad.gps.position_noise_sigma[1]"].start) == 0.3
    assert sorted(float(by[n].start) for n in names) == sorted(sigmas)
    # the bias's start is a parameter too (fixed: an initial state)
    assert by["quad.imu.accel_bias_start[2]"].causality == "parameter"


def _fmu_run(quad_fmu, quad_module, steps, seed, changed, **kw):
    return fmpy.simulate_fmu(str(quad_fmu), stop_time=steps * QUAD_DT, output_interval=QUAD_DT,
                             output=IMU_OUT + BIAS_STATE,
                             start_values=dict(_thr(quad_module), noise_seed=seed, **changed),
                             **kw)


def test_cs_sigma_and_bias_start_values_change_the_run_as_sim_does(quad_fmu, quad_module):
    steps, seed = 100, 3
    want, want_bias = _noisy_sim(quad_module, steps, seed, SIGMAS, BIAS)
    base, _ = _noisy_sim(quad_module, steps, seed, {}, np.zeros(3))
    r = _fmu_run(quad_fmu, quad_module, steps, seed, NOISY)
    got = np.column_stack([r[n][1:] for n in IMU_OUT])
    assert got.shape == want.shape
    # the change matters: accel noise 0.03 -> 0.2 m/s^2, the bias moves the mean
    assert np.abs(want - base).max() > 0.1
    np.testing.assert_array_equal(got, want)     # the same graph and draws: bit for bit
    np.testing.assert_array_equal([r[n][-1] for n in BIAS_STATE], want_bias)


def test_a_sigma_must_be_a_standard_deviation(quad_fmu, quad_module):
    with pytest.raises(Exception, match="setReal|fmi2SetReal|Error"):
        _fmu_run(quad_fmu, quad_module, 2, 0, {"quad.imu.accel_noise_sigma[1]": -0.1})


def test_me_sigma_and_bias_start_values_change_the_run_as_sim_does(quad_fmu, quad_module):
    """The biases are discrete states drawn at tick events: equal to Sim's to rounding; the
    IMU's continuous outputs at t_n+1 are their left limits (fmu/c/manta_me.c), within the
    solver's tolerance."""
    steps, seed = 50, 3
    want, want_bias = _noisy_sim(quad_module, steps, seed, SIGMAS, BIAS)
    r = _fmu_run(quad_fmu, quad_module, steps, seed, NOISY, fmi_type="ModelExchange",
                 solver="CVode", relative_tolerance=1e-10)
    np.testing.assert_allclose([r[n][-1] for n in BIAS_STATE], want_bias, rtol=0, atol=1e-15)
    # fmpy records each tick event's left limit then its right limit: the first row at t_n
    t = r["time"]
    rows = [int(np.flatnonzero(np.abs(t - (i + 1) * QUAD_DT) <= 1e-9)[0]) for i in range(steps)]
    got = np.column_stack([r[n][rows] for n in IMU_OUT])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)


def test_fmi3_sigma_and_bias_start_values_are_fmi2s(quad_fmu, quad3_scalars, quad_module):
    """FMI 3.0 (scalars: the FMI 2.0 names) takes the same sigma and bias starts: the same
    bits as FMI 2.0."""
    steps, seed = 40, 5
    r2 = _fmu_run(quad_fmu, quad_module, steps, seed, NOISY)
    r3 = _fmu_run(quad3_scalars, quad_module, steps, seed, NOISY)
    for n in IMU_OUT + BIAS_STATE:
        np.testing.assert_array_equal(r3[n], r2[n])
    assert np.ptp(r2["quad.imu.accel[1]"]) > 0.1     # the 0.2 m/s^2 noise is in it
