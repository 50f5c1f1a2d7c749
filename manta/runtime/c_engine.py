"""The step rules of `StepEngine` run in C, on the same named buffers:

- `CEngine` (one copy) by the tick's generated C runtime (`manta.runtime.c_step`): `advance`
  is one C call, `run_ticks` one C loop over k ticks;
- `CBatchEngine` (N copies) by the batch kernel's C tick (`manta.runtime.batch_kernel`):
  `advance` is one C call (latch, noise, step, check, hold, publish, commit), two where a copy
  is refused (nothing is committed before the engine decides to raise or mark).

Start values, inputs and errors are StepEngine's own code. `StepEngine` stays the reference (the
VM backend): tests/manta/runtime/test_c_engine*.py check them bit for bit."""
from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any, Mapping, cast

import numpy as np

from ..stepping.noise import noise_rates
from ..stepping.rules import StepEngine
from . import rng
from .batch_kernel import RecState, SimdKernel
from .c_step import ERR_WHAT, CKernel

if TYPE_CHECKING:  # pragma: no cover
    from ..trace.tick import Tick


class _FreshMask:
    """`fresh` read from a C runtime's per-output-slot mask (uint8, 1 = published at the last
    tick), the names cached per pattern."""

    tick: Tick
    schedule: Any
    _fresh_mask: np.ndarray

    def _init_fresh(self, tick: Tick, mask: np.ndarray) -> None:
        self._fresh_mask = mask
        self._fresh_cache: dict[bytes, frozenset[str]] = {}
        self._rated_slots = [i for i, s in enumerate(tick.output.slots) if s.rate is not None]

    @property
    def fresh(self) -> frozenset[str]:
        """The output names published on the last tick (all of them after a reset)."""
        key = self._fresh_mask.tobytes()
        got = self._fresh_cache.get(key)
        if got is None:
            got = self.schedule.fresh_names(tuple(bool(self._fresh_mask[i])
                                                  for i in self._rated_slots))
            self._fresh_cache[key] = got
        return got

    @fresh.setter
    def fresh(self, names: frozenset[str]) -> None:
        self._fresh_mask[:] = [s.name in names for s in self.tick.output.slots]


