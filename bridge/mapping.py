"""Which stepper signals feed which autopilot fields: inferred by default, overridable.

Inference, per craft `c` (a craft is a state `c.attitude` whose name has one dot):
- IMU: the one part `c.<p>` with outputs `c.<p>.accel` and `c.<p>.gyro` (3 each);
- magnetometer: the one output `c.<p>.B` (3, tesla);
- position sensor: the one output `c.<p>.position` (3, world ENU m) (the craft's own
  `c.position` is a state, not a sensor);
- airspeed (optional): the one output `c.<p>.airspeed` (1, true airspeed m/s), or none;
- actuators: every input `c.<p>.throttle`, in declaration order, as controls[0..n-1]
  (declare a quadrotor's thrusters in PX4 motor order);
- truth: the rigid states `c.position`, `c.velocity`, `c.attitude`, `c.angular_velocity`.

Override any of these with a keyword (`imu="quad.imu"`, `mag="quad.mag"`, `gps="quad.gps"`,
`actuators={0: "quad.m1.throttle", ...}`), or with `None` to go without that sensor. Every
problem is collected and raised together in one `MappingError`.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from .steppers.base import Role, Signal


class MappingError(ValueError):
    """The mapping could not be built; `problems` lists each reason with its fix."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("bridge mapping: " + "; ".join(problems))


class _Infer:
    def __repr__(self) -> str:
        return "INFER"


INFER: Any = _Infer()
TRUTH_SLOTS = ("position", "velocity", "attitude", "angular_velocity")


@dataclass(frozen=True)
class Actuator:
    """controls[index] -> input `name`, clamped to [lo, hi] (motors: [0, 1])."""

    index: int
    name: str
    lo: float = 0.0
    hi: float = 1.0


@dataclass(frozen=True)
class CraftMapping:
    """The resolved signals of one craft (names are stepper signal names)."""

    craft: str
    accel: str
    gyro: str
    mag: str | None
    gps: str | None
    actuators: tuple[Actuator, ...]
    truth: dict[str, str] | None = None
    rates: dict[str, float | None] = field(default_factory=dict)
    sigmas: dict[str, float | None] = field(default_factory=dict)
    airspeed: str | None = None         # true airspeed, m/s (PX4: HIL_SENSOR diff_pressure)

    def read_names(self) -> list[str]:
        """Every stepper signal this craft's codec reads."""
        names = [self.accel, self.gyro, self.mag, self.gps, *(self.truth or {}).values(),
                 self.airspeed]
        return [n for n in names if n]

    def describe(self) -> list[str]:
        """Human-readable lines, as the CLI prints them."""
        lines = [f"craft {self.craft!r}:",
                 f"  HIL_SENSOR accel/gyro <- {self.accel}, {self.gyro}",
                 f"  HIL_SENSOR mag        <- {self.mag or '(none)'}"
                 f"{_rate(self.rates.get('mag'))}",
                 f"  HIL_GPS               <- {self.gps or '(none)'}{_rate(self.rates.get('gps'))}"]
        if self.airspeed:
            lines.append(f"  airspeed              <- {self.airspeed}"
                         f"{_rate(self.rates.get('airspeed'))}")
        truth = ", ".join(self.truth.values()) if self.truth else "(none: no HIL_STATE_QUATERNION)"
        lines.append(f"  truth                 <- {truth}")
        for a in self.actuators:
            lines.append(f"  controls[{a.index}] -> {a.name}  (clamped to [{a.lo:g}, {a.hi:g}])")
        return lines


def _rate(rate: float | None) -> str:
    return "" if rate is None else f"  @ {rate:g} Hz"


def crafts_of(signals: Mapping[str, Signal]) -> list[str]:
    """Craft names, in signal order: every state `<craft>.attitude` with a one-dot name."""
    return [n.split(".")[0] for n, s in signals.items()
            if s.role is Role.STATE and n.count(".") == 1 and n.endswith(".attitude")]


