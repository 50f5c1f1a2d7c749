"""The ArduPilot codec, frame decoder, PWM channels and frame plan, without sockets."""
from __future__ import annotations

import math
import re
import struct

import pytest

from bridge.maps import convert
from bridge.ardupilot import wire
from bridge.ardupilot.assemble import frame_plan
from bridge.ardupilot.channels import PwmChannel, infer_ardupilot_mappings
from bridge.ardupilot.codec import ArduPilotCodec
from bridge.maps.mapping import MappingError
from bridge.steppers.base import Role, Signal


def quad_signals(truth: bool = True) -> dict[str, Signal]:
    sig = [Signal("quad.attitude", 4, Role.STATE), Signal("quad.imu.accel", 3, Role.OUTPUT),
           Signal("quad.imu.gyro", 3, Role.OUTPUT)]
    if truth:
        sig += [Signal("quad.position", 3, Role.STATE), Signal("quad.velocity", 3, Role.STATE),
                Signal("quad.angular_velocity", 3, Role.STATE)]
    sig += [Signal(f"quad.m{i}.throttle", 1, Role.INPUT) for i in range(1, 5)]
    sig.append(Signal("quad.flap.angle", 1, Role.INPUT))
    return {s.name: s for s in sig}


def sim_json_parse(datagram: bytes) -> dict:
    """What ArduPilot's SIM_JSON.cpp reads from one datagram (its original strstr/sscanf
    parser): newlines become NULs, the text between the last two NULs is parsed, each value is
    read right after `"key":`, arrays as "[%f, %f, %f]" (a format space matches any spaces)."""
    buf = datagram.replace(b"\n", b"\0")
    p2 = buf.rfind(b"\0")
    assert p2 > 0, "no terminating newline"
    p1 = buf.rfind(b"\0", 0, p2)
    assert p1 >= 0, "no leading newline: ArduPilot drops this reply"
    text = buf[p1 + 1:p2].decode()
    out = {}
    for section, key, n in (("", "timestamp", 1), ("imu", "gyro", 3), ("imu", "accel_body", 3),
                            ("", "position", 3), ("", "velocity", 3), ("", "quaternion", 4)):
        p = text.find(section) + len(section) + 1
        p = text.find(key, p)
        assert p >= 0, f"missing {key}"
        value = text[p + len(key) + 2:]
        if n == 1:
            out[key] = float(re.match(r"[-+0-9.eE]+", value).group())
        else:
            num = r"\s*([-+0-9.eE]+)\s*"
            m = re.match(r"\[" + ",".join([num] * n) + r"\]", value)
            assert m, f"{key}: sscanf('[%f, ...]') fails on {value[:40]!r}"
            out[key] = [float(x) for x in m.groups()]
    return out


def test_reply_is_what_sim_json_reads_with_frames_converted():
    (m,) = infer_ardupilot_mappings(quad_signals())
    codec = ArduPilotCodec(m)
    half = math.radians(10.0) / 2
    att = (math.cos(half), math.sin(half), 0.0, 0.0)   # +10 deg about the forward axis
    values = {"quad.position": [1.0, 2.0, 3.0], "quad.velocity": [0.1, 0.2, 0.3],
              "quad.attitude": list(att), "quad.imu.accel": [0.5, 0.25, 9.8],
              "quad.imu.gyro": [0.01, 0.02, 0.03], "quad.angular_velocity": [0.0, 0.0, 0.0]}
    codec.set_home({"quad.position": [1.0, 1.0, 1.0]})
    data = codec.encode(2_502_500, values)
    assert data.startswith(b"\n{") and data.endswith(b"}\n") and data.count(b"\n") == 2
    assert b": " not in data and b", " not in data
    got = sim_json_parse(data)
    assert got["timestamp"] == 2.5025
    assert got["gyro"] == [0.01, -0.02, -0.03]                  # FLU -> FRD
    assert got["accel_body"] == [0.5, -0.25, -9.8]
    assert got["position"] == pytest.approx([1.0, 0.0, -2.0])    # ENU - home -> NED
    assert got["velocity"] == [0.2, 0.1, -0.3]
    q = got["quaternion"]
    assert q == pytest.approx(list(convert.quat_flu_enu_to_frd_ned(att)))
    # +10 deg about the forward axis lifts the left side: right wing down, NED roll +10 deg;
    # manta's identity attitude faces east: yaw 90 deg
    roll, pitch, yaw = convert.euler_frd_ned(q)
    assert math.degrees(roll) == pytest.approx(10.0)
    assert math.degrees(yaw) == pytest.approx(90.0) and abs(pitch) < 1e-12


