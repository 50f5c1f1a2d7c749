"""Model exchange (FMI 2.0 and 3.0): fmpy's own solvers integrate the tick's dynamics.

Against closed forms (free fall: CVode exact, explicit Euler's known O(h) error) and against
Sim's RK4 (the example quadrotor, noise off, fixed inputs), plus the event semantics (noise
drawn at tick events by the same generator, held outputs), the exact directional derivatives,
FMU state and the `kinds` choice.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from fmu_helpers import QUAD_DT

import fmpy  # the FMI peer of these tests (a dependency of manta)
from fmpy import read_model_description

G = 9.81
P0, V0 = (0.0, 0.0, 100.0), (1.0, -0.5, 2.0)


def _falling_world():
    from manta import Craft, GravityField, World
    from manta.parts import Mass
    world = World()
    world.add(GravityField(g=(0.0, 0.0, -G)))
    ball = world.add(Craft("ball", position=P0, velocity=V0))
    ball.add(Mass("body", mass=0.5, moi=(0.002, 0.002, 0.002)))
    return world


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def ball_fmu(request, tmp_path_factory):
    import fmu
    path = tmp_path_factory.mktemp("ball_me") / f"ball{request.param}.fmu"
    # FMI 3.0 as arrays (`fmi3_arrays=True`; the scalar default is tested with the CLI below and
    # in test_fmi3_scalars.py): these tests read the array names, der(ball.position)
    fmu.export(_falling_world(), path, dt=0.01, fmi_version=request.param,
               **({"fmi3_arrays": True} if request.param == 3 else {}))
    return path


@pytest.fixture(scope="module", params=["quad_fmu", "quad_fmu3"], ids=["fmi2", "fmi3"])
def quad_me(request):
    """The session's quadrotor FMUs (conftest.py: both interfaces, FMI 2.0 and 3.0), read only."""
    return request.getfixturevalue(request.param)


POS = ["ball.position[1]", "ball.position[2]", "ball.position[3]"]


def _simulate(path, names, **kw):
    """fmpy.simulate_fmu as model exchange; the columns of `names` (FMI 2.0 component names,
    read from the FMI 3.0 arrays when the FMU is FMI 3.0), and the times."""
    fmi3 = read_model_description(str(path)).fmiVersion.startswith("3")
    base = list(dict.fromkeys(re.sub(r"\[\d+\]$", "", n) for n in names)) if fmi3 else names
    r = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", output=base, **kw)
    cols = []
    for n in names:
        m = re.match(r"^(.*)\[(\d+)\]$", n)
        cols.append(r[m.group(1)][:, int(m.group(2)) - 1] if fmi3 and m else r[n])
    return np.column_stack(cols), np.asarray(r["time"])


def _closed_form(t):
    return np.array(P0) + np.array(V0) * t - 0.5 * G * np.array([0.0, 0.0, 1.0]) * t * t


def test_both_interfaces_in_one_valid_archive(ball_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(ball_fmu)) == []
    md = read_model_description(str(ball_fmu))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
    # the rigid body: position, velocity, attitude (4), angular velocity
    assert md.numberOfContinuousStates == 13
    ders = [d.variable.name for d in md.derivatives]
    assert ders[0] == ("der(ball.position[1])" if md.fmiVersion == "2.0"
                       else "der(ball.position)")


def test_free_fall_cvode_is_the_closed_form(ball_fmu):
    got, t = _simulate(ball_fmu, POS, solver="CVode", relative_tolerance=1e-10, stop_time=2.0,
                       output_interval=0.1)
    want = np.array([_closed_form(s) for s in t])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)


@pytest.mark.parametrize("h", [0.01, 0.0025])
def test_free_fall_euler_has_its_known_error(ball_fmu, h):
    """Explicit Euler on p'' = -g: p_n = exact + g h t / 2 (velocity exact). fmpy's Euler
    steps from one communication point to the next: output_interval is its step."""
    got, t = _simulate(ball_fmu, POS, solver="Euler", step_size=h, output_interval=h,
                       stop_time=2.0)
    err = got - np.array([_closed_form(s) for s in t])
    np.testing.assert_allclose(err[:, 2], G * h * t / 2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(err[:, :2], 0.0, atol=1e-9)


def _throttles(quad_module, m1=1.02):
    hv = quad_module.hover_throttle()
    thr = {f"quad.m{i}.throttle": hv * 1.02 for i in range(1, 5)}
    thr["quad.m1.throttle"] = hv * m1
    return thr


def _sim_states(quad_module, thr, T, **kw):
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=False, **kw)
    sim.reset(thr)
    names = [c for s in sim.tick.state.slots for c in s.component_names()]
    rows = [np.array(sim.state_vector)]
    for _ in range(int(round(T / QUAD_DT))):
        sim.step()
        rows.append(np.array(sim.state_vector))
    return names, np.array(rows), sim


