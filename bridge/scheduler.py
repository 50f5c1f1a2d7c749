"""The lockstep scheduler: the sim clock, the order of a tick, pacing and the watchdog.

A tick n (sim time `start_us + n * dt_us`, an integer):
  1. pace (none, real time or a speed factor; real time until every link has started);
  2. every link publishes the stepper's values at tick n (PX4: HIL_SENSOR first);
  3. wait until every link that has started lockstep has answered (others are only polled:
     PX4 sends no actuator message for its first dozen steps), under the watchdog;
  4. gather the links' latest commands and step the stepper once.
It knows links and steppers by protocol only: no sockets, no MAVLink.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, Sequence

from .pacing import Pacer
from .report import Reporter, default_reporter
from .steppers.base import Stepper
from .transport import PeerGone
from .watchdog import Watchdog

_SLICE_S = 0.1


class Link(Protocol):
    name: str
    awaited: str
    answered: bool

    @property
    def blocking(self) -> bool: ...

    def wait_peer(self, timeout: float) -> bool: ...

    def begin(self) -> None: ...

    def publish(self, n: int, time_us: int, values: Mapping[str, Sequence[float]]) -> None: ...

    def pump(self, timeout: float) -> None: ...

    def take_inputs(self) -> dict[str, float]: ...

    def end(self) -> None: ...


class Observer(Protocol):
    def on_session_start(self, links: Sequence[Link], dt_us: int) -> None: ...

    def on_tick(self, n: int, time_us: int, values: Mapping[str, Any],
                links: Sequence[Link]) -> None: ...

    def on_session_end(self, summary: "SessionSummary") -> None: ...


@dataclass(frozen=True)
class LockstepOptions:
    """speed None: as fast as the autopilot answers; 1.0: real time; 2.0: twice real time."""

    speed: float | None = None
    prestart_speed: float | None = 1.0   # pacing before every link has begun lockstep
    start_us: int | None = None          # sim time of tick 0 (default one dt: PX4 wants > 0)
    max_ticks: int | None = None         # end a session after this many ticks
    watchdog_s: float = 1.5
    watchdog_repeat_s: float = 5.0
    abort_after_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("speed", "prestart_speed"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise ValueError(f"LockstepOptions: {name} must be > 0 or None (unpaced), "
                                 f"got {v!r}")


@dataclass
class SessionSummary:
    ticks: int
    sim_s: float
    wall_s: float
    reason: str
    stats: list[dict] = field(default_factory=list)
    stalls: int = 0

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


class Lockstep:
    def __init__(self, stepper: Stepper, links: Sequence[Link], *,
                 options: LockstepOptions = LockstepOptions(), reporter: Reporter | None = None,
                 observers: Sequence[Observer] = ()) -> None:
        if not links:
            raise ValueError("Lockstep: no links. Pass one link per autopilot instance.")
        self.stepper, self.links, self.options = stepper, list(links), options
        self.report = reporter or default_reporter
        self.observers = list(observers)
        self.dt_us = stepper.dt_us
        self.start_us = options.start_us if options.start_us is not None else self.dt_us
        self.pacer = Pacer(self.dt_us)
        self.watchdog = Watchdog(self.report, after_s=options.watchdog_s,
                                 repeat_s=options.watchdog_repeat_s,
                                 abort_s=options.abort_after_s)
        self.stop = threading.Event()

    def time_us(self, n: int) -> int:
        return self.start_us + n * self.dt_us

    # -- sessions -------------------------------------------------------------------------------
    def serve(self, sessions: int | None = None, *,
              connect_timeout_s: float | None = None) -> list[SessionSummary]:
        """Run `sessions` sessions (None: until `stop` is set), each from a fresh world."""
        done: list[SessionSummary] = []
        while (sessions is None or len(done) < sessions) and not self.stop.is_set():
            if not self.wait_peers(connect_timeout_s):
                break
            done.append(self.run_session())
        return done

    def wait_peers(self, timeout_s: float | None) -> bool:
        """Wait until every link has a peer; False on timeout or stop."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        for link in self.links:
            while not link.wait_peer(_SLICE_S):
                if self.stop.is_set() or (deadline is not None and time.monotonic() > deadline):
                    return False
        return True

    def run_session(self) -> SessionSummary:
        """One flight: from a reset stepper until a peer goes, `max_ticks`, or `stop`."""
        self.stepper.reset()
        for link in self.links:
            link.begin()
        for obs in self.observers:
            obs.on_session_start(self.links, self.dt_us)
        reason, wall0, stalls0 = "stopped", time.monotonic(), self.watchdog.stalls
        self._n = 0
        self.pacer.start()
        pending: BaseException | None = None
        try:
            _, reason = self._loop()
        except PeerGone as e:
            reason = f"peer gone: {e}"
        except BaseException as e:      # Ctrl-C, the watchdog's abort, a failing stepper
            reason, pending = f"{type(e).__name__}: {e}", e
        finally:
            for link in self.links:
                link.end()
        n = self._n
        summary = SessionSummary(n, n * self.dt_us / 1e6, time.monotonic() - wall0, reason,
                                 [dict(getattr(link, "stats", {})) for link in self.links],
                                 self.watchdog.stalls - stalls0)
        self.report("session", f"session ended after {summary.sim_s:.3f} s of sim time "
                               f"({summary.ticks} ticks, {summary.real_time_factor:.1f}x real "
                               f"time): {reason}")
        for obs in self.observers:
            obs.on_session_end(summary)     # the log and plot are written even on Ctrl-C
        if pending is not None:
            raise pending
        return summary

    def _loop(self) -> tuple[int, str]:
        links, stepper, opts = self.links, self.stepper, self.options
        max_ticks, stop = opts.max_ticks, self.stop
        self._n = n = 0
        while max_ticks is None or n < max_ticks:
            if stop.is_set():
                return n, "stopped"
            t_us = self.start_us + n * self.dt_us
            values = stepper.values()
            started = all(link.blocking for link in links)
            self.pacer.wait(n, opts.speed if started else opts.prestart_speed)
            for link in links:
                link.publish(n, t_us, values)
            for link in links:
                self._await(link, n, t_us)
            inputs: dict[str, float] = {}
            for link in links:
                inputs.update(link.take_inputs())
            stepper.step(inputs)
            for obs in self.observers:
                obs.on_tick(n, t_us, values, links)
            self._n = n = n + 1
        return n, f"reached max_ticks = {max_ticks}"

    def _await(self, link: Link, n: int, t_us: int) -> None:
        if not link.blocking:
            link.pump(0.0)
            return
        if not link.answered:
            link.pump(_SLICE_S)
        if link.answered:
            return
        self.watchdog.arm(f"{link.awaited} from {link.name}", n, t_us)
        while not link.answered:
            if self.stop.is_set():
                return
            self.watchdog.check()
            link.pump(_SLICE_S)
        self.watchdog.disarm()
