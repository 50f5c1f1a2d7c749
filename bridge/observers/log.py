"""Watching a flight: a live status line and a CSV log with a plot at the end."""
from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence, TextIO

from ..maps import convert


def craft_view(link: Any, values: Mapping[str, Sequence[float]]):
    """(position ENU, velocity ENU or None, attitude FLU->ENU or None) of a link's craft: its
    truth where the mapping has it, else its GPS position (every observer reads a craft so)."""
    m = link.mapping
    if m.truth:
        t = m.truth
        return values[t["position"]], values[t["velocity"]], values[t["attitude"]]
    return (values[m.gps] if m.gps else (math.nan,) * 3), None, None


class StatusLine:
    """One line, rewritten in place: sim time, real-time factor, armed, altitude per craft."""

    def __init__(self, stream: TextIO = sys.stderr, *, every_s: float = 0.5) -> None:
        self.stream, self.every_s = stream, every_s
        self._last = (0.0, 0)
        self._next = 0.0

    def on_session_start(self, links, dt_us: int) -> None:
        now = time.monotonic()
        self._last, self._next = (now, 0), now + self.every_s
        self._dt_s = dt_us * 1e-6

    def on_tick(self, n: int, time_us: int, values, links) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        t_wall, n0 = self._last
        rtf = (n - n0) * self._dt_s / (now - t_wall) if now > t_wall else 0.0
        parts = [f"t={time_us / 1e6:9.3f} s", f"{rtf:6.1f}x real time"]
        for link in links:
            pos = craft_view(link, values)[0]
            state = ("no autopilot" if not link.joined else
                     ("armed" if link.armed else "disarmed") if link.started else "booting")
            parts.append(f"{link.mapping.craft}: {state} alt {pos[2]:7.2f} m")
        self.stream.write("\r" + "  ".join(parts) + "   ")
        self.stream.flush()
        self._last, self._next = (now, n), now + self.every_s

    def on_session_end(self, summary) -> None:
        self.stream.write("\n")
        self.stream.flush()


class FlightLog:
    """A CSV of each session (`<folder>/flight_<k>.csv`, at `rate` Hz) and, at its end, a plot
    (`flight_<k>.png`: altitude, attitude, actuator commands, and the airspeed where the craft
    has an airspeed sensor) when matplotlib is available."""

    def __init__(self, folder: str | Path, *, rate: float = 50.0, plot: bool = True,
                 report=None) -> None:
        self.folder, self.rate, self.plot = Path(folder), rate, plot
        self.report = report
        self.sessions = 0
        self.paths: list[Path] = []
        self._file: TextIO | None = None

    def on_session_start(self, links, dt_us: int) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        self.sessions += 1
        path = self.folder / f"flight_{self.sessions}.csv"
        self.paths.append(path)
        self._file = open(path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(_header(links))
        self._every = max(1, round(1e6 / (self.rate * dt_us)))

    def on_tick(self, n: int, time_us: int, values, links) -> None:
        if n % self._every:
            return
        row: list[Any] = [n, time_us]
        for link in links:
            pos, vel, att = craft_view(link, values)
            rpy = convert.euler_frd_ned(convert.quat_flu_enu_to_frd_ned(att)) if att else (0,) * 3
            row += [f"{v:.6g}" for v in (*pos, *(vel or (math.nan,) * 3))]
            row += [f"{math.degrees(a):.4g}" for a in rpy]
            row.append(int(link.armed) if link.joined else 0)
            if getattr(link.mapping, "airspeed", None):     # the craft's, flown or not
                row.append(f"{values[link.mapping.airspeed][0]:.4g}")
            if link.joined:
                row += [f"{link.controls[a.index]:.4g}" for a in link.mapping.actuators]
            else:                   # no autopilot flies it: disarmed, no controls (a gap)
                row += ["nan"] * len(link.mapping.actuators)
        self._writer.writerow(row)

    def on_session_end(self, summary) -> None:
        if self._file is None:
            return
        self._file.close()
        self._file = None
        if self.plot:
            png = plot_log(self.paths[-1])
            if png and self.report:
                self.report("info", f"flight log {self.paths[-1]}, plot {png}")


def _header(links) -> list[str]:
    cols = ["tick", "time_us"]
    for link in links:
        c = link.mapping.craft
        cols += [f"{c}.{k}" for k in ("east", "north", "up", "v_east", "v_north", "v_up",
                                      "roll_deg", "pitch_deg", "yaw_deg", "armed")]
        if getattr(link.mapping, "airspeed", None):
            cols.append(f"{c}.airspeed")
        cols += [f"{c}.controls[{a.index}]" for a in link.mapping.actuators]
    return cols


def plot_log(csv_path: Path) -> Path | None:
    """Plot a flight log next to it (`.png`); None when matplotlib is missing or no rows."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np
    except ImportError:
        return None
    with open(csv_path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(csv_path, delimiter=",", skip_header=1, ndmin=2)
    if data.size == 0 or data.shape[0] < 2:
        return None
    t = data[:, 1] * 1e-6
    col = {name: i for i, name in enumerate(header)}
    panels = [("altitude (m)", lambda n: n.endswith(".up")),
              ("roll / pitch / yaw (deg, NED)", lambda n: n.endswith("_deg")),
              ("controls", lambda n: ".controls[" in n)]
    if any(name.endswith(".airspeed") for name in col):
        panels.insert(1, ("airspeed (m/s)", lambda n: n.endswith(".airspeed")))
    fig, ax = plt.subplots(len(panels), 1, figsize=(9, 2.7 * len(panels)), sharex=True)
    for a, (label, wanted) in zip(ax, panels):
        for name, i in col.items():
            if wanted(name):
                a.plot(t, data[:, i], label=name)
        a.set_ylabel(label)
        a.legend(fontsize=7, loc="upper right")
    ax[-1].set_xlabel("sim time (s)")
    fig.suptitle(f"manta SITL flight: {csv_path.name}")
    fig.tight_layout()
    png = csv_path.with_suffix(".png")
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png
