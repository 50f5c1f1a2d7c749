"""The lockstep scheduler and the PX4 link over the in-memory transport (no sockets)."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from bridge.px4.assemble import px4_lockstep
from bridge.px4 import wire
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions
from bridge.transports.memory import MemoryTransport
from bridge.core.watchdog import LockstepStalled

from standin import StandinQuad

MAV = mavlink.MAVLink(None, 1, 1)


class Px4Like:
    """Answers every HIL_SENSOR after the first `silent`, as PX4 does, synchronously."""

    def __init__(self, silent: int = 15, stop_after: int | None = None, value: float = 0.0,
                 stamp: bool = True, flags: int = 1):
        self.silent, self.stop_after, self.value, self.stamp = silent, stop_after, value, stamp
        self.flags = flags
        self.parser = wire.FrameParser()
        self.sensors: list[int] = []
        self.kinds: list[int] = []

    def __call__(self, data: bytes) -> bytes:
        out = b""
        for msg_id, f in self.parser.feed(data):
            self.kinds.append(msg_id)
            if msg_id != wire.HIL_SENSOR:
                continue
            self.sensors.append(f["time_usec"])
            n = len(self.sensors)
            if n > self.silent and (self.stop_after is None or n <= self.stop_after):
                out += mavlink.MAVLink_hil_actuator_controls_message(
                    f["time_usec"] if self.stamp else 0, [self.value] * 16, 129,
                    self.flags).pack(MAV)
        return out


def lockstep(peer, stepper=None, **options):
    t = MemoryTransport(peer)
    rep = Collect()
    ls = px4_lockstep(stepper or StandinQuad(), transports=[t], reporter=rep,
                      lockstep=LockstepOptions(**{"prestart_speed": None, **options}))
    return ls, t, rep


def test_does_not_block_before_the_first_actuator_message():
    peer = Px4Like(silent=10 ** 9)
    ls, _, _ = lockstep(peer, max_ticks=40)
    (s,) = ls.serve(1)
    assert s.ticks == 40 and len(peer.sensors) == 40
    assert peer.sensors == [4000 * (i + 1) for i in range(40)]
    assert not ls.links[0].started


def test_lockstep_applies_each_command_at_a_tick():
    stepper = StandinQuad()
    peer = Px4Like(silent=0, value=0.9)
    ls, _, _ = lockstep(peer, stepper, max_ticks=100)
    (s,) = ls.serve(1)
    assert s.stats[0]["actuator"] == 100 and ls.links[0].armed
    assert stepper.values()["quad.position"][2] > 0.1      # 0.9 throttle climbs


def test_a_missing_answer_is_reported_then_aborts_when_asked():
    peer = Px4Like(silent=2, stop_after=20)
    ls, _, rep = lockstep(peer, watchdog_s=0.1, watchdog_repeat_s=0.1, abort_after_s=0.35)
    with pytest.raises(LockstepStalled, match=r"HIL_ACTUATOR_CONTROLS from PX4 instance 0"):
        ls.serve(1)
    (first, *_) = rep.of("watchdog")
    assert "since sim time 0.084000 s (tick 20)" in first


def test_set_message_interval_is_acknowledged_and_honoured():
    peer = Px4Like(silent=0)
    ls, t, _ = lockstep(peer, max_ticks=50)
    t.feed(mavlink.MAVLink_command_long_message(0, 0, 511, 0, 115, 8000, 0, 0, 0, 0, 0)
           .pack(MAV))
    ls.serve(1)
    assert peer.kinds.count(wire.COMMAND_ACK) == 1
    states = peer.kinds.count(wire.HIL_STATE_QUATERNION)
    assert 24 <= states <= 26, "every 8000 us at a 4000 us tick"
    assert peer.kinds[0] == wire.HIL_SENSOR


def test_peer_hangup_ends_the_session_cleanly():
    peer = Px4Like(silent=0)
    ls, t, _ = lockstep(peer, max_ticks=None)
    calls = {"n": 0}

    def hang(data):
        calls["n"] += 1
        if calls["n"] == 30:
            t.hangup()
        return peer(data)

    t.responder = hang
    (s,) = ls.serve(1)
    assert "peer gone" in s.reason and 28 <= s.ticks <= 31


def test_the_clock_is_integer_for_a_day():
    ls, _, _ = lockstep(Px4Like())
    day = 86_400 * 250
    assert ls.time_us(day) == 86_400_000_000 + 4000
    assert isinstance(ls.time_us(day), int)
    frame = ls.links[0].codec.encode(day, ls.time_us(day), StandinQuad().values())
    (msg, *_) = mavlink.MAVLink(None).parse_buffer(frame)
    assert msg.time_usec == 86_400_004_000


def test_options_are_checked():
    with pytest.raises(ValueError, match="speed must be > 0"):
        LockstepOptions(speed=0)


def test_noise_free_sensors_are_reported_as_stale_for_px4():
    ls, _, rep = lockstep(Px4Like(silent=0), StandinQuad(noise=False), max_ticks=150)
    ls.serve(1)
    stale = [w for w in rep.of("warning") if "bit-identical" in w]
    assert len(stale) == 3                  # accel, gyro, magnetometer: once each
    assert any("quad.mag.B" in w for w in stale)
    ls2, _, rep2 = lockstep(Px4Like(silent=0), StandinQuad(), max_ticks=150)
    ls2.serve(1)
    assert not [w for w in rep2.of("warning") if "bit-identical" in w]


def test_speed_factor_paces_the_clock():
    """1 s of sim time at speed 5 takes at least 0.2 s of wall time (less the first tick);
    how much more depends on the machine's load, so the schedule itself is checked on a fake
    clock below."""
    import time
    ls, _, _ = lockstep(Px4Like(silent=0), speed=5.0, max_ticks=250)      # 1 s of sim time
    t = time.monotonic()
    ls.serve(1)
    assert time.monotonic() - t > 0.17


class _FakeClock:
    """time.monotonic and time.sleep for bridge.core.pacing: sleeping advances the clock."""

    def __init__(self) -> None:
        self.now, self.slept = 100.0, []

    def monotonic(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.now += s


def test_pacer_holds_tick_n_until_its_wall_time(monkeypatch):
    import bridge.core.pacing as pacing
    clock = _FakeClock()
    monkeypatch.setattr(pacing, "time", clock)
    pacer = pacing.Pacer(4000, slack_s=0.25)
    pacer.wait(0, 2.0)                       # a new speed starts the schedule at tick 0
    assert clock.slept == []
    for n in range(1, 6):                    # tick n waits until t0 + n * 4 ms / 2
        pacer.wait(n, 2.0)
        assert clock.now == pytest.approx(100.0 + n * 0.002)
    clock.now += 0.1                         # behind by less than the slack: no sleep ...
    pacer.wait(6, 2.0)
    assert len(clock.slept) == 5
    clock.now += 1.0                         # ... behind by more: the schedule is rebased
    pacer.wait(7, 2.0)
    pacer.wait(8, 2.0)
    assert clock.slept[-1] == pytest.approx(0.002)
    pacer.wait(9, None)                      # no pacing: never sleeps
    assert len(clock.slept) == 6


def test_status_line_and_log_are_written(tmp_path):
    import io

    from bridge.observers.log import FlightLog, StatusLine
    stream = io.StringIO()
    status = StatusLine(stream, every_s=0.0)
    log = FlightLog(tmp_path, rate=50.0, plot=True)
    peer = Px4Like(silent=5, value=0.7)
    t = MemoryTransport(peer)
    ls = px4_lockstep(StandinQuad(), transports=[t], reporter=Collect(), observers=[status, log],
                      lockstep=LockstepOptions(prestart_speed=None, max_ticks=300))
    ls.serve(1)
    text = stream.getvalue()
    assert "real time" in text and "quad: armed alt" in text
    rows = (tmp_path / "flight_1.csv").read_text().splitlines()
    assert len(rows) == 1 + 300 // 5
    assert (tmp_path / "flight_1.png").stat().st_size > 1000


def test_log_is_written_when_the_watchdog_aborts(tmp_path):
    from bridge.observers.log import FlightLog
    log = FlightLog(tmp_path, plot=False)
    t = MemoryTransport(Px4Like(silent=0, stop_after=30))
    ls = px4_lockstep(StandinQuad(), transports=[t], reporter=Collect(), observers=[log],
                      lockstep=LockstepOptions(prestart_speed=None, watchdog_s=0.05,
                                               abort_after_s=0.2))
    with pytest.raises(LockstepStalled):
        ls.serve(1)
    assert len((tmp_path / "flight_1.csv").read_text().splitlines()) > 3


def test_answers_match_by_time_when_px4_stamps_them_else_by_count():
    stamped, unstamped = Px4Like(silent=3), Px4Like(silent=3, stamp=False)
    for peer, timed in ((stamped, True), (unstamped, False)):
        ls, _, _ = lockstep(peer, max_ticks=60)
        (s,) = ls.serve(1)
        assert ls.links[0].timed is timed and s.ticks == 60 and s.stats[0]["actuator"] == 57


def test_a_stale_answer_does_not_release_the_tick():
    peer = Px4Like(silent=0)
    ls, t, _ = lockstep(peer, max_ticks=30)
    original = peer.__call__

    def stale_first(data):              # at tick 10, an old-stamped message comes first
        out = original(data)
        if len(peer.sensors) == 11:
            t.feed(mavlink.MAVLink_hil_actuator_controls_message(
                peer.sensors[2], [0.0] * 16, 0, 1).pack(MAV))
            return b""
        return out

    t.responder = stale_first
    ls.watchdog.after_s = 0.05
    ls.watchdog.abort_s = 0.3
    with pytest.raises(LockstepStalled, match="tick 10"):
        ls.serve(1)


def test_px4_without_lockstep_is_not_waited_for():
    peer = Px4Like(silent=2, stop_after=10, flags=0)
    ls, _, rep = lockstep(peer, max_ticks=80, watchdog_s=0.05, abort_after_s=0.2)
    (s,) = ls.serve(1)                  # no stall although PX4 stopped answering at tick 10
    assert s.ticks == 80 and not ls.links[0].blocking and ls.links[0].started
    assert any("does not run in lockstep" in w for w in rep.of("warning"))