class CEngine(_FreshMask, StepEngine):
    """`StepEngine` with its one-copy step and long runs in C (`manta_rt_step`, `manta_rt_run`):
    the same buffers, the same rules, the same errors. The tick counter, t0 and the seed live
    in the C state; the reference methods (reset, reseed, set_inputs, ...) are StepEngine's."""

    backend = "c"

    def __init__(self, tick: Tick, *, kernel: CKernel, who: str, seed: int = 0,
                 noise: bool = True, initial_outputs: Any = None) -> None:
        self._state = kernel.state
        self._init_fresh(tick, kernel.fresh)
        super().__init__(tick, kernel=kernel, who=who, seed=seed, noise=noise,
                         initial_outputs=initial_outputs)
        self.u, self.held = kernel.user, kernel.held   # the buffers the C reads and writes
        self._state.noise_on = int(self.noise_enabled)
        self._c_run, self._addr = kernel.ctick.run, kernel.addr
        stepper = kernel.stepper
        # the step, the outputs dict and scalar inputs through the extension where it built
        self._c_step = stepper.step if stepper else functools.partial(kernel.ctick.step,
                                                                      kernel.addr)
        self._c_outputs = stepper.outputs if stepper else None
        self._c_inputs = stepper.set_inputs if stepper else None
        self._c_step_outputs = stepper.step_outputs if stepper else None
        self._c_run_rows = stepper.run if stepper else None

    # the counters live in the C state
    @property
    def n(self) -> int:
        return self._state.n

    @n.setter
    def n(self, value: int) -> None:
        self._state.n = int(value)

    @property
    def t0(self) -> float:
        return self._state.t0

    @t0.setter
    def t0(self, value: float) -> None:
        self._state.t0 = float(value)

    def _set_seed(self, seed: int) -> None:
        super()._set_seed(seed)
        self._state.seed = int(rng.as_int64_seeds([self.seed])[0])

    def advance(self) -> None:
        """One tick in C (latch, noise block n + 1, step, finite checks, commit, publish)."""
        if self._c_step():
            raise FloatingPointError(self._nonfinite_message())

    def set_inputs(self, inputs: Mapping[str, Any]) -> None:
        """StepEngine.set_inputs; finite floats for scalar inputs are written by the extension
        (anything else, errors included, is the reference's code)."""
        if self._c_inputs is None or not self._c_inputs(inputs):
            super().set_inputs(inputs)

    def step_dict(self, inputs: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
        """StepEngine.step_dict in one extension call where it can (float scalar inputs)."""
        if self._c_step_outputs is None:
            return super().step_dict(inputs)
        y = self._c_step_outputs(inputs)
        if y is NotImplemented:   # inputs the extension leaves to the reference's code
            StepEngine.set_inputs(self, inputs or {})
            y = self._c_step_outputs(None)
        if y is None:
            raise FloatingPointError(self._nonfinite_message())
        return y

    def output_dict(self) -> dict[str, np.ndarray]:
        """StepEngine.output_dict, built in C where the extension is there."""
        return super().output_dict() if self._c_outputs is None else self._c_outputs()

    def run_ticks(self, k: int, X: np.ndarray | None = None, Y: np.ndarray | None = None,
                  U: np.ndarray | None = None, F: np.ndarray | None = None) -> None:
        """k ticks in one C call; row i of X, Y, U (C-ordered float64, k rows each; None: not
        kept) gets the state, the published outputs and the applied inputs of tick i, row i of
        F (uint8, one column per output slot) its fresh flags. A refused tick stops the run
        there (the ticks before it are committed, as with `advance` one by one) and raises."""
        if self._c_run_rows is not None:   # the extension checks the arrays in C
            done = self._c_run_rows(k, X, Y, U, F)
        else:
            sizes = self.tick.sizes
            done = self._c_run(self._addr, k, _rows(X, k, sizes["x"]), _rows(Y, k, sizes["y"]),
                               _rows(U, k, sizes["u"]),
                               _rows(F, k, len(self.tick.output.slots), np.uint8))
        if done < k:
            what = ERR_WHAT.get(self._state.err_what, "state")
            raise FloatingPointError(
                f"{self.who}.run: the {what} became non-finite in the step from "
                f"t={self.t:.6g} s. Check the inputs and parameters, or use a smaller dt.")


def _rows(a: np.ndarray | None, k: int, n: int, dtype: type = np.float64) -> int | None:
    """The address of `a`, checked to be k C-ordered rows of n `dtype` (the C writes there)."""
    if a is None:
        return None
    if a.dtype != dtype or a.shape != (k, n) or not a.flags.c_contiguous or \
            not a.flags.writeable:
        raise ValueError(f"run_ticks: needs a writable C-ordered {np.dtype(dtype).name} array "
                         f"of shape ({k}, {n}), got {a.dtype} {a.shape}")
    return a.ctypes.data


class CBatchEngine(_FreshMask, StepEngine):
    """`StepEngine` of N copies whose tick is the batch kernel's C (`SimdKernel.begin` / `end`):
    latching, noise, the step, the finite checks (raise or mark), hold and publish, commit.
    The user's inputs and the published outputs are (N, n) Fortran-ordered, as the kernel's."""

    backend = "simd"

    def __init__(self, tick: Tick, *, kernel: SimdKernel, who: str, copies: int, seed: int = 0,
                 noise: bool = True, initial_outputs: Any = None,
                 nonfinite: str = "raise") -> None:
        self._init_fresh(tick, np.ones(len(tick.output.slots), dtype=np.uint8))
        self._simd = kernel   # typed: the Kernel protocol has no C tick
        self._tick = kernel.tick_now
        super().__init__(tick, kernel=kernel, who=who, copies=copies, seed=seed, noise=noise,
                         initial_outputs=initial_outputs, nonfinite=nonfinite)
        self.u = np.zeros((copies, tick.inputs.size), order="F")
        self.held = np.zeros((copies, tick.output.size), order="F")
        kernel.bind(u_user=self.u, held=self.held, fresh=self._fresh_mask,
                    diverged=cast(np.ndarray, self.diverged),
                    sigma=np.ascontiguousarray(self.sigma, dtype=float),
                    u_rate=tick.inputs.component_rates(), y_rate=tick.output.component_rates(),
                    y_slot_rate=np.array([s.rate or 0.0 for s in tick.output.slots] or [0.0]),
                    w_rate=np.ascontiguousarray(noise_rates(tick)))
        kernel.state.noise_on = int(self.noise_enabled)
        # a scalar input's column of `u` (contiguous: u is copy-minor), for set_inputs
        self._u_cols = {s.name: self.u[:, s.offset] for s in tick.inputs.slots if s.size == 1}

    # the counters live in the C state, so a tick is one C call (`SimdKernel.tick_now`)
    @property
    def n(self) -> int:
        return self._simd.state.n

    @n.setter
    def n(self, value: int) -> None:
        self._simd.state.n = int(value)

    @property
    def t0(self) -> float:
        return self._simd.state.t0

    @t0.setter
    def t0(self, value: float) -> None:
        self._simd.state.t0 = float(value)

    def _set_seed(self, seed: int) -> None:
        super()._set_seed(seed)
        self._simd.bind(keys=rng.seed_key(cast(np.ndarray, self.seeds)))

    def set_inputs(self, inputs: Mapping[str, Any]) -> None:
        """StepEngine.set_inputs: finite floats for scalar inputs fill their column directly
        (anything else, errors included, is the reference's code; all checked first)."""
        cols, staged = self._u_cols, []
        for name, value in inputs.items():
            col = cols.get(name)
            if col is None or type(value) is not float or value - value != 0.0:
                super().set_inputs(inputs)
                return
            staged.append((col, value))
        for col, value in staged:
            col.fill(value)

    def advance(self) -> None:
        """One tick of every copy in C; a refused copy raises before anything is committed
        (nonfinite="raise") or is frozen and flagged in `diverged` ("mark")."""
        if self._tick():   # a copy refused: begun, not ended
            self._refused()

    def _refused(self) -> None:
        """After a tick begun with refused copies: raise, or mark them and end the tick."""
        k = self._simd
        self._mark_nonfinite(k.ok.view(bool))
        k.end()

    def run_ticks(self, k: int) -> None:
        """k ticks in one C loop (`advance` k times, the same rules and errors)."""
        while k > 0:
            done = self._simd.run(k)
            k -= done
            if k:               # the next tick refused a copy
                self._refused()
                k -= 1

    def record_sample(self, rec: RecState) -> None:
        """The run's first sample into `rec`: the state and outputs as they are now."""
        self._simd.record_sample(rec, 0)

    def kernel_cut(self, data: np.ndarray, first: int, size: int) -> np.ndarray:
        """`SimdKernel.cut_record`: one slot of a C-kept record as (N, K, size)."""
        return self._simd.cut_record(data, first, size)

    def run_recorded(self, k: int, rec: RecState) -> None:
        """`run_ticks(k)` with `rec` (csrc/manta_batch_tick.c's `manta_rec`) kept by the C loop
        after every tick: the same ticks, rules and errors; a tick refused and then marked is
        recorded as the loop records it."""
        while k > 0:
            done = self._simd.run_recorded(rec, k)
            k -= done
            if k:               # the next tick refused a copy
                self._refused()
                self._simd.record_tick(rec)
                k -= 1
