"""Closing an LQR loop around a Sim: full-state feedback `u = u0 - K (x [-] x0)`."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from ..estimation import tangent as tg

if TYPE_CHECKING:
    from ..stepping.sim import Sim


class LQRController:
    """`controller(state) -> input dict` from an `LQRResult`; `limits=(lo, hi)` clips every
    input component (e.g. (0, 1) for throttles). `target` (a state dict) moves the set point
    (the gain stays the one linearised at the result's `x0`)."""

    def __init__(self, result: Any, *, limits: tuple[float, float] | None = None,
                 target: Mapping[str, Any] | None = None) -> None:
        self.result = result
        self.tick = result.tick
        self.limits = limits
        self._x0 = self.tick.state.pack(result.x0)
        self._u0 = self.tick.inputs.pack(result.u0)
        self._idx = np.concatenate([np.arange(s.offset, s.offset + s.size)
                                    for s in self._tangent_slots()])
        self.set_target(target)

    def _tangent_slots(self) -> list:
        full = tg.tangent_layout(self.tick.state)
        return [full[s.name] for s in self.result.layout.slots]

    def set_target(self, target: Mapping[str, Any] | None) -> None:
        self._target = self.tick.state.pack(target or {}, base=self._x0)

    def __call__(self, state: Mapping[str, Any]) -> dict[str, np.ndarray]:
        x = self.tick.state.pack(state, base=self._x0)
        dx = tg.boxminus(self.tick.state, x, self._target)[self._idx]
        u = self._u0 - self.result.K @ dx
        if self.limits is not None:
            u = np.clip(u, *self.limits)
        return self.tick.inputs.unpack(u)


def closed_loop(sim: Sim, result: Any, duration: float, *,
                limits: tuple[float, float] | None = None,
                target: Mapping[str, Any] | None = None, record: Any = None) -> Any:
    """Run `sim` for `duration` s under the LQR of `result` (full-state feedback from
    `sim.state`); returns the Trajectory. `sim` must step at the gain's dt."""
    if abs(sim.dt - result.dt) > 1e-12:
        raise ValueError(f"closed_loop: the Sim steps at dt={sim.dt} s but the gain was computed "
                         f"for dt={result.dt} s; compute it with lqr(..., dt={sim.dt}).")
    ctrl = LQRController(result, limits=limits, target=target)
    return sim.run(duration, inputs=lambda t, outputs: ctrl(sim.state), record=record)
