"""The one protocol every executor of a tick implements (`Kernel`), and the kernels that
evaluate casadi's checked step: `StepKernel` (one copy, on the VM or compiled C) and
`MapKernel` (N copies through casadi's `Function.map`). The C executors are
`manta.runtime.c_step.CKernel` (one copy) and `manta.runtime.batch_kernel.SimdKernel` (N copies);
`Buffers` are argument buffers whose owner evaluates its own functions on them (the EKF).

A `manta.stepping.rules.StepEngine` steps any of them by the same rules; which one a backend
name builds is `manta.runtime.factory.step_engine`'s one decision (the names:
`manta.runtime.backend.BACKENDS`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Protocol

import casadi as ca
import numpy as np

from . import rng
from .backend import Evaluator, checked_step, select

if TYPE_CHECKING:  # pragma: no cover
    from ..trace.tick import Tick

__all__ = ["Kernel", "StepKernel", "MapKernel", "Buffers", "NoiseFill"]


class Kernel(Protocol):
    """What a StepEngine steps. Every executor declares all of it (nothing is probed):

    - argument buffers `t`, `x`, `u` (the applied inputs), `w`, `p` and result buffers
      `x_next`, `y`, `check` of the checked step: (n,) for one copy, (N, n) copy first for N;
    - `evaluate()`: the checked step on those buffers (the bare call: no schedule, no noise, no
      commit), `__call__()` the same;
    - `commit(ok)`: `x_next` becomes the state (every copy, or those where `ok`);
    - `fill_noise(seeds, block, sigma)`: `w` = noise block `block` of each copy's stream
      (`manta.runtime.rng`, scaled by `sigma`): how N copies draw their noise (one copy's
      engine reads its cached `NoiseDriver` instead).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    w: np.ndarray
    p: np.ndarray
    x_next: np.ndarray
    y: np.ndarray
    check: np.ndarray

    @property
    def evaluate(self) -> Callable[[], None]: ...

    def __call__(self) -> None: ...

    def commit(self, ok: np.ndarray | None) -> None: ...

    def fill_noise(self, seeds: np.ndarray, block: int, sigma: np.ndarray) -> None: ...


class NoiseFill:
    """`Kernel.fill_noise` in numpy, for kernels whose `w` is (nw,) or (N, nw) C-ordered."""

    w: np.ndarray

    def fill_noise(self, seeds: np.ndarray, block: int, sigma: np.ndarray) -> None:
        nw = self.w.shape[-1] if self.w.ndim else 0
        self.w[...] = (rng.normals_batch(seeds, block, nw) * sigma).reshape(self.w.shape)


class StepKernel(NoiseFill):
    """One copy's checked step `fn` on an `Evaluator`'s bound buffers; `evaluate` is the
    Evaluator's bare buffer call (the engine's hot path)."""

    def __init__(self, fn: ca.Function) -> None:
        self.ev = ev = Evaluator(fn)
        self.t, self.x, self.u, self.w, self.p = ev.args
        self.x_next, self.y, self.check = ev.res
        self.evaluate: Callable[[], None] = ev.evaluate

    def __call__(self) -> None:
        self.evaluate()

    def commit(self, ok: np.ndarray | None) -> None:
        self.x[:] = self.x_next


class PlainStepKernel(NoiseFill):
    """One copy's step `tick.step` itself on an `Evaluator`, with the finite check summed in
    numpy after it (as `c_step.CKernel` does): the VM kernel that needs no checked function
    built (`checked_step` is a second pass over a large graph: 0.7 s of a cold plane's
    `Sim`), for a VM engine that steps only until its C runtime is built
    (`manta.runtime.factory.first_engine`). The same numbers as `StepKernel`'s."""

    def __init__(self, fn: ca.Function) -> None:
        self.ev = ev = Evaluator(fn)
        self.t, self.x, self.u, self.w, self.p = ev.args
        self.x_next, self.y = ev.res
        self.check = np.zeros(1)
        self._step = ev.evaluate
        self.evaluate: Callable[[], None] = self.__call__

    def __call__(self) -> None:
        self._step()
        self.check[0] = self.x_next.sum() + self.y.sum() + self.u.sum()

    def commit(self, ok: np.ndarray | None) -> None:
        self.x[:] = self.x_next


class MapKernel(NoiseFill):
    """The checked step mapped over N copies with casadi's `Function.map` on `backend` ("vm",
    or "c": the map compiled), via `Evaluator`. Arrays are (N, n) C-order: row i is copy i
    (casadi's column i of the mapped function)."""

    def __init__(self, tick: Tick, batch: int, backend: str) -> None:
        fn = checked_step(tick.step).map(batch)
        self.ev = Evaluator(select(fn, backend))
        # (N, n) views of the bound buffers (a single copy binds 1-D arrays)
        a = [v.reshape(batch, -1) for v in self.ev.args]
        r = [v.reshape(batch, -1) for v in self.ev.res]
        self.t, self.x, self.u, self.w, self.p = (a[0].reshape(-1), a[1], a[2], a[3], a[4])
        self.x_next, self.y, self.check = r[0], r[1], r[2].reshape(-1)
        self.evaluate: Callable[[], None] = self.ev.evaluate

    def commit(self, ok: np.ndarray | None) -> None:
        """The stepped state becomes the state (only the rows where `ok`, if given)."""
        if ok is None:
            self.x[:] = self.x_next
        else:
            self.x[ok] = self.x_next[ok]

    def __call__(self) -> None:
        self.evaluate()


class Buffers(NoiseFill):
    """One copy's argument buffers (t, x, u, w, p at the tick's defaults) with no step of their
    own: an owner that evaluates its own functions on them (the EKF's predict and update
    kernels, bound to these arrays) gets a StepEngine's inputs, latching and start values over
    them. Stepping them is refused: the owner evaluates, never the engine."""

    def __init__(self, tick: Tick, *, who: str) -> None:
        self.who = who
        self.t = np.zeros(1)
        self.x = tick.state.defaults()
        self.u = tick.inputs.defaults()
        self.w = np.zeros(tick.noise.size)
        self.p = tick.params.defaults()
        self.x_next, self.y, self.check = np.zeros(tick.state.size), np.zeros(0), np.zeros(1)
        self.evaluate: Callable[[], None] = self.__call__

    def __call__(self) -> None:
        raise TypeError(f"{self.who}: its buffers have no step of their own (it evaluates its "
                        f"own kernels on them); step it with its own methods")

    def commit(self, ok: np.ndarray | None) -> None:
        self()