@pytest.mark.parametrize("rtol, atol", [(1e-10, 1e-6), (1e-8, 5e-5)])
def test_quadrotor_cvode_equals_sim_rk4(quad_me, quad_module, rtol, atol):
    """10 s of a vertical climb: fmpy's CVode (BDF, reinitialised by fmpy after each of the 100
    GPS events, 10 Hz) against Sim's RK4 at dt = 4 ms (itself 1e-10 m from a tight CVODES run).
    Measured: 7.3e-7 m at rtol 1e-10, 1.9e-5 m at rtol 1e-8 (2.6e-9 m at rtol 1e-12); without
    the events: test_quadrotor_without_time_events_cvode_is_within_1e6_m_at_rtol_1e8."""
    thr = _throttles(quad_module)
    names, want, _ = _sim_states(quad_module, thr, 10.0)
    got, t = _simulate(quad_me, names[:13], solver="CVode", relative_tolerance=rtol,
                       stop_time=10.0, output_interval=0.1,
                       start_values=dict(thr, noise_enabled=False))
    idx = np.rint(t / QUAD_DT).astype(int)
    assert np.abs(got[:, :3] - want[idx, :3]).max() <= atol


def test_quadrotor_without_time_events_cvode_is_within_1e6_m_at_rtol_1e8(quad_module, tmp_path):
    """Issue 26's "state error at most 1e-6 m over 10 s at rtol 1e-8": the quadrotor with its
    sensors unrated has no time events (noise off), so fmpy's CVode runs 10 s without a restart.
    Measured 1.8e-7 m (8.8e-9 m at rtol 1e-10); the rated quadrotor's 1.9e-5 m is fmpy's
    CVodeReInit at each of its 100 GPS events (fmu/README.md, "Accuracy")."""
    import fmu
    world = quad_module.build(noise=False)
    unrated = [p for c in world.crafts for p in c.parts() if getattr(p, "rate", None)]
    assert unrated
    for p in unrated:
        p.rate = None
    path = tmp_path / "quad_unrated.fmu"
    fmu.export(world, path, dt=QUAD_DT, kinds=("me",), platforms=["linux64"])
    md = read_model_description(str(path))
    assert not [v for v in md.modelVariables if v.variability == "discrete"]
    thr = _throttles(quad_module)
    names, want, _ = _sim_states(quad_module, thr, 10.0)
    got, t = _simulate(path, names[:13], solver="CVode", relative_tolerance=1e-8,
                       stop_time=10.0, output_interval=0.1,
                       start_values=dict(thr, noise_enabled=False))
    idx = np.rint(t / QUAD_DT).astype(int)
    assert abs(t[-1] - 10.0) < 1e-9 and want[-1, 2] > 15.0    # 10 s, a 17.6 m climb
    assert np.abs(got[:, :3] - want[idx, :3]).max() <= 1e-6


def test_quadrotor_euler_converges_to_sim_at_first_order(quad_me, quad_module):
    thr = _throttles(quad_module, m1=1.04)
    names, want, _ = _sim_states(quad_module, thr, 1.0)
    errs = []
    for h in (QUAD_DT / 2, QUAD_DT / 4):
        got, _ = _simulate(quad_me, names[:3], solver="Euler", step_size=h, output_interval=h,
                           stop_time=1.0, start_values=dict(thr, noise_enabled=False))
        errs.append(np.abs(got[-1] - want[-1, :3]).max())
    assert errs[1] < 1e-2
    assert 1.8 < errs[0] / errs[1] < 2.2  # first order


