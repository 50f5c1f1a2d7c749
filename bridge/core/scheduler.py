"""The lockstep scheduler: one world, one sim clock, and one session per autopilot.

A tick n (sim time `start_us + n * dt_us`, an integer):
  1. admit autopilots that connected since the last tick: each joins its craft at this tick,
     at the world's time (a link with a period of p ticks joins on a multiple of p);
  2. pace (none, real time or a speed factor; real time until every joined link has started);
  3. every joined link due at this tick (a link of period p: every p ticks) publishes the
     stepper's values at tick n (PX4: HIL_SENSOR first);
  4. wait until every due link that has started lockstep has answered (others are only polled:
     PX4 sends no actuator message for its first dozen steps), under the watchdog;
  5. gather the due links' latest commands and step the stepper once: a world of many crafts
     is one tick, so the whole fleet advances in one call.
It knows links and steppers by protocol only: no sockets, no MAVLink.

Sessions (see docs/sitl.md, "Fleets"). An autopilot process *joins* its craft, flies it and
*leaves* (it hung up, a new process took its port, or, while other autopilots fly, it has not
answered for `leave_after_s`). A leaving autopilot's craft stays in the world with its inputs
at their safe values (`link.safe_inputs()`: motors off) and the others fly on; a process that
connects again joins at the current sim time. A *world session* runs from the first join into
an empty world until the last autopilot has left (or `max_ticks`, or `stop`); observers see
world sessions, `serve()` counts them, and between them the world waits, keeping its state and
clock. The first world session waits for every autopilot, so a fleet starts together. `reset_on_reconnect=True` is the strict alternative: any leave ends the world session
for every autopilot, and the next one waits for all of them and starts from the initial state.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, Sequence

from ..steppers.base import Stepper
from ..transports.base import PeerGone
from .pacing import Pacer
from .report import Reporter, default_reporter
from .watchdog import Watchdog

_SLICE_S = 0.1


class LinkSilent(PeerGone):
    """A joined autopilot did not answer within `leave_after_s` while others fly: let go."""


class Link(Protocol):
    name: str
    awaited: str
    answered: bool
    joined: bool
    mapping: Any
    codec: Any          # the protocol's codec (its mapping, its tick)
    transport: Any      # what the link talks through (closed by `close`)

    @property
    def blocking(self) -> bool: ...

    @property
    def frame_us(self) -> int: ...     # one step of its autopilot, us of sim time

    def wait_peer(self, timeout: float) -> bool: ...

    def begin(self) -> None: ...

    def on_join(self, n: int, initial: Mapping[str, Sequence[float]]) -> None: ...

    def publish(self, n: int, time_us: int, values: Mapping[str, Sequence[float]]) -> None: ...

    def pump(self, timeout: float) -> None: ...

    def take_inputs(self) -> dict[str, float]: ...

    def safe_inputs(self) -> dict[str, float]: ...

    def end(self) -> None: ...


class Observer(Protocol):
    def on_session_start(self, links: Sequence[Link], dt_us: int) -> None: ...

    def on_tick(self, n: int, time_us: int, values: Mapping[str, Any],
                links: Sequence[Link]) -> None: ...

    def on_session_end(self, summary: "SessionSummary") -> None: ...


@dataclass(frozen=True)
class LockstepOptions:
    """speed None: as fast as the autopilot answers; 1.0: real time; 2.0: twice real time.

    leave_after_s: while other autopilots fly, one that has not answered for this long (wall
    time; None: the watchdog's window `watchdog_s`) leaves, so the others do not wait longer.
    reset_on_reconnect: any autopilot leaving ends the session for all; the next session
    waits for every autopilot and starts from the initial state (the strict, pre-fleet mode).
    """

    speed: float | None = None
    prestart_speed: float | None = 1.0   # pacing before every link has begun lockstep
    start_us: int | None = None          # sim time of tick 0 (default one dt: PX4 wants > 0)
    max_ticks: int | None = None         # end a session after this many ticks
    watchdog_s: float = 1.5
    watchdog_repeat_s: float = 5.0
    abort_after_s: float | None = None
    leave_after_s: float | None = None
    reset_on_reconnect: bool = False

    def __post_init__(self) -> None:
        for name in ("speed", "prestart_speed", "leave_after_s"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ValueError(f"LockstepOptions: {name} must be > 0 or None, got {v!r}")

    @property
    def leave_after(self) -> float:
        return self.watchdog_s if self.leave_after_s is None else self.leave_after_s


@dataclass
class VehicleSession:
    """One autopilot process on one craft: when it joined and left (sim time), and why."""

    link: str
    craft: str
    joined_us: int
    left_us: int | None = None
    ticks: int = 0
    reason: str = ""
    stats: dict = field(default_factory=dict)


@dataclass
class SessionSummary:
    ticks: int
    sim_s: float
    wall_s: float
    reason: str
    stats: list[dict] = field(default_factory=list)
    stalls: int = 0
    vehicles: list[VehicleSession] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


class Lockstep:
    """The world loop over `links` (one per craft). `periods[i]`: link i is served every
    `periods[i]` ticks of the stepper (default 1: every tick)."""

    def __init__(self, stepper: Stepper, links: Sequence[Link], *,
                 options: LockstepOptions = LockstepOptions(), reporter: Reporter | None = None,
                 observers: Sequence[Observer] = (), periods: Sequence[int] | None = None
                 ) -> None:
        if not links:
            raise ValueError("Lockstep: no links. Pass one link per autopilot instance.")
        self.stepper, self.links, self.options = stepper, list(links), options
        self.periods = [1] * len(self.links) if periods is None else [int(p) for p in periods]
        if len(self.periods) != len(self.links) or any(p < 1 for p in self.periods):
            raise ValueError(f"Lockstep: periods {list(periods or ())} must be one whole number "
                             f">= 1 of ticks per link ({len(self.links)} links)")
        self.report = reporter or default_reporter
        self.observers = list(observers)
        self.dt_us = stepper.dt_us
        self.start_us = options.start_us if options.start_us is not None else self.dt_us
        self.pacer = Pacer(self.dt_us)
        self.watchdog = Watchdog(self.report, after_s=options.watchdog_s,
                                 repeat_s=options.watchdog_repeat_s,
                                 abort_s=options.abort_after_s)
        self.stop = threading.Event()
        for link in self.links:
            link.joined = False
        self._n = 0                       # the world's tick: kept between world sessions
        self._fresh = True                # the stepper is reset before the first session
        self._initial: dict[str, list[float]] = {}
        self._released: dict[str, float] = {}      # safe inputs of crafts whose pilot left
        self._vehicles: list[VehicleSession | None] = [None] * len(self.links)
        self._ended: list[VehicleSession] = []
        self._last_reason = ""
        self._joined: list[int] = []
        self._all_started = False

    def time_us(self, n: int) -> int:
        return self.start_us + n * self.dt_us

    @property
    def n(self) -> int:
        """The world's tick now (the next one to be stepped)."""
        return self._n

    # -- world sessions -------------------------------------------------------------------------
    def serve(self, sessions: int | None = None, *,
              connect_timeout_s: float | None = None) -> list[SessionSummary]:
        """Run `sessions` world sessions (None: until `stop` is set)."""
        done: list[SessionSummary] = []
        while (sessions is None or len(done) < sessions) and not self.stop.is_set():
            if not self.wait_peers(connect_timeout_s):
                break
            done.append(self.run_session())
        return done

    def wait_peers(self, timeout_s: float | None) -> bool:
        """Wait until an autopilot has connected; every one of them for a world at its initial
        state (the first session, and every one with `reset_on_reconnect`), so that a fleet
        starts together. False on timeout or stop."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        if self.options.reset_on_reconnect or self._fresh:
            for link in self.links:
                while not link.wait_peer(_SLICE_S):
                    if self.stop.is_set() or _past(deadline):
                        return False
            return True
        share = _SLICE_S / len(self.links)
        while True:
            if any(link.wait_peer(share) for link in self.links):
                return True
            if self.stop.is_set() or _past(deadline):
                return False

    def run_session(self) -> SessionSummary:
        """One world session: from the first join until every autopilot has left,
        `max_ticks`, or `stop` (`reset_on_reconnect`: until the first one leaves)."""
        if self._fresh or self.options.reset_on_reconnect:
            self.stepper.reset()
            self._n, self._fresh = 0, False
            self._initial = {k: list(v) for k, v in self.stepper.values().items()}
            self._released = {}
        for obs in self.observers:
            obs.on_session_start(self.links, self.dt_us)
        reason, wall0, stalls0, n0 = "stopped", time.monotonic(), self.watchdog.stalls, self._n
        self._ended, self._last_reason = [], ""
        self.pacer.start(n0)
        pending: BaseException | None = None
        try:
            reason = self._loop(n0)
        except PeerGone as e:           # reset_on_reconnect: the first to leave ends it all
            reason = f"peer gone: {e}"
        except BaseException as e:      # Ctrl-C, the watchdog's abort, a failing stepper
            reason, pending = f"{type(e).__name__}: {e}", e
        finally:
            for i, link in enumerate(self.links):
                if link.joined:
                    self._leave(i, self._n, reason, quiet=True)
        ticks = self._n - n0
        summary = SessionSummary(ticks, ticks * self.dt_us / 1e6, time.monotonic() - wall0,
                                 reason, [dict(getattr(link, "stats", {})) for link in self.links],
                                 self.watchdog.stalls - stalls0, self._ended)
        self.report("session", f"session ended after {summary.sim_s:.3f} s of sim time "
                               f"({summary.ticks} ticks, {summary.real_time_factor:.1f}x real "
                               f"time): {reason}")
        for obs in self.observers:
            obs.on_session_end(summary)     # the log and plot are written even on Ctrl-C
        if pending is not None:
            raise pending
        return summary

    # -- the world loop -------------------------------------------------------------------------
    def _loop(self, n0: int) -> str:
        links, periods, stepper, opts = self.links, self.periods, self.stepper, self.options
        max_ticks, stop, observers = opts.max_ticks, self.stop, self.observers
        strict = opts.reset_on_reconnect
        every_tick = all(p == 1 for p in periods)
        vacant = [i for i, link in enumerate(links) if not link.joined]
        joined = self._joined           # kept by _admit and _leave, in link order
        n = self._n
        while max_ticks is None or n - n0 < max_ticks:
            if stop.is_set():
                return "stopped"
            if vacant:
                self._admit(n, vacant)
            if not joined:
                return self._last_reason or "every autopilot has gone"
            t_us = self.start_us + n * self.dt_us
            values = stepper.values()
            if not self._all_started:   # pace in real time until every joined link has begun
                self._all_started = all(links[i].blocking for i in joined)
            self.pacer.wait(n, opts.speed if self._all_started else opts.prestart_speed)
            due = tuple(joined) if every_tick else tuple(i for i in joined if n % periods[i] == 0)
            fleet = len(joined) > 1 and not strict
            for i in due:
                try:
                    links[i].publish(n // periods[i], t_us, values)
                except PeerGone as e:
                    self._gone(i, n, e, strict, vacant)
            for i in due:
                if links[i].joined:
                    try:
                        self._await(links[i], n, t_us, fleet=fleet)
                    except PeerGone as e:
                        self._gone(i, n, e, strict, vacant)
            if not joined:
                return self._last_reason          # the last one left: the world waits
            inputs: dict[str, float] = {}
            if self._released:
                inputs.update(self._released)
                self._released = {}
            for i in due:
                if links[i].joined:
                    inputs.update(links[i].take_inputs())
            stepper.step(inputs)
            for obs in observers:
                obs.on_tick(n, t_us, values, links)
            self._n = n = n + 1
        return f"reached max_ticks = {max_ticks}"

    def _admit(self, n: int, vacant: list[int]) -> None:
        """Join every vacant link whose autopilot has connected, at this tick."""
        for i in list(vacant):
            link, p = self.links[i], self.periods[i]
            if (p == 1 or n % p == 0) and link.wait_peer(0.0):
                vacant.remove(i)
                link.begin()
                link.on_join(n // p, self._initial)
                link.joined = True
                self._joined.append(i)
                self._joined.sort()
                self._all_started = False
                t_us = self.time_us(n)
                self._vehicles[i] = VehicleSession(link.name, _craft(link), t_us)
                self.report("session", f"{link.name} joined craft {_craft(link)!r} at sim time "
                                       f"{t_us / 1e6:.6f} s (tick {n})")

    def _gone(self, i: int, n: int, e: PeerGone, strict: bool, vacant: list[int]) -> None:
        if strict:
            raise e
        self._last_reason = f"peer gone: {e}"
        self._leave(i, n, str(e))
        vacant.append(i)

    def _leave(self, i: int, n: int, reason: str, *, quiet: bool = False) -> None:
        """Link i's autopilot has gone: end its session; its craft's inputs go safe."""
        link = self.links[i]
        link.joined = False
        self._joined.remove(i)
        try:
            link.end()
        finally:
            self._released.update(link.safe_inputs())
            t_us = self.time_us(n)
            v = self._vehicles[i]
            if v is not None:
                v.left_us, v.reason, v.stats = t_us, reason, dict(getattr(link, "stats", {}))
                v.ticks = (t_us - v.joined_us) // self.dt_us
                self._ended.append(v)
                self._vehicles[i] = None
            if not quiet:
                flying = [_craft(x) for x in self.links if x.joined]
                self.report("session", f"{link.name} left craft {_craft(link)!r} at sim time "
                                       f"{t_us / 1e6:.6f} s (tick {n}): {reason}. Its actuators "
                                       f"are at their safe values (motors off); "
                                       + (f"flying on: {', '.join(flying)}" if flying else
                                          "no autopilot left: the world waits"))

    def _await(self, link: Link, n: int, t_us: int, *, fleet: bool) -> None:
        if not link.blocking:
            link.pump(0.0)
            return
        if not link.answered:
            link.pump(_SLICE_S)
        if link.answered:
            return
        self.watchdog.arm(f"{link.awaited} from {link.name}", n, t_us)
        since = time.monotonic()
        while not link.answered:
            if self.stop.is_set():
                return
            self.watchdog.check()
            if fleet and time.monotonic() - since >= self.options.leave_after:
                self.watchdog.cancel()
                raise LinkSilent(f"no {link.awaited} for {self.options.leave_after:g} s of wall "
                                 "time while the others fly; let go")
            link.pump(_SLICE_S)
        self.watchdog.disarm()


def _past(deadline: float | None) -> bool:
    return deadline is not None and time.monotonic() > deadline


def _craft(link: Link) -> str:
    return link.mapping.craft


def close(lockstep: Lockstep) -> None:
    """Close every link's transport (listening sockets included)."""
    for link in lockstep.links:
        link.transport.close()
