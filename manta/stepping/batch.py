"""BatchSim: N independent copies of a world stepped at once (`Sim(world, dt, batch=N)`).

The tick's step is mapped over the copies with casadi's `Function.map(N)` (backend "vm": the
casadi VM; "c": the map compiled to C; `manta.runtime.kernel.MapKernel`) or, with backend
"simd", compiled as one vectorised C loop over the copies (`manta.runtime.batch_kernel`) that
runs the whole tick's rules in C (`manta.runtime.c_engine.CBatchEngine`); "auto" picks "simd"
where a C compiler exists and the kernel applies, else "c", else "vm"
(`manta.runtime.factory.step_engine` decides).

Copy i draws its noise from stream `seed + i` of `manta.runtime.rng`, the generator of `NoiseDriver` and
the FMU, so copy i reproduces an unbatched `Sim(world, dt, seed=seed + i)`: bit for bit on the
VM, and on the compiled backends too where the C compiler keeps casadi's operation order (no
FMA contraction) and the C libm agrees with numpy's (the tests allow 1e-12). Every copy
shares the time and so the rate schedule (sample-and-hold outputs, latched inputs) of `manta.stepping.rates`.

Arrays are indexed copy first: `sim.state["quad.position"]` has shape (N, 3), a scalar slot
(N,). Inputs, initial states and promoted parameters take one value for every copy or an array
with a leading axis of N (per-copy dispersions).
"""
from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping

import numpy as np

from .. import _deprecated as deprecated
from ..runtime.backend import resolve
from ..runtime.c_engine import CBatchEngine
from ..runtime.factory import step_engine
from .rates import due_mask
from .rules import EngineView, steps_for
from .trajectory import Trajectory

if TYPE_CHECKING:
    from ..world import World


