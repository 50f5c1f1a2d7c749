"""BatchSim: N independent copies of a world stepped at once (`Sim(world, dt, batch=N)`).

The tick's step is mapped over the copies with casadi's `Function.map(N)` (backend "vm": the
casadi VM; "c": the map compiled to C) or, with backend "simd", compiled as one vectorised C
loop over the copies (`manta.batch_kernel`); "auto" picks "simd" where a C compiler exists and the
kernel applies, else "c", else "vm".

Copy i draws its noise from stream `seed + i` of `manta.rng`, the generator of `NoiseDriver` and
the FMU, so copy i reproduces an unbatched `Sim(world, dt, seed=seed + i)`: bit for bit on the
VM, and on the compiled backends too where the C compiler keeps casadi's operation order (no
FMA contraction) and the C libm agrees with numpy's (the tests allow 1e-12). Every copy
shares the time and so the rate schedule (sample-and-hold outputs, latched inputs) of `manta.rates`.

Arrays are indexed copy first: `sim.state["quad.position"]` has shape (N, 3), a scalar slot
(N,). Inputs, initial states and promoted parameters take one value for every copy or an array
with a leading axis of N (per-copy dispersions).
"""
from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

import numpy as np

from . import rng
from .backend import Evaluator, compiler, select
from .rates import due, due_mask, next_due
from .trajectory import Trajectory

_BACKENDS = ("auto", "vm", "c", "simd")


