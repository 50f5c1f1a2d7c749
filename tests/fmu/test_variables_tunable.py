"""Everything a user sets between runs is a parameter with a start: `simulate_fmu(...,
start_values=...)` changing the mass and the thrust changes the result exactly as Sim does with
the same values (co-simulation bit for bit, model exchange within its solver's tolerance)."""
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
