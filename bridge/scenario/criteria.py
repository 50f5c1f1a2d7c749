"""Pass criteria judged on manta's truth (the stepper's rigid state, never the autopilot's view):
the largest distance from the planned path, landed within R m of the target, the largest tilt,
no ground contact between leaving the ground and the landing, the time limits.

`TruthRecorder` is a Lockstep observer keeping the truth (and any other signals asked for) at
`rate` Hz; `judge(...)` turns a recorded flight into one `Check` per criterion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from .spec import Criteria, MissionItem

AIRBORNE_M = 1.0        # above the rest height: the craft has left the ground
CONTACT_M = 0.05        # within this of the rest height: on the ground
STILL_M_S = 0.5         # slower than this: at rest


class TruthRecorder:
    """Records `names` (every one the stepper gives by default: the truth of the craft) each
    1 / rate s of sim time, and the sim time of each sample (s)."""

    def __init__(self, names: Sequence[str], *, rate: float = 50.0) -> None:
        self.names = list(dict.fromkeys(names))
        self.rate = rate
        self.times: list[float] = []
        self.samples: dict[str, list[list[float]]] = {n: [] for n in self.names}
        self._every = 1
        self.now_s = 0.0

    def on_session_start(self, links: Any, dt_us: int) -> None:
        self._every = max(1, round(1e6 / (self.rate * dt_us)))

    def on_tick(self, n: int, time_us: int, values: Mapping[str, Sequence[float]],
                links: Any) -> None:
        self.now_s = time_us * 1e-6
        if n % self._every:
            return
        self.times.append(self.now_s)
        for name in self.names:
            self.samples[name].append(list(values[name]))

    def on_session_end(self, summary: Any) -> None:
        pass

    def truth(self, name: str) -> np.ndarray:
        """The samples of `name`, shape (K, size)."""
        if name not in self.samples:
            raise KeyError(f"{name!r} was not recorded; recorded: {self.names}. Ask for it "
                           f"when the flight starts (record=[{name!r}])")
        return np.asarray(self.samples[name], dtype=float).reshape(len(self.times), -1)


@dataclass(frozen=True)
class Check:
    """One criterion's verdict: `value` measured against `limit` (units in `unit`)."""

    name: str
    passed: bool
    value: float | None
    limit: float | None
    unit: str
    detail: str

    def __post_init__(self) -> None:      # plain Python values (numpy's compare to JSON badly)
        object.__setattr__(self, "passed", bool(self.passed))
        if self.value is not None:
            object.__setattr__(self, "value", float(self.value))

    def line(self) -> str:
        mark = "PASS" if self.passed else "FAIL"
        return f"{mark} {self.name}: {self.detail}"


def planned_path(items: Sequence[MissionItem], start: Sequence[float], *,
                 vertical_landing: bool = True) -> np.ndarray:
    """The mission's path in world ENU: from the start (where the craft stood), each place in
    turn; a landing is at the rest height, an RTL flies back over the start and lands there.
    `vertical_landing` (a multirotor): a land item flies over its spot at the last altitude,
    then down (a plane glides from its last place to the touchdown)."""
    x0, y0, z0 = (float(v) for v in start)
    pts = [(x0, y0, z0)]
    last_alt = 0.0
    for it in items:
        if it.kind in ("takeoff", "waypoint", "loiter"):
            if it.kind == "takeoff" and not (it.north or it.east):
                pts.append((pts[-1][0], pts[-1][1], z0 + it.alt))
            else:
                pts.append((x0 + it.east, y0 + it.north, z0 + it.alt))
            last_alt = it.alt
        elif it.kind == "land":
            e, n = (0.0, 0.0) if it.at_home else (it.east, it.north)
            if vertical_landing:
                pts.append((x0 + e, y0 + n, pts[-1][2]))
            pts.append((x0 + e, y0 + n, z0))
        elif it.kind == "rtl":
            pts += [(x0, y0, z0 + last_alt), (x0, y0, z0)]
    return np.asarray(pts, dtype=float)