class BatchSim:
    """N copies of a world in lockstep. See the module docstring for the conventions.

    `threads` > 1 splits the copies over that many threads (backend "simd"; keep 1 under a
    process-per-core scheduler such as a campaign's workers). `nonfinite="raise"` (default)
    raises FloatingPointError naming the copies whose state became non-finite; `"mark"`
    freezes those copies at their last finite state instead, flags them in `sim.diverged`
    (bool, N) and keeps stepping the others (what campaigns use).
    """

    def __init__(self, world: Any, dt: float, *, batch: int, integrator: str = "rk4",
                 seed: int | None = None, noise: bool = True, backend: str = "auto",
                 parameters: Any = (), nonfinite: str = "raise", threads: int = 1) -> None:
        self.batch = _check_batch(batch)
        if nonfinite not in ("raise", "mark"):
            raise ValueError(f"BatchSim: nonfinite must be 'raise' or 'mark', got {nonfinite!r}")
        self.tick = world.compile(dt, integrator=integrator, parameters=parameters)
        self.world, self.dt, self.nonfinite = world, self.tick.dt, nonfinite
        self.seed = 0 if seed is None else int(seed)
        self.seeds = _copy_seeds(self.seed, self.batch)
        self.noise_enabled = bool(noise) and self.tick.noise.size > 0
        self._sigma = _sigmas(self.tick.noise)
        self.backend, self._kernel = _make_kernel(self.tick, self.batch, backend, threads)
        self._out_fn = Evaluator(self.tick.outputs.map(self.batch))
        self._views = _SlotViews(self.tick)
        self._rated_in = [(s.name, s.index, s.rate) for s in self.tick.inputs.slots
                          if s.rate is not None]
        self._rated_out = [(s.name, s.index, s.rate) for s in self.tick.output.slots
                           if s.rate is not None]
        self.reset()

    # -- state ------------------------------------------------------------------------
    def reseed(self, seed: int) -> None:
        """Use noise streams seed .. seed + N - 1 from the next reset on (campaign chunks reuse
        one compiled BatchSim for many runs)."""
        self.seed = int(seed)
        self.seeds = _copy_seeds(self.seed, self.batch)

    def reset(self, state: Mapping[str, Any] | None = None) -> None:
        """Back to t = 0 with the world's initial state, updated from `state`: state slots,
        inputs and promoted parameters by name, each one value for all copies or (N, ...)."""
        tick, N = self.tick, self.batch
        # Validate on copies first: a refused reset changes nothing.
        x = np.tile(tick.state.defaults(), (N, 1))
        u = np.tile(tick.inputs.defaults(), (N, 1))
        p = np.tile(tick.params.defaults(), (N, 1))
        problems = []
        for name, value in (state or {}).items():
            problems += self._assign(name, value, x, u, p)
        if problems:
            raise ValueError("BatchSim.reset: " + "; ".join(problems))
        _normalize_quaternions(tick.state, x)
        k = self._kernel
        self._x, self._u, self._w, self._p = k.x, k.u, k.w, k.p
        self._x[:] = x
        self._u_user = u
        self._p[:] = p
        self.n = 0
        self.t0 = 0.0
        self.diverged = np.zeros(N, dtype=bool)
        self._u[:] = self._u_user
        self._held = self._eval_outputs()
        self.fresh = frozenset(s.name for s in tick.output.slots)
        self._next_out = [next_due(0, self.dt, rate) for _, _, rate in self._rated_out]

    def _assign(self, name: str, value: Any, x: np.ndarray, u: np.ndarray, p: np.ndarray
                ) -> list[str]:
        tick = self.tick
        for layout, arr in ((tick.state, x), (tick.inputs, u), (tick.params, p)):
            if name in layout:
                try:
                    arr[:, layout[name].index] = self._per_copy(layout[name], value)
                except ValueError as e:
                    return [str(e)]
                return []
        return [f"{name!r} is not a state, input or promoted parameter (states: "
                f"{list(tick.state.names)}; inputs: {list(tick.inputs.names)}; parameters: "
                f"{list(tick.params.names)}; promote a parameter with parameters=[...])"]

    def _per_copy(self, slot: Any, value: Any) -> np.ndarray:
        """`value` as an (N, size) block: one value for every copy, or one per copy."""
        N, size = self.batch, slot.size
        a = np.asarray(value, dtype=float)
        if a.size == size:
            out = np.broadcast_to(a.reshape(1, size), (N, size))
        elif a.shape in ((N, size), (N,) if size == 1 else (N, size)):
            out = a.reshape(N, size)
        else:
            raise ValueError(f"{slot.name!r} takes {size} number(s) for all {N} copies or an "
                             f"array of shape ({N}, {size}), got shape {a.shape}")
        if not np.all(np.isfinite(out)):
            bad = np.flatnonzero(~np.all(np.isfinite(out), axis=1))
            raise ValueError(f"{slot.name!r} must be finite; copies {bad[:10].tolist()} are not")
        return out

    def _eval_outputs(self) -> np.ndarray:
        ev, N = self._out_fn, self.batch
        for arg, value in zip(ev.args, (self.t, self._x, self._u_user, self._noise(self.n),
                                         self._p)):
            arg.reshape(N, -1)[:] = value
        ev()
        return ev.res[0].reshape(N, -1).copy()

    def _noise(self, block: int) -> np.ndarray:
        if not self.noise_enabled:
            return np.zeros((self.batch, self.tick.noise.size))
        return rng.normals_batch(self.seeds, block, self.tick.noise.size) * self._sigma

    @property
    def t(self) -> float:
        return self.t0 + self.n * self.dt

    @property
    def state(self) -> dict[str, np.ndarray]:
        return self._views.unpack(self.tick.state, self._x)

    @property
    def inputs(self) -> dict[str, np.ndarray]:
        return self._views.unpack(self.tick.inputs, self._u_user)

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        return self._views.unpack(self.tick.params, self._p)

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        return self._views.unpack(self.tick.output, self._held)

    def set_parameters(self, values: Mapping[str, Any]) -> None:
        """Change promoted parameters (one value or one per copy) from the next step on."""
        staged = [(self.tick.params[k].index, self._per_copy(self.tick.params[k], v))
                  for k, v in values.items()]
        for idx, val in staged:   # all checked first: a refused change applies nothing
            self._p[:, idx] = val

    # -- stepping ---------------------------------------------------------------------
    def set_inputs(self, inputs: Mapping[str, Any]) -> None:
        """Merge inputs (one value for all copies or an array of N); they persist until
        overridden. Unknown names and non-finite values are refused before anything changes."""
        staged = []
        for k, v in inputs.items():
            slot = self.tick.inputs[k]
            try:
                staged.append((slot.index, self._per_copy(slot, v)))
            except ValueError as e:
                raise ValueError(f"BatchSim: input {e}") from None
        for idx, val in staged:
            self._u_user[:, idx] = val

    def step(self, inputs: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
        """Advance every copy one tick; return the outputs (N, ...) at the new time."""
        if inputs:
            self.set_inputs(inputs)
        n = self.n
        self._latch(n)
        k = self._kernel
        k.t[:] = self.t0 + n * self.dt
        if self.noise_enabled:
            k.fill_noise(self.seeds, n + 1, self._sigma)
        k()
        ok = np.isfinite(k.check) & ~self.diverged
        if not ok.all():
            self._on_nonfinite(ok)
        y = k.y.copy(order="K")
        all_ok = bool(ok.all())
        k.commit(None if all_ok else ok)
        self._x = k.x
        if not all_ok:
            y[~ok] = np.nan
        self.n = n + 1
        self._hold(self.n, y)
        return self._views.unpack(self.tick.output, y, copy=False)

    def _on_nonfinite(self, ok: np.ndarray) -> None:
        new_bad = np.flatnonzero(~ok & ~self.diverged)
        if new_bad.size and self.nonfinite == "raise":
            raise FloatingPointError(
                f"BatchSim: the state of copies {new_bad[:10].tolist()} (seeds "
                f"{self.seeds[new_bad[:10]].tolist()}) became non-finite in the step from "
                f"t={self.t:.6g} s. Check those copies' inputs and dispersions, use a smaller dt, "
                f"or pass nonfinite='mark' to keep stepping the others.")
        self.diverged |= ~ok

    def _latch(self, n: int) -> None:
        held = [(idx, self._u[:, idx].copy()) for _, idx, rate in self._rated_in
                if not due(n, self.dt, rate)]
        self._u[:] = self._u_user
        for idx, v in held:
            self._u[:, idx] = v

    def _hold(self, n: int, y: np.ndarray) -> None:
        """Not-due rated outputs keep their held values (the same schedule for every copy)."""
        if self._rated_out:
            fresh = {s.name for s in self.tick.output.slots if s.rate is None}
            for i, (name, idx, rate) in enumerate(self._rated_out):
                if n >= self._next_out[i]:
                    self._next_out[i] = next_due(n, self.dt, rate)
                    fresh.add(name)
                else:
                    y[:, idx] = self._held[:, idx]
            self.fresh = frozenset(fresh)
            # The caller gets views of y: keep our own copy of what later ticks republish.
            self._held = y.copy()
            return
        self._held = y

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
        n_steps = _steps_for(duration, self.dt)
        rec = _Recorder(self, record, n_steps, max(int(every), 1))
        if inputs is not None and not callable(inputs):
            self.set_inputs(inputs)
        rec.sample(self)
        from .progress import progress_bar
        with progress_bar(n_steps * self.batch, "BatchSim.run", enabled=progress,
                          unit="craft-step") as bar:
            for i in range(n_steps):
                cmd = inputs(self.t, self.outputs) if callable(inputs) else None
                self.step(cmd)
                rec.applied(self)
                if (i + 1) % rec.every == 0 or i + 1 == n_steps:
                    rec.sample(self)
                bar.update(self.batch)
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
                 every: int) -> None:
        tick = sim.tick
        layouts = (("state", tick.state), ("output", tick.output), ("input", tick.inputs))
        wanted = None if record is None else set(record)
        if wanted is not None:
            known = {s.name for _, lay in layouts for s in lay.slots}
            if wanted - known:
                raise KeyError(f"BatchSim.run: cannot record {sorted(wanted - known)}: not a "
                               f"state, output or input. Known: {sorted(known)}")
        self.sim, self.every, self.n0 = sim, every, sim.n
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
                     for kind, cols in self.cols.items() if cols}

    def sample(self, sim: BatchSim) -> None:
        k = self.k
        self.ns[k] = sim.n
        for kind, vec in (("state", sim._x), ("output", sim._held)):
            if kind in self.data:
                self.data[kind][k] = vec
        self.pending = k   # its input row is what the next step applies (latched), as in Sim
        self.k += 1

    def applied(self, sim: BatchSim) -> None:
        """After a step: the inputs it applied belong to the sample taken at its start."""
        self.last_applied = sim._u
        if self.pending is not None and self.ns[self.pending] == sim.n - 1:
            if "input" in self.data:
                self.data["input"][self.pending] = sim._u
            self.pending = None

    def finish(self) -> BatchTrajectory:
        sim, k = self.sim, self.k
        ns = self.ns[:k]
        if self.pending is not None and "input" in self.data:   # the last row repeats
            last = self.last_applied if self.last_applied is not None else sim._u_user
            self.data["input"][self.pending] = last

        def cut(kind: str) -> dict[str, np.ndarray]:
            M = self.data.get(kind)
            return {s.name: np.ascontiguousarray(
                        M[:k, :, s.offset].T if s.size == 1 else
                        M[:k, :, s.index].transpose(1, 0, 2)) for s in self.cols[kind]}

        fresh = {s.name: due_mask(ns, sim.dt, s.rate) for s in self.cols["output"]}
        return BatchTrajectory(sim.t0 + ns * sim.dt, cut("state"), cut("output"), cut("input"),
                               fresh, dt=sim.dt, seeds=sim.seeds.copy(),
                               diverged=sim.diverged.copy())


