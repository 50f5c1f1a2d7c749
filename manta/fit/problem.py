"""The least-squares problem of a Fit: records cut into shooting segments, residuals whitened by
the sensors' noise, and exact Jacobians through each segment's rollout (casadi AD)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..estimation import tangent as tg
from ..stepping.noise import NoiseDriver

if TYPE_CHECKING:
    from ..trace.tick import Tick

_DEFECT_FLOOR = 1e-4  # continuity slack per tangent component where no process noise acts


def segment_function(tick: Tick, L: int, *, last: bool) -> ca.Function:
    """seg(xr, d, p, U, T, Z, W[, xr2, d2, sd]) -> (r, J): L ticks from `xr [+] d`; r stacks the
    whitened output residuals `(y - z) * w` (and the continuity defect `(x_L [-] xr2 [+] d2) /
    sd` unless `last`); J = dr / d(p, d[, d2])."""
    nx, nd, nu, nw, npar, ny = (tick.state.size, tick.state.tangent_size, tick.inputs.size,
                                tick.noise.size, tick.params.size, tick.output.size)
    sx = [ca.SX.sym(k, tick.step.size_in(i)) for i, k in enumerate(["t", "x", "u", "w", "p"])]
    acc = ca.Function("acc", [sx[1], sx[0], sx[2], sx[3], sx[4]],
                      tick.step(sx[0], sx[1], sx[2], sx[3], sx[4]))
    roll = acc.mapaccum("roll", L)
    xr, d, p = ca.MX.sym("xr", nx), ca.MX.sym("d", nd), ca.MX.sym("p", npar)
    U, T = ca.MX.sym("U", nu, L), ca.MX.sym("T", 1, L)
    Z, W = ca.MX.sym("Z", ny, L), ca.MX.sym("W", ny, L)
    X, Y = roll(tg.chart(tick.state, xr, d), T, U, ca.MX.zeros(nw, L), ca.repmat(p, 1, L))
    r = ca.vec((Y - Z) * W)
    args, wrt = [xr, d, p, U, T, Z, W], [p, d]
    if not last:
        xr2, d2, sd = ca.MX.sym("xr2", nx), ca.MX.sym("d2", nd), ca.MX.sym("sd", nd)
        r = ca.vertcat(r, tg.minus(tick.state, X[:, -1], tg.chart(tick.state, xr2, d2)) / sd)
        args += [xr2, d2, sd]
        wrt.append(d2)
    return ca.Function(f"fit_seg{L}{'l' if last else ''}", args, [r, ca.jacobian(r, ca.vertcat(*wrt))])


@dataclass
class Segment:
    """One shooting segment of one record: ticks [a, b) and its data."""

    record: int
    a: int
    b: int
    U: np.ndarray   # (nu, L) inputs over [t_i, t_i+1)
    T: np.ndarray   # (1, L) step start times
    Z: np.ndarray   # (ny, L) recorded outputs at t_a+1 .. t_b
    W: np.ndarray   # (ny, L) whitening weights, 0 where not fresh or not fitted
    node: int       # index of this segment's node in the unknowns
    last: bool


class Problem:
    """Residuals and Jacobian over theta = [parameters, node tangents...]."""

    def __init__(self, tick: Tick, segments: list[Segment], refs: list[np.ndarray],
                 sd: np.ndarray, *, cache: dict | None = None) -> None:
        self.tick, self.segments, self.refs, self.sd = tick, segments, refs, sd
        self.np, self.nd = tick.params.size, tick.state.tangent_size
        self.n = self.np + self.nd * len(refs)
        self._fns: dict[tuple[int, bool], ca.Function] = {} if cache is None else cache
        self.rows = [s.Z.size + (0 if s.last else self.nd) for s in segments]
        self.m = int(sum(self.rows))
        self._memo: tuple[bytes, tuple] | None = None

    def fn(self, L: int, last: bool) -> ca.Function:
        key = (L, last)
        if key not in self._fns:
            self._fns[key] = segment_function(self.tick, L, last=last)
        return self._fns[key]

    def node_slice(self, k: int) -> slice:
        return slice(self.np + k * self.nd, self.np + (k + 1) * self.nd)

    def evaluate(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r, J'J, J'r) at theta. J is block-sparse (a segment touches the parameters and two
        nodes), so J'J is accumulated segment by segment and J itself is never formed. With a
        Dask `client` (see `distribute`) each record's segments run as one task."""
        key = theta.tobytes()
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        jobs = [self._job(seg, theta) for seg in self.segments]
        if self._client is None:
            terms = [segment_terms(self.fn(*fkey), args) for fkey, args in jobs]
        else:
            terms = self._remote_terms(jobs)
        r, H, g = np.zeros(self.m), np.zeros((self.n, self.n)), np.zeros(self.n)
        row = 0
        for seg, nrow, (rk, JtJ, Jtr) in zip(self.segments, self.rows, terms):
            cols = self._columns(seg)
            r[row:row + nrow] = rk
            H[np.ix_(cols, cols)] += JtJ
            g[cols] += Jtr
            row += nrow
        self._memo = (key, (r, H, g))
        return r, H, g

    def _job(self, seg: Segment, theta: np.ndarray) -> tuple[tuple[int, bool], list]:
        k = seg.node
        args = [self.refs[k], theta[self.node_slice(k)], theta[:self.np], seg.U, seg.T, seg.Z,
                seg.W]
        if not seg.last:
            args += [self.refs[k + 1], theta[self.node_slice(k + 1)], self.sd]
        return (seg.b - seg.a, seg.last), args

    def _columns(self, seg: Segment) -> np.ndarray:
        cols = np.r_[0:self.np, self.node_slice(seg.node)]
        if not seg.last:
            cols = np.r_[cols, np.arange(self.n)[self.node_slice(seg.node + 1)]]
        return cols

    # -- Dask -----------------------------------------------------------------------------
    _client: Any = None

    def distribute(self, client: Any) -> None:
        """Evaluate on a Dask client's workers, one task per record (the rollouts are sent
        once, as serialised casadi Functions)."""
        self._client = client
        keys = sorted({(s.b - s.a, s.last) for s in self.segments})
        self._remote_fns = client.scatter({k: self.fn(*k) for k in keys}, broadcast=True)

    def _remote_terms(self, jobs: list) -> list:
        by_record: dict[int, list[int]] = {}
        for i, seg in enumerate(self.segments):
            by_record.setdefault(seg.record, []).append(i)
        futures = {rec: self._client.submit(record_terms, self._remote_fns,
                                            [jobs[i] for i in idx], pure=False)
                   for rec, idx in by_record.items()}
        done = self._client.gather(list(futures.values()))
        terms: list = [None] * len(jobs)
        for idx, res in zip(by_record.values(), done):
            for i, t in zip(idx, res):
                terms[i] = t
        return terms

    def weighted_rows(self) -> int:
        """Residual rows that carry data (non-zero weight), plus the defect rows."""
        return int(sum(np.count_nonzero(s.W) + (0 if s.last else self.nd)
                       for s in self.segments))


