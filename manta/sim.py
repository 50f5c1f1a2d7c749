"""Sim: stepping a world's tick from Python, with noise, rates and persistent inputs."""
from __future__ import annotations

import math
from typing import Any, Callable, Iterable, Mapping

import casadi as ca
import numpy as np

from .backend import Evaluator, select
from .noise import NoiseDriver
from .rates import due, due_mask, next_due
from .trajectory import Trajectory

_RUN_CHUNK = 1000  # ticks per compiled rollout call in Sim.run


class Sim:
    """Steps a world. Inputs persist between steps until overridden; rated outputs are
    published once per 1/rate window and held; rated inputs are latched once per window.

    `sim.step(inputs)` returns the outputs at the new time. `backend="c"` compiles the tick
    (falls back to the VM with a warning where there is no C compiler). `batch=N` steps N
    copies at once (see `manta.batch.BatchSim`).
    """

    def __new__(cls, *args: Any, batch: int | None = None, **kwargs: Any) -> Any:
        """`Sim(world, dt, batch=N)` builds a `manta.batch.BatchSim` of N copies instead."""
        if batch is None:
            return super().__new__(cls)
        from .batch import BatchSim
        return BatchSim(*args, batch=batch, **kwargs)

    def __init__(self, world: Any, dt: float, *, integrator: str = "rk4", seed: int | None = None,
                 noise: bool = True, backend: str = "vm", parameters: Any = (),
                 batch: None = None) -> None:
        self.tick = world.compile(dt, integrator=integrator, parameters=parameters)
        self.world, self.dt, self.backend = world, self.tick.dt, backend
        self.seed = 0 if seed is None else int(seed)
        self._noise_on = bool(noise)
        self.noise = NoiseDriver(self.tick.noise, seed=self.seed, enabled=noise)
        self._step = Evaluator(select(_checked_step(self.tick.step), backend))
        self._outputs = Evaluator(self.tick.outputs)
        self._in_index = {s.name: (s.offset, s.size) for s in self.tick.inputs.slots}
        self._out_views = [(s.name, s.offset if s.size == 1 else s.index)
                           for s in self.tick.output.slots]
        self._rated_in = [(s.name, s.index, s.rate) for s in self.tick.inputs.slots
                          if s.rate is not None]
        self._rated_out = [(s.name, s.index, s.rate) for s in self.tick.output.slots
                           if s.rate is not None]
        self._unrated_names = frozenset(s.name for s in self.tick.output.slots if s.rate is None)
        self._params = self.tick.params.defaults()
        self._run_cache: dict[int, Evaluator] = {}
        self.reset()

    # -- state ------------------------------------------------------------------------
    def reset(self, state: Mapping[str, Any] | None = None) -> None:
        """Back to t = 0 with the world's initial state, updated from `state` (state slots,
        inputs and promoted parameters by name)."""
        tick = self.tick
        # Validate everything on copies first: a bad name or value changes nothing.
        x, u, p = tick.state.defaults(), tick.inputs.defaults(), tick.params.defaults()
        for k, v in (state or {}).items():
            self._assign(k, v, x, u, p)
        _normalize_quaternions(tick.state, x)
        # The step's bound argument arrays *are* the state, latched inputs and parameters:
        # a step then copies only the new state back and one noise block in.
        ev = self._step
        self._x, self._u, self._params = ev.args[1], ev.args[2], ev.args[4]
        self._x[:] = x
        # Without rated inputs nothing is latched: the user's inputs are the step's argument.
        self._u_user = self._u if not self._rated_in else u.copy()
        self._u_user[:] = u
        self._params[:] = p
        self.n = 0
        self.t0 = 0.0
        if self._u is not self._u_user:
            self._u[:] = self._u_user
        self._held = self._eval_outputs(self._x, 0)
        self.fresh = frozenset(s.name for s in tick.output.slots)
        self._reset_schedule()

    def reseed(self, seed: int, state: Mapping[str, Any] | None = None) -> None:
        """Start over (as `reset(state)`) with the noise stream of another seed: a Monte-Carlo
        run without rebuilding the tick."""
        old = self.seed, self.noise
        self.seed = int(seed)
        self.noise = NoiseDriver(self.tick.noise, seed=self.seed, enabled=self._noise_on)
        try:
            self.reset(state)
        except Exception:
            self.seed, self.noise = old   # a refused state leaves the old stream in place
            raise

    def _assign(self, name: str, value: Any, x: np.ndarray, u: np.ndarray, p: np.ndarray
                ) -> None:
        tick = self.tick
        for layout, vec in ((tick.state, x), (tick.inputs, u), (tick.params, p)):
            if name in layout:
                layout.write(vec, name, value)
                _check_finite(name, vec[layout[name].index])
                return
        raise KeyError(f"Sim.reset: {name!r} is not a state, input or promoted parameter. "
                       f"States: {list(tick.state.names)}; inputs: {list(tick.inputs.names)}; "
                       f"parameters: {list(tick.params.names)}")

    def _eval_outputs(self, x: np.ndarray, n: int) -> np.ndarray:
        ev = self._outputs
        ev.args[0][0] = self.t0 + n * self.dt
        ev.args[1][:] = x
        ev.args[2][:] = self._u_user
        ev.args[3][:] = self.noise.block(n)
        ev.args[4][:] = self._params
        ev()
        return ev.res[0].copy()

    @property
    def t(self) -> float:
        return self.t0 + self.n * self.dt

    @property
    def state(self) -> dict[str, np.ndarray]:
        return self.tick.state.unpack(self._x)

    @property
    def state_vector(self) -> np.ndarray:
        """The flat state (`tick.state` layout) as a read-only live view: no copy, and it
        changes with every step (copy it to keep a value)."""
        view = self._x.view()
        view.flags.writeable = False
        return view

    @property
    def inputs(self) -> dict[str, np.ndarray]:
        return self.tick.inputs.unpack(self._u_user)

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        return self.tick.params.unpack(self._params)

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        return self._output_dict(self._held.copy())

    def set_parameters(self, values: Mapping[str, Any]) -> None:
        """Change promoted parameters from the next step on."""
        p = self._params.copy()
        for k, v in values.items():
            self.tick.params.write(p, k, v)
            _check_finite(k, p[self.tick.params[k].index])
        self._params[:] = p   # all or nothing

    # -- stepping ---------------------------------------------------------------------
    def set_inputs(self, inputs: Mapping[str, Any]) -> None:
        """Merge inputs; they persist until overridden. Unknown names and non-finite values are
        refused before anything changes."""
        staged = []
        for k, v in inputs.items():
            try:
                off, size = self._in_index[k]
            except KeyError:
                raise KeyError(self.tick.inputs._unknown(k)) from None
            if size == 1:
                f = float(v)
                if not math.isfinite(f):
                    raise ValueError(f"Sim: input {k!r} must be finite, got {v!r}")
                staged.append((off, f))
            else:
                arr = np.asarray(v, dtype=float).reshape(-1)
                if arr.size != size or not np.all(np.isfinite(arr)):
                    raise ValueError(f"Sim: input {k!r} takes {size} finite numbers, got {v!r}")
                staged.append((slice(off, off + size), arr))
        for idx, val in staged:
            self._u_user[idx] = val

    def step(self, inputs: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
        """Advance one tick; return the outputs at the new time (held where rated)."""
        if inputs:
            self.set_inputs(inputs)
        n = self.n
        self._latch(n)
        ev = self._step
        ev.args[0][0] = self.t0 + n * self.dt
        if self.noise.enabled:
            ev.args[3][:] = self.noise.block(n + 1)
        ev()
        if not math.isfinite(ev.res[2][0]):
            raise FloatingPointError(
                f"Sim: the state became non-finite in the step from t={self.t:.6g} s (inputs "
                f"{self.inputs}). Check the inputs and parameters, or use a smaller dt.")
        self._x[:] = ev.res[0]
        self.n = n + 1
        y = ev.res[1].copy()
        self._hold(self.n, y)
        return self._output_dict(y)

    def _latch(self, n: int) -> None:
        if not self._rated_in:
            return  # self._u is self._u_user
        held = [(idx, self._u[idx].copy()) for _, idx, rate in self._rated_in
                if not due(n, self.dt, rate)]
        self._u[:] = self._u_user
        for idx, v in held:
            self._u[idx] = v

    def _hold(self, n: int, y: np.ndarray) -> None:
        """Replace not-due rated outputs in `y` by their held values; remember what is fresh."""
        if self._rated_out:
            nd = self._next_out
            fresh = None
            for i, (name, idx, rate) in enumerate(self._rated_out):
                if n >= nd[i]:
                    nd[i] = next_due(n, self.dt, rate)
                    fresh = set(self._unrated_names) if fresh is None else fresh
                    fresh.add(name)
                else:
                    y[idx] = self._held[idx]
            self.fresh = self._unrated_names if fresh is None else frozenset(fresh)
            # The caller gets views of y: keep our own copy of what later ticks republish.
            self._held = y.copy()
            return
        self._held = y

    def _reset_schedule(self) -> None:
        self._next_out = [next_due(self.n, self.dt, rate) for _, _, rate in self._rated_out]

    def _output_dict(self, y: np.ndarray) -> dict[str, np.ndarray]:
        return {name: y[idx] for name, idx in self._out_views}

    # -- long runs --------------------------------------------------------------------
    def run(self, duration: float, *, inputs: Mapping[str, Any] | Callable | None = None,
            record: Iterable[str] | None = None, progress: bool | None = None) -> Trajectory:
        """Run `duration` seconds; return the trajectory (initial sample included).

        `inputs` is a dict applied at the start (persisting), or a callable
        `inputs(t, outputs) -> dict | None` called before every step (closed loop). With a
        dict the loop runs outside Python in chunks of a compiled rollout. `record` limits
        what is kept (state, output and input names; default: everything).
        """
        n_steps = _steps_for(duration, self.dt)
        rec = Trajectory.recorder(self, record, n_steps)
        rec.sample(0, self)
        from .progress import progress_bar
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
                while done < n_steps:
                    k = min(_RUN_CHUNK, n_steps - done)
                    if k == _RUN_CHUNK:
                        self._rollout(k, rec, done)
                    else:
                        for i in range(k):
                            self.step()
                            rec.sample(done + i + 1, self)
                    done += k
                    bar.update(k)
        return rec.finish()

    def _rollout_evaluator(self, k: int) -> Evaluator:
        ev = self._run_cache.get(k)
        if ev is None:
            tick = self.tick
            sx = [ca.SX.sym(n, tick.step.size_in(i)) for i, n in
                  enumerate(["t", "x", "u", "w", "p"])]
            acc = ca.Function("acc", [sx[1], sx[0], sx[2], sx[3], sx[4]],
                              tick.step(sx[0], sx[1], sx[2], sx[3], sx[4]))
            ev = Evaluator(select(acc.mapaccum("rollout", k), self.backend))
            self._run_cache[k] = ev
        return ev

    def _rollout(self, k: int, rec: Any, done: int) -> None:
        """k ticks in one call; rate gating applied vectorised afterwards."""
        ev = self._rollout_evaluator(k)
        n0 = self.n
        ns = n0 + np.arange(k)
        U = np.repeat(self._u_user[None, :], k, axis=0)
        self._latch_block(ns, U)
        ev.args[0][:] = self._x
        ev.args[1][:] = (self.t0 + ns * self.dt).reshape(ev.args[1].shape)
        ev.args[2][:] = U.reshape(ev.args[2].shape)
        ev.args[3][:] = self.noise.blocks(n0 + 1, k).reshape(ev.args[3].shape)
        ev.args[4][:] = np.repeat(self._params[None, :], k, axis=0).reshape(ev.args[4].shape)
        ev()
        X = ev.res[0].reshape(k, -1)
        Y = ev.res[1].reshape(k, -1).copy()
        if not np.all(np.isfinite(X)):
            bad = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
            raise FloatingPointError(f"Sim.run: the state became non-finite at "
                                     f"t={self.t0 + (n0 + bad + 1) * self.dt:.6g} s")
        self._hold_block(ns + 1, Y)
        self._u[:] = U[-1]
        self._x[:] = X[-1]
        self.n = n0 + k
        self._held = Y[-1].copy()
        self._reset_schedule()
        rec.block(done + 1, X, Y, U)

    def _latch_block(self, ns: np.ndarray, U: np.ndarray) -> None:
        for _, idx, rate in self._rated_in:
            is_due = due_mask(ns, self.dt, rate)
            first_due = int(np.argmax(is_due)) if is_due.any() else len(ns)
            U[:first_due, idx] = self._u[idx]

    def _hold_block(self, ns: np.ndarray, Y: np.ndarray) -> None:
        """Sample-and-hold over a block of ticks: forward-fill each rated output from its last
        due tick (or the value held before the block)."""
        fresh_last = set(self._unrated_names)
        for name, idx, rate in self._rated_out:
            is_due = due_mask(ns, self.dt, rate)
            src = np.maximum.accumulate(np.where(is_due, np.arange(len(ns)), -1))
            held_before = np.broadcast_to(self._held[idx], Y[:, idx].shape)
            Y[:, idx] = np.where((src >= 0)[:, None], Y[np.maximum(src, 0)][:, idx], held_before)
            if is_due[-1]:
                fresh_last.add(name)
        if self._rated_out:
            self.fresh = frozenset(fresh_last)


def _checked_step(step: ca.Function) -> ca.Function:
    """The tick's step plus one scalar that is finite iff the new state and outputs are."""
    sx = [ca.SX.sym(step.name_in(i), step.size_in(i)) for i in range(step.n_in())]
    x_next, y = step(*sx)
    check = ca.sum1(x_next) + (ca.sum1(y) if y.numel() else 0)
    return ca.Function("sim_step", sx, [x_next, y, check], {"cse": True})


def _steps_for(duration: float, dt: float) -> int:
    n = duration / dt
    steps = int(round(n))
    if steps < 0 or not math.isfinite(n):
        raise ValueError(f"Sim.run: duration must be >= 0 s, got {duration!r}")
    return steps


def _normalize_quaternions(layout: Any, x: np.ndarray) -> np.ndarray:
    for s in layout.slots:
        if s.kind == "SO3":
            q = x[s.index]
            n = np.linalg.norm(q)
            if n < 1e-9:
                raise ValueError(f"Sim: {s.name} must be a non-zero quaternion, got {q}")
            x[s.index] = q / n
    return x


def _check_finite(name: str, v: np.ndarray) -> None:
    if not np.all(np.isfinite(v)):
        raise ValueError(f"Sim: {name!r} must be finite, got {v}")
