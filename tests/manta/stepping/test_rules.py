"""The one runtime (manta.stepping.rules): Sim, BatchSim and the EKF follow the same step rules, and
the drifts between their former copies stay fixed. Each test failed before the runtime."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.estimation import EKF
from manta.ir import CraftFrame, Scalar, Wrench
from manta.trace.layout import UnknownNameError
from manta.parts import Input, Mass, Output, Part, PartUpdate
from quadrotor import build, hover_throttle, throttles


class _Reciprocal(Part):
    """An output that is 1/gain: non-finite outputs from a finite state (gain = 0)."""

    gain = Input(1.0)
    inverse = Output()

    def update(self, ctx):
        g = Scalar.coerce(self.gain)
        return PartUpdate(Wrench.zero(CraftFrame), outputs={"inverse": Scalar(1.0) / g})


def _reciprocal_world() -> World:
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(1, 1, 1)))
    c.add(_Reciprocal("r"))
    return w


def test_run_checks_the_outputs_like_step():
    """Sim.run's compiled rollout refused only a non-finite state; Sim.step also the outputs."""
    for runner in (lambda s: s.step(), lambda s: s.run(1000 * s.dt)):
        sim = Sim(_reciprocal_world(), 0.01)
        sim.set_inputs({"c.r.gain": 0.0})
        before = sim.state_vector.copy()
        with pytest.raises(FloatingPointError, match="non-finite"):
            runner(sim)
        assert np.array_equal(sim.state_vector, before) and sim.n == 0


def test_reseed_starts_over_with_a_state_in_sim_and_batch():
    """BatchSim.reseed only set the seeds of the next reset; Sim.reseed reset with a state."""
    w = build()
    start = {"quad.position": [1.0, 2.0, 3.0]}
    sim, bat = Sim(w, 0.01, seed=0), Sim(w, 0.01, batch=2, seed=0, backend="vm")
    sim.step(throttles(hover_throttle()))
    bat.step(throttles(hover_throttle()))
    sim.reseed(7, start)
    bat.reseed(7, start)
    assert sim.n == bat.n == 0 and list(bat.seeds) == [7, 8]
    assert np.array_equal(sim.state["quad.position"], [1.0, 2.0, 3.0])
    assert np.array_equal(bat.state["quad.position"], [[1.0, 2.0, 3.0]] * 2)
    y_sim = sim.step(throttles(hover_throttle()))
    y_bat = bat.step(throttles(hover_throttle()))
    assert np.allclose(y_bat["quad.imu.gyro"][0], y_sim["quad.imu.gyro"], rtol=0, atol=1e-12)
    with pytest.raises(ValueError):   # a refused state keeps the old seed
        bat.reseed(9, {"quad.position": [np.nan, 0, 0]})
    assert list(bat.seeds) == [7, 8]


@pytest.mark.parametrize("make", ["sim", "batch", "ekf"])
def test_an_unknown_name_is_one_error_type_everywhere(make):
    """Sim raised KeyError, BatchSim ValueError for the same unknown name in reset."""
    w = build()
    obj = {"sim": lambda: Sim(w, 0.01), "batch": lambda: Sim(w, 0.01, batch=2, backend="vm"),
           "ekf": lambda: EKF(w, 0.01, backend="vm")}[make]()
    with pytest.raises(UnknownNameError, match="'quad.velocty' is not a state") as e:
        obj.reset({"quad.velocty": [0, 0, 0]})
    assert isinstance(e.value, KeyError) and isinstance(e.value, ValueError)
    setter = obj.set_inputs if make != "ekf" else obj.runtime.set_inputs
    with pytest.raises(UnknownNameError, match="no slot named 'quad.m9.throttle'"):
        setter({"quad.m9.throttle": 0.5})


def test_the_ekf_refuses_a_zero_quaternion_like_sim():
    """The EKF normalised a zero quaternion into NaN silently where Sim refused it."""
    w = build()
    for obj in (Sim(w, 0.01), EKF(w, 0.01, backend="vm")):
        with pytest.raises(ValueError, match="non-zero quaternion"):
            obj.reset({"quad.attitude": [0, 0, 0, 0]})
        assert np.isfinite(obj.state["quad.attitude"]).all()


