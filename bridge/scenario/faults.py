"""Sensor faults on what the autopilot is told, never on manta's truth.

PX4 reads the sensors the bridge sends (HIL_SENSOR, HIL_GPS): `FaultyPx4Codec` is PX4's codec
with the active faults applied to the values it encodes, and its "due" gates closed for a
sensor that has dropped out (no HIL_GPS; no mag, baro or diff-pressure bits in HIL_SENSOR, as a
sensor that stopped answering). The flight log, the recording and the criteria read the
stepper's own values, which no fault touches.

ArduPilot simulates its GPS, compass, barometer and airspeed itself from the truth the bridge
sends: those faults are its own SIM_ parameters, set over MAVLink (`ardupilot_parameters`).
"""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..px4.codec import Px4Codec
from .spec import AXES, Event

#: ArduPilot's SIM_ parameters for each sensor dropping out (value while out, value after), as
#: ArduPilot master of 2026 names them (libraries/SITL: SIM_GPS.cpp, SITL_Baro.cpp,
#: SITL_Airspeed.cpp, SITL.cpp)
ARDUPILOT_DROPOUT = {"gps": ("SIM_GPS1_ENABLE", 0.0, 1.0), "mag": ("SIM_MAG1_FAIL", 1.0, 0.0),
                     "baro": ("SIM_BARO_DISABLE", 1.0, 0.0),
                     "airspeed": ("SIM_ARSPD_FAIL", 1.0, 0.0)}
METRES_PER_DEG_LAT = 111_319.49     # SIM_GPS1_GLTCH_X/Y are degrees of latitude / longitude
SENSOR_KINDS = ("dropout", "gps_jump", "gps_bias", "mag_bias", "imu_noise", "imu_stuck")


class SensorFaults:
    """The sensor events of a scenario and the clock that says which are active.

    `clock()` -> seconds after the mission start (-inf before it); an event with `at == 0` is
    active from the session's start. `apply(n, values, mapping)` returns the values with every
    active fault applied (a copy of the changed names only; the rest shared)."""

    def __init__(self, events: Sequence[Event], clock: Callable[[], float], *,
                 seed: int = 0) -> None:
        self.events = [e for e in events if e.kind in SENSOR_KINDS]
        self.clock = clock
        self.seed = seed
        self._stuck: dict[tuple[int, str], float] = {}      # (event, signal) -> held value
        self._jump_start: dict[int, float] = {}

    def active(self) -> list[tuple[int, Event]]:
        t = self.clock()
        return [(i, e) for i, e in enumerate(self.events)
                if (e.at == 0 or t >= e.at) and (e.until is None or t < e.until)]

    def dropped(self, sensor: str) -> bool:
        return any(e.kind == "dropout" and e.values["sensor"] == sensor for _, e in self.active())

    def apply(self, n: int, values: Mapping[str, Sequence[float]], mapping: Any
              ) -> Mapping[str, Sequence[float]]:
        active = self.active()
        live = {i for i, _ in active}
        for key in [k for k in self._stuck if k[0] not in live]:
            del self._stuck[key]
        if not active:
            return values
        out = dict(values)
        t = self.clock()
        for i, e in active:
            v = e.values
            if e.kind in ("gps_jump", "gps_bias") and mapping.gps:
                shift = v["offset"] if e.kind == "gps_jump" else [
                    b + d * max(0.0, t - e.at) for b, d in zip(v["bias"], v["drift"])]
                out[mapping.gps] = [a + b for a, b in zip(out[mapping.gps], shift)]
            elif e.kind == "mag_bias" and mapping.mag:
                out[mapping.mag] = [a + b * 1e-6 for a, b in zip(out[mapping.mag], v["bias"])]
            elif e.kind == "imu_noise":
                w = _normals(self.seed, n, i)
                for name, sigma, k in ((mapping.accel, v["accel"], 0), (mapping.gyro, v["gyro"], 3)):
                    if sigma:
                        out[name] = [a + sigma * float(x) for a, x in zip(out[name], w[k:k + 3])]
            elif e.kind == "imu_stuck":
                name = mapping.accel if v["sensor"] == "accel" else mapping.gyro
                axis = AXES.index(v["axis"])
                held = self._stuck.setdefault((i, name), float(out[name][axis]))
                vec = list(out[name])
                vec[axis] = held
                out[name] = vec
        return out


