"""The step rules of a tick, written once: `StepEngine` over named buffers.

Sim (one copy), BatchSim (N copies), the EKF's prediction and (through Sim) the bridge's Sim
stepper all step through a `StepEngine`; the FMU's C (`fmu/c/manta_core.c`) mirrors it and is
tested bit-identical. The rules (docs/interfaces.md, "Step engine"):

- **buffers**: `x` (state), `u` (the user's persistent inputs), `u_applied` (the latched inputs
  the step reads), `p` (promoted parameters), `held` (the published outputs): 1-D for one copy,
  `(N, size)` copy first for N copies. A *kernel* (`manta.runtime.kernel.Kernel`, every
  executor of `manta.runtime`) evaluates the checked step on them: its `t`, `x`, `u`
  (= `u_applied`), `w`, `p` arguments and its `x_next`, `y`, `check` results.
- **latching** and **sample-and-hold**: `RateSchedule` (the `manta.stepping.rates` windows).
- **noise**: the step from tick n reads noise block n + 1; the outputs at tick n read block n.
- **finite checks**: the step's `check` is finite iff the new state, the outputs and the applied
  inputs are; a non-finite step changes nothing (one copy) or raises / marks those copies
  (`nonfinite`). `Sim.run`'s rollout applies the same check to every tick of a block.
- **start values**: `reset(state)` and `reseed(seed, state)` take state slots, inputs and
  promoted parameters by name, validate everything before anything changes, and normalise the
  quaternions of rotation slots (a zero quaternion is refused); an unknown name is an
  `UnknownNameError` (a KeyError and a ValueError) everywhere.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from .. import _deprecated as deprecated
from ..runtime import rng
from ..runtime.kernel import Kernel
from ..trace.layout import Layout, UnknownNameError
from .noise import NoiseDriver
from .rates import due, due_mask, next_due

if TYPE_CHECKING:
    from ..trace.layout import Slot
    from ..trace.tick import Tick

__all__ = ["Kernel", "RateSchedule", "StepEngine", "EngineView", "UnknownNameError",
           "normalize_rotations"]


class RateSchedule:
    """Latching of rated inputs and sample-and-hold of rated outputs (`manta.stepping.rates`), on one
    copy's vectors or on (N, size) blocks (the same schedule for every copy)."""

    def __init__(self, inputs: Layout, output: Layout, dt: float) -> None:
        self.dt = dt
        self.rated_inputs = [(s.index, s.rate) for s in inputs.slots if s.rate is not None]
        self.rated_outputs = [(s.name, s.index, s.rate) for s in output.slots
                              if s.rate is not None]
        self.every_output = frozenset(s.name for s in output.slots)
        self.unrated_outputs = frozenset(s.name for s in output.slots if s.rate is None)
        self._out_rates = [rate for _, _, rate in self.rated_outputs]
        # per rated output (m, d): tick m was looked at and d is the first due tick after it;
        # a tick n in (m, d] is due iff n == d (the stateless `due` answers any other n)
        self._next_out = [(0, 0) for _ in self.rated_outputs]
        self._size = output.size
        self._due_masks: dict[tuple[bool, ...], tuple[np.ndarray, frozenset[str]]] = {}
        self._all_due = tuple(True for _ in self.rated_outputs)

    def latch(self, n: int, user: np.ndarray, applied: np.ndarray) -> None:
        """`applied` = `user`, except rated inputs not due at step start n keep their value."""
        if not self.rated_inputs:
            if applied is not user:
                applied[...] = user
            return
        kept = [(idx, applied[..., idx].copy()) for idx, rate in self.rated_inputs
                if not due(n, self.dt, rate)]
        applied[...] = user
        for idx, v in kept:
            applied[..., idx] = v

    def publish(self, n: int, fresh: np.ndarray, held: np.ndarray) -> frozenset[str]:
        """Copy into `held` the outputs due at tick n; return the names published."""
        if not self.rated_outputs:
            held[...] = fresh
            return self.unrated_outputs
        flags = self._due_flags(n)
        if flags == self._all_due:
            held[...] = fresh
            return self.every_output
        mask, names = self._due_mask(flags)
        np.copyto(held, fresh, where=mask)   # one call, one copy's mask broadcast over N
        return names

    def _due_flags(self, n: int) -> tuple[bool, ...]:
        """`due(n)` of every rated output, answered from the next-due cache where it can."""
        dt, cache, flags = self.dt, self._next_out, []
        for j, rate in enumerate(self._out_rates):
            m, d = cache[j]
            if m < n < d:
                flags.append(False)
                continue
            f = n == d if m < n <= d else due(n, dt, rate)
            cache[j] = (n, next_due(n, dt, rate))
            flags.append(f)
        return tuple(flags)

    def _due_mask(self, flags: tuple[bool, ...]) -> tuple[np.ndarray, frozenset[str]]:
        """Which output components are due under `flags` (a bool mask) and the names
        published (cached per pattern)."""
        got = self._due_masks.get(flags)
        if got is None:
            due_comp = np.ones(self._size, dtype=bool)
            for (_, idx, _), f in zip(self.rated_outputs, flags):
                due_comp[idx] = f
            got = (due_comp, self.fresh_names(flags))
            self._due_masks[flags] = got
        return got

    def fresh_names(self, flags: tuple[bool, ...]) -> frozenset[str]:
        """The names published when the rated outputs' due flags are `flags`."""
        return self.unrated_outputs | {name for (name, _, _), f in
                                       zip(self.rated_outputs, flags) if f}

    def latch_block(self, ns: np.ndarray, U: np.ndarray, applied_before: np.ndarray) -> None:
        """`latch` over the step starts `ns` (consecutive): U (k, nu) holds the user's inputs and
        becomes what each step applies."""
        for idx, rate in self.rated_inputs:
            is_due = due_mask(ns, self.dt, rate)
            first_due = int(np.argmax(is_due)) if is_due.any() else len(ns)
            U[:first_due, idx] = applied_before[idx]

    def publish_block(self, ns: np.ndarray, Y: np.ndarray, held_before: np.ndarray
                      ) -> frozenset[str]:
        """`publish` over consecutive ticks `ns`: each rated output of Y (k, ny) forward-filled
        from its last due tick (or `held_before`); returns the names published at ns[-1]."""
        flags = []
        for _, idx, rate in self.rated_outputs:
            is_due = due_mask(ns, self.dt, rate)
            src = np.maximum.accumulate(np.where(is_due, np.arange(len(ns)), -1))
            before = np.broadcast_to(held_before[idx], Y[:, idx].shape)
            Y[:, idx] = np.where((src >= 0)[:, None], Y[np.maximum(src, 0)][:, idx], before)
            flags.append(bool(is_due[-1]))
        return self.fresh_names(tuple(flags))


