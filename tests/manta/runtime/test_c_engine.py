"""The C runtime (`manta.runtime.c_step`, `manta.runtime.c_engine.CEngine`) against the
reference `StepEngine` (manta/stepping/rules.py on casadi's VM), bit for bit: latching of rated
inputs, sample-and-hold of rated outputs, the fresh sets, the noise block of every tick, reset
and reseed with a state, `Sim.run` == the steps one by one, and the same refusals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Sim, World
from manta.runtime import c_step
from manta.runtime.c_engine import CEngine
from manta.stepping.rules import StepEngine
from manta.trace.layout import UnknownNameError
from quadrotor import hover_throttle, throttles
from sampled_world import DT, sampled_world as _world


@pytest.fixture(params=["extension", "ctypes"], autouse=True)
def call_path(request, monkeypatch):
    """Every test through the `_manta_fastcall` extension and through plain ctypes."""
    if request.param == "ctypes":
        monkeypatch.setattr(c_step, "fastcall", lambda: None)
    elif c_step.fastcall() is None:
        pytest.skip("the _manta_fastcall extension did not build here (no Python.h?)")
    return request.param


def _pair(world: World, seed: int = 4) -> tuple[Sim, Sim]:
    c, vm = Sim(world, DT, seed=seed, backend="c"), Sim(world, DT, seed=seed, backend="vm")
    assert isinstance(c.runtime, CEngine) and type(vm.runtime) is StepEngine
    return c, vm


def _same(c: Sim, vm: Sim) -> None:
    assert c.n == vm.n and c.t == vm.t
    assert np.array_equal(c.state_vector, vm.state_vector)
    assert np.array_equal(c.y, vm.y)
    assert np.array_equal(c.u_applied, vm.u_applied)
    assert c.fresh == vm.fresh


def test_the_c_runtime_steps_bit_for_bit_like_the_reference():
    c, vm = _pair(_world())
    fresh_seen = set()
    for i in range(400):
        u = throttles(hover_throttle() * (1.0 + 0.05 * math.sin(0.03 * i)))
        u["quad.s.cmd"] = math.cos(0.11 * i)   # changes every tick: the 30 Hz latch shows
        if i % 3:
            yc, yv = c.step(u), vm.step(u)
        else:   # the array loop on the same rules
            for sim in (c, vm):
                sim.set_inputs(u)
                sim.advance()
            yc, yv = c.outputs, vm.outputs
        assert yc.keys() == yv.keys()
        assert all(np.array_equal(yc[k], yv[k]) for k in yc)
        _same(c, vm)
        fresh_seen.add(c.fresh)
    assert len(fresh_seen) >= 3   # the GPS (10 Hz) and echo (7 Hz) windows were both seen
    latched = c.u_applied[c.input_names.index("quad.s.cmd")]
    assert latched != c.u[c.input_names.index("quad.s.cmd")]   # held since the window began


def test_reset_and_reseed_with_a_state_agree():
    c, vm = _pair(_world())
    start = {"quad.position": [1.0, -2.0, 3.0], "quad.attitude": [2.0, 0.0, 0.0, 0.0],
             "quad.s.cmd": 0.5}
    for sim in (c, vm):
        sim.run(50 * DT, inputs=throttles(0.7))
        sim.reseed(11, start)
    _same(c, vm)
    assert np.array_equal(c.state["quad.attitude"], [1.0, 0.0, 0.0, 0.0])
    for _ in range(60):
        c.step(throttles(0.71))
        vm.step(throttles(0.71))
    _same(c, vm)
    for sim in (c, vm):
        sim.reset()
    _same(c, vm)


def test_run_in_c_equals_the_steps_one_by_one_and_the_vm_run():
    world = _world()
    c, vm = _pair(world)
    u = {**throttles(0.72), "quad.s.cmd": 0.25}
    n = 2500   # two chunks and a remainder
    traj_c, traj_vm = c.run(n * DT, inputs=u), vm.run(n * DT, inputs=u)
    one = Sim(world, DT, seed=4, backend="c")
    one.set_inputs(u)
    rows = [one.state_vector.copy()]
    for _ in range(n):
        one.advance()
        rows.append(one.state_vector.copy())
    assert np.array_equal(traj_c["quad.position"], np.array(rows)[:, :3])
    for name in traj_vm.keys():
        assert np.array_equal(traj_c[name], traj_vm[name]), name
    for name in traj_vm.fresh:
        assert np.array_equal(traj_c.fresh[name], traj_vm.fresh[name]), name
    _same(c, vm)
    _same(c, one)


def test_refusals_are_the_references_messages_and_keep_the_state():
    c, vm = _pair(_world())
    messages = []
    for sim in (c, vm):
        sim.run(5 * DT, inputs=throttles(0.7))
        before = sim.state_vector.copy()
        sim.set_inputs({"quad.s.scale": -1.0})
        with pytest.raises(FloatingPointError, match="non-finite") as e:
            sim.step()
        assert np.array_equal(sim.state_vector, before) and sim.n == 5
        messages.append(str(e.value))
        sim.u[:] = np.nan   # an array input the step refuses
        with pytest.raises(FloatingPointError, match=r"input \['quad.m1.throttle'"):
            sim.advance()
    assert messages[0] == messages[1] and "output ['quad.s.root']" in messages[0]


def test_a_refused_tick_stops_the_c_run_there():
    sim = Sim(_world(), 0.01, backend="c")
    sim.run(3 * 0.01, inputs=throttles(0.7))
    sim.set_inputs({"quad.s.scale": -1.0})
    with pytest.raises(FloatingPointError, match=r"Sim.run: the outputs became non-finite in "
                                                 r"the step from t=0.03 s"):
        sim.run(10 * 0.01)
    assert sim.n == 3


def test_inputs_are_checked_before_anything_is_written(call_path):
    c, vm = _pair(_world())
    for sim in (c, vm):
        assert (getattr(sim.runtime.kernel, "stepper", None) is not None) == (
            call_path == "extension" and sim is c)
        before = sim.u.copy()
        with pytest.raises(UnknownNameError, match="no slot named 'quad.m9.throttle'"):
            sim.step({"quad.m1.throttle": 0.5, "quad.m9.throttle": 0.5})
        with pytest.raises(ValueError, match="input 'quad.m2.throttle' must be finite"):
            sim.step({"quad.m1.throttle": 0.5, "quad.m2.throttle": float("nan")})
        assert np.array_equal(sim.u, before) and sim.n == 0
        sim.step({"quad.m1.throttle": 1, "quad.s.cmd": np.float64(0.5)})  # not floats: Python
    _same(c, vm)
    assert isinstance(c.outputs["quad.s.echo"], np.float64)
    y = c.step()
    assert type(y["quad.s.echo"]) is np.float64 and y["quad.imu.gyro"].shape == (3,)
    assert y["quad.imu.gyro"].flags.writeable and not c.y.flags.writeable


def test_the_c_run_across_chunks_and_after_steps_equals_one_call(monkeypatch):
    """Sim.run's C loop in chunks of 7 ticks, started mid-window (after 13 steps), keeps the
    same trajectory and fresh masks (recorded by the C per tick, sample 0 from the schedule)
    as one call and as the VM."""
    from manta.stepping import sim as sim_module
    world = _world()
    u = {**throttles(0.71), "quad.s.cmd": -0.5}
    sims = [Sim(world, DT, seed=9, backend=b) for b in ("c", "c", "vm")]
    for s in sims:
        for _ in range(13):
            s.step(u)
    whole, vm = sims[0].run(60 * DT), sims[2].run(60 * DT)
    monkeypatch.setattr(sim_module, "_C_RUN_CHUNK", 7)
    chunked = sims[1].run(60 * DT)
    for traj in (chunked, vm):
        assert np.array_equal(traj.t, whole.t)
        for name in whole.keys():
            assert np.array_equal(traj[name], whole[name]), name
        for name, mask in whole.fresh.items():
            assert mask.dtype == bool and np.array_equal(traj.fresh[name], mask), name
    assert not whole.fresh["quad.s.echo"].all() and whole.fresh["quad.s.echo"].any()
    _same(sims[0], sims[1])


def test_run_ticks_refuses_arrays_it_cannot_write_before_any_tick():
    sim = Sim(_world(), DT, backend="c")
    rt, sizes, k = sim.runtime, sim.tick.sizes, 5
    good = [np.zeros((k, sizes[m])) for m in ("x", "y", "u")]
    flags = np.zeros((k, len(sim.tick.output.slots)), dtype=np.uint8)
    bad_cases = [(np.zeros((k, sizes["x"]), dtype=np.float32), *good[1:], flags),
                 (np.zeros((k + 1, sizes["x"])), *good[1:], flags),
                 (np.zeros((sizes["x"], k)).T, *good[1:], flags),
                 (*good, np.zeros((k, len(sim.tick.output.slots)))),
                 (*good, flags[:, :1].copy())]
    readonly = good[1].copy()
    readonly.flags.writeable = False
    bad_cases.append((good[0], readonly, good[2], flags))
    for X, Y, U, F in bad_cases:
        with pytest.raises(ValueError, match="run_ticks: .*C-ordered"):
            rt.run_ticks(k, X, Y, U, F)
        assert sim.n == 0
    rt.run_ticks(k, *good, flags)
    assert sim.n == k and np.array_equal(good[0][-1], sim.state_vector)
    assert np.array_equal(flags[-1], [s.name in sim.fresh for s in sim.tick.output.slots])


def test_the_inlined_tick_body_steps_like_casadis_function_call(monkeypatch):
    """The runtime with casadi's straight-line body inlined (`tick_body`) and the one calling
    casadi's generated function (where the body is not plain code) give the same bits."""
    world = _world()
    inlined = Sim(world, DT, seed=3, backend="c")
    monkeypatch.setattr(c_step, "tick_body", lambda src: None)
    called = Sim(world, DT, seed=3, backend="c")
    assert isinstance(called.runtime, CEngine)
    assert called.runtime.kernel.ctick is not inlined.runtime.kernel.ctick
    u = {**throttles(0.73), "quad.s.cmd": 0.4}
    a, b = inlined.run(300 * DT, inputs=u), called.run(300 * DT, inputs=u)
    for name in a.keys():
        assert np.array_equal(a[name], b[name]), name
    _same(inlined, called)


