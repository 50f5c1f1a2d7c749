"""manta's truth: the flight CSV the bridge writes (bridge/observers/log.py, `flight_<k>.csv`).

Per craft it has `<craft>.east/north/up` (m, world ENU about the world origin),
`<craft>.v_east/v_north/v_up` (m/s) and `<craft>.roll_deg/pitch_deg/yaw_deg` (the FRD body's
ZYX Euler angles against NED, as PX4 and ArduPilot write theirs), against `time_us` (sim time).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .frames import enu_to_ned, euler_to_quat

_COLUMNS = ("east", "north", "up", "v_east", "v_north", "v_up", "roll_deg", "pitch_deg",
            "yaw_deg")


class CompareError(ValueError):
    """A log or flight CSV that cannot be compared; the message names the file and the fix."""


@dataclass
class Truth:
    """One craft's truth, NED about the world origin: t (s), position (n, 3) m, velocity
    (n, 3) m/s, attitude (n, 4) quaternion w, x, y, z FRD -> NED."""

    craft: str
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray


def crafts_in(header: list[str]) -> list[str]:
    return [h[: -len(".east")] for h in header if h.endswith(".east")]


def read_truth(path: str | Path, craft: str | None = None) -> Truth:
    """The truth of `craft` (default: the CSV's only craft) from a bridge flight CSV."""
    path = Path(path)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise CompareError(f"{path}: cannot read the flight CSV ({e.strerror}); pass the "
                           f"flight_<k>.csv that `manta sitl --log DIR` wrote.") from None
    if not rows or "time_us" not in rows[0]:
        raise CompareError(f"{path}: not a manta flight CSV (no time_us column); pass the "
                           f"flight_<k>.csv that `manta sitl --log DIR` wrote.")
    header = rows[0]
    crafts = crafts_in(header)
    if craft is None:
        if len(crafts) != 1:
            raise CompareError(f"{path}: the CSV has crafts {crafts}; name one with --craft.")
        craft = crafts[0]
    missing = [f"{craft}.{c}" for c in _COLUMNS if f"{craft}.{c}" not in header]
    if missing:
        raise CompareError(f"{path}: no columns {missing} (crafts in it: {crafts}); name one "
                           f"of those crafts with --craft.")
    col = {name: i for i, name in enumerate(header)}
    data = np.array([[float(r[col["time_us"]])] + [float(r[col[f"{craft}.{c}"]])
                                                   for c in _COLUMNS] for r in rows[1:] if r],
                    dtype=float).reshape(-1, 1 + len(_COLUMNS))
    if data.shape[0] < 2:
        raise CompareError(f"{path}: fewer than two rows of truth; fly longer.")
    return Truth(craft, data[:, 0] * 1e-6, enu_to_ned(data[:, 1:4]), enu_to_ned(data[:, 4:7]),
                 euler_to_quat(np.radians(data[:, 7:10])))
