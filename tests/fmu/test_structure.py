"""<ModelStructure> from the graph's sparsity: what each output depends on, checked against the
FMU itself (perturb a known in initialization mode, see which outputs move) and, for the
example quadrotor, the IMU: the gyro sees the throttles only through the state."""
from __future__ import annotations

import numpy as np
import pytest

from fmu_helpers import QUAD_DT

import fmpy  # the FMI peer of these tests (a dependency of manta)


def _declared_fmi2(path) -> dict[str, set[str]]:
    """output component -> names of what its initial value depends on (FMI 2.0 indices)."""
    from fmpy import read_model_description
    md = read_model_description(str(path))
    _check_outputs(md)
    return {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}


def _declared_fmi3(path) -> dict[str, set[str]]:
    from fmpy import read_model_description
    md = read_model_description(str(path))
    _check_outputs(md)
    return {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}


def _check_outputs(md) -> None:
    """Co-simulation only: held outputs, no feedthrough. With model exchange in the archive the
    outputs list their continuous-time dependencies, states and inputs (tests/fmu/
    test_model_exchange.py): a superset for the co-simulation master."""
    for u in md.outputs:
        if md.modelExchange is None:
            assert u.dependencies == [], (u.variable.name, "held outputs have no feedthrough")
        else:
            assert all(d.causality in ("input", "local") for d in u.dependencies), u.variable.name


def _observed(path, tick) -> dict[str, set[str]]:
    """Which initial outputs move when one known (input, parameter, start) moves."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    knowns = [v.name for v in md.modelVariables
              if v.type == "Real" and (v.causality == "input" or v.causality == "parameter")]
    outs = tick.output.component_names()
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    # a generic point (a unit quaternion has directions the normalisation cancels)
    base = s.getReal([vr[k] for k in knowns])
    s.setReal([vr[k] for k in knowns], [v + 0.01 * (1.0 + abs(v)) for v in base])
    y0 = np.array(s.getReal([vr[n] for n in outs]))
    seen: dict[str, set[str]] = {n: set() for n in outs}
    for k in knowns:
        v0 = s.getReal([vr[k]])[0]
        s.setReal([vr[k]], [v0 + 1e-3 * max(1.0, abs(v0))])
        y = np.array(s.getReal([vr[n] for n in outs]))
        s.setReal([vr[k]], [v0])
        for j in np.flatnonzero(y != y0):
            seen[outs[j]].add(k)
    s.freeInstance()
    return seen


def _without_noise_switches(deps: set[str]) -> set[str]:
    return deps - {"noise_seed", "noise_enabled"}


@pytest.mark.parametrize("which", ["osc", "quad"])
def test_declared_dependencies_cover_every_observed_one(which, request):
    path = request.getfixturevalue(f"{which}_fmu")
    tick = request.getfixturevalue("osc_tick") if which == "osc" else \
        request.getfixturevalue("quad_module").build().compile(QUAD_DT, parameters="all")
    declared = _declared_fmi2(path)
    observed = _observed(path, tick)
    for name, seen in observed.items():
        assert seen <= declared[name], (name, seen - declared[name])
        if which == "osc":
            # exact, not conservative: every declared Real dependency moves the output here
            # (the quadrotor has structural terms too small for a finite difference to see)
            assert _without_noise_switches(declared[name]) == seen, (name, declared[name] - seen)
    n_knowns = len(tick.inputs.component_names()) + tick.params.size + tick.state.size
    assert all(len(_without_noise_switches(d)) < n_knowns for d in declared.values())


def test_quadrotor_gyro_depends_on_the_throttles_only_through_the_state(quad_fmu, quad_fmu3,
                                                                         quad_module):
    throttles = {f"quad.m{i}.throttle" for i in range(1, 5)}
    d2, d3 = _declared_fmi2(quad_fmu), _declared_fmi3(quad_fmu3)
    for i in (1, 2, 3):
        deps = _without_noise_switches(d2[f"quad.imu.gyro[{i}]"])
        # the initial state of its own axis, and its own white noise through its sigma
        sigmas = {n for n in deps if "_sigma[" in n}
        assert sigmas == {f"quad.imu.gyro_noise_sigma[{i}]"}, deps
        assert deps - sigmas and all(n.endswith(f"_start[{i}]") for n in deps - sigmas), deps
    assert not d3["quad.imu.gyro"] & throttles
    # the specific force answers the thrust at once: the accelerometer does list them
    assert throttles <= d2["quad.imu.accel[3]"] and throttles <= d3["quad.imu.accel"]
    # and through the state, one step later, the gyro does move with a throttle
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(quad_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    gyro = [vr[f"quad.imu.gyro[{i}]"] for i in (1, 2, 3)]
    unzip = extract(str(quad_fmu))

    def gyro_after(m1: float):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="g")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setBoolean([vr["noise_enabled"]], [False])
        s.setReal([vr["quad.m1.throttle"]], [m1])
        before = s.getReal(gyro)
        s.exitInitializationMode()
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=QUAD_DT)
        after = s.getReal(gyro)
        s.freeInstance()
        return before, after
    hv = quad_module.hover_throttle()
    (b1, a1), (b2, a2) = gyro_after(hv), gyro_after(hv * 1.2)
    assert b1 == b2 and a1 != a2


def test_fmi2_and_fmi3_declare_the_same_relation(osc_fmu, osc_fmu3):
    d2, d3 = _declared_fmi2(osc_fmu), _declared_fmi3(osc_fmu3)

    def base(name: str) -> str:
        return name.split("[")[0]
    merged: dict[str, set[str]] = {}
    for name, deps in d2.items():
        merged.setdefault(base(name), set()).update(base(d) for d in deps)
    assert merged == d3
    assert d3["osc.energy"] == {"osc.stiffness", "osc.position_start", "osc.velocity_start"}
    assert d3["osc.spin"] == {"osc.attitude_start"}
    assert d3["osc.sensor.reading"] >= {"noise_seed", "noise_enabled"}


def test_sample_and_hold_outputs_are_discrete(osc_fmu, osc_fmu3, quad_fmu):
    from fmpy import read_model_description
    for path, held, free in ((osc_fmu, "osc.sensor.reading[1]", "osc.energy"),
                             (osc_fmu3, "osc.sensor.reading", "osc.energy"),
                             (quad_fmu, "quad.gps.position[1]", "quad.imu.gyro[1]")):
        by = {v.name: v for v in read_model_description(str(path)).modelVariables}
        assert by[held].variability == "discrete"
        assert by[free].variability == "continuous"
