"""Sim: stepping a world's tick from Python, with noise, rates and persistent inputs.

Sim is a thin binding: the step rules live in `manta.stepping.rules.StepEngine` (shared with
BatchSim and the EKF), built by `manta.runtime.factory.step_engine`. On backend "c" (the default
where a C compiler exists) they run as the tick's generated C runtime
(`manta.runtime.c_engine.CEngine`): a step is one C call and `Sim.run` a C loop writing the
trajectory in place; on the VM Sim evaluates the checked step on one copy's buffers
(`manta.runtime.kernel.StepKernel`) and `Sim.run` uses a compiled rollout.
"""
from __future__ import annotations

import inspect
import subprocess
import time
from typing import TYPE_CHECKING, Any, Callable, ClassVar, Iterable, Mapping

import casadi as ca
import numpy as np

from .. import _deprecated as deprecated
from ..runtime.backend import Evaluator, building, resolve, select
from ..runtime.c_engine import CEngine
from ..runtime.factory import first_engine, swap_in
from .batch import BatchSim
from .rules import EngineView, steps_for
from .trajectory import Trajectory

if TYPE_CHECKING:
    from ..trace.tick import Tick
    from ..world import World

_RUN_CHUNK = 1000  # ticks per compiled rollout call in Sim.run
# ticks per call of the C runtime's loop in Sim.run (a progress update each: ~2 ms of ticks)
_C_RUN_CHUNK = 8192


