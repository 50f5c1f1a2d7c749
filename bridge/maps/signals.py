"""A model's own signals -> manta's conventions, once, in one place: frames, units, forms.

A `SignalMap` says, for one craft, which of a stepper's variables carry each autopilot field,
in which frame, unit and (attitude) form. `SignalView(stepper, maps)` is a Stepper that shows,
next to the stepper's own signals, one manta-named signal per mapped field in manta's
conventions (world ENU, body FLU, SI, the attitude as the w x y z quaternion rotating body into
world), so the inference of `bridge.maps.mapping` and the codecs read them as from a manta model:

    field             manta signal                  role     convention
    accel             <craft>.imu.accel             output   m/s^2, FLU (specific force)
    gyro              <craft>.imu.gyro              output   rad/s, FLU
    mag               <craft>.mag.B                 output   T, FLU
    gps_position      <craft>.gps.position          output   m, ENU (or WGS-84 lat, lon, alt)
    gps_velocity      <craft>.gps.velocity          output   m/s, ENU
    altitude          <craft>.baro.altitude         output   m up from the origin (baro; a
                                                             static pressure becomes its ISA
                                                             pressure altitude)
    airspeed          <craft>.airspeed.airspeed     output   m/s, true airspeed
    position          <craft>.position              state    m, ENU
    velocity          <craft>.velocity              state    m/s, ENU
    attitude          <craft>.attitude              state    w x y z, FLU -> ENU
    angular_velocity  <craft>.angular_velocity      state    rad/s, FLU

Actuators stay the stepper's own inputs; an `Actuation` with `scale`/`offset` (or a PWM band for
PX4) turns the autopilot's command u into `offset + scale * u` on the way in.

Unit factors come from `pint` (the one place that knows "deg/s", "ft", "nT", "gauss"); the frame
changes are signed permutations, so a map costs a multiplication per component and keeps the
numbers a model in manta's conventions would give to float precision.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields as dc_fields
from functools import lru_cache
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..core.autopilot import Autopilot, named
from ..steppers.base import Role, Signal
from . import convert

WORLD_FRAMES = ("ENU", "NED")
BODY_FRAMES = ("FLU", "FRD")
DIRECTIONS = ("body_to_world", "world_to_body")
_S = math.sqrt(0.5)


class SignalMapError(ValueError):
    """A signal map could not be used; `problems` lists every reason with its fix."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("signal map: " + "; ".join(problems))


@dataclass(frozen=True)
class FieldKind:
    """One autopilot field: the manta signal it becomes and what it must look like."""

    key: str
    target: str                 # the manta signal, after "<craft>."
    role: Role
    size: int
    space: str                  # "body", "world", "scalar" or "attitude"
    si: str                     # manta's unit (pint)


FIELDS: dict[str, FieldKind] = {k.key: k for k in (
    FieldKind("accel", "imu.accel", Role.OUTPUT, 3, "body", "m/s^2"),
    FieldKind("gyro", "imu.gyro", Role.OUTPUT, 3, "body", "rad/s"),
    FieldKind("mag", "mag.B", Role.OUTPUT, 3, "body", "T"),
    FieldKind("gps_position", "gps.position", Role.OUTPUT, 3, "world", "m"),
    FieldKind("gps_velocity", "gps.velocity", Role.OUTPUT, 3, "world", "m/s"),
    FieldKind("altitude", "baro.altitude", Role.OUTPUT, 1, "scalar", "m"),
    FieldKind("airspeed", "airspeed.airspeed", Role.OUTPUT, 1, "scalar", "m/s"),
    FieldKind("position", "position", Role.STATE, 3, "world", "m"),
    FieldKind("velocity", "velocity", Role.STATE, 3, "world", "m/s"),
    FieldKind("attitude", "attitude", Role.STATE, 4, "attitude", ""),
    FieldKind("angular_velocity", "angular_velocity", Role.STATE, 3, "body", "rad/s"),
)}


