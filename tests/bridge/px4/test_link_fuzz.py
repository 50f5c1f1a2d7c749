"""Hostile input on PX4's port (bridge/px4/link.py, wire.py), fuzzed with Hypothesis: bad CRCs,
truncated and oversize frames, unknown message ids, MAVLink 1 and 2 mixed, HIL_ACTUATOR_CONTROLS
with NaN, inf, float32's extremes (+-1e300 does not fit a float32: on the wire it is +-inf) or
unknown mode flags, time going backwards, an HTTP request and random bytes; over real loopback
TCP: a second autopilot on the same port and a client that connects and never speaks.

Two crafts fly one world: craft 0's PX4 sends the bad input (beside its valid answers), craft 1's
is well behaved. Each example checks that no exception escapes, the world and craft 1 fly every
tick, craft 0's session stays up or ends for it alone, the truth state stays finite, and the log
has a few lines per kind of bad input (counted: 1st, 2nd, 4th... time), not one per frame. The
figures are printed at the end of the run (tests/bridge/conftest.py)."""
from __future__ import annotations

import math
import socket
import struct
import threading
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions, close
from bridge.px4 import wire
from bridge.px4.assemble import px4_lockstep
from bridge.transports.memory import MemoryTransport
from bridge.transports.tcp import TcpServer

from standin import StandinQuad

