"""The comparison's plot: position, velocity and attitude errors (and the innovations)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def plot_comparison(cmp: Any, path: Any) -> Path | None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    path = Path(path)
    rows = 4 if cmp.innovations else 3
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), sharex=True)
    for k, axis in enumerate("NED"):
        ax[0].plot(cmp.t_position, cmp.position_error[:, k], label=axis)
        ax[1].plot(cmp.t_velocity, cmp.velocity_error[:, k], label=axis)
    ax[0].set_ylabel("position error (m)")
    ax[1].set_ylabel("velocity error (m/s)")
    for k, name in enumerate(("total", "roll", "pitch", "yaw")):
        ax[2].plot(cmp.t_attitude, np.degrees(cmp.attitude_error[:, k]), label=name)
    ax[2].set_ylabel("attitude error (deg)")
    if cmp.innovations:
        for name, s in cmp.innovations.items():
            ax[3].plot(s.t + cmp.time_offset, s.values[:, 0], label=name, lw=0.8)
        ax[3].set_ylabel("innovations")
    for a in ax:
        a.legend(fontsize=7, loc="upper right", ncol=4)
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("manta time (s)")
    fig.suptitle(f"{cmp.source} estimate - manta truth ({cmp.craft})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
