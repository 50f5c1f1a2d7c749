"""Sensor faults on what the autopilot is told: values, PX4's frames, ArduPilot's SIM_ values."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402
from standin import StandinQuad  # noqa: E402

from bridge.maps.mapping import infer_mapping  # noqa: E402
from bridge.scenario.faults import (FaultyPx4Codec, SensorFaults,  # noqa: E402
                                    ardupilot_parameters)
from bridge.scenario.parse import event_from_dict  # noqa: E402

MAG, BARO = 0x1C0, 0x1A00


def events(*tables):
    return [event_from_dict(t, timeout=100.0) for t in tables]


class Clock:
    def __init__(self, t: float = -math.inf) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def standin():
    q = StandinQuad(noise=False)
    q.reset()
    return q, infer_mapping(q.signals)


def test_gps_jump_bias_and_drift_move_only_the_gps():
    q, m = standin()
    clock = Clock(-math.inf)
    f = SensorFaults(events({"kind": "gps_jump", "at": 10, "until": 12, "offset": [5, 0, 0]},
                            {"kind": "gps_bias", "at": 20, "bias": [0, 1, 0],
                             "drift": [0, 0, 0.5]}), clock)
    values = q.values()
    assert f.apply(0, values, m) is values                  # nothing active before the start
    clock.t = 11.0
    out = f.apply(0, values, m)
    assert [a - b for a, b in zip(out[m.gps], values[m.gps])] == pytest.approx([5, 0, 0])
    assert out[m.truth["position"]] == values[m.truth["position"]]   # the truth untouched
    clock.t = 24.0                                          # the jump over, 4 s of drift
    out = f.apply(0, values, m)
    assert [a - b for a, b in zip(out[m.gps], values[m.gps])] == pytest.approx([0, 1, 2.0])


def test_mag_bias_is_microtesla_and_imu_noise_has_its_sigma():
    q, m = standin()
    f = SensorFaults(events({"kind": "mag_bias", "at": 0, "bias": [20, 0, -5]},
                            {"kind": "imu_noise", "at": 0, "accel": 0.5, "gyro": 0.02}),
                     Clock(0.0), seed=3)
    values = q.values()
    out = f.apply(7, values, m)
    assert [a - b for a, b in zip(out[m.mag], values[m.mag])] == pytest.approx([2e-5, 0, -5e-6])
    draws = np.array([[a - b for a, b in zip(f.apply(n, values, m)[m.accel], values[m.accel])]
                      for n in range(4000)])
    assert draws.std(axis=0) == pytest.approx([0.5] * 3, rel=0.05)
    assert np.abs(draws.mean(axis=0)).max() < 0.05
    again = SensorFaults(f.events, Clock(0.0), seed=3).apply(7, values, m)
    assert again[m.gyro] == out[m.gyro]                     # keyed by seed and tick


def test_a_stuck_axis_holds_its_value_from_the_onset():
    q, m = standin()
    clock = Clock(0.0)
    f = SensorFaults(events({"kind": "imu_stuck", "at": 1, "until": 3, "sensor": "gyro",
                             "axis": "y"}), clock)
    clock.t = 1.5
    first = f.apply(0, {**q.values(), m.gyro: [0.1, 0.2, 0.3]}, m)[m.gyro]
    later = f.apply(1, {**q.values(), m.gyro: [0.4, 0.5, 0.6]}, m)[m.gyro]
    assert first == [0.1, 0.2, 0.3] and later == [0.4, 0.2, 0.6]
    clock.t = 3.0                                           # over: it follows again
    assert f.apply(2, {**q.values(), m.gyro: [0.4, 0.5, 0.6]}, m)[m.gyro] == [0.4, 0.5, 0.6]


def frames(data: bytes) -> list:
    parser = mavlink.MAVLink(None)
    return [x for x in parser.parse_buffer(data) or [] if not isinstance(x, mavlink.MAVLink_bad_data)]


def test_px4_dropouts_stop_the_frames_and_bits_of_that_sensor():
    q, m = standin()
    clock = Clock(-math.inf)
    f = SensorFaults(events({"kind": "dropout", "at": 5, "until": 6, "sensor": "gps"},
                            {"kind": "dropout", "at": 5, "sensor": "mag"},
                            {"kind": "dropout", "at": 5, "until": 6, "sensor": "baro"}), clock)
    codec = FaultyPx4Codec(m, dt_us=4000, faults=f)

    def seen(ticks: range):
        kinds, bits = set(), 0
        for n in ticks:
            for x in frames(codec.encode(n, (n + 1) * 4000, q.values())):
                kinds.add(x.get_type())
                if x.get_type() == "HIL_SENSOR":
                    bits |= x.fields_updated
        return kinds, bits

    kinds, bits = seen(range(0, 50))
    assert "HIL_GPS" in kinds and bits & MAG == MAG and bits & BARO == BARO
    clock.t = 5.5
    kinds, bits = seen(range(50, 100))
    assert "HIL_GPS" not in kinds and bits & MAG == 0 and bits & BARO == 0
    assert "HIL_SENSOR" in kinds                            # the IMU goes on
    clock.t = 6.5                                           # GPS and baro back, mag still out
    kinds, bits = seen(range(100, 150))
    assert "HIL_GPS" in kinds and bits & BARO == BARO and bits & MAG == 0


def test_ardupilots_sensor_faults_are_its_sim_parameters():
    drop, jump, mag, noise = events(
        {"kind": "dropout", "at": 5, "sensor": "gps"},
        {"kind": "gps_jump", "at": 5, "offset": [0, 111.31949, 3]},
        {"kind": "mag_bias", "at": 5, "bias": [10, 20, 30]},
        {"kind": "imu_noise", "at": 5, "accel": 0.3, "gyro": math.radians(4.0)})
    assert ardupilot_parameters(drop, start=True, defaults={}) == {"SIM_GPS1_ENABLE": 0.0}
    assert ardupilot_parameters(drop, start=False, defaults={}) == {"SIM_GPS1_ENABLE": 1.0}
    glitch = ardupilot_parameters(jump, start=True, defaults={"_lat": 0.0})
    assert glitch == pytest.approx({"SIM_GPS1_GLTCH_X": 1e-3, "SIM_GPS1_GLTCH_Y": 0.0,
                                    "SIM_GPS1_GLTCH_Z": 3.0})
    # uT FLU -> mGauss FRD; ArduPilot subtracts its offset from the field it simulates
    assert ardupilot_parameters(mag, start=True, defaults={"SIM_MAG1_OFS_X": 5.0}) == \
        pytest.approx({"SIM_MAG1_OFS_X": -95.0, "SIM_MAG1_OFS_Y": 200.0,
                       "SIM_MAG1_OFS_Z": 300.0})
    more = ardupilot_parameters(noise, start=True, defaults={"SIM_ACC1_RND": 0.4,
                                                             "SIM_GYR1_RND": 3.0})
    assert more == pytest.approx({"SIM_ACC1_RND": 0.5, "SIM_GYR1_RND": 5.0})   # in quadrature
    assert ardupilot_parameters(noise, start=False, defaults={"SIM_ACC1_RND": 0.4,
                                                              "SIM_GYR1_RND": 3.0}) == \
        {"SIM_ACC1_RND": 0.4, "SIM_GYR1_RND": 3.0}
