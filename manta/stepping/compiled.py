"""`CRuntime`: the step rules of `Runtime` run by the tick's generated C runtime
(`manta.runtime.c_step`): `advance` is one C call, `run_ticks` one C loop over k ticks, on the
same named buffers; start values, inputs and errors are Runtime's own code. `Runtime` stays the
reference (the VM backend): tests/runtime/ checks the two bit for bit."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..runtime import rng
from ..runtime.c_step import ERR_WHAT, CKernel
from .rules import Runtime


class CRuntime(Runtime):
    """`Runtime` with its one-copy step and long runs in C (`manta_rt_step`, `manta_rt_run`):
    the same buffers, the same rules, the same errors. The tick counter, t0 and the seed live
    in the C state; the reference methods (reset, reseed, set_inputs, ...) are Runtime's."""

    def __init__(self, tick: Any, *, kernel: CKernel, who: str, seed: int = 0,
                 noise: bool = True, initial_outputs: Any = None) -> None:
        self._state, self._fresh_mask = kernel.state, kernel.fresh
        self._fresh_cache: dict[bytes, frozenset[str]] = {}
        self._rated_slots = [i for i, s in enumerate(tick.output.slots) if s.rate is not None]
        super().__init__(tick, kernel=kernel, who=who, seed=seed, noise=noise,
                         initial_outputs=initial_outputs)
        self.u, self.held = kernel.user, kernel.held   # the buffers the C reads and writes
        self._state.noise_on = int(self.noise_enabled)
        self._c_step, self._c_run, self._addr = kernel.ctick.step, kernel.ctick.run, kernel.addr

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

    @property
    def fresh(self) -> frozenset[str]:
        """The output names published on the last tick (read from the C's per-slot mask)."""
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

    def _set_seed(self, seed: int) -> None:
        super()._set_seed(seed)
        self._state.seed = int(rng.as_int64_seeds([self.seed])[0])

    def advance(self) -> None:
        """One tick in C (latch, noise block n + 1, step, finite checks, commit, publish)."""
        if self._c_step(self._addr):
            raise FloatingPointError(self._nonfinite_message())

    def run_ticks(self, k: int, X: np.ndarray, Y: np.ndarray, U: np.ndarray) -> None:
        """k ticks in one C call; row i of X, Y, U (C-ordered, k rows each) gets the state,
        the published outputs and the applied inputs of tick i. A refused tick stops the run
        there (the ticks before it are committed, as with `advance` one by one) and raises."""
        done = self._c_run(self._addr, k, X.ctypes.data, Y.ctypes.data, U.ctypes.data)
        if done < k:
            what = ERR_WHAT.get(self._state.err_what, "state")
            raise FloatingPointError(
                f"{self.who}.run: the {what} became non-finite in the step from "
                f"t={self.t:.6g} s. Check the inputs and parameters, or use a smaller dt.")
