"""lqr: discrete LQR on the tangent space of a tick, linearised at an equilibrium by casadi AD."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np
import scipy.linalg

from ..estimation import tangent as tg
from ..trace.layout import Layout, SlotRole
from ._model import linearize, pack, tick_of, weights

if TYPE_CHECKING:
    from ..trace.tick import Tick
    from ..world import World


@dataclass
class LQRResult:
    """The gain `K` (inputs x tangent states: `u = u0 - K (x [-] x0)`), the closed-loop
    `eigenvalues` of `A - B K`, and what they came from. Unpacks as `K, eigenvalues`."""

    K: np.ndarray
    eigenvalues: np.ndarray
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray
    layout: Layout          # the tangent blocks K acts on (its columns)
    inputs: tuple[str, ...]  # K's rows, in the tick's input order (one per component)
    x0: dict = field(repr=False, default_factory=dict)
    u0: dict = field(repr=False, default_factory=dict)
    dt: float = 0.0
    tick: Tick | None = field(repr=False, default=None)

    def __iter__(self):
        return iter((self.K, self.eigenvalues))

    @property
    def stable(self) -> bool:
        return bool(np.all(np.abs(self.eigenvalues) < 1.0))


def lqr(world: World, state: Mapping[str, Any], inputs: Mapping[str, Any], Q: Any, R: Any, *,
        dt: float | None = None, states: Iterable[str] | None = None) -> LQRResult:
    """Discrete LQR about (`state`, `inputs`), an equilibrium (e.g. from `trim`).

    `world` is a World (compiled at `dt`, default 0.01 s: use your controller's period), a Sim
    or a Tick. The model is the tick linearised on the tangent space (exact Jacobians);
    `states` names the state slots to regulate (default: all but random-walk biases, which no
    input reaches). `Q` weighs those tangent blocks, `R` the inputs: a scalar, diagonal,
    matrix, or dict by slot name. Solves the DARE (scipy)."""
    who = "lqr"
    tick = tick_of(world, dt, who=who)
    x0 = pack(tick, tick.state, state, who, "state")
    u0 = pack(tick, tick.inputs, inputs, who, "inputs")
    f, A_full, B = linearize(tick, x0, u0)
    tl = tg.tangent_layout(tick.state)
    chosen = _chosen(tl, states, who)
    idx = np.concatenate([np.arange(tl[n].offset, tl[n].offset + tl[n].size) for n in chosen])
    sub = Layout([tl[n] for n in chosen], what="LQR tangent states")
    drift = tg.boxminus(tick.state, f, x0)[idx]
    if np.max(np.abs(drift)) > 1e-6:
        warnings.warn(f"lqr: the operating point is not an equilibrium (one step moves "
                      f"{dict(zip(chosen, _per_slot(sub, drift)))}); find one with trim().",
                      RuntimeWarning, stacklevel=2)
    A, Bs = A_full[np.ix_(idx, idx)], B[idx, :]
    Qm = weights(Q, sub, who=who, what="Q")
    ul = Layout(tick.inputs.slots, what="inputs")
    Rm = weights(R, ul, who=who, what="R")
    _check_weights(Qm, Rm, who)
    unreachable = (f"Some regulated state is not reachable from the inputs; drop it from "
                   f"states= (regulating {chosen}).")
    try:
        P = scipy.linalg.solve_discrete_are(A, Bs, Qm, Rm)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise ValueError(f"{who}: the Riccati equation has no stabilising solution ({e}). "
                         f"{unreachable}") from None
    K = np.linalg.solve(Rm + Bs.T @ P @ Bs, Bs.T @ P @ A)
    eig = np.linalg.eigvals(A - Bs @ K)
    if not np.all(np.isfinite(eig)) or np.max(np.abs(eig)) >= 1.0 - 1e-12:
        raise ValueError(f"{who}: the Riccati solution does not stabilise the loop (largest "
                         f"closed-loop |eigenvalue| {np.max(np.abs(eig)):.6g}). {unreachable}")
    return LQRResult(K, eig, P, A, Bs, sub, tuple(tick.inputs.component_names()),
                     tick.state.unpack(x0), tick.inputs.unpack(u0), tick.dt, tick)


def _chosen(tl: Layout, states: Iterable[str] | None, who: str) -> list[str]:
    if states is None:
        return [s.name for s in tl.slots if s.role != SlotRole.RANDOM_WALK]
    chosen = list(states)
    bad = [n for n in chosen if n not in tl]
    if bad or not chosen:
        raise KeyError(f"{who}: states= must name state slots; unknown {bad}. States: "
                       f"{list(tl.names)}")
    return chosen


def _per_slot(sub: Layout, v: np.ndarray) -> list[float]:
    return [float(np.max(np.abs(v[s.index]))) for s in sub.slots]


def _check_weights(Q: np.ndarray, R: np.ndarray, who: str) -> None:
    if np.min(np.linalg.eigvalsh(Q)) < -1e-12:
        raise ValueError(f"{who}: Q must be positive semi-definite")
    try:
        np.linalg.cholesky(R)
    except np.linalg.LinAlgError:
        raise ValueError(f"{who}: R must be positive definite (every input needs a positive "
                         f"weight), got eigenvalues {np.linalg.eigvalsh(R)}") from None
