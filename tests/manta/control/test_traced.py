"""Controllers in the tick (manta.control.traced, manta.trace.closed_loop): the example
quadrotor's controller traced and from Python give the same runs (one craft and a batch, noise
on), a batch copy is the single craft's run, controllers that cannot be traced are told why in
one line, and what the tick cannot do is refused naming the controller."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import quadrotor as q
from manta import Sim
from manta.control import (ControlPart, ControlUpdate, FunctionController, plan, prepare,
                           python_inputs, start)
from manta.parts import Parameter
from manta.trace.closed_loop import ClosedLoopTick, ControlTraceError

DT = 0.004
COMPARED = ("quad.position", "quad.velocity", "quad.attitude", "quad.angular_velocity")


def _traced(noise: bool = True):
    return q.add_controller(q.build(noise=noise))


def test_traced_and_python_paths_give_the_same_run_with_noise():
    py = Sim(q.build(), DT, seed=11)
    tp = q.climb_and_hover(py, 3.0)
    tr = Sim(_traced(), DT, seed=11)
    assert isinstance(tr.tick, ClosedLoopTick)
    tt = q.climb_and_hover_traced(tr, 3.0)
    for name in COMPARED:
        np.testing.assert_allclose(tt[name], tp[name], rtol=0, atol=1e-12, err_msg=name)
    # the command outputs are the inputs the Python run records (its last sample repeats),
    # and run_in_tick records them as the inputs
    for rotor, *_ in q.ROTORS:
        for got in (tt[f"quad.controller.{rotor}_throttle"], tt[f"quad.{rotor}.throttle"]):
            np.testing.assert_allclose(got[:-1], tp[f"quad.{rotor}.throttle"][:-1], rtol=0,
                                       atol=1e-12)
    assert abs(tt["quad.position"][-1, 2] - q.TARGET_ALTITUDE) < 0.1   # it flew the climb


def test_without_start_the_first_command_reads_the_noise_free_outputs():
    """A plain reset leaves the held outputs unprimed: the first step reads the reset state's
    outputs without noise, so with noise off a reset and `start` give the same run."""
    a, b = Sim(_traced(noise=False), DT), Sim(_traced(noise=False), DT)
    a.reset()
    start(b)
    ta, tb = a.run(1.0), b.run(1.0)
    np.testing.assert_array_equal(ta["quad.position"], tb["quad.position"])
    assert a.state["quad.controller.primed"] == 1.0    # every step primes it


def test_batch_matches_the_python_batch_and_each_copy_its_single_craft():
    n, seed = 3, 5
    batch = Sim(_traced(), DT, batch=n, seed=seed)
    start(batch)
    tb = batch.run(1.0)
    pyb = Sim(q.build(), DT, batch=n, seed=seed)
    tp = pyb.run(1.0, inputs=python_inputs(pyb, q.controller))
    np.testing.assert_allclose(tb["quad.position"], tp["quad.position"], rtol=0, atol=1e-12)
    one = Sim(_traced(), DT, seed=0)
    start(one, seed=seed + 1)     # reseeded: the copy's stream
    t1 = one.run(1.0)
    np.testing.assert_array_equal(tb["quad.position"][1], t1["quad.position"])


def numpy_controller(t, outputs, state):
    z = state["quad.position"][..., 2]
    return {"quad.m1.throttle": np.minimum(z, 1.0)}


def branching_controller(t, outputs, state):
    return {"quad.m1.throttle": 0.7 if t > 1.0 else 0.0}


def test_a_numpy_controller_runs_in_python_and_the_line_says_where():
    world = q.build()
    p = plan(numpy_controller, world, DT)
    assert not p.traced and p.part is None
    line = p.line
    assert "\n" not in line
    assert line.startswith("numpy_controller (") and "runs in Python, not in the tick" in line
    assert "state[\"quad.position\"][..., 2]" in line and "manta.control.ops" in line
    b = plan(branching_controller, world, DT).line
    assert "0.7 if t > 1.0 else 0.0" in b and "truth value" in b
    assert [p.name for p in world.craft("quad").parts()].count("controller") == 0  # untouched


def test_a_float_of_a_symbol_is_caught_as_nan():
    def floats(t, outputs, state):
        return {"quad.m1.throttle": float(state["quad.position"][2]) * 0.1 + 0.5}
    p = plan(floats, q.build(), DT)
    assert not p.traced and "['quad.m1.throttle'] are NaN" in p.line


def test_the_example_controller_plans_traced():
    world = q.build()
    p = plan(q.controller, world, DT)
    assert p.traced and p.craft == "quad", p.line
    assert "traced into the tick" in p.line


def test_a_rated_output_is_refused_in_the_tick_and_planned_in_python():
    def gps_controller(t, outputs, state):
        return {"quad.m1.throttle": outputs["quad.gps.position"][2]}
    world = q.build()
    p = plan(gps_controller, world, DT)
    assert not p.traced and "'quad.gps.position', published at 10 Hz" in p.line
    world.craft("quad").add(FunctionController("ctl", gps_controller))
    with pytest.raises(ControlTraceError, match="FunctionController 'ctl'.*10 Hz"):
        world.compile(DT)


class _Bad(ControlPart):
    which = Parameter(0)

    def control(self, ctx):
        return ControlUpdate({"quad.m9.throttle": 1.0, "quad.m1.throttle": [1.0, 2.0],
                              "quad.m2.throttle": 0.5})


def test_every_command_problem_is_listed_naming_the_controllers():
    world = q.build(noise=False)
    world.craft("quad").add(_Bad("bad"))
    world.craft("quad").add(FunctionController(
        "other", lambda t, outputs, state: {"quad.m2.throttle": 0.1}))
    with pytest.raises(ControlTraceError) as e:
        world.compile(DT)
    msg = str(e.value)
    assert "_Bad 'bad': commands 'quad.m9.throttle', which is not an input" in msg
    assert "'quad.m1.throttle' 2 number(s); it takes 1" in msg
    assert "FunctionController 'other': commands 'quad.m2.throttle', which _Bad 'bad'" in msg


def test_a_controller_must_take_three_or_four_arguments():
    with pytest.raises(TypeError, match="takes \\(t, outputs, state\\)"):
        FunctionController("c", lambda t, outputs: {})


def test_a_world_without_controllers_compiles_to_the_plain_tick():
    tick = q.build(noise=False).compile(DT)
    assert not isinstance(tick, ClosedLoopTick)


def test_prepare_attaches_a_traceable_controller_and_leaves_the_rest_to_python():
    world = q.build(noise=False)
    p = prepare(world, q.controller, DT)
    assert p.traced and isinstance(world.compile(DT), ClosedLoopTick)
    other = q.build(noise=False)
    p2 = prepare(other, numpy_controller, DT)
    assert not p2.traced and not isinstance(other.compile(DT), ClosedLoopTick)


PYTHON_ONLY = """from quadrotor import build, dispersions, metrics, record
import quadrotor


