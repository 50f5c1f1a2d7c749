"""Our MAVLink framing against pymavlink's own encoder and parser."""
from __future__ import annotations

import os
import random

import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.px4 import wire


def pymav():
    return mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def test_our_frames_parse_with_pymavlink():
    seq = wire.Sequence()
    enc = wire.Encoder(wire.HIL_SENSOR, seq)
    frame = enc.frame(4000, 0.1, -0.2, -9.81, 0.01, 0.02, 0.03, 0.2, 0.0, 0.4, 955.9, 0.0,
                      488.0, 11.8, 0x1BFF, 0)
    (msg,) = pymav().parse_buffer(frame)
    assert msg.get_type() == "HIL_SENSOR" and msg.time_usec == 4000
    assert msg.zacc == pytest.approx(-9.81) and msg.fields_updated == 0x1BFF and msg.id == 0
    gps = wire.Encoder(wire.HIL_GPS, seq).frame(8000, 473977420, 85455940, 488000, 30, 40, 0,
                                                0, 0, 0, 65535, 3, 10, 0, 0)
    (g,) = pymav().parse_buffer(gps)
    assert (g.lat, g.fix_type, g.cog, g.satellites_visible) == (473977420, 3, 65535, 10)
    assert frame[4] == 0 and gps[4] == 1, "one sequence counter per link"


def test_payload_trailing_zeros_are_trimmed():
    frame = wire.encode(wire.HIL_SENSOR, {"time_usec": 1}, seq=0)
    assert frame[1] < wire.SPECS[wire.HIL_SENSOR].struct.size
    (msg,) = pymav().parse_buffer(frame)
    assert msg.time_usec == 1 and msg.zacc == 0.0


def test_pymavlink_frames_parse_with_ours():
    mav = pymav()
    data = b"".join([
        mavlink.MAVLink_heartbeat_message(0, 12, 0, 0, 0, 3).pack(mav),
        mavlink.MAVLink_command_long_message(0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0).pack(mav),
        mavlink.MAVLink_hil_actuator_controls_message(123, [0.5] * 4 + [0] * 12, 129, 1).pack(mav),
    ])
    p = wire.FrameParser()
    frames = p.feed(data[:7]) + p.feed(data[7:])
    assert [f[0] for f in frames] == [0, 76, 93]
    assert frames[1][1]["command"] == 511 and frames[1][1]["param1"] == 115
    assert frames[2][1]["controls"][:4] == (0.5,) * 4 and frames[2][1]["mode"] == 129
    assert p.rejected == 0


def test_mavlink1_frames_parse():
    mav = mavlink.MAVLink(None, 1, 1)
    mav.WIRE_PROTOCOL_VERSION = "1.0"
    msg = mavlink.MAVLink_heartbeat_message(0, 12, 0, 0, 0, 3)
    frame = msg.pack(mav, force_mavlink1=True)
    assert frame[0] == wire.MAGIC_V1
    assert [f[0] for f in wire.FrameParser().feed(frame)] == [0]


def test_garbage_is_skipped_and_counted():
    rnd = random.Random(5)
    good = mavlink.MAVLink_hil_actuator_controls_message(7, [0.25] * 16, 0, 1).pack(pymav())
    p = wire.FrameParser()
    got = []
    for _ in range(200):
        junk = bytes(rnd.randrange(256) for _ in range(rnd.randrange(60)))
        got += p.feed(junk + good)
    assert len(got) == 200 and all(f[1]["time_usec"] == 7 for f in got)
    assert p.rejected > 0


def test_a_bogus_long_header_does_not_stall_a_real_frame():
    good = mavlink.MAVLink_hil_actuator_controls_message(9, [0.0] * 16, 0, 1).pack(pymav())
    p = wire.FrameParser()
    assert p.feed(b"\xfd\xff\x00\x00" + good) != []       # 0xFD claiming 255 bytes: garbage
    assert p.feed(os.urandom(3000)) is not None


def test_corrupted_crc_is_rejected():
    good = bytearray(wire.encode(wire.HIL_ACTUATOR_CONTROLS, {"time_usec": 3}, seq=0))
    good[-1] ^= 0xFF
    p = wire.FrameParser()
    assert p.feed(bytes(good)) == [] and p.rejected == len(good)


def test_crc_matches_the_reference_table():
    data = os.urandom(100)
    crc = 0xFFFF
    for b in data:
        crc = (crc >> 8) ^ wire._TABLE[(crc ^ b) & 0xFF]
    assert wire.x25(data) == crc == mavlink.x25crc(data).crc


def test_the_encoder_frames_as_the_generic_encoder_does():
    """Encoder.frame (the hot path: per-sequence headers, one CRC call) gives the bytes of
    wire.encode (the spec-driven one) for every message the PX4 link sends."""
    rnd = random.Random(11)
    seq = wire.Sequence()
    for msg_id in (wire.HIL_SENSOR, wire.HIL_GPS, wire.HIL_STATE_QUATERNION,
                   wire.DISTANCE_SENSOR, wire.COMMAND_ACK):
        spec = wire.SPECS[msg_id]
        enc = wire.Encoder(msg_id, seq)
        for k in range(300):
            values, flat = {}, []
            for name, n, code in zip(spec.fields, spec.arrays, _codes(spec.struct.format)):
                draw = [_value(rnd, code, k) for _ in range(n or 1)]
                values[name] = draw if n else draw[0]
                flat += draw
            s = seq.value
            assert enc.frame(*flat) == wire.encode(msg_id, values, seq=s), (spec.name, k)
            assert seq.value == (s + 1) & 0xFF


def _codes(fmt: str) -> list[str]:
    """One struct code per field of a pymavlink format ("<Q4ff..." -> Q, f (x4 array), f)."""
    out, digits = [], ""
    for c in fmt.lstrip("<"):
        if c.isdigit():
            digits += c
            continue
        out.append(c)
        digits = ""
    return out


def _value(rnd: random.Random, code: str, k: int):
    if k % 7 == 0:              # zeros: trimmed payloads down to one byte
        return 0.0 if code in "fd" else 0
    if code in "fd":
        return rnd.uniform(-1e3, 1e3)
    bits = {"B": 8, "b": 8, "H": 16, "h": 16, "I": 32, "i": 32, "Q": 64, "q": 64}[code]
    lo, hi = (0, 2 ** bits - 1) if code.isupper() else (-2 ** (bits - 1), 2 ** (bits - 1) - 1)
    return rnd.randint(lo, hi)


def test_the_actuator_reader_agrees_with_the_parser_and_refuses_the_rest():
    rnd = random.Random(3)
    mav = pymav()
    reader = wire.ActuatorFrame()
    for k in range(200):
        controls = [0.0 if k % 5 == 0 else rnd.uniform(-1, 1) for _ in range(16)]
        msg = mavlink.MAVLink_hil_actuator_controls_message(rnd.randrange(2 ** 40), controls,
                                                            rnd.choice((0, 129)), k % 2)
        frame = msg.pack(mav)
        ((_, f),) = wire.FrameParser().feed(frame)
        assert reader.read(frame) == (f["time_usec"], f["controls"], f["mode"], f["flags"])
    bad = bytearray(frame)
    bad[-1] ^= 0xFF
    assert reader.read(bytes(bad)) is None                      # bad CRC
    assert reader.read(frame + frame) is None                   # more than one frame
    assert reader.read(frame[:-1]) is None                      # truncated
    other = mavlink.MAVLink_heartbeat_message(0, 12, 0, 0, 0, 3).pack(mav)
    assert reader.read(other) is None                           # another message
