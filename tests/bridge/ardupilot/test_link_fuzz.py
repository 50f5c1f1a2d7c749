"""Hostile input on ArduPilot's port (bridge/ardupilot/link.py, wire.py: the JSON backend's UDP
servo frames), fuzzed with Hypothesis over real loopback sockets: a bad magic, a wrong length,
frame_rate 0, "negative" (a uint16: -1 arrives as 65535) or huge, a frame_count that repeats or
goes back, pulses no servo sends (the pulses are uint16: NaN cannot be sent; 0 is "no pulse",
1..799 and 2201..65535 us are refused), an HTTP request and random bytes. UDP has no
connection, so "a client that connects and never speaks" has no meaning here: a sender that is
never heard from never opens a session (PX4's TCP port: tests/bridge/px4/test_link_fuzz.py).

Two crafts fly one world, each with its own UDP port and peer thread; craft 0's peer sends the
bad datagrams before its valid frame. Each example checks that no exception escapes, craft 1
flies every frame, craft 0 flies on (or, refused for its frame rate, ends alone), the truth
state stays finite, and the log holds a few lines per kind of bad input, not one per datagram.
The figures are printed at the end of the run (tests/bridge/conftest.py)."""
from __future__ import annotations

import math
import socket
import struct
import threading

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridge.ardupilot import wire
from bridge.ardupilot.assemble import ardupilot_lockstep
from bridge.ardupilot.codec import ArduPilotOptions
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions, close

from standin import StandinQuad

RATE, TICK_US, TICKS = 400, 2500, 60
FUZZ = settings(max_examples=4, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def frame(count: int, pwm: int = 1500, rate: int = RATE) -> bytes:
    return wire.pack(rate, count, [pwm] * 16)


# -- kinds: (data) -> bad(count) -> list of datagrams -------------------------------------------
def bad_magic(data):
    magic = data.draw(st.integers(0, 0xFFFF).filter(lambda m: m not in (wire.MAGIC_16,
                                                                        wire.MAGIC_32)))
    return lambda k: [struct.pack("<H", magic) + frame(k)[2:]]


def wrong_length(data):
    size = data.draw(st.integers(0, 600).filter(lambda n: n not in (40, 72)))
    return lambda k: [(frame(k) * 20)[:size]]


def bad_pulses(data):
    pulse = data.draw(st.one_of(st.integers(1, 799), st.integers(2201, 0xFFFF)))
    return lambda k: [frame(k, pulse)]


def repeated_count(data):
    copies = data.draw(st.integers(1, 4))
    return lambda k: [frame(k)] * copies


def http_request(data):
    path = data.draw(st.text("abcdefghijklmnopqrstuvwxyz/", max_size=30))
    return lambda k: [f"GET /{path} HTTP/1.1\r\nHost: 127.0.0.1:9002\r\n\r\n".encode()]


def random_bytes(data):
    blobs = data.draw(st.lists(st.binary(min_size=0, max_size=200), min_size=1, max_size=3))
    return lambda k: blobs


def frame_rate(value):
    return lambda data: (lambda k: [frame(k, rate=value)])


#: kinds after which craft 0 flies on; the warning each leaves in the log
STAYS = {"bad magic": (bad_magic, "not a servo frame"),
         "wrong length": (wrong_length, "not a servo frame"),
         "pulse out of band": (bad_pulses, "command"),
         "frame_count repeats": (repeated_count, None),
         "HTTP request": (http_request, "not a servo frame"),
         "random bytes": (random_bytes, "not a servo frame")}
#: kinds that end craft 0's session (its process is refused): frame_rate 0, -1 (65535), huge
REFUSED = {"frame_rate 0": frame_rate(0), "frame_rate -1 (65535)": frame_rate(0xFFFF),
           "frame_rate huge": frame_rate(50_000)}


class Peer:
    """ArduPilot's side in a thread: frame k, wait for its answer (resend after 0.3 s, as
    ArduPilot does after 1 s), k + 1; `bad[k]()` datagrams go first."""

    def __init__(self, port: int, bad=None, ticks=(), back_at: int | None = None) -> None:
        self.addr = ("127.0.0.1", port)
        self.bad, self.ticks, self.back_at = bad, set(ticks), back_at
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.3)
        self.stop = threading.Event()
        self.sent_bad = self.replies = 0
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self) -> None:
        k = 0
        while not self.stop.is_set():
            if self.bad is not None and k in self.ticks:
                self.ticks.discard(k)
                for d in self.bad(k):
                    self.sock.sendto(d, self.addr)
                    self.sent_bad += 1
            if self.back_at is not None and k == self.back_at:
                self.back_at = None
                self.sock.sendto(frame(k - 2), self.addr)     # a new process? re-synchronise
                self.sent_bad += 1
                self._answer()
            self.sock.sendto(frame(k), self.addr)
            if self._answer():
                k += 1

    def _answer(self) -> bool:
        try:
            self.sock.recv(4096)
        except (socket.timeout, OSError):
            return False
        self.replies += 1
        return True

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2.0)
        self.sock.close()