def distance_to_path(p: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The distance of each point of p (K, 3) to the polyline `path` (M, 3)."""
    if len(path) == 1:
        return np.linalg.norm(p - path[0], axis=1)
    a, b = path[:-1], path[1:]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-12)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=2).min(axis=1)


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """The angle between the body's up axis and the world's up, deg, of quaternions (w, x, y,
    z) rotating body into world."""
    x, y = q[:, 1], q[:, 2]
    cos = 1.0 - 2.0 * (x * x + y * y)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def landing_target(items: Sequence[MissionItem], start: Any) -> np.ndarray | None:
    """The landing's spot (east, north) in world ENU; None without a landing."""
    for it in reversed(items):
        if it.kind == "rtl" or (it.kind == "land" and it.at_home):
            return np.asarray(start[:2], dtype=float)
        if it.kind == "land":
            return np.asarray((start[0] + it.east, start[1] + it.north), dtype=float)
    return None


def judge(criteria: Criteria, items: Sequence[MissionItem], *, times: np.ndarray,
          position: np.ndarray, velocity: np.ndarray, attitude: np.ndarray,
          armed_at: float | None, disarmed_at: float | None, landing_from: float | None,
          end_reason: str, vertical_landing: bool = True) -> list[Check]:
    """Every criterion the scenario sets, on the recorded truth. `armed_at`, `disarmed_at`:
    the sim times the autopilot armed and disarmed; `landing_from`: when the landing began
    (its mission item became current; None: not seen)."""
    checks: list[Check] = []
    if len(times) == 0:
        return [Check("flight", False, None, None, "", f"nothing was flown ({end_reason})")]
    start = position[0]
    flying = times >= armed_at if armed_at is not None else np.zeros(len(times), bool)
    if criteria.must_land or armed_at is None:
        if armed_at is None:
            text, done = f"never armed ({end_reason})", False
        elif disarmed_at is None:
            text, done = (f"armed at {armed_at:.1f} s but not landed and disarmed "
                          f"({end_reason})"), False
        else:
            text, done = f"armed at {armed_at:.1f} s, landed and disarmed at " \
                         f"{disarmed_at:.1f} s", True
        checks.append(Check("mission_completed", done, None, None, "", text))
    if armed_at is None:                # nothing flown to judge: each criterion fails so
        for name in ("max_path_deviation", "max_tilt", "landed_within", "max_time"):
            if getattr(criteria, name) is not None:
                checks.append(Check(name, False, None, getattr(criteria, name), "",
                                    f"not judged: the mission never started ({end_reason})"))
        if criteria.no_ground_contact_before_landing:
            checks.append(Check("no_ground_contact_before_landing", False, None, None, "",
                                f"not judged: the mission never started ({end_reason})"))
        return checks
    if criteria.max_path_deviation is not None:
        path = planned_path(items, start, vertical_landing=vertical_landing)
        d = distance_to_path(position[flying], path) if flying.any() else np.zeros(1)
        worst = float(d.max())
        at = float(times[flying][int(d.argmax())]) if flying.any() else math.nan
        checks.append(_limit("max_path_deviation", worst, criteria.max_path_deviation, "m",
                             f"largest distance from the planned path {worst:.2f} m "
                             f"(at {at:.1f} s)"))
    if criteria.max_tilt is not None:
        tilt = tilt_deg(attitude[flying]) if flying.any() else np.zeros(1)
        worst = float(tilt.max())
        checks.append(_limit("max_tilt", worst, criteria.max_tilt, "deg",
                             f"largest tilt {worst:.1f} deg"))
    if criteria.landed_within is not None:
        checks.append(_landed(criteria.landed_within, items, start, position, velocity))
    if criteria.no_ground_contact_before_landing:
        checks.append(_contact(times, position, start, armed_at, landing_from))
    if criteria.max_time is not None:
        took = (disarmed_at - armed_at) if armed_at is not None and disarmed_at is not None \
            else None
        checks.append(Check("max_time", took is not None and took <= criteria.max_time, took,
                            criteria.max_time, "s",
                            f"mission took {took:.1f} s (limit {criteria.max_time:g} s)"
                            if took is not None else
                            f"mission did not end (limit {criteria.max_time:g} s)"))
    return checks


def _limit(name: str, value: float, limit: float, unit: str, detail: str) -> Check:
    return Check(name, value <= limit, value, limit, unit, f"{detail} (limit {limit:g} {unit})")


def _landed(radius: float, items: Sequence[MissionItem], start: np.ndarray,
            position: np.ndarray, velocity: np.ndarray) -> Check:
    target = landing_target(items, start)
    assert target is not None           # parse refuses landed_within without a landing
    end, speed = position[-1], float(np.linalg.norm(velocity[-1]))
    off = float(np.linalg.norm(end[:2] - target))
    down = abs(end[2] - start[2]) < 0.5 and speed < STILL_M_S
    state = "at rest on the ground" if down else \
        f"not at rest on the ground (height {end[2] - start[2]:.2f} m, speed {speed:.2f} m/s)"
    return Check("landed_within", down and off <= radius, off, radius, "m",
                 f"ended {off:.2f} m from the landing target, {state} (limit {radius:g} m)")


def _contact(times: np.ndarray, position: np.ndarray, start: np.ndarray,
             armed_at: float | None, landing_from: float | None) -> Check:
    height = position[:, 2] - start[2]
    up = np.flatnonzero((height > AIRBORNE_M) & (times >= (armed_at or 0.0)))
    if not len(up):
        return Check("no_ground_contact_before_landing", False, None, None, "",
                     "the craft never left the ground")
    end = landing_from if landing_from is not None else math.inf
    window = (times >= times[up[0]]) & (times < end)
    touched = np.flatnonzero(window & (height < CONTACT_M))
    if len(touched):
        t = float(times[touched[0]])
        return Check("no_ground_contact_before_landing", False, t, None, "s",
                     f"touched the ground at {t:.1f} s, before the landing"
                     + (f" began at {landing_from:.1f} s" if landing_from is not None else
                        " began (it never began)"))
    return Check("no_ground_contact_before_landing", True, None, None, "",
                 f"airborne from {times[up[0]]:.1f} s until the landing"
                 + (f" at {landing_from:.1f} s" if landing_from is not None else ""))
