"""The PX4 codec: what lands in each HIL field, decoded back with pymavlink."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.maps.mapping import infer_mapping
from bridge.px4.codec import BARO, MAG, IntervalRequest, Px4Codec, Px4Options

from standin import StandinQuad


def codec(**options):
    st = StandinQuad()
    c = Px4Codec(infer_mapping(st.signals), dt_us=4000, options=Px4Options(**options))
    return c, dict(st.values())


def decode(frames: bytes):
    return mavlink.MAVLink(None).parse_buffer(frames) or []


def test_ground_truth_fields():
    c, v = codec()
    c.set_interval(IntervalRequest(115, 5000))
    v.update({"quad.velocity": [1.0, 2.0, 3.0], "quad.angular_velocity": [0.1, 0.2, 0.3],
              "quad.imu.accel": [0.0, 0.0, 9.80665], "quad.position": [0.0, 0.0, 10.0]})
    (sensor, state) = [m for m in decode(c.encode(0, 4000, v)) if m.get_type() != "HIL_GPS"]
    assert sensor.get_type() == "HIL_SENSOR" and state.get_type() == "HIL_STATE_QUATERNION"
    s = math.sqrt(0.5)
    assert state.attitude_quaternion == pytest.approx([s, 0, 0, s])     # facing east: yaw 90
    assert (state.rollspeed, state.pitchspeed, state.yawspeed) == pytest.approx((0.1, -0.2, -0.3))
    assert (state.vx, state.vy, state.vz) == (200, 100, -300)           # NED cm/s
    assert state.true_airspeed == round(100 * math.sqrt(14))
    assert state.zacc == -1000 and state.alt == pytest.approx(498000, abs=1)
    assert abs(state.lat - 473977420) <= 1 and abs(state.lon - 85455940) <= 1


def test_nonfinite_or_huge_values_are_clamped_not_raised():
    c, v = codec()
    c.set_interval(IntervalRequest(115, 0))
    v.update({"quad.velocity": [float("nan"), 1e9, -float("inf")]})
    (state,) = [m for m in decode(c.encode(0, 4000, v)) if m.get_type() == "HIL_STATE_QUATERNION"]
    assert (state.vx, state.vy, state.vz) == (32767, 0, 32767)          # NED (1e9, nan, inf)


def test_mag_and_baro_bits_follow_their_rates():
    c, v = codec(mag_rate=50.0, baro_rate=25.0)
    masks = [decode(c.encode(n, 4000 * (n + 1), v))[0].fields_updated for n in range(50)]
    assert sum(bool(m & MAG == MAG) for m in masks) == 10
    assert sum(bool(m & BARO == BARO) for m in masks) == 5
    assert all(m & 0x3F == 0x3F for m in masks)


def test_state_interval_gives_the_requested_mean_rate():
    c, v = codec()
    assert c.set_interval(IntervalRequest(115, 5000)) == 0
    assert c.set_interval(IntervalRequest(33, 5000)) == 3                # unsupported id
    sent = sum(any(m.get_type() == "HIL_STATE_QUATERNION" for m in decode(
        c.encode(n, 4000 * (n + 1), v))) for n in range(250))
    assert sent in (200, 201)                                           # 1 s at 200 Hz
    assert c.set_interval(IntervalRequest(115, -1)) == 0
    assert not any(m.get_type() == "HIL_STATE_QUATERNION" for m in decode(c.encode(1, 8000, v)))
    off, _ = codec(ground_truth=False)
    assert off.set_interval(IntervalRequest(115, 5000)) == 2 and off.state_interval_us == -1


def test_baro_reads_isa_at_home_altitude():
    c, v = codec()
    m = decode(c.encode(0, 4000, v))[0]
    assert m.abs_pressure == pytest.approx(955.98, abs=0.1)              # hPa at 488 m
    assert m.temperature == pytest.approx(11.83, abs=0.1)
    assert m.pressure_alt == pytest.approx(488.0, abs=1.0)


def lidar_codec(rate: float | None = 50.0, **options):
    """A codec for a small craft with an IMU, a thruster and a downward Rangefinder 12 m over
    the ground plane."""
    from bridge.steppers import SimStepper
    from manta import Craft, World
    from manta.fields import CollisionField
    from manta.parts import IMU, Mass, Rangefinder, Thruster
    world = World()
    world.add(CollisionField())
    craft = world.add(Craft("c", position=(0.0, 0.0, 12.0)))
    craft.add(Mass("body", mass=1.0, moi=(1.0, 1.0, 1.0)))
    craft.add(IMU("imu"))
    craft.add(Thruster("m1", force_quadratic=(0.0, 0.0, 1.0)))
    craft.add(Rangefinder("lidar", rate=rate))
    st = SimStepper.from_world(world, dt_us=4000)
    mapping = infer_mapping(st.signals, mag=None, gps=None)
    return Px4Codec(mapping, dt_us=4000, options=Px4Options(**options)), st, mapping


def test_a_rangefinder_is_sent_as_a_downward_distance_sensor_at_its_rate():
    c, st, mapping = lidar_codec()
    assert mapping.rangefinder == "c.lidar.distance" and mapping.rates["rangefinder"] == 50.0
    assert any("DISTANCE_SENSOR       <- c.lidar.distance (facing down)  @ 50 Hz" in line
               for line in mapping.describe())
    v = dict(st.values())
    frames = [decode(c.encode(n, 4000 * (n + 1), v)) for n in range(50)]
    ranges = [m for f in frames for m in f if m.get_type() == "DISTANCE_SENSOR"]
    assert len(ranges) == 10                                    # 50 Hz of 250 Hz ticks
    assert all(f[0].get_type() == "HIL_SENSOR" for f in frames)
    r = ranges[0]
    assert (r.current_distance, r.min_distance, r.max_distance) == (1200, 6, 3500)
    assert (r.orientation, r.type, r.signal_quality) == (25, 0, 100)    # PITCH_270, laser


@pytest.mark.parametrize("reading, quality", [(35.0, 1), (0.06, 1), (34.9, 100), (0.2, 100)])
def test_a_reading_at_the_ends_of_the_span_is_sent_without_signal(reading, quality):
    c, _, _ = lidar_codec()
    (m,) = decode(c.distance_sensor(8000, reading))
    assert m.signal_quality == quality and m.current_distance == round(reading * 100)


def test_no_rangefinder_no_distance_sensor():
    c, v = codec()
    assert c.mapping.rangefinder is None
    assert not [m for n in range(20) for m in decode(c.encode(n, 4000 * (n + 1), v))
                if m.get_type() == "DISTANCE_SENSOR"]


def test_the_due_rules_follow_the_definition_after_a_join_at_a_later_tick():
    """A PX4 that (re)joins a running world starts its codec at tick n > 0: the O(1) rule
    resynchronises there (it had fallen back to the definition for the rest of the session)
    and keeps agreeing with manta.stepping.rates.due, repeats and jumps included."""
    from bridge.px4.codec import _Due
    from manta.stepping.rates import due
    for rate in (7.3, 10.0, 50.0, 100.0, 250.0, 1000.0):
        rule = _Due(0.004, rate)
        ticks = [*range(5000, 5400), 5399, 5399, 12, 13, *range(7001, 7300)]
        assert [rule(n) for n in ticks] == [due(n, 0.004, rate) for n in ticks], rate
        assert rule._next > 7299, "back on the O(1) path after the jumps"