def test_outputs_follow_sim_held_and_continuous(quad_me, quad_module):
    """Unrated outputs are evaluated at (t, x); the 10 Hz GPS is published at its tick events
    and held: at rtol 1e-12 both equal Sim's outputs at the tick times."""
    import manta
    thr = _throttles(quad_module, m1=1.04)
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=False)
    sim.reset(thr)
    outs = [c for s in sim.tick.output.slots for c in s.component_names()]
    want = [np.concatenate([np.atleast_1d(sim.outputs[s.name]) for s in sim.tick.output.slots])]
    for _ in range(250):
        y = sim.step()
        want.append(np.concatenate([np.atleast_1d(y[s.name]) for s in sim.tick.output.slots]))
    want = np.array(want)
    got, t = _simulate(quad_me, outs, solver="CVode", relative_tolerance=1e-12, stop_time=1.0,
                       output_interval=0.02, start_values=dict(thr, noise_enabled=False))
    idx = np.rint(t / QUAD_DT).astype(int)
    gps = [k for k, n in enumerate(outs) if n.startswith("quad.gps")]
    assert gps
    # fmpy records a row at an event's time before the event (the left limit): compare the
    # held GPS away from its 10 Hz events, the continuous outputs everywhere
    away = idx % 25 != 0
    cont = [k for k in range(len(outs)) if k not in gps]
    np.testing.assert_allclose(got[:, cont], want[idx][:, cont], rtol=0, atol=1e-6)
    np.testing.assert_allclose(got[away][:, gps], want[idx[away]][:, gps], rtol=0, atol=1e-6)
    held = got[:, gps]
    assert len({tuple(row) for row in held}) < len(held)  # held between its events


def test_noise_is_drawn_at_tick_events_like_sim(quad_me, quad_module):
    """With noise on, the IMU's random-walk biases (discrete states) take the same values as
    Sim's with the same seed: the same generator, block n + 1 at tick event n."""
    import manta
    thr = _throttles(quad_module)
    sim = manta.Sim(quad_module.build(), QUAD_DT, seed=5, parameters="all")
    sim.reset(thr)
    for _ in range(100):
        sim.step()
    names = [c for s in sim.tick.state.slots for c in s.component_names()]
    bias = [k for k, n in enumerate(names) if "bias" in n]
    assert bias
    got, _ = _simulate(quad_me, [names[k] for k in bias], solver="Euler", step_size=QUAD_DT / 2,
                       output_interval=QUAD_DT / 2, stop_time=0.4,
                       start_values=dict(thr, noise_seed=5))
    got = got[-1]
    want = np.array(sim.state_vector)[bias]
    assert np.any(want != 0.0)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def _model(path, md):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model
    cls = FMU2Model if md.fmiVersion == "2.0" else FMU3Model
    m = cls(guid=md.guid, unzipDirectory=extract(str(path)),
            modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    m.instantiate()
    if md.fmiVersion == "2.0":
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
    else:
        m.enterInitializationMode(startTime=0.0)
    return m


def _get(fn, n):
    """Call one of fmpy's low-level array getters (pointer, n) into a new array."""
    import ctypes
    a = np.zeros(n)
    fn(a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), n)
    return a


def _set(fn, a):
    import ctypes
    a = np.ascontiguousarray(a, dtype=float)
    fn(a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), a.size)


