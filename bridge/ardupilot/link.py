"""One ArduPilot process: a UDP endpoint, the servo-frame decoder and a codec, with the session.

ArduPilot drives the clock: it sends a servo frame, waits for the physics' answer, and only then
counts the frame done and sends the next (`SIM_JSON.cpp`). In the scheduler's terms, tick n's
`publish()` answers the frame accepted at tick n - 1 (the state after the step that frame
caused: timestamp n * frame), and the tick waits until the next new frame arrives:

- a new `frame_count` is a new frame: its PWM becomes the inputs of this tick's step;
- the same `frame_count` again is a resend (ArduPilot resends after 1 s without an answer): the
  last reply goes out again, nothing advances; repeats already queued behind a new frame are
  dropped (one answer is owed, not one per copy);
- a lower `frame_count`, or a frame from another address, is a new ArduPilot process: the
  session ends (`PeerGone`), and that frame opens the next one on a reset world;
- anything that is not a servo frame is counted and ignored;
- pinned (`frame_rate` given): ArduPilot does not keep a rate of its own, it derives it from
  the physics (SIM_JSON.cpp: rate = 1 / the step between the last two answers' timestamps, then
  at most 1 Hz toward its SIM_RATE_HZ). So a session's first frame says its start-up 1200 Hz
  and the next ones 1 / whatever step its first answers made (the first answer's timestamp is
  the sim time it joined at; in a fleet the first two answers carry the same time); from the
  frame after the first answer that steps the clock by exactly one frame on, `frame_rate` must
  be within RATE_SLACK_HZ of the bridge's
  rate (ArduPilot stepped at the bridge's rate says that rate, one more toward a higher
  SIM_RATE_HZ, or one or two less toward a lower one: follow.py); otherwise the session ends with `FrameRateMismatch` naming both rates, and
  that process is ignored. Excused: a frame within 1 Hz of the last one's rate after an answer
  was sent again to a resend (ArduPilot reads that copy later as a step of 0 and keeps its
  rate, `_stale`). Over the first LEAN_FRAMES judged frames the link also learns which way its
  SIM_RATE_HZ lies (`lean`) and says so once when it is not the bridge's rate;
- following (a `RateFollower` passed as `follower`): each frame's `frame_rate` is the step it
  asks for; the follower switches the model's tick when it names another rate (more than
  RATE_SLACK_HZ away: ArduPilot's own derivation of the rate, follow.py), and the replies carry
  the follower's exact clock.
"""
from __future__ import annotations

import time
from typing import Callable, Mapping, Sequence

from ..core.link_base import LinkBase
from ..core.report import Reporter, default_reporter
from ..transports.base import PeerGone
from ..transports.udp import Address, UdpEndpoint
from . import wire
from .codec import ArduPilotCodec, ArduPilotOptions
from .follow import LEAN_FRAMES, RATE_SLACK_HZ, RateFollower


# ArduPilot resends a frame after 1 s without an answer: copies can queue behind a frame only
# when it waited that long to be read (the session's first frame, or after a stall).
_RESEND_GAP_S = 0.5


class FrameRateMismatch(PeerGone):
    """ArduPilot's frame rate is not the bridge's: the session was refused."""