TICKS = 60
MAV = mavlink.MAVLink(None, 1, 1)
SPEC = wire.SPECS[wire.HIL_ACTUATOR_CONTROLS]
FUZZ = settings(max_examples=10, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def controls_frame(time_usec: int, controls, mode: int = 129, flags: int = 1, *,
                   v1: bool = False) -> bytes:
    """HIL_ACTUATOR_CONTROLS packed by hand, so that any float32 bit pattern (NaN, inf) fits."""
    payload = SPEC.pack({"time_usec": time_usec, "controls": list(controls), "flags": flags,
                         "mode": mode})
    extra = bytes((SPEC.crc_extra,))
    if v1:
        head = struct.pack("<BBBBB", len(payload), 0, 1, 1, wire.HIL_ACTUATOR_CONTROLS)
        crc = wire.x25(head + payload + extra)
        return b"\xfe" + head + payload + struct.pack("<H", crc)
    return raw_v2(wire.HIL_ACTUATOR_CONTROLS, payload, SPEC.crc_extra)


def raw_v2(msg_id: int, payload: bytes, crc_extra: int) -> bytes:
    head = struct.pack("<BBBBBBBHB", wire.MAGIC_V2, len(payload), 0, 0, 0, 1, 1,
                       msg_id & 0xFFFF, msg_id >> 16)
    crc = wire.x25(head[1:] + payload + bytes((crc_extra,)))
    return head + payload + struct.pack("<H", crc)


def good(time_usec: int, value: float = 0.6, *, v1: bool = False) -> bytes:
    return controls_frame(time_usec, [value] * 16, v1=v1)


# -- kinds of bad input: (draw) -> bad_chunk(time_usec) ----------------------------------------
finite = st.floats(-0.5, 1.5, width=32)
nonfinite = st.sampled_from([math.nan, math.inf, -math.inf, -math.nan])
extreme = st.sampled_from([3.4e38, -3.4e38, 1e30, -1e30])


def bad_crc(data):
    flip = data.draw(st.integers(1, 0xFFFF))
    def make(t):
        f = bytearray(good(t, 0.0))
        f[-2] ^= flip & 0xFF
        f[-1] ^= flip >> 8
        return bytes(f)
    return make


def truncated(data):
    cut = data.draw(st.integers(1, len(good(0)) - 1))
    return lambda t: good(t, 0.0)[:cut]


def oversize(data):
    extra = data.draw(st.binary(min_size=1, max_size=255 - SPEC.struct.size))
    crc_ok = data.draw(st.booleans())
    def make(t):
        payload = SPEC.pack({"time_usec": t, "controls": [0.0] * 16, "flags": 1,
                             "mode": 129}) + extra
        f = raw_v2(wire.HIL_ACTUATOR_CONTROLS, payload, SPEC.crc_extra)
        return f if crc_ok else f[:-1] + bytes((f[-1] ^ 1,))
    return make


def unknown_id(data):
    msg_id = data.draw(st.integers(0, 0xFFFFFF).filter(lambda i: i not in wire.SPECS))
    payload = data.draw(st.binary(min_size=1, max_size=255))
    frame = raw_v2(msg_id, payload, data.draw(st.integers(0, 255)))
    return lambda t: frame


def nan_inf_commands(data):
    values = data.draw(st.lists(st.one_of(finite, nonfinite), min_size=16, max_size=16)
                       .filter(lambda v: not all(map(math.isfinite, v[:4]))))   # mapped: 0..3
    return lambda t: controls_frame(t, values)


def extreme_commands(data):
    values = data.draw(st.lists(st.one_of(finite, extreme), min_size=16, max_size=16)
                       .filter(lambda v: any(abs(x) > 1.5 for x in v[:4])))   # mapped: 0..3
    return lambda t: controls_frame(t, values)


def unknown_mode_flags(data):
    mode = data.draw(st.integers(0, 255))
    flags = data.draw(st.integers(0, 2**64 - 1)) | 1       # bit 0 (lockstep) as PX4 sends it
    return lambda t: controls_frame(t, [0.6] * 16, mode, flags)


def time_backwards(data):
    back = data.draw(st.integers(1, 10**6))      # before the previous tick's answer (4000 us)
    return lambda t: controls_frame(max(0, t - 4000 - back), [0.0] * 16)


def http_request(data):
    path = data.draw(st.text("abcdefghijklmnopqrstuvwxyz/", max_size=30))
    return lambda t: f"GET /{path} HTTP/1.1\r\nHost: 127.0.0.1:4560\r\n\r\n".encode()


def random_bytes(data):
    blob = data.draw(st.binary(min_size=1, max_size=300))
    return lambda t: blob


KINDS = {"bad CRC": bad_crc, "truncated frame": truncated, "oversize frame": oversize,
         "unknown message id": unknown_id, "NaN/inf controls": nan_inf_commands,
         "float32 extreme controls": extreme_commands, "unknown mode flags": unknown_mode_flags,
         "time going backwards": time_backwards, "HTTP request": http_request,
         "random bytes": random_bytes}
#: the counted warning each kind raises (None: nothing to warn about, the frame is valid)
WARNS = {"NaN/inf controls": "rejected a non-finite command",
         "float32 extreme controls": "clamped out-of-range controls",
         "time going backwards": "ignored a HIL_ACTUATOR_CONTROLS stamped",
         "unknown mode flags": None}
GARBAGE = "bytes that are not a MAVLink frame"


class Hostile:
    """PX4's side of craft 0: answers every HIL_SENSOR, preceded on `bad_ticks` by bad input
    (`after`: the bad input follows the answer instead)."""

    def __init__(self, make, bad_ticks, *, after: bool = False, v1_ticks=()) -> None:
        self.make, self.bad_ticks, self.after = make, set(bad_ticks), after
        self.v1_ticks = set(v1_ticks)
        self.parser = wire.FrameParser()
        self.n = self.sent_bad = 0

    def __call__(self, data: bytes) -> bytes:
        out = b""
        for msg_id, f in self.parser.feed(data):
            if msg_id != wire.HIL_SENSOR:
                continue
            t, n = f["time_usec"], self.n
            self.n += 1
            answer = good(t, v1=n in self.v1_ticks)
            if n in self.bad_ticks:
                self.sent_bad += 1
                bad = self.make(t)
                out += answer + bad if self.after else bad + answer
            else:
                out += answer
        return out


def fly(peer0) -> tuple:
    peer1 = Hostile(None, ())
    rep = Collect()
    stepper = StandinQuad(crafts=2)
    ls = px4_lockstep(stepper, transports=[MemoryTransport(peer0), MemoryTransport(peer1)],
                      reporter=rep, lockstep=LockstepOptions(prestart_speed=None,
                                                             max_ticks=TICKS, leave_after_s=0.2))
    (s,) = ls.serve(1)      # no exception escapes
    return ls, s, rep, stepper


def finite_state(stepper) -> bool:
    return all(math.isfinite(x) for v in stepper.values().values() for x in v)


def check_flight(ls, s, rep, stepper, bad_sent: int, warn: str | None) -> None:
    assert s.ticks == TICKS and s.reason == f"reached max_ticks = {TICKS}"
    assert s.stats[1]["actuator"] == TICKS and s.stats[1]["rejected_commands"] == 0
    assert finite_state(stepper), stepper.values()
    mine = [m for k, m in rep.events if k == "warning" and m.startswith("PX4 instance 0")]
    # counted warnings: the 1st, 2nd, 4th, 8th... time, per kind; never one per frame
    assert len(mine) <= 2 * (math.floor(math.log2(max(bad_sent, 1))) + 1), mine
    if warn is not None and bad_sent:
        assert any(warn in m for m in mine), (warn, mine)


@pytest.mark.parametrize("kind", sorted(KINDS))
@FUZZ
@given(data=st.data())
def test_each_kind_of_bad_frame_costs_only_itself(fuzz_tally, kind, data):
    make = KINDS[kind](data)
    ticks = data.draw(st.sets(st.integers(1, TICKS - 1), min_size=1, max_size=TICKS))
    after = data.draw(st.booleans())
    peer = Hostile(make, ticks, after=after)
    ls, s, rep, stepper = fly(peer)
    check_flight(ls, s, rep, stepper, peer.sent_bad, WARNS.get(kind, GARBAGE))
    st0 = s.stats[0]
    # every answer arrived and counts; a bad frame counts only where it is a valid message
    applied = st0["actuator"] - st0["rejected_commands"] - st0["time_backwards"] - TICKS
    assert 0 <= applied <= peer.sent_bad
    if kind in ("unknown mode flags", "float32 extreme controls"):
        assert applied == peer.sent_bad             # valid frames: taken (clamped where needed)
    else:
        assert applied == 0                         # everything else: refused
    # craft 0 answered every tick: its session stayed up to the end
    (v0,) = [v for v in s.vehicles if v.craft == "quad0"]
    survived = v0.reason == s.reason and v0.ticks == TICKS
    fuzz_tally.add("PX4 TCP", kind, tried=peer.sent_bad, refused=peer.sent_bad - applied,
                   survived=survived)
    assert survived


@FUZZ
@given(v1=st.sets(st.integers(0, TICKS - 1)))
def test_mavlink_1_and_2_mixed_are_both_read(fuzz_tally, v1):
    peer = Hostile(None, (), v1_ticks=v1)
    ls, s, rep, stepper = fly(peer)
    check_flight(ls, s, rep, stepper, 0, None)
    assert s.stats[0]["actuator"] == TICKS and ls.links[0].parser.rejected == 0
    fuzz_tally.add("PX4 TCP", "MAVLink 1 and 2 mixed", tried=len(v1), refused=0, survived=True)


def test_an_answer_stamped_in_the_past_alone_lets_craft_0_go_and_the_world_flies_on(
        fuzz_tally):
    """Time going backwards as craft 0's only answer: it is never taken for the tick's answer,
    so craft 0 leaves after leave_after_s; craft 1 flies every tick."""
    class Backwards(Hostile):
        def __call__(self, data):
            out = b""
            for msg_id, f in self.parser.feed(data):
                if msg_id == wire.HIL_SENSOR:
                    self.n += 1
                    t = f["time_usec"]
                    out += good(t if self.n < 20 else t - 50_000)
                    self.sent_bad += self.n >= 20
            return out
    peer = Backwards(None, ())
    ls, s, rep, stepper = fly(peer)
    (left,) = s.vehicles[:1]
    assert left.craft == "quad0" and "let go" in left.reason
    assert s.ticks == TICKS and s.stats[1]["actuator"] == TICKS and finite_state(stepper)
    assert len([m for m in rep.of("warning") if "stamped" in m]) <= 2
    fuzz_tally.add("PX4 TCP", "only answer in the past", tried=peer.sent_bad,
                   refused=peer.sent_bad, survived=True)


# -- real loopback TCP ------------------------------------------------------------------------
def px4_client(port: int, ticks: int, stop: threading.Event, garbage: bytes = b"") -> dict:
    """A minimal PX4 over TCP: answers each HIL_SENSOR, `garbage` first (in a thread)."""
    out = {"answered": 0}

    def run():
        with socket.create_connection(("127.0.0.1", port)) as sock:
            sock.settimeout(0.1)
            if garbage:
                sock.sendall(garbage)
            parser = wire.FrameParser()
            while not stop.is_set() and out["answered"] < ticks:
                try:
                    data = sock.recv(65536)
                except socket.timeout:
                    continue
                if not data:
                    return
                for msg_id, f in parser.feed(data):
                    if msg_id == wire.HIL_SENSOR and out["answered"] < ticks:
                        sock.sendall(good(f["time_usec"]))
                        out["answered"] += 1
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    out["thread"] = thread
    return out


def test_tcp_a_second_autopilot_on_the_same_port_waits_and_garbage_costs_nothing(fuzz_tally):
    """A second client on PX4's port waits in the backlog while the first flies (one PX4 per
    port); it opens the next session when the first leaves, and its HTTP request is garbage."""
    rep = Collect()
    server = TcpServer("127.0.0.1", 0)
    ls = px4_lockstep(StandinQuad(), transports=[server], reporter=rep,
                      lockstep=LockstepOptions(prestart_speed=None, max_ticks=400,
                                               watchdog_s=5.0))
    stop = threading.Event()
    try:
        first = px4_client(server.port, 100, stop)
        while not server.wait_peer(0.05):
            pass
        http = b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
        second = px4_client(server.port, 100, stop, garbage=http)
        (s1,) = ls.serve(1)         # the first one's session: it stops answering at 100
        assert s1.stats[0]["actuator"] == 100 and ls.links[0].parser.rejected == 0
        first["thread"].join(2.0)
        stop_first = time.monotonic()
        (s2,) = ls.serve(1, connect_timeout_s=5.0)
        assert time.monotonic() - stop_first < 30
        assert s2.stats[0]["actuator"] == 100
        assert ls.links[0].parser.rejected == len(http)
        assert finite_state(ls.stepper)
        assert len([m for m in rep.of("warning") if GARBAGE in m]) == 1
    finally:
        stop.set()
        close(ls)
    fuzz_tally.add("PX4 TCP", "second autopilot, same port", tried=1, refused=1, survived=True)


def test_tcp_a_client_that_connects_and_never_speaks_is_served_and_ends_cleanly(fuzz_tally):
    """A silent client is taken for a PX4 still booting: the bridge sends it sensors in real
    time (it does not block on it) and the session ends when it closes; nothing escapes."""
    rep = Collect()
    server = TcpServer("127.0.0.1", 0)
    ls = px4_lockstep(StandinQuad(), transports=[server], reporter=rep,
                      lockstep=LockstepOptions(prestart_speed=None))
    sock = socket.create_connection(("127.0.0.1", server.port))
    try:
        while not server.wait_peer(0.05):
            pass
        threading.Timer(0.3, sock.close).start()
        (s,) = ls.serve(1)
        assert "peer gone" in s.reason and s.ticks > 0 and not ls.links[0].started
        assert finite_state(ls.stepper)
    finally:
        sock.close()
        close(ls)
    fuzz_tally.add("PX4 TCP", "client that never speaks", tried=0, refused=0, survived=True)
