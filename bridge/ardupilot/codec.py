"""manta signals <-> ArduPilot's JSON backend: units, frames and the PWM mapping, nothing else.

`encode(time_us, values)` is one reply, exactly as `SIM_JSON.cpp` reads it: the datagram is
"\\n" + one JSON object + "\\n" (ArduPilot turns every newline into a NUL and parses the text
between the last two, so a reply without the leading newline is dropped), with no space after a
colon (its older parser reads the value right after `"key":`):

    timestamp       s, the sim clock (to the microsecond; `encode_ns`: the nanosecond)
    imu.gyro        rad/s, body FRD            (the IMU's gyro, FLU -> FRD)
    imu.accel_body  m/s^2, body FRD            (the IMU's specific force: level at rest
                                                reads (0, 0, -9.81))
    position        m, NED from the craft's start position (ArduPilot's home)
    velocity        m/s, NED
    quaternion      w, x, y, z rotating body FRD into NED

`inputs(pwm)` maps a frame's PWM onto the craft's inputs, or rejects the whole frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

from ..core.link_base import Verdict
from ..maps import convert
from .channels import ArduPilotMapping


@dataclass(frozen=True)
class ArduPilotOptions:
    """How the bridge reads ArduPilot's frames.

    pwm_valid: a mapped channel's pulse outside this band (us) rejects the frame's command
      (ArduPilot's SERVOn_MIN/MAX range is 800..2200); 0 is "no pulse" (ArduPilot's idle output
      before its motors are set up, or with MOT_SAFE_DISARM): the channel's `no_pulse` input
      (default its pwm_min end: a motor off).
    peer_timeout_s: no datagram from the peer for this long (wall time) ends the session (UDP
      has no hang-up: this is how an ArduPilot that exited is noticed).
    """

    pwm_valid: tuple[float, float] = (800.0, 2200.0)
    peer_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        lo, hi = self.pwm_valid
        if not 0 <= lo < hi:
            raise ValueError(f"ArduPilotOptions: pwm_valid {self.pwm_valid!r} must be (lo, hi) "
                             "with 0 <= lo < hi us")
        if not self.peer_timeout_s > 0:
            raise ValueError(f"ArduPilotOptions: peer_timeout_s must be > 0, got "
                             f"{self.peer_timeout_s!r}")


# The timestamp exactly (whole microseconds), every other number to 9 significant digits: as
# exact as ArduPilot's float32 fields, 10 um at 1 km for its double position, and
# three times cheaper than repr() (formatting is most of the codec's cost per frame).
_REPLY = (b'\n{"timestamp":%d.%06d,"imu":{"gyro":[%.9g,%.9g,%.9g],"accel_body":[%.9g,%.9g,%.9g]},'
          b'"position":[%.9g,%.9g,%.9g],"velocity":[%.9g,%.9g,%.9g],'
          b'"quaternion":[%.9g,%.9g,%.9g,%.9g]}\n')
_REPLY_NS = _REPLY.replace(b"%d.%06d", b"%d.%09d", 1)     # the followed rate's exact clock


_verdict = Verdict._make      # tuple.__new__ directly, without the NamedTuple's Python __new__


class ArduPilotCodec:
    def __init__(self, mapping: ArduPilotMapping, *,
                 options: ArduPilotOptions = ArduPilotOptions()) -> None:
        self.mapping, self.options = mapping, options
        m = mapping.craft
        if m.truth is None:
            raise ValueError(f"ArduPilotCodec: craft {m.craft!r} has no truth states")
        self._gyro, self._accel = m.gyro, m.accel
        self._pos, self._vel = m.truth["position"], m.truth["velocity"]
        self._att = m.truth["attitude"]
        self._table = [(c.index, c.name, c.lo, c.pwm_min, (c.hi - c.lo) / (c.pwm_max - c.pwm_min),
                        c.pwm_max) for c in mapping.channels]
        self._idle = {c.name: c.idle for c in mapping.channels}
        self._last_index = max((c.index for c in mapping.channels), default=-1)
        self.home: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def set_home(self, values: Mapping[str, Sequence[float]]) -> None:
        """The craft's position now (world ENU) becomes the origin of `position`."""
        p = values[self._pos]
        self.home = (float(p[0]), float(p[1]), float(p[2]))

    # -- bridge -> ArduPilot --------------------------------------------------------------------
    def encode(self, time_us: int, values: Mapping[str, Sequence[float]]) -> bytes:
        """The reply at sim time `time_us` (whole microseconds)."""
        return self._reply(_REPLY, *divmod(time_us, 1_000_000), values)

    def encode_ns(self, time_ns: int, values: Mapping[str, Sequence[float]]) -> bytes:
        """The reply at sim time `time_ns` (whole nanoseconds): frames of 1/1200 s then read
        as 1/1200 s to ArduPilot (it re-derives its rate from the timestamps)."""
        return self._reply(_REPLY_NS, *divmod(time_ns, 1_000_000_000), values)

    def _reply(self, template: bytes, whole: int, fraction: int,
               values: Mapping[str, Sequence[float]]) -> bytes:
        gx, gy, gz = values[self._gyro]
        ax, ay, az = values[self._accel]
        px, py, pz = values[self._pos]
        vx, vy, vz = values[self._vel]
        hx, hy, hz = self.home
        qw, qx, qy, qz = convert.quat_flu_enu_to_frd_ned(values[self._att])
        # FLU -> FRD: (x, -y, -z); ENU -> NED: (y, x, -z). Inlined: this runs every frame.
        return template % (whole, fraction, gx, -gy, -gz, ax, -ay, -az,
                         py - hy, px - hx, hz - pz, vy, vx, -vz, qw, qx, qy, qz)

    # -- ArduPilot -> bridge --------------------------------------------------------------------
    def inputs(self, pwm: Sequence[int]) -> Verdict:
        """Mapped inputs from a frame's pwm[16 | 32]: a mapped pulse outside `pwm_valid`
        rejects the whole command; inside it but outside pwm_min..pwm_max it is clamped (both
        counted by the caller). A channel beyond a 16-channel frame reads as no pulse."""
        if len(pwm) <= self._last_index:
            pwm = tuple(pwm) + (0,) * (self._last_index + 1 - len(pwm))
        out: dict[str, float] = {}
        clamped = 0
        for index, name, lo, p0, scale, p1 in self._table:
            p = pwm[index]
            if p0 <= p <= p1:               # the usual case first: one comparison chain
                out[name] = lo + (p - p0) * scale
                continue
            if p == 0:
                out[name] = self._idle[name]
                continue
            lo_ok, hi_ok = self.options.pwm_valid
            if p < lo_ok or p > hi_ok:
                return Verdict(None, 0, f"pwm[{index}] = {p} us for {name} is outside "
                                        f"{lo_ok:g}..{hi_ok:g} us")
            out[name] = lo if p < p0 else lo + (p1 - p0) * scale
            clamped += 1
        return _verdict((out, clamped, ""))