class StepEngine:
    """The step rules over one copy's buffers (`copies=None`) or N copies' (`copies=N`).

    `kernel` (a `manta.runtime.kernel.Kernel`) owns the step's argument buffers;
    `initial_outputs(t, x, u, w, p)` returns the outputs at a state (block 0 of the noise), for
    `reset`. `who` names the owner in every error message ("Sim", "BatchSim", "EKF").
    `backend` is the registry name (`manta.runtime.backend.BACKENDS`) of what executes the
    kernel, set by `manta.runtime.factory.step_engine`.
    """

    backend: str = "vm"

    def __init__(self, tick: Tick, *, kernel: Kernel, who: str, copies: int | None = None,
                 seed: int = 0, noise: bool = True,
                 initial_outputs: Callable[..., np.ndarray] | None = None,
                 nonfinite: str = "raise") -> None:
        self.tick, self.kernel, self.who, self.copies = tick, kernel, who, copies
        self.dt = tick.dt
        self.schedule = RateSchedule(tick.inputs, tick.output, tick.dt)
        self._evaluate = kernel.evaluate   # the bare call of the step (the hot path)
        self.noise_enabled = bool(noise) and tick.noise.size > 0
        self.sigma = tick.noise.component_sigmas()
        self.nonfinite = nonfinite
        self._initial_outputs = initial_outputs
        shape = (lambda n: (n,)) if copies is None else (lambda n: (copies, n))
        # Without rated inputs nothing is latched: one copy's inputs are the step's argument.
        shared = copies is None and not self.schedule.rated_inputs
        self.u = kernel.u if shared else np.zeros(shape(tick.inputs.size))
        # where a scalar input's one float goes (the hot path of set_inputs)
        self._scalar_inputs = {s.name: (s.offset if copies is None else (slice(None), s.offset))
                               for s in tick.inputs.slots if s.size == 1}
        self.held = np.zeros(shape(tick.output.size))
        # one copy's output slots as (name, index into held): the dict of `output_dict`
        self._out_views = [(s.name, s.offset if s.size == 1 else s.index)
                           for s in tick.output.slots]
        self._views: dict[str, np.ndarray] = {}
        self.n = 0
        self.t0 = 0.0
        self.fresh: frozenset[str] = self.schedule.every_output
        self.diverged = None if copies is None else np.zeros(copies, dtype=bool)
        self.noise: NoiseDriver | None         # one copy: its stream; None: copies' seeds
        self.seeds: np.ndarray | None          # copies: seed + i; None: one copy
        self._set_seed(seed)

    # -- buffers -----------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        return self.kernel.x

    @property
    def u_applied(self) -> np.ndarray:
        return self.kernel.u

    @property
    def p(self) -> np.ndarray:
        return self.kernel.p

    @property
    def t(self) -> float:
        return self.t0 + self.n * self.dt

    def _set_seed(self, seed: int) -> None:
        self.seed = int(seed)
        if self.copies is None:
            self.seeds = None
            self.noise = NoiseDriver(self.tick.noise, seed=self.seed, enabled=self.noise_enabled)
        else:
            self.seeds = copy_seeds(self.seed, self.copies)
            self.noise = None

    def fill_noise(self, block: int) -> None:
        """The kernel's `w` = noise block `block` (zeros with noise off)."""
        k = self.kernel
        if not self.noise_enabled:
            return
        if self.noise is not None:
            k.w[:] = self.noise.block(block)
        else:
            assert self.seeds is not None      # copies: each its seed's stream
            k.fill_noise(self.seeds, block, self.sigma)

    def noise_block(self, block: int) -> np.ndarray:
        """Noise block `block` of every copy ((nw,) or (N, nw)), without touching the kernel."""
        nw = self.tick.noise.size
        if not self.noise_enabled:
            return np.zeros(nw if self.copies is None else (self.copies, nw))
        if self.noise is not None:
            return self.noise.block(block).copy()
        assert self.seeds is not None
        return rng.normals_batch(self.seeds, block, nw) * self.sigma

    # -- start values ------------------------------------------------------------------
    def reset(self, state: Mapping[str, Any] | None = None) -> None:
        """Tick 0 with the world's initial state, updated from `state` (state slots, inputs
        and promoted parameters by name). Everything is checked before anything changes."""
        x, u, p = self.stage(state, who=f"{self.who}.reset")
        k = self.kernel
        k.x[...] = x
        self.u[...] = u
        k.u[...] = u
        k.p[...] = p
        self.n, self.t0 = 0, 0.0
        if self.diverged is not None:
            self.diverged[:] = False
        if self._initial_outputs is not None and self.tick.output.size:
            self.held[...] = self._initial_outputs(self.t, k.x, u, self.noise_block(0), k.p)
        self.fresh = self.schedule.every_output

    def reseed(self, seed: int, state: Mapping[str, Any] | None = None) -> None:
        """Start over as `reset(state)` with the noise stream(s) of another seed; a refused
        state leaves the old seed and everything else in place."""
        old = self.seed
        self._set_seed(seed)
        try:
            self.reset(state)
        except Exception:
            self._set_seed(old)
            raise

    def stage(self, values: Mapping[str, Any] | None, *, who: str
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Checked copies of the default (x, u, p) with `values` written in and the rotation
        slots normalised; raises before anything is changed."""
        tick = self.tick
        vecs = [self._tile(lay.defaults()) for lay in (tick.state, tick.inputs, tick.params)]
        for name, value in (values or {}).items():
            for layout, vec in zip((tick.state, tick.inputs, tick.params), vecs):
                if name in layout:
                    slot = layout[name]
                    vec[..., slot.index] = self.coerce(slot, value, who=who)
                    break
            else:
                raise UnknownNameError(
                    f"{who}: {name!r} is not a state, input or promoted parameter. States: "
                    f"{list(tick.state.names)}; inputs: {list(tick.inputs.names)}; parameters: "
                    f"{list(tick.params.names)} (promote a parameter with parameters=[...])")
        normalize_rotations(tick.state, vecs[0], who=who)
        return vecs[0], vecs[1], vecs[2]

    def _tile(self, v: np.ndarray) -> np.ndarray:
        return v.copy() if self.copies is None else np.tile(v, (self.copies, 1))

    def coerce(self, slot: Slot, value: Any, *, who: str) -> np.ndarray:
        """`value` for `slot` as finite numbers: (size,) for one copy; for N copies one value
        for all or one per copy, as (N, size)."""
        size = slot.size
        a = np.asarray(value, dtype=float)
        if self.copies is None:
            if a.size != size:
                raise ValueError(f"{who}: {slot.name!r} takes {size} finite number(s), got "
                                 f"{value!r}")
            a = a.reshape(size)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{who}: {slot.name!r} must be finite, got {value!r}")
            return a
        N = self.copies
        if a.size == size:
            out = np.broadcast_to(a.reshape(1, size), (N, size))
        elif a.shape in ((N, size), (N,) if size == 1 else (N, size)):
            out = a.reshape(N, size)
        else:
            raise ValueError(f"{who}: {slot.name!r} takes {size} number(s) for all {N} copies "
                             f"or an array of shape ({N}, {size}), got shape {a.shape}")
        if not np.all(np.isfinite(out)):
            bad = np.flatnonzero(~np.all(np.isfinite(out), axis=1))
            raise ValueError(f"{who}: {slot.name!r} must be finite; copies {bad[:10].tolist()} "
                             f"are not")
        return out

    def set_inputs(self, inputs: Mapping[str, Any]) -> None:
        """Merge inputs (persisting until overridden); all checked before any is written."""
        scalars = self._scalar_inputs
        staged: list[tuple[Any, Any]] = []     # (index into u, value)
        for name, value in inputs.items():
            off = scalars.get(name)
            if off is not None and type(value) is float:
                if value - value != 0.0:   # the hot path (a throttle): NaN and inf refused
                    raise ValueError(f"{self.who}: input {name!r} must be finite, got {value!r}")
                staged.append((off, value))
                continue
            lay = self.tick.inputs
            if name not in lay:
                raise UnknownNameError(f"{self.who}: {lay.describe_unknown(name)}")
            slot = lay[name]
            staged.append(((Ellipsis, slot.index),
                           self.coerce(slot, value, who=f"{self.who}: input")))
        u = self.u
        for idx, value in staged:
            u[idx] = value

    def set_parameters(self, values: Mapping[str, Any]) -> None:
        """Change promoted parameters from the next step on (all or nothing)."""
        lay = self.tick.params
        staged = []
        for name, value in values.items():
            if name not in lay:
                raise UnknownNameError(f"{self.who}.set_parameters: "
                                       f"{lay.describe_unknown(name)}")
            staged.append((lay[name].index,
                           self.coerce(lay[name], value, who=f"{self.who}.set_parameters")))
        for idx, value in staged:
            self.kernel.p[..., idx] = value

    # -- stepping ----------------------------------------------------------------------
    def begin(self) -> None:
        """Load the kernel for the step from tick n: latched inputs, time, noise block n + 1."""
        n, k = self.n, self.kernel
        self.schedule.latch(n, self.u, k.u)
        k.t[...] = self.t0 + n * self.dt
        if self.noise_enabled:
            self.fill_noise(n + 1)

    def advance(self) -> None:
        """One tick: latch, evaluate, check, commit, publish (the outputs land in `held`)."""
        k = self.kernel
        if self.copies is None:   # `begin` inlined: this is the Python loop's hot path
            n, sched = self.n, self.schedule
            if sched.rated_inputs:
                sched.latch(n, self.u, k.u)
            k.t[0] = self.t0 + n * self.dt
            if self.noise_enabled:   # one copy: _set_seed made its NoiseDriver (no check here)
                k.w[:] = self.noise.block(n + 1)  # type: ignore[union-attr]
            self._evaluate()
            if not math.isfinite(k.check[0]):
                raise FloatingPointError(self._nonfinite_message())
            k.commit(None)
            self.n = n = n + 1
            self.fresh = sched.publish(n, k.y, self.held)
            return
        self.begin()
        self._evaluate()
        assert self.diverged is not None       # copies (one copy returned above)
        ok = np.isfinite(k.check) & ~self.diverged
        all_ok = bool(ok.all())
        if not all_ok:
            self._mark_nonfinite(ok)
        k.commit(None if all_ok else ok)
        self.n += 1
        if all_ok:
            self.fresh = self.schedule.publish(self.n, k.y, self.held)
        else:
            y = np.array(k.y)
            y[~ok] = np.nan
            self.fresh = self.schedule.publish(self.n, y, self.held)

    def step_dict(self, inputs: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
        """`Sim.step`: merge `inputs`, one tick, the published outputs as `output_dict`."""
        if inputs:
            self.set_inputs(inputs)
        self.advance()
        return self.output_dict()

    def output_dict(self) -> dict[str, np.ndarray]:
        """One copy's published outputs by slot name: (size,) arrays, a one-component slot a
        float64 scalar; copies (they keep their values over later steps)."""
        y = self.held.copy()
        return {name: y[idx] for name, idx in self._out_views}

    def read_only_view(self, what: str) -> np.ndarray:
        """A read-only live view of buffer `what` ("x", "u_applied" or "held"), made once
        and again only when the buffer is another array (a batch kernel swaps its states)."""
        a = getattr(self, what)
        view = self._views.get(what)
        if view is None or view.base is not a:
            view = self._views[what] = read_only(a)
        return view

    @property
    def held_view(self) -> np.ndarray:
        """`read_only_view("held")`, the array loop's `sim.y` (its hot path)."""
        view = self._views.get("held")
        if view is None or view.base is not self.held:
            view = self.read_only_view("held")
        return view

    def count_tick(self) -> None:
        """A tick evaluated by the owner's own kernel (the EKF's predict) is done."""
        self.n += 1

    def _nonfinite_message(self) -> str:
        """Which entry of the step went non-finite (the slow path of a failed step)."""
        k, tick = self.kernel, self.tick
        where = []
        for what, layout, vec in (("state", tick.state, k.x_next), ("output", tick.output, k.y),
                                  ("input", tick.inputs, k.u)):
            bad = [s.name for s in layout.slots if not np.all(np.isfinite(vec[s.index]))]
            if bad:
                where.append(f"{what} {bad[:3]}")
        return (f"{self.who}: the step from t={self.t:.6g} s became non-finite ("
                f"{'; '.join(where) or 'state'}; inputs {tick.inputs.unpack(self.u)}). "
                f"Check the inputs and parameters, or use a smaller dt. The state is kept.")

    def _mark_nonfinite(self, ok: np.ndarray) -> None:
        assert self.diverged is not None and self.seeds is not None   # copies only
        new_bad = np.flatnonzero(~ok & ~self.diverged)
        if new_bad.size and self.nonfinite == "raise":
            raise FloatingPointError(
                f"{self.who}: the state of copies {new_bad[:10].tolist()} (seeds "
                f"{self.seeds[new_bad[:10]].tolist()}) became non-finite in the step from "
                f"t={self.t:.6g} s. Check those copies' inputs and dispersions, use a smaller dt, "
                f"or pass nonfinite='mark' to keep stepping the others.")
        self.diverged |= ~ok

    def unpack(self, layout: Layout, vec: np.ndarray, *, copy: bool = True
               ) -> dict[str, np.ndarray]:
        """A flat vector (or (N, size) block) as name -> array: (size,) per slot (a scalar slot
        a float64 scalar), for N copies (N, size) / (N,). Copies, or views with copy=False."""
        if self.copies is None:
            return layout.unpack(vec)
        out = {s.name: (vec[:, s.offset] if s.size == 1 else vec[:, s.index])
               for s in layout.slots}
        return {k: v.copy() for k, v in out.items()} if copy else out

    # -- blocks of ticks (Sim.run's compiled rollout) -----------------------------------
    def block_inputs(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Tick indices of the next k step starts and the inputs each applies (k, nu)."""
        ns = self.n + np.arange(k)
        U = np.repeat(self.u[None, :], k, axis=0)
        self.schedule.latch_block(ns, U, self.kernel.u)
        return ns, U

    def commit_block(self, ns: np.ndarray, X: np.ndarray, Y: np.ndarray, U: np.ndarray) -> None:
        """After a rollout of len(ns) ticks from tick ns[0]: the finite checks of every tick's
        state and outputs (as `advance`), then commit the last tick; Y becomes the published
        outputs of each tick (held where rated)."""
        if math.isfinite(X.sum()) and math.isfinite(Y.sum()):
            finite = None   # the fast path: one sum each (a finite overflow goes the slow way)
        else:
            finite = np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(Y), axis=1)
        if finite is not None and not finite.all():
            bad = int(np.argmax(~finite))
            what = "state" if not np.all(np.isfinite(X[bad])) else "outputs"
            raise FloatingPointError(
                f"{self.who}.run: the {what} became non-finite in the step from "
                f"t={self.t0 + (ns[0] + bad) * self.dt:.6g} s. Check the inputs and parameters, "
                f"or use a smaller dt.")
        self.fresh = self.schedule.publish_block(ns + 1, Y, self.held)
        k = self.kernel
        k.u[:] = U[-1]
        k.x[:] = X[-1]
        self.held[:] = Y[-1]
        self.n = int(ns[-1]) + 1


class EngineView:
    """The public face Sim and BatchSim share over their `runtime` (a `StepEngine`): the state,
    inputs, parameters and outputs as dicts by slot name and as flat arrays, and the start
    values. Subclasses set `tick` and `runtime` and add their own stepping."""

    tick: Tick
    runtime: StepEngine

    def reset(self, state: Mapping[str, Any] | None = None) -> None:
        """Back to t = 0 with the world's initial state, updated from `state` (state slots,
        inputs and promoted parameters by name; for N copies one value for all or (N, ...))."""
        self.runtime.reset(state)

    def reseed(self, seed: int, state: Mapping[str, Any] | None = None) -> None:
        """Start over (as `reset(state)`) with the noise stream(s) of another seed: a
        Monte-Carlo run without rebuilding the tick."""
        self.runtime.reseed(seed, state)

    def set_inputs(self, inputs: Mapping[str, Any]) -> None:
        """Merge inputs; they persist until overridden. Unknown names and non-finite values are
        refused before anything changes."""
        self.runtime.set_inputs(inputs)

    def set_parameters(self, values: Mapping[str, Any]) -> None:
        """Change promoted parameters from the next step on (all or nothing)."""
        self.runtime.set_parameters(values)

    def advance(self) -> None:
        """One tick like `step()` without building the outputs dict: the array loop
        `sim.u[:] = u; sim.advance(); sim.y` (`step()` works there too, at a dict's cost)."""
        self.runtime.advance()

    @property
    def seed(self) -> int:
        return self.runtime.seed

    @property
    def n(self) -> int:
        """Ticks since reset."""
        return self.runtime.n

    @property
    def t0(self) -> float:
        return self.runtime.t0

    @property
    def t(self) -> float:
        return self.runtime.t

    @property
    def fresh(self) -> frozenset[str]:
        """The output names published on the last step (all of them after a reset)."""
        return self.runtime.fresh

    @property
    def input_names(self) -> tuple[str, ...]:
        """Component names of `u` (`name[i]`, a scalar's bare name)."""
        return tuple(self.tick.inputs.component_names())

    @property
    def output_names(self) -> tuple[str, ...]:
        """Component names of `y`."""
        return tuple(self.tick.output.component_names())

    @property
    def state(self) -> dict[str, np.ndarray]:
        return self.runtime.unpack(self.tick.state, self.runtime.x)

    @property
    def inputs(self) -> dict[str, np.ndarray]:
        return self.runtime.unpack(self.tick.inputs, self.runtime.u)

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        return self.runtime.unpack(self.tick.params, self.runtime.p)

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        """The last published outputs (copies)."""
        return self.runtime.unpack(self.tick.output, self.runtime.held)

    @property
    def state_vector(self) -> np.ndarray:
        """The flat state ((nx,) or (N, nx), `tick.state` layout) as a read-only live view: no
        copy, and it changes with every step (copy it to keep a value)."""
        return self.runtime.read_only_view("x")

    @property
    def u(self) -> np.ndarray:
        """The persistent inputs ((nu,) or (N, nu), `tick.inputs` layout, components named by
        `input_names`), a writable live view. A non-finite value is refused by the next step."""
        return self.runtime.u

    @u.setter
    def u(self, value: Any) -> None:
        self.runtime.u[...] = value

    @property
    def u_applied(self) -> np.ndarray:
        """What the last step applied (rated inputs latched), a read-only live view."""
        return self.runtime.read_only_view("u_applied")

    @property
    def y(self) -> np.ndarray:
        """The published outputs ((ny,) or (N, ny), held where rated, components named by
        `output_names`), a read-only live view."""
        return self.runtime.held_view


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of `a` (it still changes with `a`)."""
    view = a.view()
    view.flags.writeable = False
    return view


def normalize_rotations(layout: Layout, x: np.ndarray, *, who: str) -> None:
    """Scale the quaternion of every rotation slot of `x` ((size,) or (N, size)) to unit norm
    in place; a (near-)zero or non-finite quaternion is refused naming the slot (and copies)."""
    for s in layout.slots:
        if not s.manifold.is_rotation:
            continue
        q = x[..., s.index]
        if q.ndim == 1:
            norm = float(np.linalg.norm(q))
            if not norm >= 1e-9 or not math.isfinite(norm):
                raise ValueError(f"{who}: {s.name} must be a non-zero quaternion, got {q}")
            x[s.index] = q / norm
            continue
        norms = np.array([np.linalg.norm(row) for row in q])  # row by row: one copy's rounding
        bad = np.flatnonzero(~(norms >= 1e-9) | ~np.isfinite(norms))
        if bad.size:
            raise ValueError(f"{who}: {s.name} must be a non-zero quaternion; copies "
                             f"{bad[:10].tolist()} are not")
        x[:, s.index] = q / norms[:, None]


def copy_seeds(seed: int, n: int) -> np.ndarray:
    """Seeds seed .. seed + n - 1 of N copies as int64 (wrapping modulo 2**64 like manta.runtime.rng,
    so a 64-bit seed works as in the unbatched Sim)."""
    if -(1 << 63) <= seed and seed + n <= (1 << 63):
        return seed + np.arange(n, dtype=np.int64)
    return rng.as_int64_seeds([seed + i for i in range(n)])


def steps_for(duration: float, dt: float) -> int:
    """The number of ticks of `duration` seconds (rounded), refusing a negative or NaN one."""
    n = duration / dt
    steps = int(round(n))
    if steps < 0 or not math.isfinite(n):
        raise ValueError(f"Sim.run: duration must be >= 0 s, got {duration!r}")
    return steps


__getattr__ = deprecated.module_getattr(__name__)  # Runtime, RuntimeView: manta._deprecated.NAMES