class BatchSim(EngineView):
    """N copies of a world in lockstep. See the module docstring for the conventions.

    `threads` > 1 splits the copies over that many threads (backend "simd": a pool of C
    threads, one barrier per tick; bit for bit the one-thread runs). The default, None, picks
    threads only where they pay: one per `batch_kernel.THREAD_MIN_COPIES` (512) copies, at
    most one per CPU this process may use (`batch_kernel.default_threads`); give 1 under a
    process-per-core scheduler (a campaign's workers do). `nonfinite="raise"` (default)
    raises FloatingPointError naming the copies whose state became non-finite; `"mark"`
    freezes those copies at their last finite state instead, flags them in `sim.diverged`
    (bool, N) and keeps stepping the others (what campaigns use).

    Flat arrays as in `Sim`: `sim.u` (N, nu) writable persistent inputs, `sim.y` (N, ny)
    read-only published outputs, named by `sim.input_names` / `sim.output_names`.
    """

    _kernel = deprecated.renamed_attribute("kernel", since="0.2.0", removed_in="0.4.0")

    def __init__(self, world: World, dt: float, *, batch: int, integrator: str = "rk4",
                 seed: int | None = None, noise: bool = True, backend: str = "auto",
                 parameters: Any = (), nonfinite: str = "raise", threads: int | None = None
                 ) -> None:
        self.batch = _check_batch(batch)
        if nonfinite not in ("raise", "mark"):
            raise ValueError(f"BatchSim: nonfinite must be 'raise' or 'mark', got {nonfinite!r}")
        resolve(backend, who="BatchSim", batch=True)   # refused before the (long) compile
        self.tick = world.compile(dt, integrator=integrator, parameters=parameters)
        self.world, self.dt, self.nonfinite = world, self.tick.dt, nonfinite
        self.runtime = step_engine(self.tick, backend=backend, who="BatchSim", copies=self.batch,
                                   seed=0 if seed is None else int(seed), noise=noise,
                                   nonfinite=nonfinite, threads=threads)
        self.backend, self.kernel = self.runtime.backend, self.runtime.kernel
        #: the threads that step the copies (1 off the "simd" backend)
        self.threads = int(getattr(self.kernel, "threads", 1))
        # one copy's output slots as (name, column index): `step`'s dict, (N,) for a scalar
        self._out_cols = [(sl.name, sl.offset if sl.size == 1 else sl.index)
                          for sl in self.tick.output.slots]
        self.reset()

    @property
    def seeds(self) -> np.ndarray:
        """The noise stream of each copy: seed + i."""
        assert self.runtime.seeds is not None     # a BatchSim's runtime has copies
        return self.runtime.seeds

    @property
    def noise_enabled(self) -> bool:
        return self.runtime.noise_enabled

    @property
    def diverged(self) -> np.ndarray:
        """(N,) bool: copies frozen at a non-finite step (nonfinite="mark")."""
        assert self.runtime.diverged is not None
        return self.runtime.diverged

    # -- stepping ---------------------------------------------------------------------
    def step(self, inputs: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
        """Advance every copy one tick; return the outputs (N, ...) at the new time."""
        rt = self.runtime
        if inputs:
            rt.set_inputs(inputs)
        rt.advance()
        y = rt.held.copy(order="K")   # keep the (N, ny) layout: a plain copy, no transpose
        return {name: y[:, idx] for name, idx in self._out_cols}

    # -- long runs --------------------------------------------------------------------
    def run(self, duration: float, *, inputs: Mapping[str, Any] | Callable | None = None,
            record: Iterable[str] | None = None, every: int = 1,
            progress: bool | None = None) -> "BatchTrajectory":
        """Run `duration` seconds; return the batched trajectory (initial sample included).

        `inputs` is a dict applied at the start (persisting) or a callable
        `inputs(t, outputs) -> dict | None` called before every step (closed loop, as in
        `Sim.run`; the outputs and the returned commands are arrays of N).
        `record` limits what is kept (state, output and input names); `every` keeps one sample
        in `every` ticks (plus the first).
        """
        n_steps = steps_for(duration, self.dt)
        in_c = isinstance(self.runtime, CBatchEngine) and n_steps > 0 and not callable(inputs)
        rec = _Recorder(self, record, n_steps, max(int(every), 1), keep=not in_c)
        if inputs is not None and not callable(inputs):
            self.set_inputs(inputs)
        if in_c:
            return self._drive_c(_CRecord(rec), n_steps, progress)
        if callable(inputs):
            step_once = lambda: self.step(inputs(self.t, self.outputs))  # noqa: E731
            return self._drive(rec, n_steps, step_once, progress)
        return self._drive(rec, n_steps, self.runtime.advance, progress, between=self._ticks)

    def _drive_c(self, crec: "_CRecord", n_steps: int,
                 progress: bool | None) -> "BatchTrajectory":
        """`_drive` with nothing between the ticks: the C loop keeps the record itself
        (`CBatchEngine.run_recorded`), in one call, or in 50 where a progress bar is shown."""
        from ..progress import progress_bar
        rt = self.runtime
        assert isinstance(rt, CBatchEngine)
        crec.start()
        with progress_bar(n_steps * self.batch, "BatchSim.run", enabled=progress,
                          unit="craft-step") as bar:
            maybe_shown = progress or (progress is None and sys.stderr.isatty())
            piece = max(1, -(-n_steps // 50)) if maybe_shown else n_steps
            done = 0
            while done < n_steps:
                k = min(piece, n_steps - done)
                rt.run_recorded(k, crec.state)
                done += k
                bar.update(k * self.batch)
        return crec.finish()

    def _ticks(self, k: int) -> None:
        """k ticks with nothing read in between: one C loop on "simd", else advance k times."""
        rt = self.runtime
        if isinstance(rt, CBatchEngine):
            rt.run_ticks(k)
        else:
            for _ in range(k):
                rt.advance()

    def run_arrays(self, duration: float, *, control: Callable[[float], None],
                   record: Iterable[str] | None = None, every: int = 1,
                   progress: bool | None = None) -> "BatchTrajectory":
        """`run` with a closed loop on the flat arrays: `control(t)` is called before every
        step and writes that step's commands into `sim.u` itself (reading `sim.y` and
        `sim.state_vector`); no outputs or inputs dict is built or re-checked per step. The
        caller checks its commands: a non-finite one is caught only by the step's finite check
        (FloatingPointError, or a diverged copy with nonfinite="mark"). Same trajectory as
        `run(inputs=f)` where `control` writes what `f` returns."""
        n_steps = steps_for(duration, self.dt)
        rec = _Recorder(self, record, n_steps, max(int(every), 1))

        def step_once() -> None:
            control(self.t)
            self.runtime.advance()
        return self._drive(rec, n_steps, step_once, progress)

    def _drive(self, rec: "_Recorder", n_steps: int, step_once: Callable[[], Any],
               progress: bool | None,
               between: Callable[[int], None] | None = None) -> "BatchTrajectory":
        """`step_once` n_steps times, sampled as `rec` says. With `between(k)` (k ticks that
        read nothing in between, as `step_once` k times), only the first tick after each
        sample is a `step_once` (its applied inputs belong to that sample); the rest up to the
        next sample are `between`."""
        rec.sample(self)
        from ..progress import progress_bar
        with progress_bar(n_steps * self.batch, "BatchSim.run", enabled=progress,
                          unit="craft-step") as bar:
            i = 0
            while i < n_steps:
                k = min(rec.every - i % rec.every, n_steps - i) if between else 1
                step_once()
                rec.applied(self)
                if k > 1:
                    assert between is not None
                    between(k - 1)
                i += k
                if i % rec.every == 0 or i == n_steps:
                    rec.sample(self)
                bar.update(k * self.batch)
        return rec.finish()


class BatchTrajectory(Trajectory):
    """Samples of N copies: `traj.t` (K,), `traj["quad.position"]` (N, K, 3), scalars (N, K).

    `inputs[name][:, k]` is what was applied from t_k on; `traj.copy(i)` is copy i as an
    unbatched `manta.Trajectory`; `seeds[i]` replays copy i alone; `diverged[i]` flags copies
    frozen at a non-finite step (nonfinite="mark").
    """

    def __init__(self, t: np.ndarray, states: dict, outputs: dict, inputs: dict, fresh: dict,
                 *, dt: float, seeds: np.ndarray, diverged: np.ndarray) -> None:
        super().__init__(t, states, outputs, inputs, fresh, dt=dt, seed=int(seeds[0]))
        self.seeds, self.diverged = seeds, diverged

    @property
    def batch(self) -> int:
        return len(self.seeds)

    def copy(self, i: int) -> Trajectory:
        pick = lambda d: {k: v[i] for k, v in d.items()}  # noqa: E731
        return Trajectory(self.t, pick(self.states), pick(self.outputs), pick(self.inputs),
                          dict(self.fresh), dt=self.dt, seed=int(self.seeds[i]))


class _Recorder:
    def __init__(self, sim: BatchSim, record: Iterable[str] | None, n_steps: int,
                 every: int, keep: bool = True) -> None:
        tick = sim.tick
        layouts = (("state", tick.state), ("output", tick.output), ("input", tick.inputs))
        wanted = None if record is None else set(record)
        if wanted is not None:
            known = {s.name for _, lay in layouts for s in lay.slots}
            if wanted - known:
                raise KeyError(f"BatchSim.run: cannot record {sorted(wanted - known)}: not a "
                               f"state, output or input. Known: {sorted(known)}")
        self.sim, self.every, self.n0, self.n_steps = sim, every, sim.n, n_steps
        self.cols = {kind: [s for s in lay.slots if wanted is None or s.name in wanted]
                     for kind, lay in layouts}
        self.k = 0
        self.pending: int | None = None
        self.last_applied: np.ndarray | None = None
        n_samples = 1 + n_steps // every + (1 if n_steps % every else 0)
        self.ns = np.zeros(n_samples, dtype=np.int64)
        # Whole vectors per sample (one copy each); cut into slots once, at the end.
        sizes = {"state": tick.state.size, "output": tick.output.size, "input": tick.inputs.size}
        self.data = {kind: np.zeros((n_samples, sim.batch, sizes[kind]))
                     for kind, cols in self.cols.items() if cols and keep}

    def sample(self, sim: BatchSim) -> None:
        k = self.k
        self.ns[k] = sim.n
        for kind, vec in (("state", sim.state_vector), ("output", sim.y)):
            if kind in self.data:
                self.data[kind][k] = vec
        self.pending = k   # its input row is what the next step applies (latched), as in Sim
        self.k += 1

    def applied(self, sim: BatchSim) -> None:
        """After a step: the inputs it applied belong to the sample taken at its start."""
        self.last_applied = sim.u_applied
        if self.pending is not None and self.ns[self.pending] == sim.n - 1:
            if "input" in self.data:
                self.data["input"][self.pending] = sim.u_applied
            self.pending = None

    def finish(self) -> BatchTrajectory:
        sim, k = self.sim, self.k
        ns = self.ns[:k]
        if self.pending is not None and "input" in self.data:   # the last row repeats
            last = self.last_applied if self.last_applied is not None else sim.u
            self.data["input"][self.pending] = last

        def cut(kind: str) -> dict[str, np.ndarray]:
            M = self.data.get(kind)
            if M is None:               # nothing of this kind recorded (no columns)
                return {}
            return {s.name: np.ascontiguousarray(
                        M[:k, :, s.offset].T if s.size == 1 else
                        M[:k, :, s.index].transpose(1, 0, 2)) for s in self.cols[kind]}

        fresh = {s.name: due_mask(ns, sim.dt, s.rate) for s in self.cols["output"]}
        return BatchTrajectory(sim.t0 + ns * sim.dt, cut("state"), cut("output"), cut("input"),
                               fresh, dt=sim.dt, seeds=sim.seeds.copy(),
                               diverged=sim.diverged.copy())


class _CRecord:
    """A `_Recorder`'s samples kept by the batch kernel's C loop (`manta_rec`): only the
    recorded slots' columns, copied from the buffers the Python recorder reads, at the same
    ticks, so the trajectory is the same bit for bit (tests/manta/runtime/test_batch_kernel_record.py).
    Each sample is (columns, N): one contiguous copy per column from the copy-minor buffers."""

    def __init__(self, rec: _Recorder) -> None:
        from ..runtime.batch_kernel import RecState
        sim = rec.sim
        self.rec, self.sim = rec, sim
        n_samples, N = len(rec.ns), sim.batch
        self.cols: dict[str, list[int]] = {}
        self.data: dict[str, np.ndarray] = {}
        fields = {}
        for kind, key in (("state", "x"), ("output", "y"), ("input", "u")):
            cols = [int(c) for s in rec.cols[kind] for c in range(s.offset, s.offset + s.size)]
            self.cols[kind] = cols
            self.data[kind] = np.zeros((n_samples, len(cols), N))
            idx = np.array(cols or [0], dtype=np.int64)
            fields[key] = (idx, self.data[kind], len(cols))
        self._keep = fields   # alive as long as the C holds the pointers
        self.state = RecState(
            **{f"{k}cols": v[0].ctypes.data for k, v in fields.items()},
            **{k.upper(): v[1].ctypes.data for k, v in fields.items()},
            **{f"n{k}c": v[2] for k, v in fields.items()},
            every=rec.every, n_steps=rec.n_steps, done=0)

    def start(self) -> None:
        """Sample 0: the state and outputs at the run's start."""
        rt = self.sim.runtime
        assert isinstance(rt, CBatchEngine)
        rt.record_sample(self.state)

    def finish(self) -> BatchTrajectory:
        rec, sim = self.rec, self.sim
        every, n_steps = rec.every, int(self.state.n_steps)
        ticks = np.minimum(np.arange(len(rec.ns), dtype=np.int64) * every, n_steps)
        ns = rec.n0 + ticks

        rt = sim.runtime
        assert isinstance(rt, CBatchEngine)

        def cut(kind: str) -> dict[str, np.ndarray]:
            M, out, at = self.data[kind], {}, 0
            for s in rec.cols[kind]:
                block = rt.kernel_cut(M, at, s.size)
                at += s.size
                out[s.name] = block[:, :, 0] if s.size == 1 else block
            return out

        fresh = {s.name: due_mask(ns, sim.dt, s.rate) for s in rec.cols["output"]}
        return BatchTrajectory(sim.t0 + ns * sim.dt, cut("state"), cut("output"), cut("input"),
                               fresh, dt=sim.dt, seeds=sim.seeds.copy(),
                               diverged=sim.diverged.copy())


def _check_batch(batch: Any) -> int:
    try:
        n = int(batch)
    except (TypeError, ValueError):
        n = 0
    if n < 1 or n != batch:
        raise ValueError(f"Sim: batch must be a positive whole number of copies, got {batch!r}")
    return n


__getattr__ = deprecated.module_getattr(__name__)  # _copy_seeds, _MapKernel: manta._deprecated