def segment_terms(fn: ca.Function, args: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(r_k, J_k'J_k, J_k'r_k) of one segment."""
    rk, Jk = fn(*args)
    rk, Jk = np.array(rk).reshape(-1), np.array(Jk)
    return rk, Jk.T @ Jk, Jk.T @ rk


def record_terms(fns: dict, jobs: list) -> list:
    """`segment_terms` of several segments (one Dask task)."""
    return [segment_terms(fns[key], args) for key, args in jobs]


def defect_sd(tick: Tick, x: np.ndarray, u: np.ndarray, L: int) -> np.ndarray:
    """Per-tangent-component slack of a node's continuity: the process noise one segment
    accumulates (sqrt(L diag(G Sigma G'))), floored where no noise acts."""
    if tick.noise.size == 0:
        return np.full(tick.state.tangent_size, _DEFECT_FLOOR)
    s = tg.symbols(tick)
    _, _, _, G, _ = tg.step_jacobians(tick, s)
    Gn = np.array(ca.Function("G", [s["t"], s["x"], s["u"], s["p"]], [G])(
        0.0, x, u, tick.params.defaults()))
    sigma2 = NoiseDriver.sigmas(tick.noise) ** 2
    q = np.einsum("ij,j,ij->i", Gn, sigma2, Gn)
    return np.sqrt(L * q + _DEFECT_FLOOR ** 2)