def test_directional_derivatives_are_the_graphs_jacobian(quad_me, quad_module):
    """d xdot/dx, d xdot/du and dy/dx from fmi*GetDirectionalDerivative against casadi's
    Jacobian of tick.dynamics at the same point."""
    import casadi as ca
    md = read_model_description(str(quad_me))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    m = _model(quad_me, md)
    thr = _throttles(quad_module, m1=1.04)
    is2 = md.fmiVersion == "2.0"
    set_real = m.setReal if is2 else m.setFloat64
    set_real([vr[k] for k in thr], list(thr.values()))
    m.exitInitializationMode()
    (m.newDiscreteStates if is2 else m.updateDiscreteStates)()
    m.enterContinuousTimeMode()
    nx = md.numberOfContinuousStates
    x = _get(m.getContinuousStates, nx)
    tick = quad_module.build().compile(QUAD_DT, parameters="all")
    u = np.array([thr[s.name] for s in tick.inputs.slots])
    p = tick.params.defaults()
    x_full = tick.state.defaults().copy()
    x_full[:nx] = x
    xs, us = ca.SX.sym("x", tick.state.size), ca.SX.sym("u", tick.inputs.size)
    xdot, _, y = tick.dynamics(0.0, xs, us, np.zeros(tick.noise.size), p)
    jac = ca.Function("jacobians", [xs, us], [ca.jacobian(xdot, xs), ca.jacobian(xdot, us),
                                        ca.jacobian(y, xs)])
    jx, ju, jy = (np.array(a) for a in jac(x_full, u))
    ders = [d.variable.valueReference for d in md.derivatives]
    states = [d.variable.derivative.valueReference for d in md.derivatives]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    gdd = m.getDirectionalDerivative
    if is2:
        for k in (0, 3, 6, 10):
            col = gdd(ders, [states[k]], [1.0])
            np.testing.assert_allclose(col, jx[:nx, k], rtol=1e-12, atol=1e-12)
        col = gdd(ders, [vr["quad.m1.throttle"]], [1.0])
        np.testing.assert_allclose(col, ju[:nx, 0], rtol=1e-12, atol=1e-12)
        ycol = gdd(outs, [states[6]], [1.0])
        np.testing.assert_allclose(ycol[:9], jy[:9, 6], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ycol[9:], 0.0)  # the held GPS
    else:
        sizes = {v.valueReference: (int(v.dimensions[0].start) if v.dimensions else 1)
                 for v in md.modelVariables}
        n_der = sum(sizes[d] for d in ders)
        col = gdd(ders, [vr["quad.m1.throttle"]], [1.0], n_der)
        np.testing.assert_allclose(col, ju[:nx, 0], rtol=1e-12, atol=1e-12)
    m.terminate()
    m.freeInstance()


def test_fmu_state_replays_model_exchange(quad_me, quad_module):
    """fmi*GetFMUstate in continuous-time mode, integrate on, restore: the same derivatives."""
    md = read_model_description(str(quad_me))
    if md.fmiVersion != "2.0":
        pytest.skip("FMI 3.0: the same core functions (manta_state.c); fmpy's FMU3Model state "
                    "calls are exercised by the fuzz worker")
    m = _model(quad_me, md)
    m.exitInitializationMode()
    m.newDiscreteStates()
    m.enterContinuousTimeMode()
    nx = md.numberOfContinuousStates
    state = m.getFMUstate()
    b = _get(m.getDerivatives, nx)
    m.setTime(0.01)
    x = _get(m.getContinuousStates, nx) + 0.1
    _set(m.setContinuousStates, x)
    a = _get(m.getDerivatives, nx)
    m.setFMUstate(state)
    np.testing.assert_array_equal(_get(m.getDerivatives, nx), b)
    m.setTime(0.01)
    _set(m.setContinuousStates, x)
    np.testing.assert_array_equal(_get(m.getDerivatives, nx), a)
    assert not np.array_equal(a, b)
    m.freeFMUstate(state)
    m.terminate()
    m.freeInstance()


def test_kinds_choose_the_interfaces(tmp_path):
    import fmu
    from fmu.errors import ExportError
    world = _falling_world()
    cs = fmu.export(world, tmp_path / "cs.fmu", dt=0.01, kinds=("cs",))
    md = read_model_description(str(cs.path))
    assert md.modelExchange is None and md.coSimulation is not None
    me = fmu.export(world, tmp_path / "me.fmu", dt=0.01, kinds="me")
    md = read_model_description(str(me.path))
    assert md.modelExchange is not None and md.coSimulation is None
    assert "model exchange" in me.summary().splitlines()[0]
    with pytest.raises(ExportError, match="kinds"):
        fmu.export(world, tmp_path / "x.fmu", dt=0.01, kinds=("ms",))
    with pytest.raises(Exception, match="co-simulation only|ModelExchange"):
        fmpy.simulate_fmu(str(cs.path), fmi_type="ModelExchange", stop_time=0.1)


