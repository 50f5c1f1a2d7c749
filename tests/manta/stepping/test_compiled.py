"""The C runtime (`manta.runtime.c_step`, `manta.stepping.compiled.CRuntime`) against the
reference `Runtime` (manta/stepping/rules.py on casadi's VM), bit for bit: latching of rated
inputs, sample-and-hold of rated outputs, the fresh sets, the noise block of every tick, reset
and reseed with a state, `Sim.run` == the steps one by one, and the same refusals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Sim, World
from manta.runtime import c_step
from manta.stepping.compiled import CRuntime
from manta.stepping.rules import Runtime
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
    assert isinstance(c.runtime, CRuntime) and type(vm.runtime) is Runtime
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