@dataclass(frozen=True)
class Field:
    """Where one field comes from and how it is expressed.

    source: a vector signal's name (`"omega_b"`, the FMU's `omega_b[1..3]`) or a list of scalar
      names (`["acc_x", "acc_y", "acc_z"]`; an element may be `"a[2]"`, one component).
    frame: world "ENU" | "NED" (gps_position also "WGS84": lat, lon, alt), body "FLU" | "FRD";
      for the attitude the world frame (its body frame is `body`); altitude "up" | "MSL".
    unit: any unit pint knows with the field's dimension ("deg/s", "g", "gauss", "nT", "ft",
      "kn", ...); gps_position in WGS84: the unit of lat/lon ("deg", "rad"), `alt_unit` of alt;
      altitude also a pressure ("hPa", "Pa", "mbar"): a barometer's static pressure.
    form: the attitude's form: "quaternion_wxyz" | "quaternion_xyzw" | "euler_zyx_deg" |
      "euler_zyx_rad" (values roll, pitch, yaw; R = Rz(yaw) Ry(pitch) Rx(roll)) |
      "dcm_rowmajor" (9 values), rotating `direction` "body_to_world" or "world_to_body".
    """

    source: str | Sequence[str]
    frame: str | None = None
    unit: str | None = None
    form: str | None = None
    direction: str = "body_to_world"
    body: str | None = None
    alt_unit: str = "m"


@dataclass(frozen=True)
class Actuation:
    """Autopilot command u (clamped to [min, max]) -> stepper input `input` = offset + scale * u.

    pwm_min/pwm_max: with an autopilot that commands u (PX4), the input takes a pulse: [min, max]
    maps onto pwm_min..pwm_max us; with one that commands pulses (ArduPilot), the band of its
    pulse that maps onto [min, max] (its meaning in that autopilot's channel table). The
    autopilot says which (`Autopilot.maps.reads_pwm`); a name is looked up (`"px4"`)."""

    input: str
    min: float = 0.0
    max: float = 1.0
    scale: float = 1.0
    offset: float = 0.0
    pwm_min: float | None = None
    pwm_max: float | None = None

    def affine(self, autopilot: Autopilot | str) -> tuple[float, float]:
        """(scale, offset) of the input as a function of u."""
        if not named(autopilot).maps.reads_pwm and self.pwm_min is not None \
                and self.pwm_max is not None:
            scale = (self.pwm_max - self.pwm_min) / (self.max - self.min)
            return scale, self.pwm_min - self.min * scale
        return self.scale, self.offset

    def override(self, autopilot: Autopilot | str) -> dict[str, Any]:
        """This channel as the autopilot's channel table reads it (`bridge.maps.mapping`; the
        PWM band for one that reads pulses)."""
        out: dict[str, Any] = {"input": self.input, "min": self.min, "max": self.max}
        if named(autopilot).maps.reads_pwm:
            out.update((k, v) for k, v in (("pwm_min", self.pwm_min), ("pwm_max", self.pwm_max))
                       if v is not None)
        return out


@dataclass(frozen=True)
class SignalMap:
    """One craft's explicit signal map (fields not given: the stepper's own manta names)."""

    craft: str = "craft"
    accel: Field | None = None
    gyro: Field | None = None
    mag: Field | None = None
    gps_position: Field | None = None
    gps_velocity: Field | None = None
    altitude: Field | None = None
    airspeed: Field | None = None
    position: Field | None = None
    velocity: Field | None = None
    attitude: Field | None = None
    angular_velocity: Field | None = None
    actuators: Mapping[int, Actuation] = field(default_factory=dict)
    guessed: bool = False       # made by bridge.maps.guess from spellings, not written by a person

    def fields(self) -> dict[str, Field]:
        return {k: getattr(self, k) for k in FIELDS if getattr(self, k) is not None}

    def overrides(self, autopilot: Autopilot | str) -> dict[str, Any]:
        """What `bridge.maps.mapping.infer_mapping` is to be told (the actuator table)."""
        if not self.actuators:
            return {}
        return {"actuators": {i: a.override(autopilot) for i, a in self.actuators.items()}}