def _normals(seed: int, n: int, event: int) -> np.ndarray:
    """Six standard normals for tick n of event `event`: the same for the same seed at any
    pacing (keyed, not drawn in sequence)."""
    return np.random.default_rng([int(seed) % 2 ** 63, 0x5CE7A, event, n]).standard_normal(6)


class _Gate:
    """A codec's "due" rule, closed while `open()` is False."""

    def __init__(self, due: Callable[[int], bool], open_: Callable[[], bool]) -> None:
        self.due, self.open = due, open_

    def __call__(self, n: int) -> bool:
        due = self.due(n)           # asked every tick, so the rule's own bookkeeping goes on
        return due and self.open()


class FaultyPx4Codec(Px4Codec):
    """PX4's codec with `faults` applied to what it sends (see the module docstring). The
    gates wrap the codec's own due rules (a _Gate calls like one)."""

    def __init__(self, *args: Any, faults: SensorFaults, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.faults = faults
        self._gps_due = _Gate(self._gps_due,  # type: ignore[assignment]
                              lambda: not faults.dropped("gps"))
        self._mag_due = _Gate(self._mag_due,  # type: ignore[assignment]
                              lambda: not faults.dropped("mag"))
        self._baro_due = _Gate(self._baro_due,  # type: ignore[assignment]
                              lambda: not faults.dropped("baro"))
        self._airspeed_due = _Gate(self._airspeed_due,  # type: ignore[assignment]
                              lambda: not faults.dropped("airspeed"))

    def encode(self, n: int, time_us: int, values: Mapping[str, Sequence[float]]) -> bytes:
        return super().encode(n, time_us, self.faults.apply(n, values, self.mapping))


def ardupilot_parameters(event: Event, *, start: bool, defaults: Mapping[str, float]
                         ) -> dict[str, float]:
    """The SIM_ parameters an ArduPilot sensor event sets at its start (`start`) or its end;
    `defaults` holds ArduPilot's values before the event (read from it) for what is added to."""
    v = event.values
    if event.kind == "dropout":
        name, on, off = ARDUPILOT_DROPOUT[v["sensor"]]
        return {name: on if start else off}
    if event.kind in ("gps_jump", "gps_bias"):
        east, north, up = v["offset"] if event.kind == "gps_jump" else v["bias"]
        lat0 = defaults.get("_lat", 0.0)
        scale = 1.0 if start else 0.0
        return {"SIM_GPS1_GLTCH_X": scale * north / METRES_PER_DEG_LAT,
                "SIM_GPS1_GLTCH_Y": scale * east / (METRES_PER_DEG_LAT
                                                    * max(1e-6, math.cos(math.radians(lat0)))),
                "SIM_GPS1_GLTCH_Z": scale * up}
    if event.kind == "mag_bias":
        # uT body FLU -> mGauss body FRD; ArduPilot subtracts SIM_MAG1_OFS from the field
        x, y, z = v["bias"]
        frd = (x * 10.0, -y * 10.0, -z * 10.0)
        return {f"SIM_MAG1_OFS_{a}": defaults.get(f"SIM_MAG1_OFS_{a}", 0.0)
                - (d if start else 0.0) for a, d in zip("XYZ", frd)}
    if event.kind == "imu_noise":         # SIM_ACC1_RND m/s^2, SIM_GYR1_RND deg/s
        acc, gyr = defaults.get("SIM_ACC1_RND", 0.0), defaults.get("SIM_GYR1_RND", 0.0)
        if not start:
            return {"SIM_ACC1_RND": acc, "SIM_GYR1_RND": gyr}
        return {"SIM_ACC1_RND": math.hypot(acc, v["accel"]),
                "SIM_GYR1_RND": math.hypot(gyr, math.degrees(v["gyro"]))}
    raise ValueError(f"{event.where}: {event.kind} has no ArduPilot SIM_ parameter (ArduPilot "
                     "SITL simulates no stuck IMU axis); fly it with PX4, whose IMU the bridge "
                     "sends")


#: the SIM_ parameters read from ArduPilot before its first event (what faults add to)
ARDUPILOT_READ = ("SIM_MAG1_OFS_X", "SIM_MAG1_OFS_Y", "SIM_MAG1_OFS_Z", "SIM_ACC1_RND",
                  "SIM_GYR1_RND")