def fly(make_peer0):
    rep = Collect()
    stepper = StandinQuad(crafts=2, dt_us=TICK_US)
    ls = ardupilot_lockstep(stepper, port=0, frame_rate=RATE, reporter=rep,
                            options=ArduPilotOptions(peer_timeout_s=2.0),
                            lockstep=LockstepOptions(prestart_speed=None, max_ticks=TICKS,
                                                     leave_after_s=2.0))
    ports = [link.transport.port for link in ls.links]
    peers = [make_peer0(ports[0]), Peer(ports[1])]
    try:
        (s,) = ls.serve(1, connect_timeout_s=10.0)      # no exception escapes
    finally:
        for p in peers:
            p.close()
        close(ls)
    assert s.ticks == TICKS and s.reason == f"reached max_ticks = {TICKS}"
    assert all(math.isfinite(x) for v in stepper.values().values() for x in v)
    (v1,) = [v for v in s.vehicles if v.craft == "quad1"]
    assert v1.ticks == TICKS and v1.stats["rejected_commands"] == 0
    mine = [m for k, m in rep.events if k == "warning" and m.startswith("ArduPilot instance 0")]
    return s, rep, peers[0], mine


def bounded(lines: list[str], count: int) -> bool:
    """At most the counted warnings (1st, 2nd, 4th...) of two kinds for `count` bad inputs."""
    return len(lines) <= 2 * (math.floor(math.log2(max(count, 1))) + 1)


@pytest.mark.parametrize("kind", sorted(STAYS))
@FUZZ
@given(data=st.data())
def test_bad_datagrams_cost_only_themselves(fuzz_tally, kind, data):
    make, warn = STAYS[kind]
    bad = make(data)
    ticks = data.draw(st.sets(st.integers(1, TICKS - 5), min_size=1, max_size=TICKS // 2))
    s, rep, peer, mine = fly(lambda port: Peer(port, bad, ticks))
    (v0,) = [v for v in s.vehicles if v.craft == "quad0"]
    assert v0.reason == s.reason and v0.ticks == TICKS, v0      # it flew every frame
    assert bounded(mine, peer.sent_bad), mine
    if warn is not None:
        assert any(warn in m for m in mine), mine
    st0 = v0.stats
    refused = st0["rejected_datagrams"] + st0["rejected_commands"]
    if kind == "frame_count repeats":
        assert refused == 0 and st0["resends"] + st0["coalesced"] >= 1
    else:
        assert refused == peer.sent_bad
    fuzz_tally.add("ArduPilot UDP", kind, tried=peer.sent_bad, refused=refused,
                   survived=True)


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(sorted(REFUSED)), at=st.integers(2, TICKS - 5))
def test_a_frame_rate_not_the_bridges_ends_that_vehicle_alone(fuzz_tally, kind, at):
    """Judged once an answer has stepped one frame (from frame 2 on here): the first frames
    carry ArduPilot's start-up rate and the one it derived from the first answer alone."""
    bad = REFUSED[kind](None)
    s, rep, peer, mine = fly(lambda port: Peer(port, bad, {at}))
    (v0,) = [v for v in s.vehicles if v.craft == "quad0"]
    assert "sends frames at" in v0.reason and v0.ticks == at, v0
    session = [m for m in rep.of("session") if "ArduPilot instance 0" in m and "left" in m]
    assert len(session) == 1 and not mine
    fuzz_tally.add("ArduPilot UDP", kind, tried=peer.sent_bad,
                   refused=peer.sent_bad, survived=True)


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(at=st.integers(3, TICKS - 10))
def test_a_frame_count_that_goes_back_resynchronises_that_vehicle(fuzz_tally, at):
    s, rep, peer, mine = fly(lambda port: Peer(port, back_at=at))
    sessions = [v for v in s.vehicles if v.craft == "quad0"]
    assert len(sessions) == 2 and "frame_count went back" in sessions[0].reason, sessions
    assert sessions[1].reason == s.reason
    lines = [m for m in rep.of("session") if "ArduPilot instance 0" in m]
    assert len(lines) == 3, lines    # joined; then one left, one joined: per event, not per frame
    fuzz_tally.add("ArduPilot UDP", "frame_count goes back", tried=peer.sent_bad, refused=0,
                   survived=True)


def test_garbage_before_any_frame_is_dropped_and_the_first_frame_opens_the_session(
        fuzz_tally):
    """An HTTP request and random bytes before ArduPilot starts: counted in the session they
    precede, never taken for a process."""
    junk = [b"GET / HTTP/1.1\r\n\r\n", bytes(range(256)), b""]
    s, rep, peer, mine = fly(lambda port: Peer(port, lambda k: junk, {0}))
    (v0,) = [v for v in s.vehicles if v.craft == "quad0"]
    assert v0.reason == s.reason and v0.stats["rejected_datagrams"] == len(junk)
    assert len(mine) == 1 and f"ignored {len(junk)} datagram(s)" in mine[0], mine
    fuzz_tally.add("ArduPilot UDP", "garbage before the first frame", tried=len(junk),
                   refused=len(junk), survived=True)