class _SlotViews:
    """Unpacking (N, size) blocks into name -> (N, size) / (N,) dicts."""

    def __init__(self, tick: Any) -> None:
        self.tick = tick

    @staticmethod
    def unpack(layout: Any, block: np.ndarray, *, copy: bool = True) -> dict[str, np.ndarray]:
        out = {s.name: (block[:, s.offset] if s.size == 1 else block[:, s.index])
               for s in layout.slots}
        return {k: v.copy() for k, v in out.items()} if copy else out


# -- kernels: one batched step, whatever evaluates it ------------------------------------
class _MapKernel:
    """The checked step mapped over N copies with casadi's `Function.map`, via `Evaluator`.

    Arrays are (N, n) C-order: row i is copy i (casadi's column i of the mapped function)."""

    def __init__(self, tick: Any, batch: int, backend: str) -> None:
        from .sim import _checked_step
        fn = _checked_step(tick.step).map(batch)
        self.ev = Evaluator(select(fn, backend))
        # (N, n) views of the bound buffers (a single copy binds 1-D arrays)
        a = [v.reshape(batch, -1) for v in self.ev.args]
        r = [v.reshape(batch, -1) for v in self.ev.res]
        self.t, self.x, self.u, self.w, self.p = (a[0].reshape(-1), a[1], a[2], a[3], a[4])
        self.x_next, self.y, self.check = r[0], r[1], r[2].reshape(-1)

    def fill_noise(self, seeds: np.ndarray, block: int, sigma: np.ndarray) -> None:
        self.w[:] = rng.normals_batch(seeds, block, self.w.shape[1]) * sigma

    def commit(self, ok: np.ndarray | None) -> None:
        """The stepped state becomes the state (only the rows where `ok`, if given)."""
        if ok is None:
            self.x[:] = self.x_next
        else:
            self.x[ok] = self.x_next[ok]

    def __call__(self) -> None:
        self.ev()


