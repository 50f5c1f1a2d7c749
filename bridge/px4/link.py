"""One PX4 instance: a transport, a frame parser and a codec, with the lockstep session state.

The link never steps anything: the scheduler calls `publish()` at a tick, `pump(timeout)` while
it waits, and `take_inputs()` when it steps. Inbound commands are held until that moment, so a
command is applied at a tick or not at all.

Which message answers a tick: in lockstep PX4 stamps HIL_ACTUATOR_CONTROLS with its clock, which
is the time of the last HIL_SENSOR it read. When the first actuator message carries one of the
times the link has published, the link matches by time (the answer to tick n is the message
stamped >= tick n's time), so the lag PX4 may build while it boots (sensors sent unpaced before
it answers) drains at once. Otherwise any actuator message answers the tick (one per sensor).
"""
from __future__ import annotations

import collections
from typing import Callable, Mapping, Sequence

from ..core.link_base import LinkBase
from ..core.report import Reporter, default_reporter
from ..transports.base import Transport
from . import wire
from .codec import ARMED_FLAG, LOCKSTEP_FLAG, STALE_RUN, IntervalRequest, Px4Codec


class Px4Link(LinkBase):
    awaited = "HIL_ACTUATOR_CONTROLS"

    def __init__(self, transport: Transport, codec_factory: Callable[[], Px4Codec], *,
                 index: int = 0, reporter: Reporter | None = None) -> None:
        self.transport = transport
        self.index = index
        self.name = f"PX4 instance {index} ({transport.address})"
        self._factory = codec_factory
        self.report = reporter or default_reporter
        self.codec = codec_factory()
        self.mapping = self.codec.mapping
        self._reset_session()

    def _reset_session(self) -> None:
        self.parser = wire.FrameParser()
        self._actuator = wire.ActuatorFrame()
        self.started = False          # the first HIL_ACTUATOR_CONTROLS has arrived
        self.lockstep = True          # PX4's flags bit 0 (off: PX4 runs on its own clock)
        self.answered = False         # the answer to the last publish has arrived
        self.timed = False            # answers matched by time_usec (see the module docstring)
        self._published: collections.deque[int] = collections.deque(maxlen=512)
        self.armed = False
        self.controls: tuple[float, ...] = (0.0,) * 16
        self._pending: dict[str, float] = {}
        self._last_stamp = -1         # time_usec of the last command applied
        self.stats = {"actuator": 0, "rejected_commands": 0, "clamped": 0, "ignored": 0,
                      "interval_requests": 0, "garbage_reads": 0, "time_backwards": 0}

    @property
    def frame_us(self) -> int:
        """PX4's step: one HIL_SENSOR every this many microseconds of sim time."""
        return self.codec.dt_us

    # -- session ----------------------------------------------------------------------------------
    def wait_peer(self, timeout: float) -> bool:
        return self.transport.wait_peer(timeout)

    def begin(self) -> None:
        """A new PX4 process: fresh parser, codec and counters."""
        self.codec = self._factory()
        self._reset_session()

    def end(self) -> None:
        self.transport.drop_peer()

    @property
    def blocking(self) -> bool:
        """Whether the scheduler must wait for this link's answer: lockstep has begun (and PX4
        runs in lockstep: without it PX4 keeps its own time and is never waited for)."""
        return self.started and self.lockstep

    @property
    def rejected_bytes(self) -> int:
        return self.parser.rejected

    # -- tick -----------------------------------------------------------------------------------
    def publish(self, n: int, time_us: int, values: Mapping[str, Sequence[float]]) -> None:
        self.answered = False
        self._published.append(time_us)
        self.transport.send(self.codec.encode(n, time_us, values))
        if self.codec.stale:
            for name in self.codec.stale:
                self.report("warning", f"{self.name}: {name} has sent {STALE_RUN} bit-identical "
                            "samples in a row; PX4 will mark it stale and refuse to arm. Give "
                            "the sensor noise (e.g. its *_noise_sigma).")
            self.codec.stale.clear()

    def pump(self, timeout: float) -> None:
        """Read what PX4 sent within `timeout` s; raises PeerGone when it has gone."""
        data = self.transport.recv(timeout)
        if not data:
            return
        parser = self.parser
        if not parser.pending:          # the lockstep case: one whole HIL_ACTUATOR_CONTROLS
            one = self._actuator.read(data)
            if one is not None:
                parser.frames += 1
                self._on_controls(*one)
                return
        rejected = parser.rejected
        frames = parser.feed(data)
        if parser.rejected != rejected:
            self.stats["garbage_reads"] += 1
            self._warn("garbage_reads", f"ignored {parser.rejected - rejected} bytes that are not "
                       "a MAVLink frame of a known message (bad CRC, unknown id, truncated, "
                       f"oversize, or not MAVLink at all; {parser.rejected} bytes in all)")
        for msg_id, fields in frames:
            if msg_id == wire.HIL_ACTUATOR_CONTROLS:
                self._on_controls(fields["time_usec"], fields["controls"], fields["mode"],
                                  fields["flags"])
                continue
            for event in self.codec.decode([(msg_id, fields)]):
                if isinstance(event, IntervalRequest):
                    self.stats["interval_requests"] += 1
                    result = self.codec.set_interval(event)
                    self.transport.send(self.codec.ack(wire.MAV_CMD_SET_MESSAGE_INTERVAL,
                                                       result))
                else:
                    self.stats["ignored"] += 1

    def _on_controls(self, stamp: int, controls: tuple[float, ...], mode: int,
                     flags: int) -> None:
        """One HIL_ACTUATOR_CONTROLS (its time_usec, controls[16], mode and flags)."""
        stats = self.stats
        stats["actuator"] += 1
        if not self.started:
            self.started = True
            self.lockstep = flags & LOCKSTEP_FLAG != 0
            if not self.lockstep:
                self.report("warning", f"{self.name}: PX4 does not run in lockstep (flags bit 0 "
                            "clear); the bridge paces in real time and does not wait for it")
            self.timed = stamp in self._published
        if stamp < self._last_stamp:        # PX4's clock never goes back within one process
            stats["time_backwards"] += 1
            self._warn("time_backwards", f"ignored a HIL_ACTUATOR_CONTROLS stamped {stamp} us, "
                       f"before the previous command's {self._last_stamp} us; holding that one")
            return
        if not self.timed or not self._published or stamp >= self._published[-1]:
            self.answered = True
        verdict = self.codec.inputs(controls)
        if verdict.inputs is None:
            stats["rejected_commands"] += 1
            self._warn("rejected_commands", f"rejected a non-finite command ({verdict.reason}); "
                       "holding the previous one")
            return
        if verdict.clamped:
            stats["clamped"] += verdict.clamped
            self._warn("clamped", "clamped out-of-range controls to their actuator range",
                       verdict.clamped)
        self._last_stamp = stamp
        self.armed, self.controls = mode & ARMED_FLAG != 0, controls
        self._pending = verdict.inputs