def test_servo_frames_of_both_magics_and_nothing_else():
    f16 = wire.parse(struct.pack("<HHI16H", 18458, 400, 7, *range(1000, 1016)))
    assert f16 == wire.ServoFrame(18458, 400, 7, tuple(range(1000, 1016)))
    f32 = wire.parse(struct.pack("<HHI32H", 29569, 1000, 2**32 - 1, *range(1000, 1032)))
    assert f32.frame_count == 2**32 - 1 and len(f32.pwm) == 32
    assert wire.parse(wire.pack(400, 3, [1500] * 4, channels=32)).pwm[:5] == (1500,) * 4 + (0,)
    for junk in (b"", b"\x00H" * 20, struct.pack("<HHI16H", 29569, 400, 1, *[0] * 16),
                 struct.pack("<HHI32H", 18458, 400, 1, *[0] * 32), b"x" * 41):
        assert wire.parse(junk) is None


def test_pwm_maps_onto_inputs_and_bad_pulses_reject_the_frame():
    (m,) = infer_ardupilot_mappings(quad_signals(), {None: {"actuators": {
        "0": "quad.m1.throttle", "1": "quad.m2.throttle", "2": "quad.m3.throttle",
        "3": "quad.m4.throttle",
        "20": {"input": "quad.flap.angle", "min": -0.5, "max": 0.5, "pwm_min": 1100,
               "pwm_max": 1900}}}})
    assert [c.index for c in m.channels] == [0, 1, 2, 3, 20]
    codec = ArduPilotCodec(m)
    pwm = [1000, 1500, 2000, 0] + [0] * 16 + [1500] + [0] * 11
    v = codec.inputs(pwm)
    assert v.clamped == 0 and v.inputs == {"quad.m1.throttle": 0.0, "quad.m2.throttle": 0.5,
                                           "quad.m3.throttle": 1.0, "quad.m4.throttle": 0.0,
                                           "quad.flap.angle": 0.0}
    assert codec.inputs([900, 2100, 1500, 1500] + [0] * 28).clamped == 2
    bad = codec.inputs([1500, 2500, 1500, 1500] + [0] * 28)
    assert bad.inputs is None and "pwm[1] = 2500 us" in bad.reason
    assert codec.inputs([1500, 1500, 1500, 700] + [0] * 28).inputs is None
    assert codec.inputs([1500] * 4 + [65535] * 12).inputs is not None, "unmapped: ignored"
    short = codec.inputs([1500] * 16)           # a 16-channel frame: pwm[20] is no pulse
    assert short.inputs["quad.flap.angle"] == -0.5


def test_mapping_problems_are_collected_and_name_the_fix():
    with pytest.raises(MappingError) as e:
        infer_ardupilot_mappings(quad_signals(), {None: {"actuators": {
            "40": "quad.m1.throttle", "1": "quad.m2.thrtle",
            "2": {"input": "quad.m3.throttle", "pwm_min": 2000, "pwm_max": 1000},
            "3": {"input": "quad.m4.throttle", "speed": 1}}}})
    text = str(e.value)
    assert "outside ArduPilot's 0..31" in text and "Did you mean ['quad.m2.throttle'" in text
    assert "pwm_min 2000 must be below pwm_max 1000" in text and "unknown keys ['speed']" in text
    with pytest.raises(MappingError, match="truth states .* are missing"):
        infer_ardupilot_mappings(quad_signals(truth=False))
    with pytest.raises(MappingError, match="ArduPilot's JSON backend needs the rigid state"):
        infer_ardupilot_mappings(quad_signals(), {None: {"truth": None}})


def test_default_mapping_needs_no_magnetometer_or_gps():
    (m,) = infer_ardupilot_mappings(quad_signals())
    assert m.craft.mag is None and m.craft.gps is None
    assert m.channels == tuple(PwmChannel(i, f"quad.m{i + 1}.throttle") for i in range(4))
    text = "\n".join(m.describe())
    assert "pwm[0] (SERVO1) 1000-2000 us -> quad.m1.throttle 0..1" in text


def test_frame_plan_steps_whole_ticks_or_refuses_naming_both_rates():
    assert frame_plan(2500, None) == (400, 2500, 1)
    assert frame_plan(1250, 400) == (400, 2500, 2)
    assert frame_plan(1000, 1000.0) == (1000, 1000, 1)
    with pytest.raises(ValueError, match=r"1200 Hz last 833\.333 us"):
        frame_plan(1000, 1200)
    with pytest.raises(ValueError, match=r"1000 Hz \(1000 us\).*2500 us ticks \(400 Hz\)"):
        frame_plan(2500, 1000)
    with pytest.raises(ValueError, match="not a whole frame rate"):
        frame_plan(3000, None)
