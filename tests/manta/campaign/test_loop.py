"""A campaign's fast closed loop (`BatchSim.run_arrays` driven by `ArrayControl`) computes the
dict path's trajectories bit for bit, refuses what the dict path refuses, and a campaign's
table does not depend on how many workers ran it nor on how its runs were chunked."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from manta.campaign import ArrayControl
from manta.campaign.chunks import chunk_size
from manta.model_file import load_model
from manta.stepping.batch import BatchSim
from manta.trace.layout import UnknownNameError

QUAD = Path(__file__).resolve().parents[3] / "examples" / "quadrotor.py"
DT = 0.01


@pytest.fixture(scope="module")
def model():
    return load_model(QUAD)


def _sim(model, n=5):
    """n copies of the example quadrotor with dispersed masses (a promoted parameter)."""
    sim = BatchSim(model.world(), DT, batch=n, parameters=["quad.body.mass"], nonfinite="mark")
    sim.reseed(40, {"quad.body.mass": np.linspace(1.4, 1.6, n)})
    return sim


def _same(a, b):
    for kind in ("states", "outputs", "inputs"):
        for name, v in getattr(a, kind).items():
            np.testing.assert_array_equal(getattr(b, kind)[name], v, err_msg=name)


def test_campaign_fast_path_equals_dict_path(model):
    """The example's controller over 1.5 s (its altitude step at 1 s included), noise on."""
    sim = _sim(model)
    by_dict = sim.run(1.5, inputs=model.drive(sim))
    sim.reseed(40, {"quad.body.mass": np.linspace(1.4, 1.6, 5)})
    by_arrays = sim.run_arrays(1.5, control=ArrayControl(model.inputs.controller(), sim))
    _same(by_dict, by_arrays)
    assert np.all(by_arrays["quad.position"][:, -1, 2] > 0.3)   # it is climbing to 2 m


def _switching(t, outputs, state):
    """Commands whose names and shapes change between steps: one value for all copies, then
    one per copy, then a subset of the rotors (the others keep their last command)."""
    names = [f"quad.m{k}.throttle" for k in range(1, 5)]
    if t < 0.05:
        return {n: 0.7 for n in names}
    if t < 0.1:
        return {n: 0.7 + 0.01 * state["quad.position"][:, 2] for n in names}
    return {names[0]: np.full(len(state["quad.position"]), 0.75)} if t < 0.15 else None


def test_campaign_fast_path_follows_changing_commands(model):
    sim = _sim(model)
    by_dict = sim.run(0.2, inputs=lambda t, outputs: _switching(t, sim.outputs, sim.state))
    sim.reseed(40, {"quad.body.mass": np.linspace(1.4, 1.6, 5)})
    _same(by_dict, sim.run_arrays(0.2, control=ArrayControl(_switching, sim)))


@pytest.mark.parametrize("bad, error, match", [
    ({"quad.m1.throttle": np.nan}, ValueError, "finite"),
    ({"quad.m1.throttle": np.array([0.7, 0.7, np.inf, 0.7, 0.7])}, ValueError, "finite"),
    ({"quad.m9.throttle": 0.7}, UnknownNameError, "m9"),
    ({"quad.m1.throttle": np.zeros(3)}, ValueError, "shape"),
])
def test_campaign_fast_path_refuses_what_set_inputs_refuses(model, bad, error, match):
    """A bad command after good ones: the same error as `sim.set_inputs`, nothing written."""
    sim = _sim(model)

    def controller(t, outputs, state):
        return {"quad.m1.throttle": np.full(5, 0.7)} if sim.n < 3 else bad
    control = ArrayControl(controller, sim)
    with pytest.raises(error, match=match):
        sim.run_arrays(0.1, control=control)
    assert sim.n == 3
    np.testing.assert_array_equal(sim.inputs["quad.m1.throttle"], np.full(5, 0.7))
    with pytest.raises(error, match=match):
        sim.set_inputs(bad)   # the dict path's own refusal, for comparison


def test_campaign_fast_path_controller_sees_the_dict_layout(model):
    """The controller's arrays have the shapes, order and values of `sim.state` / `sim.outputs`
    (so any numpy code computes the same on both), and only the slots it reads are copied."""
    sim = _sim(model, n=3)
    seen = []

    def controller(t, outputs, state):
        seen.append((sim.state, sim.outputs, dict(state), dict(outputs)))
        return None
    sim.run_arrays(0.03, control=ArrayControl(controller, sim))
    for want_state, want_out, state, out in seen:
        for want, got in ((want_state, state), (want_out, out)):
            assert list(got) == list(want)
            for name, v in want.items():
                assert got[name].shape == v.shape and got[name].flags.c_contiguous
                np.testing.assert_array_equal(got[name], v)
    control = ArrayControl(lambda t, o, s: {"quad.m1.throttle": s["quad.position"][:, 2]}, sim)
    control(sim.t)
    assert "quad.velocity" in control.state and "quad.nope" not in control.state
    assert list(control.state.taken) == ["quad.position"] and not control.outputs.taken


