"""What a campaign writes for people: its table as CSV and the histograms of its metrics."""
from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .result import CampaignResult


def write_csv(table: Any, path: str | Path) -> Path:
    """The table as CSV (pandas' writer, or a plain one for structured arrays)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if hasattr(table, "to_csv"):
        table.to_csv(path, index=False)
        return path
    names = table.dtype.names
    with path.open("w") as f:
        f.write(",".join(names) + "\n")
        for row in table:
            f.write(",".join(repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)
                             for v in row) + "\n")
    return path


def summary_plot(result: CampaignResult, path: str | Path, *, max_metrics: int = 12) -> Path:
    """Histograms of the metrics (the first `max_metrics`; not the dispersed values) over the
    runs that finished, each marked at its p5 / p50 / p95, written with matplotlib Agg."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = result.metric_names[:max_metrics]
    ok = np.asarray(result.columns["status"]) == "ok"
    cols = min(3, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        v = np.asarray(result.columns[name], float)[ok]
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(50, max(5, int(np.sqrt(v.size)))), color="#4477aa")
        if v.size:
            for q, style in zip(np.percentile(v, [5, 50, 95]), (":", "-", ":")):
                ax.axvline(q, color="k", ls=style, lw=1)
        ax.set_title(f"{name} ({v.size} runs; p5, p50, p95)", fontsize=9)
        ax.set_ylabel("runs", fontsize=8)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    from ..view.plot import save_figure
    bad = int((~ok).sum())
    return save_figure(fig, path, title=f"manta campaign: {len(result)} runs, {int(ok.sum())} ok"
                       + (f", {bad} not ok" if bad else ""), dpi=100)
