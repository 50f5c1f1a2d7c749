"""Metrics: what a campaign measures on each chunk's trajectory, one value per run."""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

_WORKER_CACHE: dict = {}  # per worker process: what metrics build once (worker_cache)


def worker_cache(key: Any, factory: Callable[[], Any]) -> Any:
    """`factory()` built once per worker process under `key` and reused by every chunk there
    (for what a metric needs and is slow to build: an EKF, a compiled model)."""
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = factory()
    return _WORKER_CACHE[key]


def final_state(traj: Any) -> dict[str, np.ndarray]:
    """The default metrics: every state slot at the end of the run (`final.<name>` columns)."""
    return {f"final.{name}": v[:, -1] for name, v in traj.states.items()}


def metric_columns(metrics: Any, traj: Any) -> dict[str, np.ndarray]:
    """Evaluate the metrics on a chunk's trajectory: name -> (n,) float columns."""
    n = traj.batch
    raw = metrics(traj) if callable(metrics) else {k: f(traj) for k, f in metrics.items()}
    out: dict[str, np.ndarray] = {}
    for name, v in raw.items():
        a = np.asarray(v, dtype=float)
        if a.shape[:1] != (n,):
            raise ValueError(f"campaign: metric {name!r} must return one value per run (shape "
                             f"({n},) or ({n}, k)), got shape {a.shape}")
        a = a.reshape(n, -1)
        if a.shape[1] == 1:
            out[name] = a[:, 0]
        else:
            out.update({f"{name}[{j + 1}]": a[:, j] for j in range(a.shape[1])})
    return out
