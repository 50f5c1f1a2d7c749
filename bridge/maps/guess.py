"""Inference that tries harder: a `SignalMap` guessed from a foreign model's own spellings.

Used when a stepper has no manta-named craft (no `<craft>.attitude`). Each field is looked up
by common spellings of its last name component (`acc`, `accel`, `a`; `gyro`, `omega`, `w`;
`mag`, `B`; ...), as one vector of the right size (an FMU's `a[1..3]`) or as three scalars
(`acc_x`, `acc_y`, `acc_z`); a frame tag in the name (`_ned`, `_frd`) sets the frame (and one
NED-tagged vector makes NED/FRD the default of the untagged ones), the unit the model declares
sets the unit. What it finds is printed, and `map_template()` writes it as a
map file to edit (`manta sitl x.fmu --write-map`).
"""
from __future__ import annotations

import difflib
import re
from typing import Mapping, Sequence

from ..steppers.base import Role, Signal
from .signals import FIELDS, Actuation, Field, SignalMap, unit_factor

SPELLINGS: dict[str, tuple[str, ...]] = {
    "accel": ("accel", "acc", "a", "acceleration", "accelerometer", "specific_force", "f"),
    "gyro": ("gyro", "gyroscope", "omega", "w", "rates", "pqr", "angular_rate"),
    "mag": ("mag", "b", "magnetometer", "magnetic_field", "b_field"),
    "gps_position": ("gps", "gps_position", "gps_pos", "gnss", "fix"),
    "gps_velocity": ("gps_velocity", "gps_vel"),
    "altitude": ("altitude", "alt", "baro", "h"),
    "airspeed": ("airspeed", "tas", "v_air"),
    "position": ("position", "pos", "p", "r"),
    "velocity": ("velocity", "vel", "v"),
    "angular_velocity": ("angular_velocity", "omega", "w", "rates", "pqr", "gyro"),
}
ATTITUDE: dict[int, tuple[tuple[str, ...], str]] = {
    4: (("attitude", "q", "quat", "quaternion", "att"), "quaternion_wxyz"),
    3: (("euler", "rpy", "eul", "attitude", "angles", "att"), "euler_zyx_rad"),
    9: (("dcm", "r", "rotation", "c_bn", "attitude"), "dcm_rowmajor"),
}
_SENSORISH = re.compile(r"imu|sens|meas|gyro|acc|mag")
_SENSORS = ("accel", "gyro", "mag")
_TAGS = {"ned": "NED", "frd": "FRD", "enu": "ENU", "flu": "FLU"}
_STRIP = re.compile(r"[_.]?(ned|frd|enu|flu|b|body|w|world|meas|m)$"
                    r"|_(nt|ut|mg|gauss|deg|rad|dps|rps|ft|mps|ms2|si)$")
_AXES = (("_x", "_y", "_z"), ("x", "y", "z"), ("1", "2", "3"), ("_1", "_2", "_3"),
         ("_n", "_e", "_d"), ("_e", "_n", "_u"))


def _stem(name: str) -> str:
    """The spelling of a name's last component without frame and unit tags (`gyro_frd_dps`
    -> `gyro`)."""
    last = stem = name.rsplit(".", 1)[-1].lower()
    while True:
        stripped = _STRIP.sub("", stem)
        if stripped == stem or not stripped:
            return stem or last
        stem = stripped


def _tag(names: Sequence[str]) -> str | None:
    for n in names:
        for token in re.split(r"[^a-z]+", n.lower()):
            if token in _TAGS:
                return _TAGS[token]
    return None


