"""A gain from `manta.control.lqr` as a state feedback in the tick.

`StateFeedback(name, result)` commands every input the gain has a row for,
`u = u0 - K (x [-] x_target)` on the tangent space of the regulated state slots (an attitude's
error is the SO(3) boxminus, as `lqr` linearised it), each component clipped to `limits`.
`LQRController` (manta.control.loop) is the same law from Python; the two give the same runs.
Linearising the closed-loop tick gives back the gain's `A - B K` (its eigenvalues are the
result's `eigenvalues`).
"""
from __future__ import annotations

from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..parts.control import ControlContext, ControlPart, ControlUpdate


class StateFeedback(ControlPart):
    """Full-state feedback `u = u0 - K (x [-] target)` of an `LQRResult` (see the module
    docstring). `target` (state slot name -> value) moves the set point from the result's `x0`
    (the gain stays the one linearised there); `limits=(lo, hi)` clips every command. Put it on
    the craft whose inputs it commands: the world compiles it into the tick at the gain's dt."""

    def __init__(self, name: str, result: Any, *, limits: tuple[float, float] | None = None,
                 target: Mapping[str, Any] | None = None, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        if result.tick is None:
            raise ValueError(f"{self.who}: the LQRResult carries no tick; compute it with "
                             f"manta.control.lqr(world, ...)")
        self.result = result
        self.limits = None if limits is None else (float(limits[0]), float(limits[1]))
        tick = result.tick
        x0 = tick.state.pack(result.x0)
        self._target = tick.state.pack(dict(target or {}), base=x0)
        self._u0 = tick.inputs.pack(result.u0)
        self._slots = [tick.state[s.name] for s in result.layout.slots]
        self._inputs = list(tick.inputs.slots)

    def control(self, ctx: ControlContext) -> ControlUpdate:
        if abs(ctx.dt - self.result.dt) > 1e-12:
            raise ValueError(f"{self.who}: the world steps at dt={ctx.dt} s but the gain was "
                             f"computed for dt={self.result.dt} s; compute it with "
                             f"lqr(..., dt={ctx.dt}).")
        dx = []
        for s in self._slots:
            x = ctx.state(s.name)
            ref = ca.SX(ca.DM(self._target[s.index]))
            dx.append(s.manifold.boxminus(x, ref) if s.manifold.is_rotation else x - ref)
        u = ca.SX(ca.DM(self._u0)) - ca.mtimes(ca.SX(ca.DM(self.result.K)), ca.vertcat(*dx))
        if self.limits is not None:
            u = ca.fmin(ca.fmax(u, self.limits[0]), self.limits[1])
        return ControlUpdate({s.name: u[s.offset:s.offset + s.size] for s in self._inputs})


def closed_loop_eigenvalues(tick: Any, state: Mapping[str, Any], inputs: Mapping[str, Any],
                            states: list[str]) -> np.ndarray:
    """Eigenvalues of a closed-loop tick linearised about (`state`, `inputs`) on the tangent
    blocks `states` (the regulated ones of an LQR)."""
    from . import _model
    from ..estimation import tangent as tg
    x0 = _model.pack(tick, tick.state, state, "closed_loop_eigenvalues", "state")
    u0 = _model.pack(tick, tick.inputs, inputs, "closed_loop_eigenvalues", "inputs")
    _, A, _ = _model.linearize(tick, x0, u0)
    tl = tg.tangent_layout(tick.state)
    idx = np.concatenate([np.arange(tl[n].offset, tl[n].offset + tl[n].size) for n in states])
    return np.linalg.eigvals(A[np.ix_(idx, idx)])