def controller(t, outputs, state):
    if t < 0.0:     # a Python `if` on the time: numbers only, so this one runs in Python
        raise ValueError("negative time")
    return quadrotor.controller(t, outputs, state)
"""


def test_a_campaign_runs_a_traceable_controller_in_the_tick_and_says_so(tmp_path):
    """The example's campaign with its controller in the tick, against the same controller
    stopped from tracing (Python, the fast array path): the same metrics, and the report
    says where each ran. A replay of a run flies the traced loop too."""
    from manta.model_file import load_model
    traced = load_model(Path(q.__file__)).campaign(runs=4, duration=2.0, client="serial",
                                                     progress=False, seed=3)
    model_file = tmp_path / "python_quad.py"
    model_file.write_text(PYTHON_ONLY)
    python = load_model(model_file).campaign(runs=4, duration=2.0, client="serial",
                                             progress=False, seed=3)
    assert "controller controller (" in str(traced.report)
    assert "traced into the tick" in str(traced.report)
    assert "runs in Python, not in the tick: `if t < 0.0:` (line 6)" in str(python.report)
    for name in ("peak_tilt_deg", "quad.body.mass"):
        np.testing.assert_allclose(np.asarray(traced[name]), np.asarray(python[name]),
                                   rtol=0, atol=1e-9)
    again = traced.replay(2)
    assert abs(again["quad.position"][-1, 2] - 2.0) < 0.5     # climbing towards 2 m
    assert again["quad.m1.throttle"].min() > 0.1             # the commands, as applied


def test_model_run_and_manta_run_fly_the_traced_controller(capsys):
    from manta.cli.command import main
    from manta.model_file import load_model
    model = load_model(Path(q.__file__))
    sim, p = model.simulator(DT, seed=1)
    assert p.traced and isinstance(sim.tick, ClosedLoopTick)
    traj = model.run(3.0, dt=DT, seed=1)
    ref = Sim(q.build(), DT, seed=1)
    np.testing.assert_allclose(traj["quad.position"], q.climb_and_hover(ref, 3.0)["quad.position"],
                               rtol=0, atol=1e-12)
    assert main(["run", q.__file__, "--duration", "1", "--no-plot"]) == 0
    assert "controller controller (" in capsys.readouterr().err
