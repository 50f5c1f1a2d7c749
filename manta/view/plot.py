"""The picture `manta run` writes (a view of one run, for people): each craft's main states (and
the inputs) over time; and `save_figure`, which the campaign's histograms use too."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def craft_names(traj: Any) -> list[str]:
    """Crafts of a trajectory: the `<craft>` of every `<craft>.position` state."""
    return [k[: -len(".position")] for k in traj.states
            if k.endswith(".position") and "." not in k[: -len(".position")]]


def euler_deg(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (degrees, ZYX) of (..., 4) unit quaternions (w, x, y, z)."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(np.stack([roll, pitch, yaw], axis=-1))


def _panels(traj: Any) -> list[tuple[str, np.ndarray, list[str]]]:
    """(title, (K, m) values, legend) for each craft's rigid body, then the inputs."""
    xyz = ["x", "y", "z"]
    panels = []
    for c in craft_names(traj):
        s = traj.states
        panels.append((f"{c}.position (m, world ENU)", s[f"{c}.position"], xyz))
        if f"{c}.velocity" in s:
            panels.append((f"{c}.velocity (m/s, world)", s[f"{c}.velocity"], xyz))
        if f"{c}.attitude" in s:
            panels.append((f"{c} attitude (deg)", euler_deg(s[f"{c}.attitude"]),
                           ["roll", "pitch", "yaw"]))
        if f"{c}.angular_velocity" in s:
            panels.append((f"{c}.angular_velocity (rad/s, body)", s[f"{c}.angular_velocity"],
                           ["p", "q", "r"]))
    if traj.inputs:
        names = list(traj.inputs)
        cols = [np.asarray(traj.inputs[n], float).reshape(len(traj.t), -1) for n in names]
        legend = [n if c.shape[1] == 1 else f"{n}[{j + 1}]" for n, c in zip(names, cols)
                  for j in range(c.shape[1])]
        panels.append(("inputs (as applied)", np.hstack(cols), legend))
    return panels


def plot_run(traj: Any, path: str | Path, *, title: str, dpi: int = 90) -> Path:
    """Write the main states of `traj` (an unbatched Trajectory) as a PNG (matplotlib Agg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = _panels(traj)
    if not panels:  # no rigid body: every state instead
        panels = [(k, np.asarray(v, float).reshape(len(traj.t), -1), []) for k, v in
                  list(traj.states.items())[:6]]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 1.9 * len(panels) + 0.6),
                             sharex=True, squeeze=False)
    for ax, (name, values, legend) in zip(axes[:, 0], panels):
        values = np.asarray(values, float).reshape(len(traj.t), -1)
        for j in range(values.shape[1]):
            ax.plot(traj.t, values[:, j], lw=1.2, label=legend[j] if j < len(legend) else None)
        ax.set_title(name, fontsize=9, loc="left")
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
        if legend and len(legend) <= 6:
            ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("t (s)")
    return save_figure(fig, path, title=title, dpi=dpi)


def save_figure(fig: Any, path: str | Path, *, title: str, dpi: int) -> Path:
    """Title, lay out, write (making the folder) and close a matplotlib figure."""
    import matplotlib.pyplot as plt
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
