"""`Fit.run(records, client=...)`: a Fit's residuals and Jacobians evaluated on Dask workers.

The least-squares problem of a Fit is a sum over shooting segments (`manta.fit.problem`:
`evaluate(theta) -> (r, J'J, J'r)`, accumulated segment by segment). Here the segments are split
into contiguous groups, two per worker; each group (its data and its segment functions) is sent
to the cluster once, and every evaluation sends only the unknowns: the groups' residuals are
stacked in the original order and their J'J and J'r summed, so the optimiser sees the same
problem as in one process (to the rounding of the sums' order).
"""
from __future__ import annotations

from typing import Any

import numpy as np


class DistributedProblem:
    """A `manta.fit.problem.Problem` whose `evaluate` runs on the workers of `client`."""

    def __init__(self, problem: Any, client: Any, *, groups: int | None = None) -> None:
        self.problem = problem
        self.client = client
        # Attributes the Fit reads besides evaluate (rows, sizes, the segments themselves).
        for name in ("tick", "segments", "refs", "sd", "np", "nd", "n", "rows", "m"):
            setattr(self, name, getattr(problem, name))
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        parts = _split(problem, groups or 2 * n_workers)
        self._parts = client.scatter(parts, broadcast=False)
        self._memo: tuple[bytes, tuple] | None = None

    def evaluate(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = theta.tobytes()
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        futures = [self.client.submit(_evaluate, part, theta, pure=False) for part in self._parts]
        results = self.client.gather(futures)
        out = (np.concatenate([r for r, _, _ in results]), sum(H for _, H, _ in results),
               sum(g for _, _, g in results))
        self._memo = (key, out)
        return out

    def weighted_rows(self) -> int:
        return self.problem.weighted_rows()


def distributed(problem: Any, client: Any) -> Any:
    """`problem` evaluated on `client` (a distributed.Client or a scheduler address); the
    problem itself where `client` is None."""
    if client is None:
        return problem
    if isinstance(client, str):
        from distributed import Client
        client = Client(client)
    return DistributedProblem(problem, client)


def _split(problem: Any, groups: int) -> list:
    """Contiguous groups of segments as Problems of their own (segment functions prebuilt, so
    workers never redo casadi's differentiation)."""
    from .fit.problem import Problem
    segs = problem.segments
    bounds = np.linspace(0, len(segs), min(groups, len(segs)) + 1).round().astype(int)
    parts = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        part = Problem(problem.tick, segs[a:b], problem.refs, problem.sd)
        for s in part.segments:
            part._fns.setdefault((s.b - s.a, s.last), problem.fn(s.b - s.a, s.last))
        part.tick = _TickSizes(problem.tick)  # what evaluate needs; the world stays here
        parts.append(part)
    return parts


class _TickSizes:
    """The slice of a Tick a group's evaluation reads (picklable without the world)."""

    def __init__(self, tick: Any) -> None:
        self.dt = tick.dt


def _evaluate(part: Any, theta: np.ndarray) -> tuple:
    return part.evaluate(theta)