# -- units ---------------------------------------------------------------------------------------
@lru_cache(maxsize=1)
def _units():
    import pint
    return pint.UnitRegistry()


# pint reads "g" as the gram; in an acceleration it is the standard gravity, as in datasheets
_GRAVITY_ALIASES = {"g": "g0", "mg": "mg0", "G": "g0"}


def unit_factor(unit: str, si: str) -> float:
    """The factor taking a value in `unit` to manta's `si` unit; ValueError on an unknown unit
    or a dimension mismatch ("deg/s" for an acceleration)."""
    import pint
    ureg = _units()
    if si == "m/s^2":
        unit = _GRAVITY_ALIASES.get(unit.strip(), unit)
    try:
        q = ureg.Quantity(1.0, unit)
    except (pint.UndefinedUnitError, pint.errors.DefinitionSyntaxError, ValueError,
            AttributeError, TypeError) as e:
        raise ValueError(f"unknown unit {unit!r} ({e})") from None
    if si == "T" and q.dimensionality == ureg.Quantity(1.0, "gauss").dimensionality:
        return float(q.to("gauss").magnitude) * 1e-4     # 1 G = 1e-4 T, as datasheets have it
    try:
        return float(q.to(si).magnitude)
    except pint.DimensionalityError:
        raise ValueError(f"unit {unit!r} ({q.dimensionality}) does not measure "
                         f"{_dimension(si)} (like {si!r})") from None


def _is_pressure(unit: str) -> bool:
    try:
        unit_factor(unit, "Pa")
    except ValueError:
        return False
    return True


def _dimension(si: str) -> str:
    return {"m/s^2": "acceleration", "rad/s": "angular rate", "T": "magnetic field",
            "m": "length", "m/s": "speed", "rad": "angle"}.get(si, si)


# -- frames and attitude forms -------------------------------------------------------------------
_WORLD_TO_ENU = {"ENU": (1.0, 0.0, 0.0, 0.0), "NED": (0.0, _S, _S, 0.0)}      # q_ENU_W
_FLU_TO_BODY = {"FLU": (1.0, 0.0, 0.0, 0.0), "FRD": (0.0, 1.0, 0.0, 0.0)}     # q_B_FLU


