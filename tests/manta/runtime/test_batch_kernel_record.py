"""BatchSim.run's record kept by the batch kernel's C loop (`manta_rec`,
csrc/manta_batch_tick.c) against the reference StepEngine's run recorded in Python (backend
"vm"), bit for bit: every sample of the state, the held outputs (rated ones too), the applied
inputs (latched) and the fresh flags, for sample intervals that do and do not divide the run,
with refused copies marked inside the loop, over threads, and a traced closed loop against
its copies flown one at a time."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Sim
from manta.runtime.c_engine import CBatchEngine
from quadrotor import throttles
from sampled_world import DT, sampled_world as _world

NAMES = ["quad.position", "quad.attitude", "quad.s.echo", "quad.s.live", "quad.s.cmd",
         "quad.imu.gyro", "quad.m1.throttle"]


def _same_traj(a, b) -> None:
    assert np.array_equal(a.t, b.t)
    for kind in ("states", "outputs", "inputs"):
        da, db = getattr(a, kind), getattr(b, kind)
        assert da.keys() == db.keys(), kind
        for name in da:
            assert da[name].shape == db[name].shape, name
            assert da[name].flags.c_contiguous, name
            assert np.array_equal(da[name], db[name], equal_nan=True), name
    assert a.fresh.keys() == b.fresh.keys()
    assert all(np.array_equal(a.fresh[k], b.fresh[k]) for k in a.fresh)
    assert np.array_equal(a.diverged, b.diverged)


def _pair(n: int, **kw):
    world = _world()
    c = Sim(world, DT, batch=n, seed=5, backend="simd", **kw)
    vm = Sim(world, DT, batch=n, seed=5, backend="vm", **kw)
    assert isinstance(c.runtime, CBatchEngine) and not isinstance(vm.runtime, CBatchEngine)
    return c, vm


@pytest.mark.parametrize("every, steps", [(1, 40), (7, 40), (10, 40), (60, 40)])
@pytest.mark.parametrize("threads", [1, 2])
def test_the_c_record_is_the_python_record(every, steps, threads):
    c, vm = _pair(133, threads=threads)
    cmd = np.linspace(-1.0, 1.0, 133)
    u = {**throttles(0.72), "quad.s.cmd": cmd}
    for record in (NAMES, None):
        trajs = [sim.run(steps * DT, inputs=u, record=record, every=every) for sim in (c, vm)]
        _same_traj(*trajs)
    assert c.n == vm.n == 2 * steps


def test_refused_copies_marked_inside_the_recording_loop():
    c, vm = _pair(9, nonfinite="mark")
    scale = np.ones(9)
    scale[[2, 7]] = -1.0
    for sim in (c, vm):
        sim.run(3 * DT, inputs=throttles(0.7))
        sim.set_inputs({"quad.s.scale": scale})
    trajs = [sim.run(23 * DT, record=["quad.position", "quad.s.root", "quad.s.cmd"], every=4)
             for sim in (c, vm)]
    _same_traj(*trajs)
    assert list(np.flatnonzero(c.diverged)) == [2, 7]
    assert np.isnan(trajs[0]["quad.s.root"][2, -1])


def test_a_refusal_inside_the_recording_loop_raises_as_the_reference():
    c, vm = _pair(9)
    scale = np.ones(9)
    scale[4] = -1.0
    for sim in (c, vm):
        sim.run(3 * DT, inputs=throttles(0.7))
        sim.set_inputs({"quad.s.scale": scale})
        with pytest.raises(FloatingPointError, match=r"copies \[4\]"):
            sim.run(10 * DT, record=["quad.position"])
    assert c.n == vm.n == 3
    assert np.array_equal(c.state_vector, vm.state_vector)


def test_a_traced_closed_loop_batch_is_its_copies_one_at_a_time():
    """The campaign's path: the example's controller in the tick, N copies recorded in C, equal
    bit for bit to each copy flown alone (Sim of one craft, seed + i) on the same backend's C."""
    import quadrotor as q
    from manta.control import run_in_tick, start
    n, steps = 6, 300
    batch = Sim(q.add_controller(q.build()), DT, batch=n, seed=11)
    assert batch.backend == "simd"
    start(batch)
    traj = run_in_tick(batch, steps * DT, record=q.record)
    one = Sim(q.add_controller(q.build()), DT, seed=11)
    for i in range(n):
        start(one, seed=11 + i)
        alone = run_in_tick(one, steps * DT, record=q.record)
        for name in q.record:
            assert np.array_equal(traj[name][i], alone[name]), (i, name)
    assert np.ptp(traj["quad.position"][:, -1, 2]) > 0.0   # the noise differs by copy
    # the controller's angles are manta.control.ops' (no libm call): the kernel is one SIMD
    # loop over the copies, not tiles split around scalar calls
    from manta.runtime.backend import checked_step, generate_c
    from manta.runtime.batch_kernel import kernel_source
    code, why = kernel_source(generate_c(checked_step(batch.tick.step), "sim_step"),
                              batch.tick.sizes)
    assert why is None and "double T[" not in code and "#pragma omp simd" in code


@pytest.mark.parametrize("mode", ["raise", "mark"])
def test_threads_stop_together_at_a_refused_tick(mode):
    """Two C threads in step (`manta_pool_run`, one barrier per tick): a copy refused in either
    block stops both before anything of that tick is committed, as one thread does."""
    c, vm = _pair(300, nonfinite=mode, threads=2)
    assert len(c.kernel._blocks) == 2
    scale = np.ones(300)
    scale[[5, 290]] = -1.0   # one in each thread's block
    for sim in (c, vm):
        sim.run(3 * DT, inputs=throttles(0.7))
        sim.set_inputs({"quad.s.scale": scale})
    if mode == "raise":
        for sim in (c, vm):
            with pytest.raises(FloatingPointError, match=r"copies \[5, 290\]"):
                sim.run(10 * DT, record=["quad.position"])
        assert c.n == vm.n == 3
    else:
        trajs = [sim.run(12 * DT, record=["quad.position", "quad.s.root"], every=5)
                 for sim in (c, vm)]
        _same_traj(*trajs)
        c.runtime.run_ticks(4)
        for _ in range(4):
            vm.runtime.advance()
    assert np.array_equal(c.state_vector, vm.state_vector, equal_nan=True)
    assert np.array_equal(c.diverged, vm.diverged)


def test_a_forked_child_steps_on_threads_of_its_own():
    """The thread pool belongs to the process that made it: a fork (a campaign worker forked
    after a BatchSim was built) makes its own at its first threaded tick, with the same numbers."""
    import os
    c, _ = _pair(300, threads=2)
    c.run(2 * DT, inputs=throttles(0.7))          # the parent's pool exists now
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:   # the child: step on, send the state back, leave without cleanup
        try:
            c.run(5 * DT)
            c.step()
            os.write(w, np.ascontiguousarray(c.state_vector).tobytes())
        finally:
            os._exit(0)
    os.close(w)
    data = b""
    while chunk := os.read(r, 1 << 20):
        data += chunk
    os.close(r)
    os.waitpid(pid, 0)
    c.run(5 * DT)
    c.step()
    got = np.frombuffer(data).reshape(c.state_vector.shape)
    assert np.array_equal(got, np.ascontiguousarray(c.state_vector))
