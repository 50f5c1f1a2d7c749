"""Which stepper signals feed which autopilot fields: inferred by default, overridable.

Inference, per craft `c` (a craft is a state `c.attitude` whose name has one dot):
- IMU: the one part `c.<p>` with outputs `c.<p>.accel` and `c.<p>.gyro` (3 each);
- magnetometer: the one output `c.<p>.B` (3, tesla);
- position sensor: the one output `c.<p>.position` (3, world ENU m) (the craft's own
  `c.position` is a state, not a sensor);
- airspeed (optional): the one output `c.<p>.airspeed` (1, true airspeed m/s), or none;
- rangefinder (optional): the one output `c.<p>.distance` (1, m, a downward Rangefinder), or
  none;
- actuators: every input `c.<p>.throttle`, in declaration order, as controls[0..n-1]
  (declare a quadrotor's thrusters in PX4 motor order);
- truth: the rigid states `c.position`, `c.velocity`, `c.attitude`, `c.angular_velocity`.

Optional, when the stepper has them (a signal map gives them to a foreign model, see
`bridge.maps.signals`): the GPS part's `c.<p>.velocity` (else HIL_GPS velocity is synthesised from
the truth velocity), one `c.<p>.altitude` (size 1; else the barometer is synthesised from the truth
altitude) and one `c.<p>.airspeed` (size 1, true airspeed m/s).

Override any of these with a keyword (`imu="quad.imu"`, `mag="quad.mag"`, `gps="quad.gps"`,
`actuators={0: "quad.m1.throttle", ...}`), or with `None` to go without that sensor. Every
problem is collected and raised together in one `MappingError`.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

from ..core.autopilot import Autopilot, named
from ..steppers.base import Role, Signal
from . import convert
from .guess import closest, guess_signal_map, map_template
from .signals import (TRANSFORM_KEYS, SignalMap, SignalMapError, SignalView,
                      signal_map_from_tables)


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
    gps_velocity: str | None = None     # None: synthesised from the truth velocity (+ noise)
    altitude: str | None = None         # None: the baro is synthesised from the truth altitude
    rangefinder: str | None = None      # downward range, m (PX4: DISTANCE_SENSOR)

    def read_names(self) -> list[str]:
        """Every stepper signal this craft's codec reads."""
        names = [self.accel, self.gyro, self.mag, self.gps, *(self.truth or {}).values(),
                 self.airspeed, self.gps_velocity, self.altitude, self.rangefinder]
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
        if self.rangefinder:
            lines.append(f"  DISTANCE_SENSOR       <- {self.rangefinder} (facing down)"
                         f"{_rate(self.rates.get('rangefinder'))}")
        truth = ", ".join(self.truth.values()) if self.truth else "(none: no HIL_STATE_QUATERNION)"
        lines.append(f"  truth                 <- {truth}")
        lines += self._synthesised()
        for a in self.actuators:
            lines.append(f"  controls[{a.index}] -> {a.name}  (clamped to [{a.lo:g}, {a.hi:g}])")
        return lines


    def _synthesised(self) -> list[str]:
        """Which fields the bridge makes up, and from what (honest only where it is)."""
        up = (f"{self.truth['position']} (up)" if self.truth else
              f"{self.gps} (up)" if self.gps else "0 m")
        vel = self.truth["velocity"] if self.truth else f"differences of {self.gps}"
        lines = [f"  baro                  <- "
                 + (f"{self.altitude} (ISA pressure + noise)" if self.altitude else
                    f"synthesised: ISA pressure + noise at the altitude of {up}")]
        if self.gps:
            lines.append(f"  HIL_GPS velocity      <- "
                         + (self.gps_velocity or f"synthesised: {vel} + noise"))
        return lines


def _rate(rate: float | None) -> str:
    return "" if rate is None else f"  @ {rate:g} Hz"


def crafts_of(signals: Mapping[str, Signal]) -> list[str]:
    """Craft names, in signal order: every `<craft>.attitude` of size 4 with a one-dot name, a
    state (manta's models, an FMU's locals) or an output (how other tools expose it)."""
    return [n.split(".")[0] for n, s in signals.items()
            if s.role is not Role.INPUT and s.size == 4 and n.count(".") == 1
            and n.endswith(".attitude")]


def infer_mapping(signals: Mapping[str, Signal], craft: str | None = None, *,
                  imu: Any = INFER, mag: Any = INFER, gps: Any = INFER,
                  actuators: Any = INFER, truth: Any = INFER,
                  airspeed: Any = INFER, rangefinder: Any = INFER) -> CraftMapping:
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
    airspeed_name = r.scalar_sensor(airspeed, "airspeed", "airspeed sensor")
    range_name = r.scalar_sensor(rangefinder, "distance", "rangefinder")
    if problems:
        raise MappingError(problems)
    rates = {"mag": _signal_rate(signals, mag_name), "gps": _signal_rate(signals, gps_name),
             "airspeed": _signal_rate(signals, airspeed_name),
             "rangefinder": _signal_rate(signals, range_name)}
    sigmas = {"gps": signals[gps_name].sigma if gps_name else None}
    gps_velocity = r.optional(f"{gps_name.rsplit('.', 1)[0]}.velocity", 3) if gps_name else None
    return CraftMapping(craft, accel, gyro, mag_name, gps_name, acts, truth_names, rates, sigmas,
                        airspeed_name, gps_velocity, r.unique_output("altitude"), range_name)