class _Catalogue:
    def __init__(self, signals: Mapping[str, Signal]) -> None:
        self.signals = signals
        self.readable = {n: s for n, s in signals.items() if s.role is not Role.INPUT}
        self.used: set[str] = set()

    def vector(self, spellings: Sequence[str], size: int, *, sensor: bool = False
               ) -> str | list[str] | None:
        """The first readable vector (or scalar triple) spelt like one of `spellings`; for a
        sensor, one under a sensor's name (`imu.w`, `gyro_meas`) before any other."""
        if sensor:
            full = self.readable
            self.readable = {n: s for n, s in full.items() if _SENSORISH.search(n.lower())}
            try:
                found = self.vector(spellings, size)
            finally:
                self.readable = full
            if found is not None:
                return found
        for spelling in spellings:
            for n, s in self.readable.items():
                if s.size == size and _stem(n) == spelling and n not in self.used:
                    return n
            if size == 3:
                triple = self._triple(spelling)
                if triple:
                    return triple
            if size == 1:
                for n, s in self.readable.items():
                    if s.size == 1 and _stem(n) == spelling:
                        return n
        return None

    def _triple(self, spelling: str) -> list[str] | None:
        scalars = {n.rsplit(".", 1)[-1].lower(): n for n, s in self.readable.items()
                   if s.size == 1}
        for axes in _AXES:
            for base in {k[: -len(axes[0])] for k in scalars if k.endswith(axes[0])}:
                if _stem(base) != spelling and base.rstrip("_") != spelling:
                    continue
                names = [scalars.get(base + a) for a in axes]
                if all(names):
                    return names          # type: ignore[return-value]
        return None

    def unit(self, source, si: str) -> str | None:
        """The unit the model declares for `source`, where it converts to `si`."""
        first = source if isinstance(source, str) else source[0]
        unit = self.readable[first].unit if first in self.readable else None
        if unit is None:
            return None
        try:
            unit_factor(unit, si)
        except ValueError:
            return None
        return unit


def guess_signal_map(signals: Mapping[str, Signal]) -> tuple[SignalMap, list[str]]:
    """(the guessed map, what was not found) for a stepper without manta-named crafts."""
    cat = _Catalogue(signals)
    found: dict[str, tuple] = {}
    missing: list[str] = []
    for key, spellings in SPELLINGS.items():
        source = cat.vector(spellings, FIELDS[key].size, sensor=key in _SENSORS)
        if source is None:
            missing.append(key)
            continue
        found[key] = (source, _tag([source] if isinstance(source, str) else source))
    # one tagged NED vector makes NED/FRD the model's convention for the untagged ones
    ned = any(tag in ("NED", "FRD") for _, tag in found.values())
    made: dict[str, Field] = {}
    for key, (source, tag) in found.items():
        kind = FIELDS[key]
        frame = None if kind.space == "scalar" else tag or (
            ("FRD" if kind.space == "body" else "NED") if ned else None)
        made[key] = Field(source, frame=frame, unit=cat.unit(source, kind.si))
    if "gps_position" not in made and (geo := _geodetic(cat)) is not None:
        made["gps_position"] = geo
        missing.remove("gps_position")
    attitude = _guess_attitude(cat, ned)
    if attitude is None:
        missing.append("attitude")
    else:
        made["attitude"] = attitude
    craft = _craft_name([n for f in made.values() for n in
                         ([f.source] if isinstance(f.source, str) else f.source)])
    acts = {i: Actuation(n) for i, n in enumerate(_inputs(signals))}
    return SignalMap(craft=craft, actuators=acts, guessed=True, **made), missing


def _guess_attitude(cat: _Catalogue, ned: bool) -> Field | None:
    for size, (spellings, form) in ATTITUDE.items():
        source = cat.vector(spellings, size)
        if source is None:
            continue
        names = [source] if isinstance(source, str) else source
        world = _tag(names) or ("NED" if ned else "ENU")
        body = "FRD" if world == "NED" else "FLU"
        if size == 3 and cat.unit(source, "rad") not in (None, "rad", "radian"):
            form = "euler_zyx_deg"
        return Field(source, frame=world, body=body, form=form)
    return None