def test_campaign_table_does_not_depend_on_workers_or_chunks(model, cluster):
    """The example's campaign (its controller, dispersions and metrics): serially in one
    chunk and in chunks of 5, on the shared 2-worker cluster in chunks of 4, and on the
    campaign's own local cluster of 2 workers (from its fork server) with its default chunks."""
    kw = dict(runs=12, duration=1.2, dt=DT, seed=5)
    tables = {"serial, one chunk": model.campaign(client="serial", chunk=12, **kw),
              "serial, chunks of 5": model.campaign(client="serial", chunk=5, **kw),
              "2 workers, chunks of 4": model.campaign(client=cluster, chunk=4, **kw),
              "own cluster, 2 workers": model.campaign(workers=2, **kw)}
    ref = tables.pop("serial, one chunk")
    assert ref.report.chunks == 1 and set(np.asarray(ref["status"])) == {"ok"}
    assert np.all(np.isfinite(ref["peak_tilt_deg"]))
    for what, res in tables.items():
        assert list(res.columns) == list(ref.columns), what
        for name in ref.columns:
            np.testing.assert_array_equal(res[name], ref[name], err_msg=f"{what}: {name}")
    own = tables["own cluster, 2 workers"].report
    assert own.workers == 2 and own.chunks == 6 and len(own.work) == 2


def test_campaign_replay_equals_its_row(model):
    """A run replayed alone (the dict path, a batch of one) gives its row's metrics exactly."""
    res = model.campaign(runs=4, duration=1.2, dt=DT, seed=9, client="serial")
    import quadrotor as q
    for k in (0, 3):
        traj = res.replay(k)
        assert q.peak_tilt(traj) == res["peak_tilt_deg"][k]


@pytest.mark.parametrize("runs, workers, size, chunks", [
    (4000, 1, 250, 16), (4000, 2, 250, 16), (4002, 2, 251, 16), (30, 4, 2, 15), (3, 2, 1, 3)])
def test_campaign_chunks_are_equal_whole_rounds(runs, workers, size, chunks):
    """At most 256 runs a chunk (the memory budget allows that here), at least 4 chunks per
    worker where there are runs enough, all of one size but the last, their number rounded up
    to whole rounds of the workers where chunks of one size allow it (not for 30 runs on 4):
    1 and 2 workers get the same 16 chunks of the README's 4000 runs."""
    got = chunk_size(None, runs, 30.0, 0.004, workers, ["quad.position"], 1)
    assert (got, math.ceil(runs / got)) == (size, chunks)


def test_campaign_report_phases_and_work(model):
    res = model.campaign(runs=6, duration=0.3, dt=DT, client="serial", chunk=3)
    rep = res.report
    start, chunks, finish = rep.phases()
    assert min(start, chunks, finish) >= 0.0
    assert start + chunks + finish == pytest.approx(rep.seconds, rel=1e-6)
    (share,) = rep.work.values()
    # building is CPU time (process_time), part of the chunks' CPU seconds, not of their wall
    assert share.chunks == 2 and 0.0 <= share.build_seconds <= share.cpu_seconds
    assert share.process_cpu >= share.cpu_seconds > 0.0 and rep.main_cpu >= share.cpu_seconds
    assert "2 chunk(s)" in rep.work_split() and "building" in rep.work_split()


def test_run_arrays_catches_a_non_finite_command_in_the_step(model):
    """`run_arrays` itself checks nothing: a NaN written into `sim.u` is the step's finite
    check's to find (a diverged copy with nonfinite="mark", frozen at its last state)."""
    sim = _sim(model)

    def control(t):
        sim.u[:, :] = 0.7
        if sim.n == 4:
            sim.u[2, 0] = np.nan
    traj = sim.run_arrays(0.1, control=control)
    np.testing.assert_array_equal(sim.diverged, [False, False, True, False, False])
    z = traj["quad.position"][:, :, 2]
    assert np.all(z[2, 5:] == z[2, 4]) and np.all(np.isfinite(z))
