"""A scenario file (TOML, read as data, never executed) -> `Scenario`, or one `ScenarioError`
listing every problem with the file, the key and the fix, before anything starts.

    name = "hexacopter loses a motor"
    model = "hexacopter.py"            # relative to this file
    autopilot = "px4"                  # or "ardupilot"
    timeout = 240                      # s of sim time: the flight fails after it
    [[mission]]
    kind = "takeoff"
    alt = 10
    [[events]]
    kind = "motor"
    at = 40                            # s after the mission starts
    motor = 2
    fraction = 0.0
    [criteria]
    landed_within = 3.0

The keys, the mission kinds and the event kinds are docs/scenarios.md's (and spec.py's tables).
"""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

from .spec import (AXES, EVENT_KINDS, IMU_SENSORS, MISSION_KINDS, SENSORS, Criteria, Event,
                   MissionItem, Scenario)

TOP = ("name", "model", "autopilot", "craft", "map", "airframe", "defaults", "home", "speed",
       "seed", "arm_after", "timeout", "mission", "events", "criteria")
CRITERIA = ("max_path_deviation", "landed_within", "max_tilt",
            "no_ground_contact_before_landing", "max_time", "must_land")
AUTOPILOTS = ("px4", "ardupilot")
TURBULENCE = ("light", "moderate", "severe")


class ScenarioError(ValueError):
    """A scenario that cannot fly: every problem, one per line, each with its key and fix."""

    def __init__(self, source: str, problems: list[str]) -> None:
        self.source, self.problems = source, list(problems)
        super().__init__(f"{source}: {len(problems)} problem(s) in the scenario:\n  "
                         + "\n  ".join(problems))


def load_scenario(path: str | Path, *, model: str | None = None) -> Scenario:
    """Read and check a scenario file; relative `model` / `map` / `defaults` paths are taken
    from the file's folder. `model` (the command line's MODEL) replaces the file's."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ScenarioError(str(p), ["no such file: pass the path of a scenario .toml"]) from None
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(str(p), [f"not valid TOML ({e}): fix the syntax at that line"]) \
            from None
    return scenario_from_dict(data, source=str(p), folder=p.parent, model=model)


def scenario_from_dict(data: Mapping[str, Any], *, source: str = "<dict>",
                       folder: Path | None = None, model: str | None = None) -> Scenario:
    """A scenario from the TOML's table (the Python form of the same keys); `model` replaces
    the table's (and is then not needed in it)."""
    c = _Checker(source)
    c.unknown(data, TOP, "")
    given = c.text(data, "model", required=model is None)
    if given is not None and folder is not None and not Path(given).is_absolute() and \
            not given.startswith("model://"):
        given = str(folder / given)
    model = model if model is not None else given
    autopilot = c.choice(data, "autopilot", AUTOPILOTS, default="px4")
    timeout = c.number(data, "timeout", default=300.0, positive=True)
    kw: dict[str, Any] = dict(
        name=c.text(data, "name") or (Path(source).stem if source != "<dict>" else "scenario"),
        craft=c.text(data, "craft"), airframe=c.text(data, "airframe"),
        map=_relative(c.text(data, "map"), folder),
        defaults=tuple(_relative(d, folder) or d for d in c.texts(data, "defaults")),
        home=c.home(data), speed=c.speed(data), seed=int(c.number(data, "seed", default=0.0)),
        arm_after=c.number(data, "arm_after", default=5.0, minimum=0.0))
    mission = tuple(c.mission(data.get("mission", []), autopilot))
    events = tuple(c.events(data.get("events", []), timeout))
    if autopilot == "ardupilot":
        c.ardupilot(events)
    criteria = c.criteria(data.get("criteria", {}), mission)
    c.raise_if_any()
    assert model is not None and autopilot is not None
    return Scenario(model=model, autopilot=autopilot, timeout=timeout, mission=mission,
                    events=events, criteria=criteria, source=source, **kw)


