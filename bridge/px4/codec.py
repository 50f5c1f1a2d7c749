"""PX4's HIL messages <-> manta signals: units, frames and `fields_updated`, nothing else.

`Px4Codec.encode(n, time_us, values)` turns the stepper's values at tick n into the frames
PX4 reads (HIL_SENSOR always, first; HIL_GPS, mag, baro and diff-pressure bits when due;
DISTANCE_SENSOR from a mapped rangefinder at its rate; HIL_STATE_QUATERNION at the interval PX4
asked for). `Px4Codec.decode(frames)` turns PX4's frames into events, and
`Px4Codec.inputs(controls)` validates an actuator command against the mapping.
"""
from __future__ import annotations

import math
import struct
import warnings
from dataclasses import dataclass, field
from typing import Mapping, NamedTuple, Sequence

from manta.stepping.rates import due, next_due

from ..core.link_base import Verdict
from ..maps import convert
from ..maps.mapping import CraftMapping
from . import wire
from .synth import Synth, SynthOptions

ACCEL, GYRO, MAG, BARO = 0x7, 0x38, 0x1C0, 0x1A00
DIFF_PRESSURE = 0x400       # fields_updated bit 10: diff_pressure (an airspeed sensor)
R_AIR = 287.05              # J/(kg K), dry air: rho = p / (R T)
ARMED_FLAG = 128            # MAV_MODE_FLAG_SAFETY_ARMED in HIL_ACTUATOR_CONTROLS.mode
LOCKSTEP_FLAG = 1
STALE_RUN = 100             # PX4: more identical samples in a row than this mark a sensor stale
MAV_DISTANCE_SENSOR_LASER = 0
MAV_SENSOR_ROTATION_PITCH_270 = 25      # facing down: PX4's ROTATION_DOWNWARD_FACING
#: DISTANCE_SENSOR.signal_quality: 1 is PX4's 0 ("no signal"), 100 its best
RANGE_INVALID, RANGE_GOOD = 1, 100


@dataclass(frozen=True)
class Px4Options:
    """What the bridge tells PX4 beyond the model's own signals."""

    home: convert.Home = field(default_factory=convert.Home)
    gps_rate: float | None = None       # Hz; None: the position sensor's rate, else 10
    mag_rate: float | None = None       # Hz; None: the magnetometer's rate, else every tick
    baro_rate: float = 50.0
    eph_m: float = 0.3                  # used when the position sensor declares no sigma
    epv_m: float = 0.4
    satellites: int = 10
    sensor_id: int = 0                  # only id 0 drives PX4's clock
    gps_id: int = 0
    ground_truth: bool = True           # HIL_STATE_QUATERNION when PX4 asks (its logs only)
    #: a mapped rangefinder's span (m), as DISTANCE_SENSOR min/max_distance: manta's
    #: Rangefinder defaults (the Gazebo lidar's); a reading at either end is sent as no signal
    range_span_m: tuple[float, float] = (0.06, 35.0)
    synth: SynthOptions = field(default_factory=SynthOptions)


class Controls(NamedTuple):
    time_usec: int
    controls: tuple[float, ...]
    armed: bool
    lockstep: bool


class IntervalRequest(NamedTuple):
    msg_id: int
    interval_us: float


class OtherMessage(NamedTuple):
    msg_id: int


_I32_MIN, _I32_MAX = -2**31, 2**31 - 1
_I16, _U16 = (-32768, 32767), (0, 65535)
#: HIL_STATE_QUATERNION's integer fields after the rates: lat, lon, alt, vx, vy, vz,
#: ind_airspeed, true_airspeed, xacc, yacc, zacc
_STATE_RANGES = ((_I32_MIN, _I32_MAX),) * 3 + (_I16,) * 3 + (_U16,) * 2 + (_I16,) * 3


class _Due:
    """manta.stepping.rates.due(n) for one rate, O(1) per tick when asked in increasing n."""

    def __init__(self, dt: float, rate: float | None) -> None:
        self.dt, self.rate = dt, rate
        self._n = -1
        self._next = 0

    def __call__(self, n: int) -> bool:
        if self.rate is None:
            return True
        if n <= self._n or n > self._next:      # out of order, or a link joined at n > 0
            self._next = n if due(n, self.dt, self.rate) else next_due(n, self.dt, self.rate)
        self._n = n
        if n == self._next:
            self._next = next_due(n, self.dt, self.rate)
            return True
        return False