def infer_mappings(signals: Mapping[str, Signal], crafts: list[str] | None = None,
                   overrides: Mapping[str | None, Mapping[str, Any]] | None = None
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

    def optional(self, name: str, size: int) -> str | None:
        s = self.signals.get(name)
        return name if s is not None and s.role is Role.OUTPUT and s.size == size else None

    def unique_output(self, slot: str) -> str | None:
        """The one output `<craft>.<part>.<slot>` of size 1, or None (none, or ambiguous)."""
        found = self._outputs(slot, size=1)
        return found[0] if len(found) == 1 else None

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

    def scalar_sensor(self, given: Any, slot: str, what: str) -> str | None:
        """An optional size-1 sensor output `<craft>.<part>.<slot>` (the airspeed, the
        rangefinder's distance): inferred when there is exactly one."""
        if given is INFER:
            found = self._outputs(slot, size=1)
            if len(found) > 1:
                key = "airspeed" if slot == "airspeed" else "rangefinder"
                self.problems.append(f"several {what}s {found}. Pass {key}='<craft>.<part>'.")
            return found[0] if len(found) == 1 else None
        if given is None:
            return None
        name = given if given in self.signals and self.signals[given].role is Role.OUTPUT \
            else f"{given}.{slot}"
        return name if self._check(name, Role.OUTPUT, 1, what) else None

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


_OVERRIDE_KEYS = {"imu", "mag", "gps", "actuators", "truth", "airspeed", "rangefinder"}


@dataclass(frozen=True)
class MapFile:
    """A map file: per craft (None: the only one) its overrides (imu, mag, gps, truth) and its
    signal map (`[signals]` fields, `[actuators]` with their ranges and transforms)."""

    path: str
    overrides: dict[str | None, dict[str, Any]]
    signal_maps: dict[str | None, SignalMap]


def read_map(path: str) -> MapFile:
    """Parse and check a TOML map file; every problem is raised together in a MappingError.

    Top-level keys for the one craft (`craft = "quad"`), or one `[crafts.<name>]` table per
    craft. Keys: imu, mag, gps (a name or "none"), truth ("none"), `[signals]` (one table per
    field: source, frame, unit, form, direction, body, alt_unit; see bridge.maps.signals) and
    `[actuators]` ("0" = "quad.m1.throttle", or "0" = {input, min, max, scale, offset, pwm_min,
    pwm_max})."""
    import tomllib
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise MappingError([f"{path}: not valid TOML ({e})"]) from None
    tables = doc.get("crafts") or {doc.get("craft"): {k: v for k, v in doc.items()
                                                      if k != "craft"}}
    overrides: dict[str | None, dict[str, Any]] = {}
    maps: dict[str | None, SignalMap] = {}
    problems: list[str] = []
    for craft, table in tables.items():
        opts = {k: (None if v == "none" else v) for k, v in table.items()
                if k not in ("autopilot", "port", "frame_rate")}   # bridge/fleet.py FLEET_KEYS
        unknown = set(opts) - _OVERRIDE_KEYS - {"signals"}
        if unknown:
            problems.append(f"{path}: unknown keys {sorted(unknown)} for craft {craft!r}; known: "
                            "imu, mag, gps, truth, airspeed, rangefinder, signals, actuators")
            continue
        where = f"{path} [{craft or 'the craft'}]"
        try:
            maps[craft or None] = signal_map_from_tables(
                craft or "", opts.pop("signals", None), opts.get("actuators") or {},
                where=where)
        except SignalMapError as e:
            problems += e.problems
        if "actuators" in table and table["actuators"] in (None, "none"):
            opts["actuators"] = {}
        overrides[craft or None] = opts
    if problems:
        raise MappingError(problems)
    return MapFile(str(path), overrides, maps)


def load_map(path: str) -> dict[str | None, dict[str, Any]]:
    """Overrides from a TOML map file (see `read_map`) for `infer_mappings`: imu, mag, gps,
    truth and the actuator table. A file with `[signals]` tables or actuator transforms needs
    the stepper converted as well: use `resolve_model` (the CLI does)."""
    mf = read_map(path)
    out = {}
    for craft, opts in mf.overrides.items():
        smap = mf.signal_maps[craft]
        if smap.fields() or any((a.scale, a.offset) != (1.0, 0.0)
                                for a in smap.actuators.values()):
            raise MappingError([f"{path}: craft {craft!r} has a [signals] table or actuator "
                                "transforms, which convert the stepper's values: load it with "
                                "bridge.maps.mapping.resolve_model(stepper, map_path=...)"])
        out[craft] = opts
    return out


def resolve_model(stepper: Any, *, map_path: str | None = None,
                  autopilot: Autopilot | str = "px4", home: convert.Home = convert.Home()
                  ) -> tuple[Any, dict[str | None, dict]]:
    """(the stepper as the bridge reads it, the overrides for the mapping inference), for
    `autopilot` (its object or its name: what it asks of a signal map differs).

    With a map file, its signal maps turn the stepper's own signals into manta-named ones in
    manta's conventions (a `SignalView`). Without one, a stepper with no manta-named craft gets
    its fields guessed from common spellings (`bridge.maps.guess`); when that finds no attitude or
    no IMU, a MappingError lists the model's outputs with the closest matches and says how to
    write a map to edit (`--write-map`)."""
    autopilot = named(autopilot)
    if map_path is not None:
        mf = read_map(map_path)
        maps = {c: m for c, m in mf.signal_maps.items()}
        overrides = {c: dict(o) for c, o in mf.overrides.items()}
    elif crafts_of(stepper.signals):
        return stepper, {}
    else:
        guessed, missing = guess_signal_map(stepper.signals)
        _refuse_poor_guess(stepper.signals, missing, autopilot)
        maps, overrides = {guessed.craft: guessed}, {guessed.craft: {}}
    by_craft = _name_crafts(maps, stepper.signals)
    for craft, smap in list(by_craft.items()):
        opts = dict(overrides.pop(_key_of(craft, maps), {}))
        if opts.get("actuators"):       # the autopilot's channel table, less the transforms
            opts["actuators"] = _without_transforms(opts["actuators"], autopilot)
        elif smap.actuators:            # a guessed map's channels
            opts.update(smap.overrides(autopilot))
        overrides[craft] = opts
    used = [m for m in by_craft.values() if m.fields() or any(
        a.affine(autopilot) != (1.0, 0.0) for a in m.actuators.values())]
    if not used:
        return stepper, overrides
    try:
        view = SignalView(stepper, used, home=home, autopilot=autopilot)
    except SignalMapError as e:
        raise MappingError(e.problems) from None
    return view, overrides


def _without_transforms(table: Mapping[Any, Any], autopilot: Autopilot) -> dict[Any, Any]:
    """An [actuators] table as the autopilot's channel parser reads it: the signal map's keys
    (scale, offset; the input's PWM band where the autopilot commands u, not pulses) are the
    SignalView's."""
    drop = set(TRANSFORM_KEYS) | (set() if autopilot.maps.reads_pwm else {"pwm_min", "pwm_max"})

    def clean(entry):
        if isinstance(entry, Mapping):
            return {k: v for k, v in entry.items() if k not in drop}
        if isinstance(entry, list):
            return [clean(e) for e in entry]
        return entry

    return {k: clean(v) for k, v in table.items()}


def _key_of(craft: str, maps: Mapping[str | None, SignalMap]) -> str | None:
    return craft if craft in maps else None


def _name_crafts(maps: Mapping[str | None, SignalMap], signals) -> dict[str, SignalMap]:
    """Each map under its craft's name; the unnamed one is the stepper's only craft, or
    "craft" for a model without manta names."""
    out = {}
    for craft, smap in maps.items():
        if craft is None or not smap.craft:
            known = crafts_of(signals)
            craft = known[0] if len(known) == 1 else smap.craft or "craft"
        out[craft] = replace(smap, craft=craft)
    return out


def _refuse_poor_guess(signals, missing: list[str], autopilot: Autopilot) -> None:
    needed = ["attitude", "accel", "gyro", *autopilot.maps.needs]
    lacking = [k for k in needed if k in missing]
    if not lacking:
        return
    outputs = [n for n, s in signals.items() if s.role is not Role.INPUT]
    what = ("no craft found: no '<craft>.attitude' signal, and nothing in the model is spelt "
            "like" if "attitude" in lacking else "the model has no manta names, and nothing in "
            "it is spelt like")
    problems = [f"{what} {', '.join(lacking)}. Its outputs: {outputs}"]
    for key in lacking:
        near = closest(signals, key)
        problems.append(f"{key}: " + (f"closest outputs {near}" if near else "no close output"))
    problems.append("write a map to edit with `manta sitl MODEL.fmu --write-map` (it lands next "
                    "to the FMU as MODEL.map.toml), then fly with --map MODEL.map.toml")
    raise MappingError(problems)


def write_map_template(stepper: Any, model_path: str) -> str:
    """Write `<model>.map.toml` next to the model (refusing to overwrite one); its path."""
    from pathlib import Path
    model = Path(model_path)
    target = model.with_name(model.stem + ".map.toml")
    if target.exists():
        raise FileExistsError(f"{target} exists; edit it, or move it away to write a new one")
    guessed, _ = guess_signal_map(stepper.signals)
    known = crafts_of(stepper.signals)
    if known:
        guessed = replace(guessed, craft=known[0])
    target.write_text(map_template(stepper.signals, guessed, model=model.name))
    return str(target)