def test_tick_body_takes_only_plain_straight_line_code():
    import casadi as ca
    from manta.runtime.backend import generate_c
    x = ca.SX.sym("x", 2)
    plain = ca.Function("f", [x], [ca.vertcat(x[0] * x[1], ca.sqrt(x[0]))])
    body = c_step.tick_body(generate_c(plain, "f"))
    assert body is not None and "A0[1]" in body and "R0[1]=" in body and "arg" not in body
    inner = ca.Function("g", [x], [x * 2])
    m = ca.MX.sym("m", 2)
    calls = ca.Function("h", [m], [inner(m) + 1])   # an MX graph calls g: casadi_f1(...)
    assert "casadi_f1" in generate_c(calls, "h")
    assert c_step.tick_body(generate_c(calls, "h")) is None


def test_the_c_runtime_draws_the_gps_noise_only_for_its_fixes():
    """The quadrotor's GPS position noise (read only by the 10 Hz GPS) is drawn only for the
    ticks that publish a fix; every published number stays the reference's."""
    from manta.stepping.noise import noise_rates
    c, vm = _pair(_world())
    gps = noise_rates(c.tick) == 10.0
    assert gps.sum() == 3
    w = c.runtime.kernel.w
    seen = []
    for _ in range(30):
        before = w.copy()
        c.step(throttles(0.7))
        vm.step(throttles(0.7))
        _same(c, vm)
        fix = "quad.gps.position" in c.fresh
        assert np.array_equal(w[gps], vm.runtime.kernel.w[gps]) or not fix
        assert np.array_equal(w[gps], before[gps]) != fix
        assert np.array_equal(w[~gps], vm.runtime.kernel.w[~gps])
        seen.append(fix)
    assert 0 < sum(seen) < len(seen)


def test_a_state_that_overflows_is_refused_first_like_the_reference():
    """A finite but huge throttle overflows the new state (and the outputs): the C runtime's
    check, summed in the inlined tick, refuses it as the state, with the reference's message,
    in a step and in a run."""
    c, vm = _pair(_world())
    messages = []
    for sim in (c, vm):
        sim.run(4 * DT, inputs=throttles(0.7))
        before = sim.state_vector.copy()
        sim.set_inputs({"quad.m1.throttle": 1e200})
        with pytest.raises(FloatingPointError, match="non-finite") as e:
            sim.step()
        messages.append(str(e.value))
        assert np.array_equal(sim.state_vector, before) and sim.n == 4
    assert messages[0] == messages[1] and "state" in messages[0]
    with pytest.raises(FloatingPointError, match=r"Sim.run: the state became non-finite"):
        c.run(10 * DT)
    assert c.n == 4