def _euler_zyx(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _from_matrix(m) -> tuple[float, ...]:
    """The unit quaternion of a row-major rotation matrix (Shepperd's method)."""
    r = [[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]
    tr = r[0][0] + r[1][1] + r[2][2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        return (0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s,
                (r[1][0] - r[0][1]) / s)
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + r[i][i] - r[j][j] - r[k][k])
    q = [0.0] * 4
    q[0] = (r[k][j] - r[j][k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (r[j][i] + r[i][j]) / s
    q[1 + k] = (r[k][i] + r[i][k]) / s
    return tuple(q)


#: attitude form -> (number of values, values -> w x y z quaternion in the map's frames)
FORMS: dict[str, tuple[int, Callable[[Sequence[float]], tuple[float, ...]]]] = {
    "quaternion_wxyz": (4, lambda v: (v[0], v[1], v[2], v[3])),
    "quaternion_xyzw": (4, lambda v: (v[3], v[0], v[1], v[2])),
    "euler_zyx_deg": (3, lambda v: _euler_zyx(*(math.radians(a) for a in v))),
    "euler_zyx_rad": (3, lambda v: _euler_zyx(v[0], v[1], v[2])),
    "dcm_rowmajor": (9, _from_matrix),
}


def attitude_converter(form: str, *, world: str, body: str, direction: str
                       ) -> Callable[[Sequence[float]], list[float]]:
    """values -> manta's attitude (w x y z, FLU -> ENU): q_ENU_FLU = q_ENU_W q_WB q_B_FLU."""
    _, to_quat = FORMS[form]
    q_enu_w, q_b_flu = _WORLD_TO_ENU[world], _FLU_TO_BODY[body]
    inverse = direction == "world_to_body"
    plain = world == "ENU" and body == "FLU"

    def convert_attitude(v: Sequence[float]) -> list[float]:
        w, x, y, z = to_quat(v)
        q = (w, -x, -y, -z) if inverse else (w, x, y, z)
        if plain:
            return list(q)
        return list(convert.quat_mul(convert.quat_mul(q_enu_w, q), q_b_flu))

    return convert_attitude


# -- compiling a map against a stepper's signals -------------------------------------------------
@dataclass(frozen=True)
class Derived:
    """One manta-named signal computed from the stepper's own: `compute(values)`."""

    signal: Signal
    reads: tuple[str, ...]                          # the stepper signals it needs
    compute: Callable[[Mapping[str, Sequence[float]]], list[float]]
    note: str                                       # where it comes from, for the printout


def _component(name: str) -> tuple[str, int] | None:
    if name.endswith("]") and "[" in name:
        base, _, index = name[:-1].rpartition("[")
        if index.isdigit() and int(index) >= 1:
            return base, int(index) - 1
    return None


class _Compiler:
    """Resolves one SignalMap against `signals`, collecting every problem."""

    def __init__(self, smap: SignalMap, signals: Mapping[str, Signal], home: convert.Home,
                 problems: list[str]) -> None:
        self.smap, self.signals, self.home, self.problems = smap, signals, home, problems
        self.who = f"craft {smap.craft!r}"

    def problem(self, key: str, text: str) -> None:
        self.problems.append(f"{self.who}, {key}: {text}")

    def readers(self, key: str, source: Any, size: int) -> list[tuple[str, int]] | None:
        """(signal, component) per value of the field, or None after reporting why not."""
        if isinstance(source, str):
            s = self.signals.get(source)
            if s is None and size == 1:         # a scalar field from one component, "h[2]"
                one = self._scalar(key, source)
                return None if one is None else [one]
            if s is None:
                self._unknown(key, source)
                return None
            if s.role is Role.INPUT or s.size != size:
                self.problem(key, f"{source!r} is {_what(s)}; this field needs {size} values "
                                  f"(a readable signal of size {size}, or a list of {size} names)")
                return None
            return [(source, i) for i in range(size)]
        names = list(source) if isinstance(source, (list, tuple)) else None
        if names is None or not all(isinstance(n, str) for n in names):
            self.problem(key, f"source {source!r} must be a signal name or a list of names")
            return None
        if len(names) != size:
            self.problem(key, f"source has {len(names)} names, this field needs {size}")
            return None
        out = [self._scalar(key, n) for n in names]
        return None if any(r is None for r in out) else out   # type: ignore[return-value]

    def _scalar(self, key: str, name: str) -> tuple[str, int] | None:
        s = self.signals.get(name)
        if s is not None and s.role is not Role.INPUT and s.size == 1:
            return name, 0
        comp = _component(name)
        if s is None and comp is not None and comp[0] in self.signals:
            base = self.signals[comp[0]]
            if base.role is not Role.INPUT and comp[1] < base.size:
                return comp
        if s is None:
            self._unknown(key, name)
        else:
            self.problem(key, f"{name!r} is {_what(s)}; a list names readable scalars")
        return None

    def _unknown(self, key: str, name: str) -> None:
        readable = [n for n, s in self.signals.items() if s.role is not Role.INPUT]
        close = difflib.get_close_matches(name, readable, n=3, cutoff=0.5)
        self.problem(key, f"no variable {name!r}" + (f"; closest: {close}" if close else
                                                     f"; readable: {readable[:12]}"))

    def factor(self, key: str, unit: str | None, si: str) -> float | None:
        if unit is None:
            return 1.0
        try:
            return unit_factor(unit, si)
        except ValueError as e:
            self.problem(key, str(e))
            return None

    def frame(self, key: str, frame: str | None, allowed: Sequence[str]) -> str | None:
        chosen = allowed[0] if frame is None else frame
        if chosen not in allowed:
            self.problem(key, f"frame {frame!r} is not one of {list(allowed)}")
            return None
        return chosen

    def derive(self, key: str, f: Field) -> Derived | None:
        kind = FIELDS[key]
        name = f"{self.smap.craft}.{kind.target}"
        build = {"body": self._vector, "world": self._vector, "scalar": self._scalar_field,
                 "attitude": self._attitude}[kind.space]
        made = build(key, kind, f)
        if made is None:
            return None
        readers, compute, note = made
        reads = tuple(dict.fromkeys(r for r, _ in readers))
        signal = Signal(name, kind.size, kind.role, unit=kind.si or None)
        return Derived(signal, reads, compute, note)

    def _vector(self, key: str, kind: FieldKind, f: Field):
        geodetic = key == "gps_position" and f.frame == "WGS84"
        if geodetic:
            return self._geodetic(key, f)
        if f.form is not None:
            self.problem(key, f"form {f.form!r} is for the attitude only")
        allowed = BODY_FRAMES if kind.space == "body" else WORLD_FRAMES
        frame = self.frame(key, f.frame, allowed)
        factor = self.factor(key, f.unit, kind.si)
        readers = self.readers(key, f.source, 3)
        if frame is None or factor is None or readers is None:
            return None
        compute = _vector_reader(readers, factor, frame)
        target = allowed[0]
        note = (f"{_names(f.source)} ({frame}, {f.unit or kind.si}"
                f"{'' if frame == target and factor == 1.0 else f' -> {target}, {kind.si}'})")
        return readers, compute, note

    def _geodetic(self, key: str, f: Field):
        angle = self.factor(key, f.unit or "deg", "rad")
        alt = self.factor(key, f.alt_unit, "m")
        readers = self.readers(key, f.source, 3)
        if angle is None or alt is None or readers is None:
            return None
        plane = convert.TangentPlane(self.home)
        to_deg = math.degrees(angle)
        (n0, i0), (n1, i1), (n2, i2) = readers

        def enu(values):
            return list(plane.to_enu(values[n0][i0] * to_deg, values[n1][i1] * to_deg,
                                     values[n2][i2] * alt))

        return readers, enu, (f"{_names(f.source)} (WGS-84 lat, lon {f.unit or 'deg'}, alt "
                              f"{f.alt_unit} MSL -> ENU m at home {self.home.lat:g}, "
                              f"{self.home.lon:g}, {self.home.alt:g})")

    def _scalar_field(self, key: str, kind: FieldKind, f: Field):
        if key == "airspeed" and f.frame is not None:
            self.problem(key, f"a true airspeed has no frame; drop frame = {f.frame!r}")
        if key == "altitude" and f.unit is not None and _is_pressure(f.unit):
            return self._static_pressure(key, f)
        frame = self.frame(key, f.frame if key == "altitude" else None,
                           ("up", "MSL") if key == "altitude" else ("scalar",))
        factor = self.factor(key, f.unit, kind.si)
        readers = self.readers(key, f.source, 1)
        if frame is None or factor is None or readers is None:
            return None
        (n, i), = readers
        datum = self.home.alt if frame == "MSL" else 0.0

        def scalar(values):
            return [values[n][i] * factor - datum]

        extra = " MSL -> m above the origin" if frame == "MSL" else ""
        return readers, scalar, f"{_names(f.source)} ({f.unit or kind.si}{extra})"

    def _static_pressure(self, key: str, f: Field):
        """A barometer's static pressure as the ISA pressure altitude above the origin (the
        codec turns it back into the same pressure, plus its noise)."""
        if f.frame is not None:
            self.problem(key, f"a static pressure has no frame; drop frame = {f.frame!r}")
        assert f.unit is not None       # only a pressure unit routes a field here
        factor = unit_factor(f.unit, "Pa")
        readers = self.readers(key, f.source, 1)
        if readers is None:
            return None
        (n, i), = readers
        datum = self.home.alt

        def altitude(values):
            return [convert.isa_altitude(values[n][i] * factor) - datum]

        return readers, altitude, (f"{_names(f.source)} (static pressure, {f.unit} -> ISA "
                                   "pressure altitude above the origin, m)")

    def _attitude(self, key: str, kind: FieldKind, f: Field):
        form = f.form or "quaternion_wxyz"
        if form not in FORMS:
            self.problem(key, f"form {form!r} is not one of {list(FORMS)}")
            return None
        if f.unit is not None:
            self.problem(key, f"an attitude has no unit (the form {form!r} says it); drop "
                              f"unit = {f.unit!r}")
        if f.direction not in DIRECTIONS:
            self.problem(key, f"direction {f.direction!r} is not one of {list(DIRECTIONS)}")
            return None
        world = self.frame(key, f.frame, WORLD_FRAMES)
        body = self.frame(key, f.body or ("FRD" if world == "NED" else "FLU"), BODY_FRAMES)
        readers = self.readers(key, f.source, FORMS[form][0])
        if world is None or body is None or readers is None:
            return None
        turn = attitude_converter(form, world=world, body=body, direction=f.direction)
        read = _vector_reader(readers, 1.0)
        return readers, lambda values: turn(read(values)), (
            f"{_names(f.source)} ({form}, {body} {'->' if f.direction == 'body_to_world' else '<-'}"
            f" {world} -> w x y z FLU -> ENU)")


def _vector_reader(readers, factor: float, turn: str | None = None):
    """values -> the field's components times `factor`, in manta's frame: `turn` "NED" or
    "FRD" is a signed permutation folded into the per-component factors (one multiplication a
    component: this runs every step)."""
    same: tuple[tuple[int, ...], tuple[float, ...]] = (tuple(range(len(readers))),
                                                      (1.0,) * len(readers))
    perm, signs = _TURNS[turn] if turn is not None and turn in _TURNS else same
    picked = [readers[p] for p in perm]
    scales = [factor * sign for sign in signs]
    names = {n for n, _ in picked}
    if len(names) == 1 and len(picked) == 3:
        (name,), (i0, i1, i2) = names, [i for _, i in picked]
        k0, k1, k2 = scales
        if scales == [1.0, 1.0, 1.0] and (i0, i1, i2) == (0, 1, 2):
            return lambda v: list(v[name])

        def read3(v):
            x = v[name]
            return [x[i0] * k0, x[i1] * k1, x[i2] * k2]
        return read3
    pairs = tuple((n, i, k) for (n, i), k in zip(picked, scales))
    return lambda v: [v[n][i] * k for n, i, k in pairs]


#: world NED -> ENU and body FRD -> FLU as (which component, its sign) per manta component
_TURNS: dict[str, tuple[tuple[int, ...], tuple[float, ...]]] = {
    "NED": ((1, 0, 2), (1.0, 1.0, -1.0)), "FRD": ((0, 1, 2), (1.0, -1.0, -1.0))}


def _names(source: Any) -> str:
    return source if isinstance(source, str) else ", ".join(source)


def _what(s: Signal) -> str:
    return f"a{'n' if s.role is Role.INPUT else ''} {s.role.value} of size {s.size}"


def compile_map(smap: SignalMap, signals: Mapping[str, Signal], *,
                home: convert.Home = convert.Home(), autopilot: Autopilot | str = "px4"
                ) -> tuple[list[Derived], dict[str, tuple[float, float]]]:
    """The derived signals and input transforms {input: (scale, offset)} of one map for
    `autopilot` (its object, or its name); every problem is raised together in a
    SignalMapError."""
    autopilot = named(autopilot)
    problems: list[str] = []
    c = _Compiler(smap, signals, home, problems)
    derived = [d for key, f in smap.fields().items() if (d := c.derive(key, f)) is not None]
    transforms = {}
    for index, act in smap.actuators.items():
        s = signals.get(act.input)
        if s is None or s.role is not Role.INPUT or s.size != 1:
            inputs = [n for n, x in signals.items() if x.role is Role.INPUT]
            close = difflib.get_close_matches(act.input, inputs, n=3, cutoff=0.5)
            problems.append(f"craft {smap.craft!r}, actuators[{index}]: {act.input!r} is "
                            + ("absent" if s is None else _what(s)) + "; it must be an input of "
                            f"size 1" + (f"; closest: {close}" if close else f"; inputs: {inputs}"))
            continue
        if not (math.isfinite(act.min) and math.isfinite(act.max) and act.min != act.max):
            problems.append(f"craft {smap.craft!r}, actuators[{index}]: min {act.min} and max "
                            f"{act.max} must be finite and differ")
            continue
        scale, offset = act.affine(autopilot)
        if (scale, offset) != (1.0, 0.0):
            transforms[act.input] = (scale, offset)
    if problems:
        raise SignalMapError(problems)
    return derived, transforms


# -- the view ------------------------------------------------------------------------------------
class SignalView:
    """A Stepper showing `inner`'s signals plus, per map, its fields as manta-named signals in
    manta's conventions; inputs pass through, transformed where an Actuation says so."""

    def __init__(self, inner: Any, maps: Sequence[SignalMap], *,
                 home: convert.Home = convert.Home(), autopilot: Autopilot | str = "px4"
                 ) -> None:
        self.inner, self.autopilot = inner, named(autopilot)
        self.maps = list(maps)
        problems: list[str] = []
        self._derived: dict[str, Derived] = {}
        self._transforms: dict[str, tuple[float, float]] = {}
        for m in self.maps:
            try:
                derived, transforms = compile_map(m, inner.signals, home=home,
                                                  autopilot=autopilot)
            except SignalMapError as e:
                problems += e.problems
                continue
            self._derived.update((d.signal.name, d) for d in derived)
            self._transforms.update(transforms)
        if problems:
            raise SignalMapError(problems)
        self.dt_us = inner.dt_us
        self.signals = {**inner.signals, **{n: d.signal for n, d in self._derived.items()}}
        self._passthrough: list[str] | None = None
        self._set_plan(tuple(self._derived.values()))

    def _set_plan(self, plan: tuple[Derived, ...]) -> None:
        self._plan = plan
        self._plan_by_name = {d.signal.name: d for d in plan}
        shown = self._passthrough if self._passthrough is not None else [
            n for n, s in self.inner.signals.items() if s.role is not Role.INPUT]
        self._names = tuple(dict.fromkeys([*shown, *self._plan_by_name]))

    @property
    def n(self) -> int:
        return self.inner.n

    def select(self, names: Iterable[str]) -> None:
        """Narrow `values()` to `names` (derived ones read their sources)."""
        names = list(dict.fromkeys(names))
        unknown = [n for n in names if n not in self.signals]
        if unknown:
            raise KeyError(f"SignalView: no signals {unknown}")
        self._passthrough = [n for n in names if n not in self._derived]
        self._set_plan(tuple(self._derived[n] for n in names if n in self._derived))
        self.inner.select(list(dict.fromkeys([*self._passthrough,
                                              *(r for d in self._plan for r in d.reads)])))

    def reset(self) -> None:
        self.inner.reset()

    def step(self, inputs: Mapping[str, float]) -> None:
        t = self._transforms
        if t:
            inputs = {k: (t[k][1] + t[k][0] * v if k in t else v) for k, v in inputs.items()}
        self.inner.step(inputs)

    def values(self) -> Mapping[str, Sequence[float]]:
        """The inner values plus the derived ones, each converted when first read (a codec
        reads the GPS at 10 Hz: its geodesy is not paid at every tick)."""
        raw = self.inner.values()
        if self._passthrough is not None:
            raw = {n: raw[n] for n in self._passthrough if n in raw} | \
                {r: raw[r] for d in self._plan for r in d.reads}
        return _Converted(raw, self._plan_by_name, self._names)

    def overrides(self) -> dict[str, dict[str, Any]]:
        """Per craft, what `bridge.maps.mapping.infer_mappings` is to be told (the actuator
        tables)."""
        return {m.craft: m.overrides(self.autopilot) for m in self.maps}

    def describe(self) -> list[str]:
        lines = []
        for m in self.maps:
            lines.append(f"signal map for craft {m.craft!r}" + (
                " (GUESSED from the names: check each frame and unit, or draft a map to edit "
                "with --write-map):" if m.guessed else ":"))
            lines += [f"  {d.signal.name:<26} <- {d.note}" for d in self._derived.values()
                      if d.signal.name.startswith(m.craft + ".")]
            for i, a in sorted(m.actuators.items()):
                if a.input in self._transforms:
                    scale, offset = self._transforms[a.input]
                    lines.append(f"  actuator {i}: {a.input} = {offset:g} + {scale:g} * u")
        return lines

    def close(self) -> None:
        close = getattr(self.inner, "close", None)
        if close is not None:
            close()


# -- from a map file's tables ------------------------------------------------------------------
_FIELD_KEYS = {f.name for f in dc_fields(Field)}
_ACTUATION_KEYS = {f.name for f in dc_fields(Actuation)}


def signal_map_from_tables(craft: str, signals: Mapping[str, Any] | None,
                           actuators: Mapping[Any, Any] | None, *, where: str) -> SignalMap:
    """A SignalMap from a map file's `[signals]` and `[actuators]` tables of one craft; every
    problem (unknown field or key, wrong type) is raised together in a SignalMapError."""
    problems: list[str] = []
    made: dict[str, Any] = {}
    for key, table in dict(signals or {}).items():
        if key not in FIELDS:
            close = difflib.get_close_matches(key, list(FIELDS), n=2)
            problems.append(f"{where}: unknown field {key!r}" + (f"; did you mean {close}?" if close
                            else f"; fields: {list(FIELDS)}"))
            continue
        if isinstance(table, (str, list)):
            table = {"source": table}
        if not isinstance(table, Mapping) or "source" not in table:
            problems.append(f"{where}: signals.{key} must be a table with a source (a name or a "
                            f"list of names), got {table!r}")
            continue
        unknown = set(table) - _FIELD_KEYS
        if unknown:
            problems.append(f"{where}: signals.{key}: unknown keys {sorted(unknown)}; known: "
                            f"{sorted(_FIELD_KEYS)}")
            continue
        made[key] = Field(**table)
    acts: dict[int, Actuation] = {}
    for index, target in dict(actuators or {}).items():
        act = _actuation(index, target, where, problems)
        if act is not None:
            acts[act[0]] = act[1]
    if problems:
        raise SignalMapError(problems)
    return SignalMap(craft=craft, actuators=acts, **made)


TRANSFORM_KEYS = ("scale", "offset")


def _actuation(index: Any, target: Any, where: str, problems: list[str]
               ) -> tuple[int, Actuation] | None:
    """The channel's Actuation where it has a transform (scale, offset, or a PWM band); other
    channel forms (a name, a list of tables, an autopilot's own keys) are the autopilot's
    channel table's to check."""
    if not isinstance(target, Mapping) or "input" not in target or not (
            set(target) & {"scale", "offset", "pwm_min", "pwm_max"}):
        return None
    try:
        i = int(index)
    except (TypeError, ValueError):
        problems.append(f"{where}: actuator index {index!r} is not an integer")
        return None
    try:
        numbers = {k: float(v) for k, v in target.items() if k in _ACTUATION_KEYS - {"input"}}
    except (TypeError, ValueError) as e:
        problems.append(f"{where}: actuators.{i}: min, max, scale, offset, pwm_min, pwm_max "
                        f"must be numbers ({e})")
        return None
    return i, Actuation(str(target["input"]), **numbers)


class _Converted(Mapping):
    """One tick's values: the inner stepper's as they are, the derived ones computed on first
    read from that same tick's inner values."""

    __slots__ = ("_raw", "_plan", "_names", "_done")

    def __init__(self, raw: Mapping[str, Sequence[float]], plan: Mapping[str, Derived],
                 names: tuple[str, ...]) -> None:
        self._raw, self._plan, self._names = raw, plan, names
        self._done: dict[str, list[float]] = {}

    def __getitem__(self, name: str) -> Sequence[float]:
        d = self._plan.get(name)
        if d is None:
            return self._raw[name]
        value = self._done.get(name)
        if value is None:
            value = self._done[name] = d.compute(self._raw)
        return value

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)
