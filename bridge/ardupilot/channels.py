"""ArduPilot's servo channels -> stepper inputs: which PWM channel drives which input, and how.

The craft's sensors and truth come from the shared mapping (`bridge.maps.mapping`): the IMU for
`imu.gyro` / `imu.accel_body`, the rigid state for position, velocity and attitude. ArduPilot
simulates its own GPS, compass and barometer from that truth, so no magnetometer or position
sensor is needed. What differs from PX4 is the actuator side: a PWM pulse per channel.

Default: every thruster input `<craft>.<part>.throttle`, in declaration order, on channels
0, 1, 2, ... (SERVO1, SERVO2, ...), 1000-2000 us -> 0..1. ArduCopter's quad-X motor order is
PX4's none_iris order, so a quadrotor declared in PX4 motor order flies as is. Override per
channel in the map file's `[actuators]` table (indices 0..31):

    0 = "quad.m1.throttle"
    1 = { input = "quad.m2.throttle", min = 0.0, max = 1.0, pwm_min = 1100, pwm_max = 1900 }

A channel may drive several inputs (a list of tables: one aileron channel, two ailerons), and
`min` above `max` reverses it (a surface whose deflection falls as the pulse rises);
`no_pulse` is the input while ArduPilot sends 0 us on the channel (default `min`: a motor off;
a surface's neutral is 0).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from ..maps.mapping import INFER, Actuator, CraftMapping, MappingError, crafts_of, infer_mappings
from ..steppers.base import Role, Signal

MAX_CHANNELS = 32


@dataclass(frozen=True)
class PwmChannel:
    """pwm[index] (us) -> input `name`: pwm_min..pwm_max maps linearly onto lo..hi."""

    index: int
    name: str
    lo: float = 0.0
    hi: float = 1.0
    pwm_min: float = 1000.0
    pwm_max: float = 2000.0
    no_pulse: float | None = None       # the input at 0 us (None: lo)

    @property
    def idle(self) -> float:
        """The input while ArduPilot sends no pulse (0 us) on the channel."""
        return self.lo if self.no_pulse is None else self.no_pulse

    def describe(self) -> str:
        return (f"  pwm[{self.index}] (SERVO{self.index + 1}) {self.pwm_min:g}-{self.pwm_max:g} us"
                f" -> {self.name} {self.lo:g}..{self.hi:g}")


@dataclass(frozen=True)
class ArduPilotMapping:
    """A craft's shared mapping (sensors, truth) and its servo channels."""

    craft: CraftMapping
    channels: tuple[PwmChannel, ...]

    def read_names(self) -> list[str]:
        """Every stepper signal this craft's codec reads."""
        return self.craft.read_names()

    def describe(self) -> list[str]:
        m, t = self.craft, self.craft.truth or {}
        lines = [f"craft {m.craft!r} (ArduPilot JSON):",
                 f"  imu.gyro / imu.accel_body <- {m.gyro}, {m.accel} (FLU -> FRD)",
                 f"  position / velocity       <- {t.get('position')}, {t.get('velocity')}"
                 " (ENU -> NED, from the start position)",
                 f"  quaternion                <- {t.get('attitude')} (FLU->ENU -> FRD->NED)"]
        return lines + [c.describe() for c in self.channels]


def infer_ardupilot_mappings(signals: Mapping[str, Signal],
                             overrides: Mapping[Any, Mapping[str, Any]] | None = None, *,
                             crafts: list[str] | None = None) -> list[ArduPilotMapping]:
    """One ArduPilotMapping per craft (`crafts`, default all), from the shared inference plus
    PWM channels; every problem of every craft is raised together in one MappingError."""
    own: dict[Any, dict[str, Any]] = {k: dict(v) for k, v in (overrides or {}).items()}
    crafts = crafts_of(signals) if crafts is None else list(crafts)
    if None in own and len(crafts) == 1:
        own[crafts[0]] = own.pop(None)
    given_channels = {c: ov.pop("actuators") for c, ov in own.items() if "actuators" in ov}
    for c in crafts:
        ov = own.setdefault(c, {})
        ov.setdefault("mag", None)      # ArduPilot simulates its own compass and GPS
        ov.setdefault("gps", None)
        if c in given_channels:
            ov["actuators"] = {}
    shared = infer_mappings(signals, crafts, overrides=own)
    out, problems = [], []
    for m in shared:
        if m.truth is None:
            problems.append(f"craft {m.craft!r}: ArduPilot's JSON backend needs the rigid state "
                            f"({m.craft}.position, .velocity, .attitude); expose it (FMU: as "
                            "local variables) or fly this model with PX4")
        given = given_channels.get(m.craft, INFER)
        chans = (tuple(PwmChannel(a.index, a.name, a.lo, a.hi) for a in m.actuators)
                 if given is INFER else _parse_channels(given, signals, m.craft, problems))
        if not chans and given is INFER:
            problems.append(f"craft {m.craft!r}: no servo channels; add thrusters or an "
                            "[actuators] table")
        acts = tuple(Actuator(c.index, c.name, c.lo, c.hi) for c in chans)
        out.append(ArduPilotMapping(replace(m, actuators=acts), chans))
    if problems:
        raise MappingError(problems)
    return out