class ArduPilotLink(LinkBase):
    awaited = "a servo frame"
    idle_command = (0,) * 32       # no pulse on any channel: every input at its pwm_min end

    def __init__(self, endpoint: UdpEndpoint, codec_factory: Callable[[], ArduPilotCodec], *,
                 frame_rate: int, frame_us: int, tick_us: int, index: int = 0,
                 options: ArduPilotOptions = ArduPilotOptions(),
                 reporter: Reporter | None = None,
                 follower: RateFollower | None = None) -> None:
        self.transport = endpoint
        self.follower = follower
        self.index = index
        self.name = f"ArduPilot instance {index} (UDP {endpoint.address})"
        self.frame_rate, self.frame_us, self.tick_us = frame_rate, frame_us, tick_us
        self.options = options
        self._factory = codec_factory
        self.report = reporter or default_reporter
        self.codec = codec_factory()
        self.mapping = self.codec.mapping.craft
        self._channels = [(c.index, c.name, c.lo) for c in self.codec.mapping.channels]
        # "armed": a motor driven above its low end (the thrusters' channels where there are
        # any: a plane's surfaces sit mid-range whether ArduPilot is armed or not)
        motors = [c for c in self._channels if c[1].endswith(".throttle")]
        self._motors = motors or self._channels
        self.peer: Address | None = None
        self._refused: dict[Address, int] = {}     # refused process -> its frame_count
        self._garbage_waiting = 0
        self._reset_session()

    def _reset_session(self) -> None:
        self.started = False          # the session's first frame has been accepted
        self.answered = False         # a new frame arrived since the last publish
        self.frame_count: int | None = None
        self._pending: dict[str, float] = {}
        self._owed = False            # the accepted frame's reply is due at the next publish
        self._reply: bytes | None = None
        self._replied_us: int | None = None   # the last answer's sim time (pinned)
        self._judging = False        # an answer stepped one frame: ArduPilot now says our rate
        self._leans = [0, 0, 0]      # judged frames below, at, above our rate (follow.py: lean)
        self._repeated = 0           # answers sent again (to resends) not yet read as stale
        self._last_rate: int | None = None   # the last accepted frame's frame_rate
        self.lean: int | None = None     # its SIM_RATE_HZ below (-1), at (0), above (1) ours
        self._heard = time.monotonic()
        self.stats = {"frames": 0, "resends": 0, "coalesced": 0, "missed": 0,
                      "rejected_datagrams": 0, "rejected_commands": 0, "clamped": 0,
                      "refused_frames": 0}

    # -- session ----------------------------------------------------------------------------------
    def wait_peer(self, timeout: float) -> bool:
        """True once a servo frame from an ArduPilot process is waiting (it opens the session);
        garbage and frames of a refused process are dropped meanwhile."""
        deadline = time.monotonic() + max(0.0, timeout)
        while True:
            item = self.transport.recv_from(max(0.0, deadline - time.monotonic()))
            if item is None:
                return False
            data, addr = item
            frame = wire.parse(data)
            if frame is None:
                self._garbage_waiting += 1      # counted in the session it precedes
                continue
            if self._is_refused(addr, frame):
                continue
            self.transport.push_back(data, addr)
            self.peer = addr
            return True

    def _is_refused(self, addr: Address, frame: wire.ServoFrame) -> bool:
        """Frames of a refused process stay refused; a lower frame_count from its address is
        a new process."""
        count = self._refused.get(addr)
        if count is None:
            return False
        if frame.frame_count >= count:
            return True
        del self._refused[addr]
        return False

    def begin(self) -> None:
        """A new session: fresh codec and counters; the waiting frame is its first."""
        self.codec = self._factory()
        self._reset_session()
        waiting, self._garbage_waiting = self._garbage_waiting, 0
        if waiting:
            self.stats["rejected_datagrams"] = waiting
            self._warn("rejected_datagrams", f"ignored {waiting} datagram(s) that are not servo "
                       "frames before ArduPilot's first frame", waiting)

    def end(self) -> None:
        self.peer = None

    def on_join(self, n: int, initial: Mapping[str, Sequence[float]]) -> None:
        """ArduPilot's home is the craft's start position, whenever the process joins."""
        self.codec.set_home(initial)

    @property
    def blocking(self) -> bool:
        return True         # ArduPilot drives every frame, from the first one

    # -- tick -----------------------------------------------------------------------------------
    def publish(self, n: int, time_us: int, values: Mapping[str, Sequence[float]]) -> None:
        """Answer the frame accepted at the previous tick with the state now."""
        self.answered = False
        if self._owed:
            self._owed = False
            f = self.follower
            self._reply = (self.codec.encode(time_us, values) if f is None else
                           self.codec.encode_ns(f.clock_ns(), values))
            if self._replied_us is not None and time_us - self._replied_us == self.frame_us:
                self._judging = True         # its next frame_rate is derived from our frame
            self._replied_us = time_us
            assert self.peer is not None    # a frame was owed to it
            self.transport.send_to(self._reply, self.peer)

    def pump(self, timeout: float) -> None:
        """Read datagrams for up to `timeout` s, until a new frame has been accepted."""
        recv = self.transport.recv_from
        item = recv(timeout)
        while item is not None:
            self._on_datagram(*item)
            if self.answered:
                return
            item = recv(0.0)
        if time.monotonic() - self._heard > self.options.peer_timeout_s:
            raise PeerGone(f"{self.name}: nothing from ArduPilot at {_fmt(self.peer)} for "
                           f"{self.options.peer_timeout_s:g} s; it has gone")

    def _on_datagram(self, data: bytes, addr: Address) -> None:
        frame = wire.parse(data)
        if frame is None:
            self.stats["rejected_datagrams"] += 1
            self._warn("rejected_datagrams", f"ignored a datagram of {len(data)} bytes that is "
                       "not a servo frame (magic 18458/40 bytes or 29569/72 bytes)")
            return
        if addr != self.peer:
            if self._is_refused(addr, frame):
                self.stats["refused_frames"] += 1
                return
            self._new_process(data, addr, f"frames now come from {_fmt(addr)}")
        now = time.monotonic()
        gap, self._heard = now - self._heard, now
        last, count = self.frame_count, frame.frame_count
        if last is None:                        # the session's first frame: any frame_rate
            self._accept(frame)
            self._coalesce()
            return
        if count <= last:
            if count < last:
                self._new_process(data, addr, f"frame_count went back from {last} to {count}")
            self.stats["resends"] += 1
            if self._reply is not None:
                self.transport.send_to(self._reply, addr)
                self._repeated += 1
            return
        if self.follower is None and self._judging:
            if abs(frame.frame_rate - self.frame_rate) > RATE_SLACK_HZ and not self._stale(frame):
                self._refuse(frame, addr)
            if self.lean is None:
                self._judge_lean(frame.frame_rate)
        if count > last + 1:
            self.stats["missed"] += count - last - 1
        self._accept(frame)
        if gap > _RESEND_GAP_S:
            self._coalesce()

    def _new_process(self, data: bytes, addr: Address, why: str) -> None:
        """End the session; the frame that showed the new process opens the next one."""
        self.transport.push_back(data, addr)
        raise PeerGone(f"a new ArduPilot process ({why}); re-synchronising")

    def _accept(self, frame: wire.ServoFrame) -> None:
        if self.follower is not None:
            self._follow(frame)
        self.frame_count, self._last_rate = frame.frame_count, frame.frame_rate
        self.started = self.answered = self._owed = True
        self.stats["frames"] += 1
        verdict = self.codec.inputs(frame.pwm)
        if verdict.inputs is None:
            self.stats["rejected_commands"] += 1
            self._warn("rejected_commands", f"rejected frame {frame.frame_count}'s command "
                       f"({verdict.reason}); holding the previous one")
            return
        if verdict.clamped:
            self.stats["clamped"] += verdict.clamped
            self._warn("clamped", "clamped PWM outside pwm_min..pwm_max to its channel's range",
                       verdict.clamped)
        self._pending = verdict.inputs

    # -- for the status line and the flight log (read at their own, lower rates) --------------
    @property
    def controls(self) -> list[float]:
        """The applied inputs by channel (32, 0.0 where unmapped)."""
        out, pending = [0.0] * 32, self._pending
        for index, name, _ in self._channels:
            out[index] = pending.get(name, 0.0)
        return out

    @property
    def armed(self) -> bool:
        """Whether a motor's channel (any channel, without thrusters) drives its input above its
        low end (the JSON backend does not say whether ArduPilot is armed)."""
        pending = self._pending
        return any(pending.get(name, lo) > lo for _, name, lo in self._motors)

    def _coalesce(self) -> None:
        """Drop copies of the accepted frame already queued behind it (ArduPilot resent it
        before it could be read); keep the first other datagram for the next tick."""
        recv, count = self.transport.recv_from, self.frame_count
        while (item := recv(0.0)) is not None:
            frame = wire.parse(item[0])
            if frame is None or item[1] != self.peer or frame.frame_count != count:
                self.transport.push_back(*item)
                return
            self.stats["coalesced"] += 1

    def _follow(self, frame: wire.ServoFrame) -> None:
        """The frame's step is 1 / its frame_rate: switch the model's tick when that is
        another rate (a rate ArduPilot cannot mean ends the session)."""
        f = self.follower
        assert f is not None and self.peer is not None   # called for a follower's peer frames
        try:
            switched = f.follow(frame.frame_rate)
        except ValueError as e:          # that process stays refused, as a pinned mismatch
            self._refused[self.peer] = frame.frame_count
            raise FrameRateMismatch(f"{self.name}: frame {frame.frame_count}: {e}") from None
        if switched and self.started:
            self.report("info", f"{self.name}: ArduPilot now frames at {f.rate} Hz; the model "
                                f"steps 1/{f.rate} s from sim time {float(f.clock):.6f} s")
        self.frame_rate, self.frame_us = f.rate, f.dt_us

    def _stale(self, frame: wire.ServoFrame) -> bool:
        """Whether an off-rate frame is ArduPilot keeping its rate over a repeated answer: an
        answer sent again to a resend waits in its socket and is read as the answer to a later
        frame, a step of 0 after which it keeps its rate (SIM_JSON.cpp: no 1 / deltat) and
        moves 1 Hz toward SIM_RATE_HZ, so the next frame says the last one's rate + or - 1
        (at start-up 502 after 501, before the bridge's 1000 reached it). Each answer sent again
        excuses one such frame; a rate that jumps is never excused."""
        last = self._last_rate
        if self._repeated and last is not None and abs(frame.frame_rate - last) <= 1:
            self._repeated -= 1
            return True
        return False

    def _judge_lean(self, rate: int) -> None:
        """Which way ArduPilot's SIM_RATE_HZ lies from our rate R, once LEAN_FRAMES judged frames
        agree (follow.py, `lean`: frames above R and none below, below and none above, or all
        at R); said once per session where it is not ours."""
        leans = self._leans
        leans[(rate > self.frame_rate) - (rate < self.frame_rate) + 1] += 1
        if sum(leans) < LEAN_FRAMES:
            return
        below, _, above = leans
        self._leans = [0, 0, 0]
        if below and above:
            return                          # mixed: judge the next LEAN_FRAMES
        self.lean = 1 if above else -1 if below else 0
        if self.lean:
            side = "above" if self.lean > 0 else "below"
            self.report("info", f"{self.name}: ArduPilot's SIM_RATE_HZ is {side} the bridge's "
                                f"{self.frame_rate} Hz (its frame_rate leans {side} it over "
                                f"{LEAN_FRAMES} frames): it follows the bridge's frames, as it "
                                "follows any physics; to frame it at a rate of its own, give its "
                                "craft frame_rate = that rate in the map (`manta docs sitl`, "
                                "\"Fleets\")")

    def _refuse(self, frame: wire.ServoFrame, addr: Address) -> None:
        self._refused[addr] = frame.frame_count
        ours, theirs = self.frame_rate, frame.frame_rate
        fix = (f"Set SIM_RATE_HZ {ours} in ArduPilot (param set SIM_RATE_HZ {ours}, or a .parm "
               "file) and restart it")
        if theirs and 1_000_000 % theirs == 0:
            fix += (f", or start manta sitl with --frame-rate {theirs} and a model tick that "
                    f"divides {1_000_000 // theirs} us")
        raise FrameRateMismatch(
            f"{self.name}: ArduPilot sends frames at {theirs} Hz but the bridge steps the model "
            f"at {ours} Hz (a {self.frame_us} us frame = {self.frame_us // self.tick_us} tick(s) "
            f"of {self.tick_us} us); refused frame {frame.frame_count}. {fix}.")


def _fmt(addr: Address | None) -> str:
    return "nobody" if addr is None else f"{addr[0]}:{addr[1]}"