def _make_kernel(tick: Any, batch: int, backend: str, threads: int) -> tuple[str, Any]:
    if backend not in _BACKENDS:
        raise ValueError(f"BatchSim: unknown backend {backend!r}; choose one of {_BACKENDS} "
                         f"('auto' picks the fastest available)")
    if backend in ("auto", "simd"):
        from . import batch_kernel
        kernel, why = (batch_kernel.build(tick, batch, threads) if compiler()
                       else (None, "no C compiler"))
        if kernel is not None:
            return "simd", kernel
        if backend == "simd":
            import warnings
            warnings.warn(f"BatchSim: the vectorised kernel is unavailable ({why}); using "
                          f"casadi's map instead", RuntimeWarning, stacklevel=3)
        backend = "c" if compiler() else "vm"
    return backend, _MapKernel(tick, batch, backend)


def _check_batch(batch: Any) -> int:
    try:
        n = int(batch)
    except (TypeError, ValueError):
        n = 0
    if n < 1 or n != batch:
        raise ValueError(f"Sim: batch must be a positive whole number of copies, got {batch!r}")
    return n


def _sigmas(layout: Any) -> np.ndarray:
    return np.concatenate([s.sigma for s in layout.slots]) if layout.size else np.zeros(0)


def _steps_for(duration: float, dt: float) -> int:
    from .sim import _steps_for as steps
    return steps(duration, dt)


def _copy_seeds(seed: int, n: int) -> np.ndarray:
    """Seeds seed .. seed + n - 1 of the copies as int64 (wrapping modulo 2**64 like manta.rng,
    so a 64-bit seed works as in the unbatched Sim)."""
    if -(1 << 63) <= seed and seed + n <= (1 << 63):
        return seed + np.arange(n, dtype=np.int64)
    return rng._as_int64_seeds([seed + i for i in range(n)])


def _normalize_quaternions(layout: Any, X: np.ndarray) -> None:
    for s in layout.slots:
        if s.kind == "SO3":
            norm = np.linalg.norm(X[:, s.index], axis=1)
            bad = np.flatnonzero(norm < 1e-9)
            if bad.size:
                raise ValueError(f"BatchSim: {s.name} must be a non-zero quaternion; copies "
                                 f"{bad[:10].tolist()} are not")
            for i in range(len(X)):  # row by row: the same rounding as the unbatched Sim
                X[i, s.index] = X[i, s.index] / np.linalg.norm(X[i, s.index])