def _parse_channels(given: Any, signals, craft: str, problems: list[str]
                    ) -> tuple[PwmChannel, ...]:
    out: list[PwmChannel] = []
    if not isinstance(given, Mapping):
        problems.append(f"craft {craft!r}: actuators must be a table of channel -> input, "
                        f"got {given!r}")
        return ()
    for index, target in given.items():
        for one in (target if isinstance(target, list) else [target]):
            ch = _channel(index, one, craft, problems)
            if ch is not None and _is_input(signals, ch, craft, problems):
                out.append(ch)
    return tuple(sorted(out, key=lambda c: c.index))


def _channel(index: Any, target: Any, craft: str, problems: list[str]) -> PwmChannel | None:
    who = f"craft {craft!r}: pwm[{index}]"
    try:
        i = int(index)
    except (TypeError, ValueError):
        problems.append(f"{who}: the channel {index!r} is not an integer; use 0..31")
        return None
    if not 0 <= i < MAX_CHANNELS:
        problems.append(f"{who}: channel {i} is outside ArduPilot's 0..31 (SERVO1..SERVO32)")
        return None
    if isinstance(target, str):
        return PwmChannel(i, target)
    if not isinstance(target, Mapping) or "input" not in target:
        problems.append(f"{who}: {target!r} must be an input name or {{input = name, min = lo, "
                        "max = hi, pwm_min = us, pwm_max = us}}")
        return None
    unknown = set(target) - {"input", "min", "max", "pwm_min", "pwm_max", "no_pulse"}
    if unknown:
        problems.append(f"{who}: unknown keys {sorted(unknown)}; known: input, min, max, "
                        "pwm_min, pwm_max, no_pulse")
        return None
    try:
        lo, hi = float(target.get("min", 0.0)), float(target.get("max", 1.0))
        p0, p1 = float(target.get("pwm_min", 1000)), float(target.get("pwm_max", 2000))
        idle = None if target.get("no_pulse") is None else float(target["no_pulse"])
    except (TypeError, ValueError) as e:
        problems.append(f"{who}: min/max/pwm_min/pwm_max/no_pulse must be numbers ({e})")
        return None
    bad = [f"min {lo} and max {hi} must differ (min above max reverses the channel)"] if not (
        math.isfinite(lo) and math.isfinite(hi) and lo != hi) else []
    if idle is not None and not math.isfinite(idle):
        bad.append(f"no_pulse {idle} must be finite")
    if not (0 < p0 < p1 < 65536):
        bad.append(f"pwm_min {p0:g} must be below pwm_max {p1:g}, both in 1..65535 us")
    if bad:
        problems.append(f"{who}: " + "; ".join(bad))
        return None
    return PwmChannel(i, str(target["input"]), lo, hi, p0, p1, idle)


def _is_input(signals, ch: PwmChannel, craft: str, problems: list[str]) -> bool:
    s = signals.get(ch.name)
    if s is not None and s.role is Role.INPUT and s.size == 1:
        return True
    close = difflib.get_close_matches(ch.name, list(signals), n=3)
    got = "absent" if s is None else f"a {s.role.value} of size {s.size}"
    problems.append(f"craft {craft!r}: pwm[{ch.index}] target {ch.name!r} must be an input of "
                    f"size 1, but it is {got}." + (f" Did you mean {close}?" if close else ""))
    return False
