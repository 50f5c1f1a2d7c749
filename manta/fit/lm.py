"""A small Levenberg-Marquardt on the normal equations, with box bounds by projection.

The Fit's Jacobian is block-sparse and tall (thousands of residual rows per parameter), so the
problem is handed over as `evaluate(theta) -> (r, J'J, J'r)`, never as a dense J."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass
class Solution:
    x: np.ndarray
    cost: float
    nfev: int
    success: bool
    message: str


def levenberg_marquardt(evaluate: Callable, theta0: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                        *, max_iter: int = 100, ftol: float = 1e-10, atol: float = 1e-4,
                        xtol: float = 1e-10, on_iteration: Callable[[], None] | None = None
                        ) -> Solution:
    """Minimise 1/2 |r(theta)|^2 within [lb, ub] (Marquardt's diagonal scaling).

    Stops when a step gains less than `atol + ftol * cost`: with whitened residuals a gain of
    1e-4 means the estimates sit about 0.01 standard errors from the optimum."""
    theta = np.clip(theta0, lb, ub)
    r, H, g = evaluate(theta)
    cost, lam, nfev = 0.5 * float(r @ r), 1e-3, 1
    for _ in range(max_iter):
        if on_iteration is not None:
            on_iteration()
        d = np.maximum(np.diag(H), 1e-12 * max(np.max(np.diag(H)), 1e-300))
        # active set: a variable on a bound that the gradient pushes outward stays there
        free = ~(((theta <= lb) & (g > 0)) | ((theta >= ub) & (g < 0)))
        while True:
            step = np.zeros_like(theta)
            step[free] = _solve((H + lam * np.diag(d))[np.ix_(free, free)], -g[free])
            cand = np.clip(theta + step, lb, ub)
            rc, Hc, gc = evaluate(cand)
            nfev += 1
            cost_c = 0.5 * float(rc @ rc)
            if np.isfinite(cost_c) and cost_c <= cost:
                break
            lam *= 4.0
            if lam > 1e16:
                return Solution(theta, cost, nfev, False, "no step lowers the cost")
        small_step = np.all(np.abs(cand - theta) <= xtol * (np.abs(theta) + xtol))
        small_gain = cost - cost_c <= atol + ftol * cost
        theta, r, H, g, cost = cand, rc, Hc, gc, cost_c
        lam = max(lam / 10.0, 1e-15)
        if small_step or small_gain:
            return Solution(theta, cost, nfev, True, "converged (cost change below "
                            f"{atol:g} + {ftol:g} cost)" if small_gain
                            else "converged (step below tolerance)")
    return Solution(theta, cost, nfev, False, f"stopped after {max_iter} iterations")


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    s = 1.0 / np.sqrt(np.maximum(np.diag(M), 1e-300))
    Ms = M * np.outer(s, s)
    try:
        L = np.linalg.cholesky(Ms)
        y = np.linalg.solve(L, b * s)
        return np.linalg.solve(L.T, y) * s
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(Ms, b * s, rcond=None)[0] * s
