"""The launcher's ground link decodes only the messages it reads: `wanted_frames` keeps those
frames of a datagram (bytes unchanged, in order) and passes anything that is not whole frames
on whole, for pymavlink's own parser to judge."""
from __future__ import annotations

import os
import random

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from bridge.launch.ground import READ_IDS, wanted_frames  # noqa: E402


def frames(mav):
    return [mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(mav),
            mavlink.MAVLink_attitude_message(5, 0.1, 0, 0, 0, 0, 0).pack(mav),
            mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav),
            mavlink.MAVLink_global_position_int_message(9, 1, 2, 3, 2500, 0, 0, 0, 0).pack(mav),
            mavlink.MAVLink_vfr_hud_message(1, 2, 3, 4, 5, 6).pack(mav),
            mavlink.MAVLink_statustext_message(6, b"Ready for takeoff!").pack(mav)]


def test_only_the_read_messages_are_kept_whole_and_in_order():
    mav = mavlink.MAVLink(None, 1, 1)
    rnd = random.Random(1)
    for _ in range(50):
        pick = [rnd.choice(frames(mav)) for _ in range(rnd.randrange(1, 12))]
        kept = wanted_frames(b"".join(pick))
        want = [f for f in pick if (f[7] | f[8] << 8 | f[9] << 16) in READ_IDS]
        assert kept == b"".join(want)
        got = mavlink.MAVLink(None, 255, 190).parse_buffer(kept) or []
        assert len(got) == len(want)


def test_mavlink1_frames_are_sorted_too():
    mav = mavlink.MAVLink(None, 1, 1)
    mav1 = mavlink.MAVLink(None, 1, 1)
    mav1.WIRE_PROTOCOL_VERSION = "1.0"
    beat = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(mav1, force_mavlink1=True)
    hud = mavlink.MAVLink_vfr_hud_message(1, 2, 3, 4, 5, 6).pack(mav1, force_mavlink1=True)
    assert beat[0] == 0xFE
    assert wanted_frames(hud + beat) == beat
    assert wanted_frames(frames(mav)[4]) == b""


def test_what_is_not_whole_frames_is_passed_on_whole():
    mav = mavlink.MAVLink(None, 1, 1)
    data = b"".join(frames(mav))
    for junk in (data[:-4], b"\x00garbage" + data, data + b"\xfd\x09", data + b"\x01"):
        assert wanted_frames(junk) == junk