def _geodetic(cat: _Catalogue) -> Field | None:
    """lat, lon and alt (or height, h) scalars: a WGS-84 fix."""
    scalars = {n.rsplit(".", 1)[-1].lower(): n for n, s in cat.readable.items() if s.size == 1}
    lat, lon = scalars.get("lat") or scalars.get("latitude"), \
        scalars.get("lon") or scalars.get("longitude")
    alt = next((scalars[k] for k in ("alt", "altitude", "height", "h") if k in scalars), None)
    if not (lat and lon and alt):
        return None
    angle = cat.unit(lat, "rad") or "deg"
    return Field([lat, lon, alt], frame="WGS84", unit=angle, alt_unit=cat.unit(alt, "m") or "m")


def _craft_name(names: list[str]) -> str:
    heads = {n.split(".")[0] for n in names if "." in n}
    return heads.pop() if len(heads) == 1 and all("." in n for n in names) else "craft"


def _inputs(signals: Mapping[str, Signal]) -> list[str]:
    """The model's scalar inputs in declaration order (an FMU vector input by component)."""
    return [n for n, s in signals.items() if s.role is Role.INPUT and s.size == 1]


def closest(signals: Mapping[str, Signal], key: str) -> list[str]:
    """The readable signals nearest to a field's spellings (for messages and the template)."""
    readable = [n for n, s in signals.items() if s.role is not Role.INPUT]
    stems = {_stem(n): n for n in readable}
    spellings = SPELLINGS.get(key) or ATTITUDE[4][0] + ATTITUDE[3][0]
    out: list[str] = []
    for spelling in spellings:
        for stem in difflib.get_close_matches(spelling, list(stems), n=3, cutoff=0.6):
            if stems[stem] not in out:
                out.append(stems[stem])
    return out[:3]


def map_template(signals: Mapping[str, Signal], smap: SignalMap, *, model: str) -> str:
    """A map file to edit: the guessed fields filled in, the others commented out with the
    closest outputs, every output and input listed."""
    found = smap.fields()
    lines = [f"# Signal map for {model}: check every line, then `manta sitl {model} --map <this>`.",
             "# Frames: world ENU | NED (gps_position also WGS84), body FLU | FRD. Units: any pint",
             "# unit of the field's dimension. See `manta docs sitl`, 'Signal maps'.",
             f'craft = "{smap.craft}"', "", "[signals]"]
    for key, kind in FIELDS.items():
        if key in found:
            lines.append(f"{key} = {_toml_field(found[key])}")
            continue
        near = closest(signals, key)
        hint = f"closest outputs: {near}" if near else "no output looks like it"
        example = {"attitude": '{ source = "?", form = "quaternion_wxyz", frame = "ENU" }'}.get(
            key, f'{{ source = "?", unit = "{kind.si}"' +
            (f', frame = "{"FLU" if kind.space == "body" else "ENU"}"'
             if kind.space in ("body", "world") else "") + " }")
        lines.append(f"# {key} = {example}    # {hint}")
    lines += ["", "[actuators]   # autopilot channel -> input = offset + scale * u"]
    lines += [f'{i} = {{ input = "{a.input}", min = 0.0, max = 1.0, scale = 1.0, offset = 0.0 }}'
              for i, a in sorted(smap.actuators.items())]
    outputs = [f"{n}[{s.size}]" if s.size > 1 else n for n, s in signals.items()
               if s.role is not Role.INPUT]
    lines += ["", f"# outputs: {', '.join(outputs)}",
              f"# inputs: {', '.join(_inputs(signals))}"]
    return "\n".join(lines) + "\n"


def _toml_field(f: Field) -> str:
    src = f'"{f.source}"' if isinstance(f.source, str) else \
        "[" + ", ".join(f'"{n}"' for n in f.source) + "]"
    parts = [f"source = {src}"]
    attitude = f.form is not None
    parts += [f'{k} = "{v}"' for k, v in (
        ("frame", f.frame), ("unit", f.unit), ("form", f.form), ("body", f.body),
        ("direction", f.direction if attitude else None),
        ("alt_unit", f.alt_unit if f.frame == "WGS84" else None)) if v]
    return "{ " + ", ".join(parts) + " }"