class Sim(EngineView):
    """Steps a world: `Sim(world, dt)`. Inputs persist between steps until overridden; rated
    outputs are published once per 1/rate window and held; rated inputs are latched once per
    window.

    `sim.step(inputs)` returns the outputs at the new time. `integrator` is "rk4" (default)
    or another of `manta.dynamics.integrators`; `seed` (None: 0) picks the noise stream and
    `noise=False` turns every noise channel off; `parameters` names the Parameters made live
    inputs of the tick (`sim.set_parameters`; "all" for every promotable one).
    `backend="auto"` (default) runs the tick as generated C where a C compiler exists (built
    once, cached by the graph's hash) and on casadi's VM without one (with a warning for
    "c"); `$MANTA_BACKEND` overrides what "auto" means (the names:
    `manta.runtime.backend.BACKENDS`). On a cold cache "auto" does not wait for the
    compiler: it steps on the VM while a detached process builds the C runtime, and swaps to
    it at the first step after the build is done (bit for bit the same numbers;
    `sim.wait_build()` waits for it). `backend="c"` waits for the build, with a line on
    stderr when it takes over a second.

    `batch=N` returns a `manta.stepping.batch.BatchSim` of N copies instead (copy i is
    `Sim(world, dt, seed=seed + i)`), which also takes `nonfinite` ("raise", or "mark": freeze
    and flag a diverging copy) and `threads`, and the backend "simd" (its default).

    Besides the dicts, flat arrays: `sim.u` (the persistent inputs, writable, components named
    by `sim.input_names`) and `sim.y` (the published outputs, read-only, `sim.output_names`),
    so `sim.u[:] = u; sim.step(); sim.y` runs without building a dict.
    """

    #: what `help(Sim)` and `inspect.signature(Sim)` show: `__init__`'s parameters and
    #: BatchSim's own (`batch`, `nonfinite`, `threads`), not `__new__`'s pass-through
    __signature__: ClassVar[inspect.Signature]

    def __new__(cls, *args: Any, batch: int | None = None, **kwargs: Any) -> Any:
        """`Sim(world, dt, batch=N)` builds a `manta.stepping.batch.BatchSim` of N copies."""
        if batch is None:
            extra = sorted(set(kwargs) & _BATCH_ONLY)
            if extra:
                names = " and ".join(f"{n}=" for n in extra)
                raise TypeError(f"Sim: {names} take effect with N copies only; pass batch=N "
                                f"(a BatchSim) or drop {names}")
            return super().__new__(cls)
        return BatchSim(*args, batch=batch, **kwargs)

    def __init__(self, world: World, dt: float, *, integrator: str = "rk4", seed: int | None = None,
                 noise: bool = True, backend: str = "auto", parameters: Any = (),
                 batch: None = None) -> None:
        asked, backend = backend, resolve(backend)
        with building("the tick (tracing the world)", cached=False):
            self.tick = world.compile(dt, integrator=integrator, parameters=parameters)
        self.world, self.dt, self.backend = world, self.tick.dt, backend
        # "auto" on a cold cache: the VM until the C runtime's background build is in
        self.runtime, self._build = first_engine(self.tick, backend=asked, who="Sim",
                                                 seed=0 if seed is None else int(seed),
                                                 noise=noise)
        self.kernel = self.runtime.kernel
        self._run_cache: dict[int, Evaluator] = {}
        self._next_poll = 0.0
        if self._build is not None:   # step and advance look for the build first, until it is in
            self.step = self._step_building          # type: ignore[method-assign]
            self.advance = self._advance_building    # type: ignore[method-assign]
        self.reset()

    @property
    def building(self) -> bool:
        """True while the C runtime is being built in the background (`backend="auto"` on a
        cold cache): the sim steps on casadi's VM until then."""
        return self._build is not None

    def wait_build(self, timeout: float | None = None) -> bool:
        """Wait up to `timeout` s (None: as long as it takes) for the C runtime that
        `backend="auto"` builds in the background on a cold cache, and step on it from now on;
        True when the sim runs on the C runtime. Without it the swap happens by itself at the
        first `step`, `advance` or `run` chunk after the build is done; the C runtime steps bit
        for bit as the VM does, so where it happens changes no number."""
        if self._build is not None:
            try:
                self._build.result(timeout)
            except subprocess.TimeoutExpired:
                return False
            self._swap()
        return isinstance(self.runtime, CEngine)

    def _poll_build(self) -> None:
        """Swap to the C runtime if its background build is done (asked every 10 ms at most)."""
        now = time.monotonic()
        if now >= self._next_poll:
            self._next_poll = now + 0.01
            if self._build is not None and self._build.done():
                self._swap()

    def _swap(self) -> None:
        build, self._build = self._build, None
        del self.step, self.advance   # the class's own again: no look-up on the hot path
        ctick = build.result() if build is not None else None
        if ctick is not None:
            self.runtime = swap_in(self.runtime, ctick)
            self.kernel = self.runtime.kernel

    def _step_building(self, inputs: Mapping[str, Any] | None = None
                       ) -> dict[str, np.ndarray]:
        self._poll_build()
        return self.runtime.step_dict(inputs)

    def _advance_building(self) -> None:
        self._poll_build()
        self.runtime.advance()

    @property
    def noise(self) -> Any:
        """The `manta.stepping.noise.NoiseDriver` of the current seed."""
        return self.runtime.noise

    # -- stepping ---------------------------------------------------------------------
    def step(self, inputs: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
        """Advance one tick; return the outputs at the new time (held where rated)."""
        return self.runtime.step_dict(inputs)

    # -- long runs --------------------------------------------------------------------
    def run(self, duration: float, *, inputs: Mapping[str, Any] | Callable | None = None,
            record: Iterable[str] | None = None, progress: bool | None = None) -> Trajectory:
        """Run `duration` seconds; return the trajectory (initial sample included).

        `inputs` is a dict applied at the start (persisting), or a callable
        `inputs(t, outputs) -> dict | None` called before every step (closed loop). With a
        dict the loop runs outside Python in chunks of a compiled rollout. `record` limits
        what is kept (state, output and input names; default: everything).
        """
        n_steps = steps_for(duration, self.dt)
        rec = Trajectory.recorder(self, record, n_steps)
        rec.sample(0, self)
        from ..progress import progress_bar
        with progress_bar(n_steps, "Sim.run", enabled=progress) as bar:
            if callable(inputs):
                for i in range(n_steps):
                    cmd = inputs(self.t, self.outputs)
                    self.step(cmd)
                    rec.sample(i + 1, self)
                    bar.update(1)
            else:
                if inputs:
                    self.set_inputs(inputs)
                done = 0
                chunk = _C_RUN_CHUNK if isinstance(self.runtime, CEngine) else _RUN_CHUNK
                while done < n_steps:
                    if self._build is not None:
                        self._poll_build()
                    k = min(chunk, n_steps - done)
                    self._run_block(k, rec, done)
                    done += k
                    bar.update(k)
        return rec.finish()

    def _run_block(self, k: int, rec: Any, done: int) -> None:
        """k ticks: one call of the C runtime's loop, or (on the VM) the compiled rollout for
        a whole chunk and single steps for the rest."""
        rt = self.runtime
        if isinstance(rt, CEngine):
            X, Y, U = rec.rows(done + 1, k)
            rt.run_ticks(k, X, Y, U, rec.fresh_rows(done + 1, k))
        elif k == _RUN_CHUNK:
            self._rollout(k, rec, done)
        else:
            for i in range(k):
                rt.advance()
                rec.sample(done + i + 1, self)

    def _rollout_evaluator(self, k: int) -> Evaluator:
        ev = self._run_cache.get(k)
        if ev is None:
            tick = self.tick
            sx = [ca.SX.sym(n, tick.step.size_in(i)) for i, n in
                  enumerate(["t", "x", "u", "w", "p"])]
            acc = ca.Function("acc", [sx[1], sx[0], sx[2], sx[3], sx[4]],
                              tick.step(sx[0], sx[1], sx[2], sx[3], sx[4]))
            ev = Evaluator(select(acc.mapaccum("rollout", k), self.runtime.backend,
                                  key=f"{tick.graph_hash()}_{k}"))
            self._run_cache[k] = ev
        return ev

    def _rollout(self, k: int, rec: Any, done: int) -> None:
        """k ticks in one call of the compiled rollout; the runtime latches the inputs of the
        block before and checks, holds and commits it after."""
        rt = self.runtime
        assert rt.noise is not None     # one copy: its own noise stream
        ev = self._rollout_evaluator(k)
        ns, U = rt.block_inputs(k)
        ev.args[0][:] = rt.x
        ev.args[1][:] = (rt.t0 + ns * self.dt).reshape(ev.args[1].shape)
        ev.args[2][:] = U.reshape(ev.args[2].shape)
        ev.args[3][:] = rt.noise.blocks(rt.n + 1, k).reshape(ev.args[3].shape)
        ev.args[4][:] = np.repeat(rt.p[None, :], k, axis=0).reshape(ev.args[4].shape)
        ev()
        X = ev.res[0].reshape(k, -1)
        Y = ev.res[1].reshape(k, -1).copy()
        rt.commit_block(ns, X, Y, U)
        rec.block(done + 1, X, Y, U)


#: BatchSim's own keywords (`Sim(..., batch=N, nonfinite=..., threads=...)`)
_BATCH_ONLY = frozenset({"nonfinite", "threads"})


def _signature() -> inspect.Signature:
    """Sim's parameters as a caller writes them: `__init__`'s, `batch` an int or None, then
    BatchSim's own keywords."""
    own = list(inspect.signature(Sim.__init__).parameters.values())[1:]
    extra = inspect.signature(BatchSim.__init__).parameters
    params = [p.replace(annotation="int | None") if p.name == "batch" else p for p in own]
    params += [extra[name] for name in sorted(_BATCH_ONLY)]
    return inspect.Signature(params)


Sim.__signature__ = _signature()

__getattr__ = deprecated.module_getattr(__name__)  # StepKernel: manta._deprecated.NAMES
