"""Exact derivatives (casadi's forward and reverse modes in the FMU's C) against central finite
differences taken through fmpy: fmi2GetDirectionalDerivative, fmi3GetDirectionalDerivative and
fmi3GetAdjointDerivative of the outputs w.r.t. inputs, tunable parameters and initial states."""
from __future__ import annotations

import numpy as np
import pytest

import fmpy  # the FMI peer of these tests (a dependency of manta)
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmi3_host import Host  # noqa: E402

RTOL = 1e-6


def _fmi2_slave(path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="d")
    s.instantiate()
    s.setupExperiment(startTime=0.25)
    s.enterInitializationMode()
    return s, md


def _knowns(md) -> list:
    return [v for v in md.modelVariables if v.type == "Real"
            and v.causality in ("input", "parameter")]


def _generic_point(s, md, knowns):
    """Move every known off its default (a unit quaternion, zero speeds, ... are special)."""
    vrs = [v.valueReference for v in knowns]
    s.setReal(vrs, [x + 0.01 * (1.0 + abs(x)) for x in s.getReal(vrs)])


def _central_differences(s, knowns, outs) -> np.ndarray:
    """J[i, k] = d out_i / d known_k by central differences in initialization mode."""
    cols = []
    for v in knowns:
        x0 = s.getReal([v.valueReference])[0]
        h = 1e-4 * max(1.0, abs(x0))
        s.setReal([v.valueReference], [x0 + h])
        plus = np.array(s.getReal(outs))
        s.setReal([v.valueReference], [x0 - h])
        minus = np.array(s.getReal(outs))
        s.setReal([v.valueReference], [x0])
        cols.append((plus - minus) / (2 * h))
    return np.column_stack(cols)


def _assert_close(exact: np.ndarray, fd: np.ndarray) -> None:
    """Agreement to RTOL relative to each column's scale (FD noise is absolute)."""
    scale = np.maximum(np.abs(exact).max(axis=0, keepdims=True), 1e-3)
    err = np.abs(exact - fd) / scale
    assert err.max() <= RTOL, (err.max(), np.unravel_index(err.argmax(), err.shape))


@pytest.mark.parametrize("which", ["osc_fmu", "quad_fmu"])
def test_fmi2_directional_derivative_equals_central_differences(which, request):
    s, md = _fmi2_slave(request.getfixturevalue(which))
    knowns = _knowns(md)
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    _generic_point(s, md, knowns)
    fd = _central_differences(s, knowns, outs)
    exact = np.column_stack([
        s.getDirectionalDerivative(vUnknown_ref=outs, vKnown_ref=[v.valueReference],
                                   dvKnown=[1.0]) for v in knowns])
    _assert_close(exact, fd)
    assert np.abs(exact).max() > 0.1  # not a vacuous comparison
    # one call with every known seeded is the sum of the columns (linearity)
    seed = np.linspace(-1, 1, len(knowns))
    both = s.getDirectionalDerivative(vUnknown_ref=outs,
                                      vKnown_ref=[v.valueReference for v in knowns],
                                      dvKnown=list(seed))
    np.testing.assert_allclose(both, exact @ seed, rtol=1e-12, atol=1e-12)
    s.freeInstance()


def test_fmi2_after_initialization_held_outputs_have_zero_derivatives(osc_fmu):
    s, md = _fmi2_slave(osc_fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.exitInitializationMode()
    s.doStep(currentCommunicationPoint=0.25, communicationStepSize=0.01)
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    before = s.getReal(outs)
    s.setReal([vr["osc.force"], vr["osc.stiffness"]], [3.0, 7.0])
    assert s.getReal(outs) == before  # what the zero derivative says: no feedthrough
    d = s.getDirectionalDerivative(vUnknown_ref=outs,
                                   vKnown_ref=[vr["osc.force"], vr["osc.stiffness"]],
                                   dvKnown=[1.0, 1.0])
    assert d == [0.0] * len(outs)
    with pytest.raises(FMICallException):  # an initial state is no longer a known
        s.getDirectionalDerivative(vUnknown_ref=outs[:1], vKnown_ref=[vr["osc.position_start"]],
                                   dvKnown=[1.0])
    s.freeInstance()


def _fmi3_jacobians(path):
    """(exact forward J, exact adjoint J, central differences) over FMI 3.0 arrays."""
    h = Host(path)
    h.slave.enterInitializationMode(startTime=0.25)
    knowns = [n for n in h.names("input") + h.names("parameter")
              if h.vars[n].type == "Float64"]
    outs = h.names("output")
    n_out = sum(h.size(n) for n in outs)
    for n in knowns:
        h.set(n, [x + 0.01 * (1.0 + abs(x)) for x in h.get(n)])
    cols_fd, cols_fwd = [], []
    for n in knowns:
        x0 = h.get(n)
        for k in range(h.size(n)):
            step = 1e-4 * max(1.0, abs(x0[k]))
            plus, minus = list(x0), list(x0)
            plus[k] += step
            minus[k] -= step
            h.set(n, plus)
            yp = np.array(h.get(*outs))
            h.set(n, minus)
            ym = np.array(h.get(*outs))
            h.set(n, x0)
            cols_fd.append((yp - ym) / (2 * step))
            seed = [0.0] * h.size(n)
            seed[k] = 1.0
            cols_fwd.append(h.slave.getDirectionalDerivative(
                [h.vr(o) for o in outs], [h.vr(n)], seed, n_out))
    n_known = len(cols_fd)
    rows_adj = []
    for i in range(n_out):
        seed = [0.0] * n_out
        seed[i] = 1.0
        rows_adj.append(h.slave.getAdjointDerivative(
            [h.vr(o) for o in outs], [h.vr(n) for n in knowns], seed, n_known))
    h.free()
    return np.column_stack(cols_fwd), np.array(rows_adj), np.column_stack(cols_fd)


@pytest.mark.parametrize("which", ["osc_fmu3", "quad_fmu3"])
def test_fmi3_directional_and_adjoint_derivatives(which, request):
    fwd, adj, fd = _fmi3_jacobians(request.getfixturevalue(which))
    _assert_close(fwd, fd)
    _assert_close(adj, fd)
    np.testing.assert_allclose(adj, fwd, rtol=1e-12, atol=1e-12)


def test_fmi3_bad_derivative_calls_are_refused(osc_fmu3):
    h = Host(osc_fmu3)
    h.slave.enterInitializationMode()
    spin, force = h.vr("osc.spin"), h.vr("osc.force")
    cases = [
        (lambda: h.slave.getDirectionalDerivative([spin], [force], [1.0], 2), "nSensitivity = 2"),
        (lambda: h.slave.getDirectionalDerivative([h.vr("osc.attitude")], [force], [1.0], 4),
         "is not an output"),
        (lambda: h.slave.getDirectionalDerivative([spin], [h.vr("osc.energy")], [1.0], 4),
         "is an output"),
        (lambda: h.slave.getDirectionalDerivative([spin], [force], [float("nan")], 4),
         "seeds must be finite"),
        (lambda: h.slave.getAdjointDerivative([spin], [h.vr("time")], [1.0] * 4, 1),
         "time is not a known"),
    ]
    for call, fragment in cases:
        h.messages.clear()
        with pytest.raises(FMICallException):
            call()
        assert any(fragment in m for _, m in h.messages), (fragment, h.messages)
    h.free()