class Px4Codec:
    def __init__(self, mapping: CraftMapping, *, dt_us: int, seed: int = 0, craft_index: int = 0,
                 options: Px4Options = Px4Options()) -> None:
        self.mapping, self.dt_us, self.options = mapping, dt_us, options
        if mapping.gps and not mapping.truth:
            warnings.warn(
                f"PX4 codec: no truth velocity is mapped, so HIL_GPS velocity is differenced from "
                f"the noisy fixes of {mapping.gps} (metres per second of noise at 10 Hz), which "
                f"PX4's GPS checks can refuse. Map the rigid states (truth=...) for GPS velocity.",
                RuntimeWarning, stacklevel=2)
        self.dt = dt_us * 1e-6
        self.plane = convert.TangentPlane(options.home)
        self.synth = Synth(options.synth, seed=seed, craft_index=craft_index)
        self.gps_rate = options.gps_rate or mapping.rates.get("gps") or 10.0
        self.mag_rate = options.mag_rate or mapping.rates.get("mag")
        gps_sigma = mapping.sigmas.get("gps")
        self.eph = convert.accuracy_cm(gps_sigma if gps_sigma else options.eph_m)
        self.epv = convert.accuracy_cm(gps_sigma if gps_sigma else options.epv_m)
        self.state_interval_us = -1     # HIL_STATE_QUATERNION off until PX4 asks
        self._gps_due = _Due(self.dt, self.gps_rate)
        self._mag_due = _Due(self.dt, self.mag_rate)
        self._airspeed_due = _Due(self.dt, mapping.rates.get("airspeed"))
        self._baro_due = _Due(self.dt, options.baro_rate)
        self._range_due = _Due(self.dt, mapping.rates.get("rangefinder"))
        seq = wire.Sequence()
        self._sensor = wire.Encoder(wire.HIL_SENSOR, seq)
        self._gps = wire.Encoder(wire.HIL_GPS, seq)
        self._state = wire.Encoder(wire.HIL_STATE_QUATERNION, seq)
        self._range = wire.Encoder(wire.DISTANCE_SENSOR, seq)
        self._ack = wire.Encoder(wire.COMMAND_ACK, seq)
        self.stale: list[str] = []      # signals that just became bit-identical for STALE_RUN
        self._last: dict[str, tuple] = {}
        self._same: dict[str, int] = {}
        self._baro = (0.0, 0.0, 0.0)
        self._mag: tuple[float, float, float] = (0.0, 0.0, 0.0)
        # the hot path's constants, read once: (controls index, input, lo, hi) per actuator,
        # and where the barometer's altitude comes from
        self._actuators = tuple((a.index, a.name, a.lo, a.hi) for a in mapping.actuators)
        self._up_from = (mapping.altitude, 0) if mapping.altitude else \
            (mapping.truth["position"], 2) if mapping.truth else \
            (mapping.gps, 2) if mapping.gps else (None, 0)
        self._diff_hpa = 0.0
        self._last_gps: tuple[int, Sequence[float]] | None = None

    # -- bridge -> PX4 --------------------------------------------------------------------------
    def encode(self, n: int, time_us: int, values: Mapping[str, Sequence[float]]) -> bytes:
        """The frames for tick n, HIL_SENSOR first."""
        out = [self._hil_sensor(n, time_us, values)]
        if self.mapping.gps and self._gps_due(n):
            out.append(self._hil_gps(n, time_us, values))
        if self.mapping.rangefinder and self._range_due(n):
            out.append(self.distance_sensor(time_us, values[self.mapping.rangefinder][0]))
        if self.mapping.truth and self._state_due(n, time_us):
            out.append(self._hil_state(time_us, values))
        return b"".join(out)

    def _hil_sensor(self, n: int, time_us: int, values) -> bytes:
        m = self.mapping
        a = values[m.accel]
        g = values[m.gyro]
        accel = (a[0], -a[1], -a[2])            # convert.flu_to_frd, inline (every tick)
        gyro = (g[0], -g[1], -g[2])
        self._watch(m.accel, accel)
        self._watch(m.gyro, gyro)
        fields = ACCEL | GYRO
        if m.mag and self._mag_due(n):
            self._mag = convert.flu_to_frd(convert.tesla_to_gauss(values[m.mag]))
            self._watch(m.mag, self._mag)
            fields |= MAG
        if self._baro_due(n):
            self._baro = self.synth.baro(n, self.options.home.alt + self._up(values))
            fields |= BARO
        if m.airspeed and self._airspeed_due(n):
            self._diff_hpa = self.diff_pressure_hpa(values[m.airspeed][0], values)
            self._watch(m.airspeed, (self._diff_hpa,))
            fields |= DIFF_PRESSURE
        hpa, temp, palt = self._baro
        mx, my, mz = self._mag
        return self._sensor.frame(time_us, accel[0], accel[1], accel[2], gyro[0], gyro[1],
                                  gyro[2], mx, my, mz, hpa, self._diff_hpa, palt, temp, fields,
                                  self.options.sensor_id)

    def diff_pressure_hpa(self, airspeed: float, values) -> float:
        """The pitot's differential pressure (hPa) for a true airspeed (m/s) in the ISA air at
        the craft's altitude, where PX4's barometer says it is: rho V |V| / 2, so that PX4,
        converting back with the density of its baro's pressure and temperature, reads the
        same true airspeed (as PX4's Gazebo airspeed plugin)."""
        alt = self.options.home.alt + self._up(values)
        rho = convert.isa_pressure_pa(alt) / (R_AIR * (convert.isa_temperature_c(alt) + 273.15))
        return 0.005 * rho * airspeed * abs(airspeed)

    def distance_sensor(self, time_us: int, distance_m: float) -> bytes:
        """DISTANCE_SENSOR (cm) of a downward laser rangefinder, as PX4's Gazebo lidar sends
        it; a reading at the span's ends (beyond its reach, or blocked) has signal quality 0
        on PX4's side, so the EKF does not take the end of the span for the ground."""
        lo, hi = self.options.range_span_m
        in_span = lo + 0.005 < distance_m < hi - 0.005
        cm = convert.clamp_int(distance_m * 100.0, 0, 65535)
        return self._range.frame(time_us // 1000 & 0xFFFFFFFF, round(lo * 100), round(hi * 100),
                                 cm, MAV_DISTANCE_SENSOR_LASER, 0, MAV_SENSOR_ROTATION_PITCH_270,
                                 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                 RANGE_GOOD if in_span else RANGE_INVALID)

    def _watch(self, name: str, sample: tuple) -> None:
        """PX4 marks a sensor stale after more than 100 bit-identical samples in a row."""
        if sample != self._last.get(name):
            self._last[name] = sample
            self._same[name] = 0
            return
        count = self._same[name] = self._same[name] + 1
        if count == STALE_RUN:
            self.stale.append(name)

    def _up(self, values) -> float:
        """The craft's height above the origin: the model's own altitude (a signal map's
        `altitude`), else the truth position's or the GPS fix's up component, else 0."""
        name, k = self._up_from
        return float(values[name][k]) if name else 0.0

    def _hil_gps(self, n: int, time_us: int, values) -> bytes:
        pos = values[self.mapping.gps]
        lat, lon, alt = self.plane.to_geodetic(pos)
        given = self.mapping.gps_velocity       # the model's own GPS velocity, noise and all
        v_ned = (convert.enu_to_ned(values[given]) if given
                 else self.synth.gps_velocity(n, self._velocity_ned(n, pos, values)))
        vel, vn, ve, vd, cog = convert.gps_velocity(v_ned)
        o = self.options
        return self._gps.frame(time_us, convert.deg_e7(lat), convert.deg_e7(lon),
                               convert.clamp_int(alt * 1000.0, _I32_MIN, _I32_MAX), self.eph,
                               self.epv, vel, vn, ve, vd, cog, 3, o.satellites, o.gps_id, 0)

    def _velocity_ned(self, n: int, pos, values) -> tuple[float, float, float]:
        if self.mapping.truth:
            return convert.enu_to_ned(values[self.mapping.truth["velocity"]])
        last, self._last_gps = self._last_gps, (n, list(pos))
        if last is None or last[0] == n:
            return (0.0, 0.0, 0.0)
        span = (n - last[0]) * self.dt
        return convert.enu_to_ned([(a - b) / span for a, b in zip(pos, last[1])])

    def _state_due(self, n: int, time_us: int) -> bool:
        iv = self.state_interval_us
        if iv < 0:
            return False
        if iv == 0 or n == 0:
            return True
        return time_us // iv != (time_us - self.dt_us) // iv

    def _hil_state(self, time_us: int, values) -> bytes:
        t = self.mapping.truth
        assert t is not None        # encode sends HIL_STATE_QUATERNION only with a truth
        q = convert.quat_flu_enu_to_frd_ned(values[t["attitude"]])
        w = values[t["angular_velocity"]]
        lat, lon, alt = self.plane.to_geodetic(values[t["position"]])
        v = values[t["velocity"]]
        vn, ve, vd = v[1], v[0], -v[2]          # convert.enu_to_ned, inline
        a = values[self.mapping.accel]
        k = convert.MILLI_G
        speed = 100.0 * math.sqrt(vn * vn + ve * ve + vd * vd)
        raw = (lat * 1e7, lon * 1e7, alt * 1000.0, vn * 100.0, ve * 100.0, vd * 100.0, speed,
               speed, a[0] * k, -a[1] * k, -a[2] * k)
        try:        # every field in range: round and pack (the common case, fast)
            return self._state.frame(time_us, q[0], q[1], q[2], q[3], w[0], -w[1], -w[2],
                                     *map(round, raw))
        except (ValueError, OverflowError, struct.error):   # NaN, inf or out of range: clamp
            ints = [convert.clamp_int(x, lo, hi) for x, (lo, hi) in zip(raw, _STATE_RANGES)]
            return self._state.frame(time_us, q[0], q[1], q[2], q[3], w[0], -w[1], -w[2],
                                     *ints)

    def ack(self, command: int, result: int) -> bytes:
        return self._ack.frame(command, result, 0, 0, 0, 0)

    # -- PX4 -> bridge --------------------------------------------------------------------------
    @staticmethod
    def decode(frames: list[tuple[int, dict]]) -> list[object]:
        out: list[object] = []
        for msg_id, f in frames:
            if msg_id == wire.HIL_ACTUATOR_CONTROLS:
                out.append(Controls(f["time_usec"], f["controls"], f["mode"] & ARMED_FLAG != 0,
                                    f["flags"] & LOCKSTEP_FLAG != 0))
            elif msg_id == wire.COMMAND_LONG and f["command"] == wire.MAV_CMD_SET_MESSAGE_INTERVAL:
                out.append(IntervalRequest(int(f["param1"]), f["param2"]))
            else:
                out.append(OtherMessage(msg_id))
        return out

    @staticmethod
    def lockstep(fields: dict) -> bool:
        """Whether a HIL_ACTUATOR_CONTROLS says PX4 runs in lockstep (flags bit 0)."""
        return fields["flags"] & LOCKSTEP_FLAG != 0

    @staticmethod
    def armed(fields: dict) -> bool:
        """Whether a HIL_ACTUATOR_CONTROLS (as parsed fields) says PX4 is armed."""
        return fields["mode"] & ARMED_FLAG != 0

    def inputs(self, controls: Sequence[float]) -> Verdict:
        """Mapped inputs from controls[16]: NaN/inf rejects the whole command, out-of-range
        values are clamped (both counted by the caller)."""
        out: dict[str, float] = {}
        clamped = 0
        finite = math.isfinite
        for index, name, lo, hi in self._actuators:
            v = controls[index]
            if not finite(v):
                return Verdict(None, 0, f"controls[{index}] = {v} for {name}")
            if v < lo or v > hi:
                v = lo if v < lo else hi
                clamped += 1
            out[name] = v
        return Verdict(out, clamped)

    def set_interval(self, req: IntervalRequest) -> int:
        """Apply SET_MESSAGE_INTERVAL; returns the MAV_RESULT to acknowledge with."""
        if req.msg_id != wire.HIL_STATE_QUATERNION:
            return 3    # MAV_RESULT_UNSUPPORTED
        if not self.options.ground_truth:
            return 2    # MAV_RESULT_DENIED: switched off (Px4Options.ground_truth)
        iv = req.interval_us
        if not math.isfinite(iv):
            return 2    # MAV_RESULT_DENIED
        self.state_interval_us = -1 if iv < 0 else int(iv)
        return 0        # MAV_RESULT_ACCEPTED