def test_closed_loop_ticks_export_co_simulation_and_refuse_model_exchange(tmp_path,
                                                                         quad_module):
    """A controller traced into the tick (ClosedLoopTick) has no continuous dynamics: the
    default kinds are co-simulation only, and asking for model exchange is refused before
    anything is generated, naming the controller and the two ways out."""
    import fmu
    from fmu.errors import ExportError
    from fmu.model_exchange import default_kinds
    from manta.control import FunctionController
    world = quad_module.build(noise=False)
    hv = quad_module.hover_throttle()
    world.craft("quad").add(FunctionController(
        "ctl", lambda t, outputs, state: {"quad.m1.throttle": hv - 0.1 *
                                          state["quad.velocity"][2]}))
    tick = world.compile(QUAD_DT, parameters="all")
    assert tick.controllers and default_kinds(tick) == ("cs",)
    for kinds in (("me",), ("cs", "me"), "cs,me"):
        with pytest.raises(ExportError, match=r"controllers in it \(quad\.ctl.*kinds=\('cs',\)"
                                              r".*without its ControlPart"):
            fmu.export_tick(tick, tmp_path / "loop.fmu", kinds=kinds)
    assert not (tmp_path / "loop.fmu").exists()


def test_cs_instance_refuses_me_calls_with_a_message(ball_fmu, ctypes_host):
    """A co-simulation instance refuses the model-exchange entry points (fmi2Error, logged)."""
    import ctypes
    md = read_model_description(str(ball_fmu))
    if md.fmiVersion != "2.0":
        pytest.skip("FMI 3.0: the same core check (manta_me.c is_me)")
    h = ctypes_host.FMU(ctypes_host.unzip(str(ball_fmu)))
    c = h.instantiate()
    assert h.start(c) == ctypes_host.OK
    buf = (ctypes.c_double * 13)()
    h.lib.fmi2GetDerivatives.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
    assert h.lib.fmi2GetDerivatives(c, buf, 13) == ctypes_host.ERROR
    assert any("model-exchange function" in m for _, m in h.messages)
    h.lib.fmi2FreeInstance(c)


def test_cli_kinds_and_fmi3_arrays(tmp_path, capsys):
    from fmu.cli import main
    model = tmp_path / "ball.py"
    from tests.fmu.test_fmi3_scalars import BALL    # the falling ball as a MODEL.py
    model.write_text(BALL)
    out = tmp_path / "ball.fmu"
    assert main(["fmu", "export", str(model), "-o", str(out), "--dt", "0.01", "--kinds", "me",
                 "--fmi", "3", "--no-fmi3-arrays", "--platforms", "x86_64-linux"]) == 0
    assert "FMI 3.0 model exchange" in capsys.readouterr().out
    md = read_model_description(str(out))
    assert md.coSimulation is None and md.modelExchange is not None
    assert "ball.position[3]" in {v.name for v in md.modelVariables}
    assert main(["fmu", "export", str(model), "-o", str(out), "--dt", "0.01",
                 "--kinds", "cs,xx"]) == 1
    assert "kinds" in capsys.readouterr().err


def test_cs_master_reads_the_derivatives_at_the_current_state(ball_fmu):
    """A co-simulation master that reads every variable (the bridge's FmuStepper, observers) gets
    the derivatives at the current state, as the next tick's first stage sees them: the ball's
    der(position) is its velocity V0 - g t e_z and der(velocity) is -g e_z, after each step."""
    from fmpy import extract, instantiate_fmu
    md = read_model_description(str(ball_fmu))
    fmi3 = md.fmiVersion.startswith("3")
    refs = {v.name: v.valueReference for v in md.modelVariables}
    der_p, der_v = ("der(ball.position)", "der(ball.velocity)") if fmi3 else (
        [f"der(ball.position[{i}])" for i in (1, 2, 3)],
        [f"der(ball.velocity[{i}])" for i in (1, 2, 3)])
    inst = instantiate_fmu(extract(str(ball_fmu)), md, fmi_type="CoSimulation")
    try:
        inst.setupExperiment(startTime=0.0) if not fmi3 else None
        inst.enterInitializationMode()
        inst.exitInitializationMode()
        t = 0.0
        for _ in range(3):
            if fmi3:
                p, v = (inst.getFloat64([refs[der_p]], nValues=3),
                        inst.getFloat64([refs[der_v]], nValues=3))
            else:
                p, v = inst.getReal([refs[n] for n in der_p]), inst.getReal([refs[n] for n in der_v])
            np.testing.assert_allclose(p, np.array(V0) - G * t * np.array([0, 0, 1.0]),
                                       rtol=0, atol=1e-12)
            np.testing.assert_allclose(v, [0.0, 0.0, -G], rtol=0, atol=1e-12)
            inst.doStep(currentCommunicationPoint=t, communicationStepSize=0.1)
            t += 0.1
    finally:
        inst.terminate()
        inst.freeInstance()
