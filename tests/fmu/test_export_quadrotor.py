"""The example quadrotor's FMU against manta's own Sim (the living definition)."""
from __future__ import annotations

import numpy as np
import pytest

from fmu_helpers import QUAD_DT, json_result, run_python

import fmpy  # the FMI peer of these tests (a dependency of manta)

STEPS = 400


def _names(sim):
    return [c for s in sim.tick.output.slots for c in s.component_names()]


def _inputs(quad_module):
    hv = quad_module.hover_throttle()
    thr = {f"quad.m{i}.throttle": hv * 1.02 for i in range(1, 5)}
    thr["quad.m1.throttle"] = hv * 1.04  # a slow yaw/roll so that every output moves
    return thr


def _flat(sim, y):
    return np.concatenate([np.atleast_1d(y[s.name]) for s in sim.tick.output.slots])


def _sim_rows(quad_module, *, steps=STEPS, every=1, **kw):
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, **kw)
    sim.reset(_inputs(quad_module))
    rows = [_flat(sim, sim.outputs)]
    for k in range(steps):
        y = sim.step()
        if (k + 1) % every == 0:
            rows.append(_flat(sim, y))
    return sim, np.array(rows)


def _fmu_rows(path, names, *, steps=STEPS, every=1, start):
    r = fmpy.simulate_fmu(str(path), stop_time=steps * QUAD_DT, output_interval=every * QUAD_DT,
                          start_values=start, output=names)
    return np.column_stack([r[n] for n in names])


def test_quadrotor_fmu_is_valid(quad_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(quad_fmu)) == []


def test_noise_off_matches_sim(quad_fmu, quad_module):
    sim, want = _sim_rows(quad_module, noise=False)
    got = _fmu_rows(quad_fmu, _names(sim),
                    start=dict(_inputs(quad_module), noise_enabled=False))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 12345])
def test_noise_on_matches_sim_with_the_same_seed(quad_fmu, quad_module, seed):
    sim, want = _sim_rows(quad_module, seed=seed)
    got = _fmu_rows(quad_fmu, _names(sim), start=dict(_inputs(quad_module), noise_seed=seed))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_sim_with_promoted_parameters_is_reproduced_exactly(quad_fmu, quad_module):
    """The same graph (every parameter promoted) gives the same bits, held GPS included."""
    sim, want = _sim_rows(quad_module, seed=5, parameters="all", every=5)
    got = _fmu_rows(quad_fmu, _names(sim), every=5,
                    start=dict(_inputs(quad_module), noise_seed=5))
    assert np.array_equal(got, want)


def test_tunable_mass_change_mid_run(quad_fmu, quad_module):
    import manta
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(quad_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(quad_fmu)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="q")
    sim = manta.Sim(quad_module.build(), QUAD_DT, seed=1, parameters="all")
    sim.reset(_inputs(quad_module))
    names = _names(sim)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for k, v in _inputs(quad_module).items():
        s.setReal([vr[k]], [v])
    s.setInteger([vr["noise_seed"]], [1])
    s.exitInitializationMode()
    got, want = [], []
    for k in range(200):
        if k == 100:
            s.setReal([vr["quad.body.mass"]], [2.0])
            sim.set_parameters({"quad.body.mass": 2.0})
        s.doStep(currentCommunicationPoint=k * QUAD_DT, communicationStepSize=QUAD_DT)
        got.append(s.getReal([vr[n] for n in names]))
        want.append(_flat(sim, sim.step()))
    s.terminate()
    s.freeInstance()
    assert np.array_equal(np.array(got), np.array(want))
    _, unchanged = _sim_rows(quad_module, seed=1, parameters="all", steps=200)
    assert np.array_equal(np.array(got)[:100], unchanged[1:101])
    assert np.abs(np.array(got)[100:] - unchanged[101:]).max() > 1e-3


_ISOLATED = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import fmi2_ctypes as F
h = F.FMU(F.unzip(sys.argv[2]))
rows = F.run_outputs(h, steps=100, h=float(sys.argv[3]), start=json.loads(sys.argv[4]))
mods = sorted(m for m in ("casadi", "manta", "numpy", "fmpy") if m in sys.modules)
print(json.dumps({"rows": rows, "modules": mods}))
"""


def test_quadrotor_fmu_runs_where_casadi_and_manta_are_not_importable(quad_fmu, quad_module):
    import json
    from fmu_helpers import HERE
    start = dict(_inputs(quad_module), noise_seed=3)
    r = json_result(run_python(_ISOLATED, str(HERE), str(quad_fmu), str(QUAD_DT),
                               json.dumps(start), isolated=True))
    assert r["modules"] == []
    _, want = _sim_rows(quad_module, seed=3, steps=100)
    np.testing.assert_allclose(np.array(r["rows"]), want[1:], rtol=0, atol=1e-12)