def event_from_dict(raw: Mapping[str, Any], *, timeout: float, autopilot: str = "px4",
                    source: str = "event") -> Event:
    """One event from its table (`{"kind": "motor", "at": 10, "motor": 2, "fraction": 0}`),
    checked as a scenario's are."""
    c = _Checker(source)
    events = c.events([dict(raw)], timeout)
    if autopilot == "ardupilot":
        c.ardupilot(tuple(events))
    c.raise_if_any()
    return events[0]


def _relative(path: str | None, folder: Path | None) -> str | None:
    if path is None or folder is None or Path(path).is_absolute():
        return path
    return str(folder / path)


class _Checker:
    """Collects every problem (a user fixes several at once)."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.problems: list[str] = []

    def raise_if_any(self) -> None:
        if self.problems:
            raise ScenarioError(self.source, self.problems)

    def bad(self, key: str, message: str) -> None:
        self.problems.append(f"{key}: {message}")

    def unknown(self, table: Mapping[str, Any], known: tuple[str, ...], where: str) -> None:
        for k in table:
            if k not in known:
                near = difflib.get_close_matches(k, known, n=1)
                hint = f"did you mean {near[0]!r}?" if near else "known: " + ", ".join(known)
                self.bad(f"{where}{k}", f"unknown key; {hint}")

    # -- scalars ---------------------------------------------------------------------------------
    def text(self, t: Mapping[str, Any], key: str, *, where: str = "",
             required: bool = False) -> str | None:
        v = t.get(key)
        if v is None:
            if required:
                self.bad(f"{where}{key}", "missing; give it, e.g. model = \"quadrotor.py\"")
            return None
        if not isinstance(v, str):
            self.bad(f"{where}{key}", f"{v!r} is not a string; quote it")
            return None
        return v

    def texts(self, t: Mapping[str, Any], key: str) -> list[str]:
        v = t.get(key, [])
        if isinstance(v, str):
            return [x for x in v.split(",") if x]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            self.bad(key, f"{v!r}: give a list of file names, e.g. [\"a.parm\", \"b.parm\"]")
            return []
        return list(v)

    def choice(self, t: Mapping[str, Any], key: str, choices: tuple[str, ...], *,
               where: str = "", default: str | None = None) -> str | None:
        v = t.get(key, default)
        if v is None:
            self.bad(f"{where}{key}", f"missing; one of {', '.join(choices)}")
            return None
        if v not in choices:
            near = difflib.get_close_matches(str(v), choices, n=1)
            self.bad(f"{where}{key}", f"{v!r} is not one of {', '.join(choices)}"
                     + (f"; did you mean {near[0]!r}?" if near else ""))
            return default
        return str(v)

    def number(self, t: Mapping[str, Any], key: str, *, where: str = "",
               default: float | None = None, positive: bool = False,
               minimum: float | None = None, maximum: float | None = None,
               required: bool = False) -> Any:
        v = t.get(key)
        if v is None:
            if required:
                self.bad(f"{where}{key}", "missing; give a number")
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.bad(f"{where}{key}", f"{v!r} is not a finite number")
            return default
        if positive and not v > 0:
            self.bad(f"{where}{key}", f"{v!r} must be > 0")
        if minimum is not None and v < minimum:
            self.bad(f"{where}{key}", f"{v!r} must be >= {minimum:g}")
        if maximum is not None and v > maximum:
            self.bad(f"{where}{key}", f"{v!r} must be <= {maximum:g}")
        return float(v)

    def vector(self, t: Mapping[str, Any], key: str, *, where: str, unit: str,
               required: bool = False) -> tuple[float, float, float] | None:
        v = t.get(key)
        if v is None:
            if required:
                self.bad(f"{where}{key}", f"missing; give three numbers [x, y, z] in {unit}")
            return None
        if (not isinstance(v, list) or len(v) != 3 or any(
                isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)
                for x in v)):
            self.bad(f"{where}{key}", f"{v!r}: give three finite numbers [x, y, z] in {unit}")
            return None
        return (float(v[0]), float(v[1]), float(v[2]))

    def home(self, t: Mapping[str, Any]) -> tuple[float, float, float] | None:
        v = t.get("home")
        if v is None:
            return None
        if (not isinstance(v, list) or len(v) != 3
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                or not (-90 <= v[0] <= 90 and -180 <= v[1] <= 180)):
            self.bad("home", f"{v!r}: give [lat, lon, alt] in deg, deg, m, e.g. "
                     "[47.397742, 8.545594, 488.0]")
            return None
        return (float(v[0]), float(v[1]), float(v[2]))

    def speed(self, t: Mapping[str, Any]) -> str:
        v = t.get("speed", "max")
        if isinstance(v, str) and v.lower() in ("max", "0", "none"):
            return "max"
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0 \
                or not math.isfinite(v):
            self.bad("speed", f"{v!r}: give a real-time factor > 0 or \"max\"")
            return "max"
        return str(float(v))

    # -- the mission -----------------------------------------------------------------------------
    def mission(self, items: Any, autopilot: str | None) -> list[MissionItem]:
        if not isinstance(items, list):
            self.bad("mission", "give an array of tables: [[mission]] kind = \"takeoff\" ...")
            return []
        out = []
        for i, raw in enumerate(items):
            where = f"mission[{i}]."
            if not isinstance(raw, dict):
                self.bad(f"mission[{i}]", "not a table; write [[mission]] kind = ...")
                continue
            kind = self.choice(raw, "kind", tuple(MISSION_KINDS), where=where)
            if kind is None or kind not in MISSION_KINDS:
                continue
            self.unknown(raw, ("kind", *MISSION_KINDS[kind]), where)
            kw = {k: self.number(raw, k, where=where, default=0.0,
                                 minimum=0.0 if k in ("time", "radius", "hold", "acceptance")
                                 else None)
                  for k in MISSION_KINDS[kind] if k in raw}
            if kind in ("takeoff", "waypoint", "loiter") and "alt" not in raw:
                self.bad(f"{where}alt", f"missing: a {kind} needs its altitude (m above home)")
            if kind == "loiter" and "time" not in raw:
                self.bad(f"{where}time", "missing: how long to loiter (s)")
            land_home = kind == "land" and "north" not in raw and "east" not in raw
            out.append(MissionItem(kind=kind, at_home=land_home,
                                   **{k: v for k, v in kw.items() if v is not None}))
        self._mission_order(out)
        return out

    def _mission_order(self, items: list[MissionItem]) -> None:
        kinds = [m.kind for m in items]
        for i, k in enumerate(kinds):
            if k in ("land", "rtl") and i != len(kinds) - 1:
                self.bad(f"mission[{i}]", f"a {k} must be the last item (nothing is flown after "
                         "it); move it to the end")
            if k == "land_start" and "land" not in kinds[i + 1:]:
                self.bad(f"mission[{i}]", "a land_start needs a land after it")
        if "takeoff" in kinds and kinds.index("takeoff") != 0:
            self.bad(f"mission[{kinds.index('takeoff')}]", "the takeoff must be the first item")

    # -- events ----------------------------------------------------------------------------------
    def events(self, items: Any, timeout: float) -> list[Event]:
        if not isinstance(items, list):
            self.bad("events", "give an array of tables: [[events]] kind = \"motor\" at = 30 ...")
            return []
        out = []
        for i, raw in enumerate(items):
            where = f"events[{i}]."
            if not isinstance(raw, dict):
                self.bad(f"events[{i}]", "not a table; write [[events]] kind = ... at = ...")
                continue
            kind = self.choice(raw, "kind", tuple(EVENT_KINDS), where=where)
            at = self.number(raw, "at", where=where, default=0.0)
            until = self.number(raw, "until", where=where)
            self._in_flight(where, at, until, timeout)
            if kind is None or kind not in EVENT_KINDS:
                continue
            self.unknown(raw, ("kind", "at", "until", *EVENT_KINDS[kind]), where)
            values = getattr(self, f"_event_{kind}")(raw, where)
            out.append(Event(kind=kind, at=at, until=until, values=values,
                             where=f"{self.source}: events[{i}]"))
        return out

    def _in_flight(self, where: str, at: float, until: float | None, timeout: float) -> None:
        if at < 0 or at >= timeout:
            self.bad(f"{where}at", f"{at:g} s is outside the flight (0 <= at < timeout = "
                     f"{timeout:g} s, seconds after the mission starts); move the event into "
                     "the flight or raise timeout")
        if until is not None and not at < until <= timeout:
            self.bad(f"{where}until", f"{until:g} s must be after at = {at:g} s and within the "
                     f"flight (timeout = {timeout:g} s); leave it out to last to the end")

    def _event_motor(self, raw, where: str) -> dict:
        motor = raw.get("motor")
        if isinstance(motor, bool) or not isinstance(motor, int) or motor < 1:
            self.bad(f"{where}motor", f"{motor!r}: give the motor's number as the autopilot "
                     "counts it, 1 for the first (controls[0] / SERVO1)")
            motor = 1
        return {"motor": motor, "fraction": self.number(raw, "fraction", where=where,
                                                        required=True, minimum=0.0, maximum=1.0)}

    def _event_wind(self, raw, where: str) -> dict:
        out: dict[str, Any] = {}
        if "mean" in raw:
            mean = raw["mean"]
            if isinstance(mean, dict):
                self.unknown(mean, ("speed", "from", "up"), f"{where}mean.")
                speed = self.number(mean, "speed", where=f"{where}mean.", required=True,
                                    minimum=0.0) or 0.0
                frm = self.number(mean, "from", where=f"{where}mean.", default=0.0) or 0.0
                up = self.number(mean, "up", where=f"{where}mean.", default=0.0) or 0.0
                # meteorological: the direction it blows FROM (deg from north, clockwise)
                a = math.radians(frm)
                out["mean"] = (-speed * math.sin(a), -speed * math.cos(a), up)
            else:
                out["mean"] = self.vector(raw, "mean", where=where, unit="m/s (east, north, up)")
        if "gust" in raw:
            out["gust"] = self.vector(raw, "gust", where=where, unit="m/s (east, north, up)")
            out["gust_length"] = self.number(raw, "gust_length", where=where, default=2.0,
                                             positive=True)
        if "turbulence" in raw:
            v = raw["turbulence"]
            if isinstance(v, str):
                out["turbulence"] = self.choice(raw, "turbulence", TURBULENCE, where=where)
            else:
                out["turbulence"] = self.number(raw, "turbulence", where=where, minimum=0.0)
            out["turbulence_scale"] = self.number(raw, "turbulence_scale", where=where,
                                                  positive=True)
        if not out:
            self.bad(f"{where}mean", "a wind event needs mean, gust or turbulence")
        return out

    def _event_parameters(self, raw, where: str) -> dict:
        values = raw.get("set")
        if not isinstance(values, dict) or not values:
            self.bad(f"{where}set", "give a table of manta parameter names and values, e.g. "
                     "set = { \"quad.body.mass\" = 1.6 }")
            return {"set": {}}
        for k, v in values.items():
            flat = v if isinstance(v, list) else [v]
            if not flat or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                   for x in flat):
                self.bad(f"{where}set.{k}", f"{v!r}: give a number or a list of numbers")
        return {"set": dict(values)}

    def _event_dropout(self, raw, where: str) -> dict:
        return {"sensor": self.choice(raw, "sensor", SENSORS, where=where)}

    def _event_gps_jump(self, raw, where: str) -> dict:
        return {"offset": self.vector(raw, "offset", where=where, unit="m (east, north, up)",
                                      required=True)}

    def _event_gps_bias(self, raw, where: str) -> dict:
        bias = self.vector(raw, "bias", where=where, unit="m (east, north, up)")
        drift = self.vector(raw, "drift", where=where, unit="m/s (east, north, up)")
        if bias is None and drift is None:
            self.bad(f"{where}bias", "a gps_bias needs bias (m) or drift (m/s)")
        return {"bias": bias or (0.0, 0.0, 0.0), "drift": drift or (0.0, 0.0, 0.0)}

    def _event_mag_bias(self, raw, where: str) -> dict:
        return {"bias": self.vector(raw, "bias", where=where, unit="uT (body x forward, y left, "
                                    "z up)", required=True)}

    def _event_imu_noise(self, raw, where: str) -> dict:
        accel = self.number(raw, "accel", where=where, default=0.0, minimum=0.0)
        gyro = self.number(raw, "gyro", where=where, default=0.0, minimum=0.0)
        if not (accel or gyro):
            self.bad(f"{where}accel", "an imu_noise needs accel (m/s^2) or gyro (rad/s), the "
                     "added 1-sigma per sample")
        return {"accel": accel, "gyro": gyro}

    def _event_imu_stuck(self, raw, where: str) -> dict:
        return {"sensor": self.choice(raw, "sensor", IMU_SENSORS, where=where),
                "axis": self.choice(raw, "axis", AXES, where=where)}

    def ardupilot(self, events: tuple[Event, ...]) -> None:
        """What ArduPilot cannot be given: its IMU faults are its SIM_ parameters (no stuck
        axis), and its GPS glitch is a fixed offset (no drift)."""
        for e in events:
            key = e.where.split(": ", 1)[-1]
            if e.kind == "imu_stuck":
                self.bad(key, "imu_stuck: ArduPilot SITL has no stuck IMU axis (its IMU faults "
                         "are its SIM_ parameters); fly it with autopilot = \"px4\", or use "
                         "imu_noise")
            if e.kind == "gps_bias" and any(e.values["drift"]):
                self.bad(f"{key}.drift", "ArduPilot's GPS glitch (SIM_GPS1_GLTCH_*) is a fixed "
                         "offset: give bias without drift, or fly it with PX4")

    # -- criteria --------------------------------------------------------------------------------
    def criteria(self, raw: Any, mission: tuple[MissionItem, ...] | list) -> Criteria:
        if not isinstance(raw, dict):
            self.bad("criteria", "give a table: [criteria] max_tilt = 30 ...")
            return Criteria()
        self.unknown(raw, CRITERIA, "criteria.")
        where = "criteria."
        kw: dict[str, Any] = {k: self.number(raw, k, where=where, positive=True)
                              for k in ("max_path_deviation", "landed_within", "max_tilt",
                                        "max_time") if k in raw}
        for flag in ("no_ground_contact_before_landing", "must_land"):
            if flag in raw:
                if not isinstance(raw[flag], bool):
                    self.bad(f"{where}{flag}", f"{raw[flag]!r}: give true or false")
                else:
                    kw[flag] = raw[flag]
        lands = any(m.kind in ("land", "rtl") for m in mission)
        if ("landed_within" in raw or raw.get("no_ground_contact_before_landing")) and not lands:
            self.bad("criteria.landed_within" if "landed_within" in raw else
                     "criteria.no_ground_contact_before_landing",
                     "the mission has no land or rtl item to judge it by; add one")
        if "max_path_deviation" in raw and not any(m.positioned for m in mission):
            self.bad("criteria.max_path_deviation", "the mission has no places to make a path")
        if not lands and "must_land" not in raw:
            kw["must_land"] = False
        return Criteria(**{k: v for k, v in kw.items() if v is not None})