def test_the_array_loop_equals_the_dict_loop():
    w = build()
    a, b = Sim(w, 0.01, seed=3), Sim(w, 0.01, seed=3)
    u = np.full(4, hover_throttle() * 1.01)
    assert a.input_names == ("quad.m1.throttle", "quad.m2.throttle", "quad.m3.throttle",
                             "quad.m4.throttle")
    for _ in range(120):  # past a GPS fix (rated output) and its holds
        a.u[:] = u
        a.step()
        y = b.step(throttles(hover_throttle() * 1.01))
        got = a.y
        for s in a.tick.output.slots:
            assert np.array_equal(got[s.index], np.atleast_1d(y[s.name])), s.name
    assert len(a.output_names) == a.y.size and not a.y.flags.writeable
    assert a.fresh == b.fresh


def test_a_non_finite_array_input_is_refused_by_the_step_and_the_state_kept():
    sim = Sim(build(), 0.01)
    sim.step()
    before = sim.state_vector.copy()
    sim.u[0] = np.nan
    with pytest.raises(FloatingPointError, match=r"input \['quad.m1.throttle'\]"):
        sim.step()
    assert np.array_equal(sim.state_vector, before) and sim.n == 1


def test_batch_array_views_are_copy_first():
    w = build()
    bat = Sim(w, 0.01, batch=3, backend="vm")
    bat.u[:] = hover_throttle()
    bat.u[1, 0] = 0.0
    bat.step()
    assert bat.u.shape == (3, 4) and bat.y.shape == (3, bat.tick.output.size)
    assert np.array_equal(bat.inputs["quad.m1.throttle"], [hover_throttle(), 0.0,
                                                           hover_throttle()])


def test_the_euler_step_follows_the_declared_velocity():
    """Semi-implicit Euler advances a position with the velocity its slot declares."""
    w = World()
    c = w.add(Craft("c", velocity=(1.0, 2.0, 3.0)))
    c.add(Mass("body", mass=1.0, moi=(1, 1, 1)))
    sim = Sim(w, 0.1, integrator="euler", noise=False)
    sim.step()
    assert np.allclose(sim.state["c.position"], [0.1, 0.2, 0.3], rtol=0, atol=1e-15)


def test_the_default_backend_is_compiled_c_where_a_compiler_exists(monkeypatch):
    from manta.runtime.backend import compiler, resolve
    monkeypatch.delenv("MANTA_BACKEND", raising=False)
    assert resolve("auto") == ("c" if compiler() else "vm")
    monkeypatch.setenv("MANTA_BACKEND", "vm")
    assert resolve("auto") == "vm" and resolve("c") == "c"
    monkeypatch.setenv("MANTA_BACKEND", "gpu")
    with pytest.raises(ValueError, match="MANTA_BACKEND='gpu'"):
        resolve("auto")


def test_compiled_c_steps_like_the_vm_and_run_like_step():
    """The default backend where a compiler exists; Sim.run's rollout == the steps one by one."""
    w = build()
    c, vm = Sim(w, 0.01, seed=2, backend="c"), Sim(w, 0.01, seed=2, backend="vm")
    for _ in range(30):
        yc, yv = c.step(throttles(0.6)), vm.step(throttles(0.6))
    for name in yv:
        np.testing.assert_allclose(yc[name], yv[name], rtol=0, atol=1e-12)
    c.reset()
    traj = c.run(1000 * c.dt, inputs=throttles(0.6))
    c.reset()
    c.set_inputs(throttles(0.6))
    for _ in range(1000):
        c.step()
    assert np.array_equal(traj["quad.position"][-1], c.state["quad.position"])
    assert np.array_equal(traj["quad.gps.position"][-1], c.outputs["quad.gps.position"])


def test_the_schedule_answers_due_for_any_tick_order():
    """RateSchedule's next-due cache agrees with manta.stepping.rates.due, whatever order the ticks
    come in (sequential steps, a rollout's jump, a reset back to 0)."""
    from manta.stepping.rates import due
    from manta.stepping.rules import RateSchedule
    tick = Sim(build(), 0.004).tick
    sched = RateSchedule(tick.inputs, tick.output, tick.dt)
    rng = np.random.default_rng(0)
    order = list(range(200)) + [1000, 1001, 0, 5, 4, 25, 26, 3000] + \
        rng.integers(0, 5000, 300).tolist()
    for n in order:
        assert sched._due_flags(n) == (due(n, tick.dt, 10.0),), n
