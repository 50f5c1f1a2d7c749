"""trim: the inputs (and optionally states) that make a state an equilibrium of the tick."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterable, Mapping

import casadi as ca
import numpy as np

from ..estimation import tangent as tg
from ..trace.layout import SlotRole
from ._model import pack

if TYPE_CHECKING:
    from ..trace.tick import Tick
    from ..world import World


class TrimResult(dict):
    """The trimmed inputs, a dict by input name (every input of the tick), plus `.state` (the
    equilibrium state dict), `.residual` (the largest remaining state rate) and `.iterations`."""

    state: dict
    residual: float
    iterations: int


def trim(world: World, *, inputs: Iterable[str], state: Mapping[str, Any] | None = None,
         free: Iterable[str] = (), guess: Mapping[str, Any] | None = None, dt: float = 0.01,
         tol: float = 1e-12, max_iter: int = 50) -> TrimResult:
    """Solve for the `inputs` (names) that hold `state` (a dict of state slots over the world's
    initial state) still: every state slot except positions has zero rate. `free` names state
    slots to solve for as well. Newton iterations with exact casadi Jacobians (minimum-norm
    steps when there are more unknowns than equations); the search starts at `guess` or the
    inputs' seeded values (an input whose effect vanishes there, a quadratic throttle at 0,
    starts at 0.5). Raises ValueError when no equilibrium is found, naming what still moves."""
    tick = world.compile(dt)
    names, free = list(inputs), list(free)
    who = "trim"
    problems = [f"{n!r} is not an input (inputs: {list(tick.inputs.names)})" for n in names
                if n not in tick.inputs]
    problems += [f"{n!r} is not a state (states: {list(tick.state.names)})" for n in free
                 if n not in tick.state]
    if not names and not free:
        problems.append("nothing to solve for: pass inputs=[...] (and/or free=[...])")
    if problems:
        raise ValueError(f"{who}:\n  " + "\n  ".join(problems))
    x0 = pack(tick, tick.state, state or {}, who, "state")
    u0 = tick.inputs.pack(guess or {})
    fn, unknown_size = _residual_function(tick, names, free)
    theta = np.zeros(unknown_size)
    theta[:len(_indices(tick, names))] = u0[_indices(tick, names)]
    p = tick.params.defaults()
    r, J = (np.array(v) for v in fn(theta, x0, u0, p))
    r = r.reshape(-1)
    dead = [i for i in range(len(_indices(tick, names))) if not np.any(J[:, i])]
    theta[dead] = 0.5
    it = 0
    for it in range(1, max_iter + 1):
        r, J = (np.array(v) for v in fn(theta, x0, u0, p))
        r = r.reshape(-1)
        if np.max(np.abs(r)) < tol:
            break
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        theta = _line_search(fn, theta, step, r, x0, u0, p)
    r = np.array(fn(theta, x0, u0, p)[0]).reshape(-1)
    return _result(tick, names, free, theta, x0, u0, r, it, tol)


def _indices(tick: Tick, names: list[str]) -> list[int]:
    return [i for n in names for i in range(tick.inputs[n].offset,
                                            tick.inputs[n].offset + tick.inputs[n].size)]


def _residual_function(tick: Tick, names: list[str], free: list[str]) -> tuple[ca.Function, int]:
    """res(theta, x0, u0, p) -> (rates, d rates / d theta); theta = [inputs, free tangents]."""
    idx = _indices(tick, names)
    tl = tg.tangent_layout(tick.state)
    free_idx = [i for n in free for i in range(tl[n].offset, tl[n].offset + tl[n].size)]
    theta = ca.SX.sym("theta", len(idx) + len(free_idx))
    x0, u0 = ca.SX.sym("x0", tick.state.size), ca.SX.sym("u0", tick.inputs.size)
    p = ca.SX.sym("p", tick.params.size)
    u = ca.vertcat(*[theta[idx.index(i)] if i in idx else u0[i] for i in range(tick.inputs.size)])
    dx = ca.SX.zeros(tl.size)
    for j, i in enumerate(free_idx):
        dx[i] = theta[len(idx) + j]
    x = tg.chart(tick.state, x0, dx)
    x_next = tick.step(0.0, x, u, ca.DM.zeros(tick.noise.size), p)[0]
    rate = tg.minus(tick.state, x_next, x) / tick.dt
    keep = [i for s in tl.slots if s.role != SlotRole.RIGID_POSITION
            for i in range(s.offset, s.offset + s.size)]
    rate = rate[keep]
    fn = ca.Function("trim_res", [theta, x0, u0, p], [rate, ca.jacobian(rate, theta)])
    return fn, theta.numel()


def _line_search(fn: ca.Function, theta: np.ndarray, step: np.ndarray, r: np.ndarray,
                 x0: np.ndarray, u0: np.ndarray, p: np.ndarray) -> np.ndarray:
    base = float(r @ r)
    a = 1.0
    for _ in range(30):
        cand = theta + a * step
        rc = np.array(fn(cand, x0, u0, p)[0]).reshape(-1)
        if np.all(np.isfinite(rc)) and float(rc @ rc) < base:
            return cand
        a /= 2
    return theta + a * step


def _result(tick: Tick, names: list[str], free: list[str], theta: np.ndarray, x0: np.ndarray,
            u0: np.ndarray, r: np.ndarray, it: int, tol: float) -> TrimResult:
    idx = _indices(tick, names)
    u = u0.copy()
    u[idx] = theta[:len(idx)]
    tl = tg.tangent_layout(tick.state)
    dx = np.zeros(tl.size)
    free_idx = [i for n in free for i in range(tl[n].offset, tl[n].offset + tl[n].size)]
    dx[free_idx] = theta[len(idx):]
    xs, ds = ca.SX.sym("x", tick.state.size), ca.SX.sym("d", tl.size)
    x = np.array(ca.Function("c", [xs, ds], [tg.chart(tick.state, xs, ds)])(x0, dx)).reshape(-1)
    worst = float(np.max(np.abs(r))) if r.size else 0.0
    if not np.isfinite(worst) or worst > max(tol * 1e3, 1e-9):
        moving = _moving(tick, r)
        raise ValueError(f"trim: no equilibrium found after {it} iterations solving for "
                         f"{names + free}; still moving: {moving}. Free more inputs or states "
                         f"(free=[...]), or start elsewhere (guess={{...}}).")
    out = TrimResult(tick.inputs.unpack(u))
    out.state, out.residual, out.iterations = tick.state.unpack(x), worst, it
    return out


def _moving(tick: Tick, r: np.ndarray) -> dict[str, float]:
    tl = tg.tangent_layout(tick.state)
    moving, off = {}, 0
    for s in tl.slots:
        if s.role == SlotRole.RIGID_POSITION:
            continue
        v = float(np.max(np.abs(r[off:off + s.size])))
        off += s.size
        if v > 1e-9:
            moving[s.name] = v
    return moving
