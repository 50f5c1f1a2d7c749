"""System identification: fit promoted parameters of a world to recorded trajectories.

`Fit(world, parameters=[...], dt=...)` promotes the parameters (as `Sim(world, dt,
parameters=[...])` does); `fit.run(records)` fits them to one or many Trajectories from
`Sim.run` (inputs and outputs; recorded states, where present, seed the shooting nodes) by
weighted least squares: residuals whitened by each sensor's Noise declaration, multiple shooting
over segments of `segment` seconds, exact Jacobians through each segment's rollout (casadi AD).
The result carries estimates and standard errors by parameter name and residual plots.
"""
from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np

from ..estimation import measurement as meas
from ..progress import progress_bar
from .lm import levenberg_marquardt
from .problem import Problem, Segment, defect_sd
from .result import FitResult

if TYPE_CHECKING:
    from ..world import World

__all__ = ["Fit", "FitResult"]


class Fit:
    """Least-squares identification of promoted parameters (see the module docstring).

    `outputs` limits the fitted outputs (default: every recorded output whose sensor declares
    a noise sigma); `bounds` is {parameter: (lo, hi)} (a number or one per component).
    """

    def __init__(self, world: World, parameters: Iterable[str], dt: float, *,
                 outputs: Iterable[str] | None = None, segment: float = 1.0,
                 bounds: Mapping[str, Any] | None = None, integrator: str = "rk4") -> None:
        names = [parameters] if isinstance(parameters, str) else list(parameters)
        if not names:
            raise ValueError("Fit: parameters=[...] must name at least one promotable parameter "
                             "'<craft>.<part>.<param>'")
        self.world = world
        self.tick = world.compile(dt, integrator=integrator, parameters=names)
        self.dt = self.tick.dt
        self.parameters = tuple(self.tick.params.names)
        rotations = [s.name for s in self.tick.params.slots if s.manifold.is_rotation]
        if rotations:
            raise NotImplementedError(f"Fit: {rotations} are rotations (SO3); Fit estimates "
                                      f"vector-space parameters (R1, R3, Rn) only. Fit an "
                                      f"angle parameter instead.")
        self.segment_ticks = max(1, int(round(segment / self.dt)))
        self._outputs = None if outputs is None else list(outputs)
        for o in self._outputs or []:
            if o not in self.tick.output:
                raise KeyError(f"Fit: {self.tick.output.describe_unknown(o)}")
        self._bounds = self._check_bounds(bounds or {})
        self._functions: dict = {}  # segment rollouts by (length, last), kept across runs

    # -- configuration ------------------------------------------------------------------------
    def _check_bounds(self, bounds: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(self.tick.params.size, -np.inf)
        hi = np.full(self.tick.params.size, np.inf)
        for k, (a, b) in bounds.items():
            if k not in self.tick.params:
                raise KeyError(f"Fit: bounds name {k!r}, which is not a fitted parameter "
                               f"{list(self.parameters)}")
            s = self.tick.params[k]
            lo[s.index], hi[s.index] = a, b
        if np.any(lo >= hi):
            raise ValueError("Fit: every bound needs lo < hi")
        return lo, hi

    def _sigmas(self, records: list) -> dict[str, np.ndarray]:
        """Per-component noise std of every fitted output (from the sensors' declarations)."""
        recorded = set.intersection(*[set(r.outputs) for r in records])
        wanted = self._outputs
        out = {}
        for name in (wanted if wanted is not None else self.tick.output.names):
            if name not in recorded:
                if wanted is not None:
                    raise KeyError(f"Fit: output {name!r} is not in every record; record it "
                                   f"(Sim.run(record=...)) or leave it out of outputs=")
                continue
            try:
                R = meas.noise_R(self.world, self.tick, name, who="Fit",
                                 remedy="leave the output out of outputs=[...]")
            except ValueError:
                if wanted is not None:
                    raise
                continue  # a noise-free output cannot be weighed; it is left out
            out[name] = np.sqrt(np.diag(R))
        if not out:
            raise ValueError("Fit: no output to fit: the records hold no output whose sensor "
                             "declares a noise sigma. Record the sensors' outputs.")
        return out

    # -- the data -------------------------------------------------------------------------------
    def _check_record(self, i: int, rec: Any) -> None:
        if not hasattr(rec, "inputs") or not hasattr(rec, "outputs"):
            raise TypeError(f"Fit.run: record {i} is not a Trajectory (Sim.run's result), got "
                            f"{type(rec).__name__}")
        if abs(rec.dt - self.dt) > 1e-9 * self.dt:
            raise ValueError(f"Fit.run: record {i} was sampled at dt={rec.dt} s but the Fit steps "
                             f"at dt={self.dt} s; build Fit(..., dt={rec.dt}).")
        missing = [n for n in self.tick.inputs.names if n not in rec.inputs]
        if missing:
            raise KeyError(f"Fit.run: record {i} lacks the inputs {missing}; record every input")
        if len(rec) < 2:
            raise ValueError(f"Fit.run: record {i} holds {len(rec)} sample(s); it needs a step")

    def _segments(self, records: list, sigmas: dict, p0: np.ndarray
                  ) -> tuple[list[Segment], list[np.ndarray]]:
        tick, L = self.tick, self.segment_ticks
        segs: list[Segment] = []
        refs: list[np.ndarray] = []
        for ri, rec in enumerate(records):
            N = len(rec) - 1
            U = np.column_stack([rec.inputs[s.name].reshape(len(rec), -1)
                                 for s in tick.inputs.slots]) if tick.inputs.size else \
                np.zeros((len(rec), 0))
            Z = np.zeros((len(rec), tick.output.size))
            Wt = np.zeros_like(Z)
            for name, sig in sigmas.items():
                s = tick.output[name]
                Z[:, s.index] = rec.outputs[name].reshape(len(rec), -1)
                fresh = np.asarray(rec.fresh.get(name, np.ones(len(rec), bool)), dtype=bool)
                Wt[:, s.index] = np.where(fresh[:, None], 1.0 / sig[None, :], 0.0)
            starts = list(range(0, N, L))
            first_node = len(refs)
            refs.extend(self._node_refs(rec, starts, U, p0))
            for j, a in enumerate(starts):
                b = min(a + L, N)
                segs.append(Segment(ri, a, b, U[a:b].T.copy(),
                                    rec.t[a:b].reshape(1, -1).copy(), Z[a + 1:b + 1].T.copy(),
                                    Wt[a + 1:b + 1].T.copy(), first_node + j,
                                    last=j == len(starts) - 1))
        return segs, refs

    def _node_refs(self, rec: Any, starts: list[int], U: np.ndarray, p0: np.ndarray
                   ) -> list[np.ndarray]:
        """Shooting-node guesses: the record's states where recorded, else a rollout."""
        tick = self.tick
        if all(n in rec.states for n in tick.state.names):
            return [tick.state.pack({n: rec.states[n][a] for n in tick.state.names})
                    for a in starts]
        x = tick.state.pack({n: rec.states[n][0] for n in tick.state.names if n in rec.states})
        refs, zeros = [], np.zeros(tick.noise.size)
        for i in range(len(rec) - 1):
            if i in starts:
                refs.append(x.copy())
            x = np.array(tick.step(rec.t[i], x, U[i], zeros, p0)[0]).reshape(-1)
        return refs

    # -- the fit --------------------------------------------------------------------------------
    def run(self, records: Any, *, guess: Mapping[str, Any] | None = None,
            progress: bool | None = None, max_iter: int = 100, client: Any = None
            ) -> FitResult:
        """Fit to `records` (a Trajectory or several); `guess` {parameter: value} starts the
        search (default: the parameters' declared values). `client` (a Dask
        `distributed.Client`) evaluates the records in parallel on its workers, one task per
        record per iteration; the result is the same as in one process."""
        records = [records] if hasattr(records, "inputs") else list(records)
        if not records:
            raise ValueError("Fit.run: no records given")
        for i, rec in enumerate(records):
            self._check_record(i, rec)
        unknown = [k for k in (guess or {}) if k not in self.tick.params]
        if unknown:
            raise KeyError(f"Fit.run: guess names {unknown}, which are not fitted parameters "
                           f"{list(self.parameters)}")
        p0 = self.tick.params.pack(guess or {})
        lo, hi = self._bounds
        p0 = np.clip(p0, np.where(np.isfinite(lo), lo + 1e-12, lo),
                     np.where(np.isfinite(hi), hi - 1e-12, hi))
        sigmas = self._sigmas(records)
        segs, refs = self._segments(records, sigmas, p0)
        u_ref = segs[0].U[:, 0]
        sd = defect_sd(self.tick, refs[0], u_ref, self.segment_ticks)
        prob = Problem(self.tick, segs, refs, sd, cache=self._functions)
        if client is not None:
            prob.distribute(client)
        theta0 = np.concatenate([p0, np.zeros(prob.n - prob.np)])
        lb = np.concatenate([lo, np.full(prob.n - prob.np, -np.inf)])
        ub = np.concatenate([hi, np.full(prob.n - prob.np, np.inf)])
        enabled = sys.stderr.isatty() if progress is None else progress
        with progress_bar(max_iter, "Fit", enabled=enabled, unit="iter") as bar:
            sol = levenberg_marquardt(prob.evaluate, theta0, lb, ub, max_iter=max_iter,
                                      on_iteration=lambda: bar.update(1))
        return self._result(prob, sol, sigmas)

    def _result(self, prob: Problem, sol: Any, sigmas: dict) -> FitResult:
        r, H, _ = prob.evaluate(sol.x)
        dof = max(prob.weighted_rows() - prob.n, 1)
        chi2 = float(r @ r) / dof
        # Gauss-Newton covariance, scaled by chi2/dof; the nodes are marginalised out
        cov = _inverse(H)[:prob.np, :prob.np] * max(chi2, 1e-300)
        pl = self.tick.params
        est, se = pl.unpack(sol.x[:prob.np]), pl.unpack(np.sqrt(np.diag(cov)))
        est = {k: (float(v) if np.ndim(v) == 0 else v) for k, v in est.items()}
        se = {k: (float(v) if np.ndim(v) == 0 else v) for k, v in se.items()}
        return FitResult(est, se, cov, tuple(pl.names), chi2, int(sol.nfev), bool(sol.success),
                         str(sol.message), _residuals(prob, r, sigmas), sigmas)


def _inverse(H: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.maximum(np.diag(H), 1e-300))
    return np.linalg.pinv(H / np.outer(d, d), rcond=1e-13) / np.outer(d, d)


def _residuals(prob: Problem, r: np.ndarray, sigmas: dict) -> dict:
    """Residuals in output units at the used samples, per output and record."""
    out: dict[str, dict[int, list]] = {k: {} for k in sigmas}
    row = 0
    tick = prob.tick
    for seg, nrow in zip(prob.segments, prob.rows):
        L = seg.b - seg.a
        ry = r[row:row + seg.Z.size].reshape(L, -1).T  # (ny, L), casadi's vec is column-major
        t = seg.T.reshape(-1) + tick.dt
        for name, sig in sigmas.items():
            s = tick.output[name]
            used = np.all(seg.W[s.index] != 0, axis=0)
            res = (ry[s.index][:, used] / seg.W[s.index][:, used]).T
            out[name].setdefault(seg.record, []).append((t[used], res))
        row += nrow
    return {k: [(np.concatenate([a for a, _ in v[i]]), np.concatenate([b for _, b in v[i]]))
                for i in sorted(v)] for k, v in out.items()}
