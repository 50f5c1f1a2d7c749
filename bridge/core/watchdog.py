"""The lockstep watchdog: says what the bridge waits for, and since which sim time."""
from __future__ import annotations

import time

from .report import Reporter


class LockstepStalled(TimeoutError):
    """The autopilot did not answer within the abort limit."""


class Watchdog:
    """`arm()` when a wait begins, `check()` while waiting, `disarm()` when the answer came.

    After `after_s` of wall time without an answer it reports what it waits for, from whom
    and since which sim time (then every `repeat_s`); with `abort_s` set it raises
    LockstepStalled after that long. An answer after a report is reported as a resume.
    """

    def __init__(self, report: Reporter, *, after_s: float = 1.5, repeat_s: float = 5.0,
                 abort_s: float | None = None) -> None:
        self.report, self.after_s, self.repeat_s, self.abort_s = report, after_s, repeat_s, abort_s
        self._since = 0.0
        self._next = 0.0
        self._what = ""
        self._reported = False
        self.stalls = 0

    def arm(self, what: str, n: int, time_us: int) -> None:
        self._since = time.monotonic()
        self._next = self._cap(self._since + self.after_s)
        self._what = f"{what} since sim time {time_us / 1e6:.6f} s (tick {n})"
        self._reported = False

    def check(self) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        waited = now - self._since
        if self.abort_s is not None and waited >= self.abort_s:
            raise LockstepStalled(f"lockstep: gave up waiting for {self._what} after "
                                  f"{waited:.1f} s of wall time (abort limit {self.abort_s} s). "
                                  "Is PX4 paused or stuck? Raise --abort-after or leave it off.")
        if not self._reported:
            self.stalls += 1
        self._reported = True
        self._next = self._cap(now + self.repeat_s)
        self.report("watchdog", f"lockstep: waiting for {self._what}, {waited:.1f} s of wall "
                                "time without an answer")

    def _cap(self, t: float) -> float:
        return t if self.abort_s is None else min(t, self._since + self.abort_s)

    def cancel(self) -> None:
        """The wait was given up on (the link was let go): no resume to report."""
        self._reported = False

    def disarm(self) -> None:
        if self._reported:
            self.report("watchdog", f"lockstep: resumed; {self._what} came after "
                                    f"{time.monotonic() - self._since:.1f} s of wall time")
            self._reported = False