def infer_mapping(signals: Mapping[str, Signal], craft: str | None = None, *,
                  imu: Any = INFER, mag: Any = INFER, gps: Any = INFER,
                  actuators: Any = INFER, truth: Any = INFER,
                  airspeed: Any = INFER) -> CraftMapping:
    """The mapping for one craft, inferred where not given; raises MappingError on problems."""
    problems: list[str] = []
    craft = _pick_craft(signals, craft, problems)
    if craft is None:
        raise MappingError(problems)
    r = _Resolver(signals, craft, problems)
    accel, gyro = r.imu(imu)
    mag_name = r.sensor(mag, "B", "magnetometer", "mag", "a Magnetometer")
    gps_name = r.sensor(gps, "position", "position sensor", "gps", "a PositionSensor")
    acts = r.actuators(actuators)
    truth_names = r.truth(truth)
    airspeed_name = r.airspeed(airspeed)
    if problems:
        raise MappingError(problems)
    rates = {"mag": _signal_rate(signals, mag_name), "gps": _signal_rate(signals, gps_name),
             "airspeed": _signal_rate(signals, airspeed_name)}
    sigmas = {"gps": signals[gps_name].sigma if gps_name else None}
    return CraftMapping(craft, accel, gyro, mag_name, gps_name, acts, truth_names, rates, sigmas,
                        airspeed_name)


def infer_mappings(signals: Mapping[str, Signal], crafts: list[str] | None = None,
                   overrides: Mapping[str, Mapping[str, Any]] | None = None
                   ) -> list[CraftMapping]:
    """One mapping per craft (all crafts by default), each with its own overrides."""
    names = crafts if crafts is not None else crafts_of(signals)
    overrides = dict(overrides or {})
    if None in overrides:
        if len(names) != 1:
            raise MappingError([f"the map names no craft but {len(names)} crafts {names} fly; "
                                "use one [crafts.<name>] table per craft"])
        overrides[names[0]] = overrides.pop(None)
    unknown = [c for c in overrides if c not in names]
    if unknown:
        raise MappingError([f"overrides name crafts {unknown} that are not flown {names}"])
    out, problems = [], []
    for c in names:
        try:
            out.append(infer_mapping(signals, c, **dict(overrides.get(c, {}))))
        except MappingError as e:
            problems += [f"craft {c!r}: {p}" for p in e.problems]
    if problems:
        raise MappingError(problems)
    return out


def _pick_craft(signals, craft, problems) -> str | None:
    crafts = crafts_of(signals)
    if craft is not None:
        if craft not in crafts:
            problems.append(f"no craft {craft!r} (known crafts: {crafts}); a craft is named by "
                            "its state '<craft>.attitude'")
            return None
        return craft
    if len(crafts) == 1:
        return crafts[0]
    if not crafts:
        problems.append("no craft found: the stepper has no state '<craft>.attitude'")
    else:
        problems.append(f"several crafts {crafts}: pass craft=<name>")
    return None


def _signal_rate(signals, name: str | None) -> float | None:
    return signals[name].rate if name else None


