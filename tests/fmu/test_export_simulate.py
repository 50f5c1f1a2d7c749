"""The FMU steps like the spec (latched inputs, held outputs, seeded noise), through fmpy."""
from __future__ import annotations

import numpy as np

from fmu_reference import Reference

import fmpy  # the FMI peer of these tests (a dependency of manta)


def _outputs(tick):
    return tick.output.component_names()


def _simulate(path, tick, *, steps, every=1, start=None):
    dt = tick.dt
    res = fmpy.simulate_fmu(str(path), stop_time=steps * dt, output_interval=every * dt,
                            start_values=start or {}, output=_outputs(tick))
    return np.column_stack([res[n] for n in _outputs(tick)])


def _reference(tick, *, steps, every=1, **kw):
    ref = Reference(tick, **kw)
    rows = [ref.y.copy()]
    for k in range(steps):
        ref.step()
        if (k + 1) % every == 0:
            rows.append(ref.y.copy())
    return np.array(rows)


def test_noise_off_matches_reference(osc_fmu, osc_tick):
    got = _simulate(osc_fmu, osc_tick, steps=120, start={"noise_enabled": False})
    want = _reference(osc_tick, steps=120, noise=False)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_noise_on_matches_reference_with_the_same_seed(osc_fmu, osc_tick):
    got = _simulate(osc_fmu, osc_tick, steps=120, start={"noise_seed": 7})
    want = _reference(osc_tick, steps=120, seed=7)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    other = _simulate(osc_fmu, osc_tick, steps=120, start={"noise_seed": 8})
    assert np.abs(other - got).max() > 1e-3


def test_multi_tick_communication_steps(osc_fmu, osc_tick):
    got = _simulate(osc_fmu, osc_tick, steps=120, every=3, start={"noise_seed": 3})
    want = _reference(osc_tick, steps=120, every=3, seed=3)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_start_values_and_parameters(osc_fmu, osc_tick):
    start = {"osc.position_start": -0.5, "osc.damping": 1.5, "osc.force": -1.0,
             "noise_enabled": False}
    got = _simulate(osc_fmu, osc_tick, steps=60, start=start)
    want = _reference(osc_tick, steps=60, noise=False, state={"osc.position": [-0.5]},
                      params={"osc.damping": [1.5]}, inputs={"osc.force": [-1.0]})
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def _slave(path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    unzip = extract(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return s, vr


def test_tunable_parameter_and_input_changes_mid_run(osc_fmu, osc_tick):
    s, vr = _slave(osc_fmu)
    outs = [vr[n] for n in _outputs(osc_tick)]
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    ref = Reference(osc_tick, seed=0)
    dt, rows, want = osc_tick.dt, [], []
    for k in range(90):
        if k == 30:
            s.setReal([vr["osc.stiffness"]], [9.0])
            ref.set_params({"osc.stiffness": 9.0})
        if k == 47:
            s.setReal([vr["osc.force"]], [2.0])
            ref.set_inputs({"osc.force": 2.0})
        s.doStep(currentCommunicationPoint=k * dt, communicationStepSize=dt)
        rows.append(s.getReal(outs))
        want.append(ref.step())
    s.terminate()
    s.freeInstance()
    rows, want = np.array(rows), np.array(want)
    np.testing.assert_allclose(rows, want, rtol=0, atol=1e-12)
    unchanged = _reference(osc_tick, steps=90)[1:]
    assert np.allclose(rows[:30], unchanged[:30], atol=1e-12)
    assert np.abs(rows[30:] - unchanged[30:]).max() > 1e-3