class _Resolver:
    def __init__(self, signals: Mapping[str, Signal], craft: str, problems: list[str]) -> None:
        self.signals, self.craft, self.problems = signals, craft, problems

    def _outputs(self, slot: str, size: int = 3) -> list[str]:
        pre = self.craft + "."
        return [n for n, s in self.signals.items()
                if s.role is Role.OUTPUT and n.startswith(pre) and n.count(".") == 2
                and n.endswith("." + slot) and s.size == size]

    def _check(self, name: str, role: Role, size: int | None, what: str) -> bool:
        s = self.signals.get(name)
        if s is None or s.role is not role or (size is not None and s.size != size):
            close = difflib.get_close_matches(name, list(self.signals), n=3)
            hint = f" Did you mean {close}?" if close else ""
            got = "absent" if s is None else f"a {s.role.value} of size {s.size}"
            self.problems.append(f"{what} {name!r} must be a {role.value}"
                                 f"{f' of size {size}' if size else ''}, but it is {got}.{hint}")
            return False
        return True

    def imu(self, given: Any) -> tuple[str, str]:
        if given is INFER:
            parts = sorted({n.rsplit(".", 1)[0] for n in self._outputs("accel")} &
                           {n.rsplit(".", 1)[0] for n in self._outputs("gyro")})
            if len(parts) != 1:
                self.problems.append(
                    f"{'no IMU' if not parts else f'several IMUs {parts}'} "
                    f"(outputs '<part>.accel' and '<part>.gyro'). "
                    + ("Add an IMU part." if not parts else "Pass imu='<craft>.<part>'."))
                return "", ""
            given = parts[0]
        if given is None:
            self.problems.append("an IMU is required: PX4's clock runs on HIL_SENSOR; pass "
                                 "imu='<craft>.<part>'")
            return "", ""
        accel, gyro = f"{given}.accel", f"{given}.gyro"
        ok = self._check(accel, Role.OUTPUT, 3, "IMU accel") & \
            self._check(gyro, Role.OUTPUT, 3, "IMU gyro")
        return (accel, gyro) if ok else ("", "")

    def sensor(self, given: Any, slot: str, what: str, key: str, part: str) -> str | None:
        if given is INFER:
            found = self._outputs(slot)
            if len(found) == 1:
                return found[0]
            fix = (f"Add {part}, or pass {key}=None to fly without one." if not found else
                   f"Pass {key}='<craft>.<part>'.")
            self.problems.append(f"{'no' if not found else f'several {found}:'} {what} "
                                 f"(output '<part>.{slot}', size 3). {fix}")
            return None
        if given is None:
            return None
        name = given if given in self.signals and self.signals[given].role is Role.OUTPUT \
            else f"{given}.{slot}"
        return name if self._check(name, Role.OUTPUT, 3, what) else None

    def airspeed(self, given: Any) -> str | None:
        """The optional airspeed output (size 1): inferred when there is exactly one."""
        if given is INFER:
            found = self._outputs("airspeed", size=1)
            if len(found) > 1:
                self.problems.append(f"several airspeed sensors {found}. Pass "
                                     "airspeed='<craft>.<part>'.")
            return found[0] if len(found) == 1 else None
        if given is None:
            return None
        name = given if given in self.signals and self.signals[given].role is Role.OUTPUT \
            else f"{given}.airspeed"
        return name if self._check(name, Role.OUTPUT, 1, "airspeed sensor") else None

    def actuators(self, given: Any) -> tuple[Actuator, ...]:
        if given is INFER:
            pre = self.craft + "."
            names = [n for n, s in self.signals.items() if s.role is Role.INPUT
                     and n.startswith(pre) and n.endswith(".throttle") and s.size == 1]
            if not names:
                self.problems.append("no thrusters (inputs '<part>.throttle'). Pass "
                                     "actuators={0: '<craft>.<part>.<input>', ...}.")
            return tuple(Actuator(i, n) for i, n in enumerate(names))
        out = []
        for index, target in dict(given or {}).items():
            act = _actuator(index, target, self.problems)
            if act and self._check(act.name, Role.INPUT, 1, f"controls[{act.index}] target"):
                out.append(act)
        return tuple(sorted(out, key=lambda a: a.index))

    def truth(self, given: Any) -> dict[str, str] | None:
        if given is None:
            return None
        names = {k: f"{self.craft}.{k}" for k in TRUTH_SLOTS}
        missing = [n for n in names.values() if self.signals.get(n) is None]
        if missing:
            if given is INFER and len(missing) == len(names):
                return None
            self.problems.append(f"truth states {missing} are missing; expose them (FMU: "
                                 "local variables) or pass truth=None")
            return None
        return names


def _actuator(index: Any, target: Any, problems: list[str]) -> Actuator | None:
    try:
        i = int(index)
    except (TypeError, ValueError):
        problems.append(f"actuator index {index!r} is not an integer; use 0..15")
        return None
    if not 0 <= i < 16:
        problems.append(f"actuator index {i} is outside HIL_ACTUATOR_CONTROLS' 0..15")
        return None
    if isinstance(target, str):
        return Actuator(i, target)
    if isinstance(target, Mapping):
        lo, hi = float(target.get("min", 0.0)), float(target.get("max", 1.0))
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            problems.append(f"controls[{i}]: min {lo} must be below max {hi}")
            return None
        return Actuator(i, str(target["input"]), lo, hi)
    problems.append(f"controls[{i}]: target {target!r} must be an input name or "
                    "{{'input': name, 'min': lo, 'max': hi}}")
    return None


def load_map(path: str) -> dict[str | None, dict[str, Any]]:
    """Overrides from a TOML file: top-level keys for the one craft (`craft = "quad"`), or one
    `[crafts.<name>]` table per craft (key None: the only craft). Keys: imu, mag, gps (a name
    or "none"), actuators (a table "0" = "quad.m1.throttle", or "0" = {input = ..., min = ...,
    max = ...})."""
    import tomllib
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    tables = doc.get("crafts") or {doc.get("craft"): {k: v for k, v in doc.items()
                                                      if k != "craft"}}
    out: dict[str | None, dict[str, Any]] = {}
    for craft, table in tables.items():
        opts = {k: (None if v == "none" else v) for k, v in table.items()
                if k not in ("autopilot", "port")}     # the fleet's keys: bridge/fleet.py
        unknown = set(opts) - {"imu", "mag", "gps", "actuators", "truth", "airspeed"}
        if unknown:
            raise MappingError([f"{path}: unknown keys {sorted(unknown)} for craft {craft!r}; "
                                "known: imu, mag, gps, actuators, truth, airspeed"])
        out[craft or None] = opts
    return out
