"""Wall-clock pacing of the sim clock: none (lockstep as fast as the autopilot answers),
real time, or a speed factor."""
from __future__ import annotations

import time

UNPACED = ("max", "0", "none")


def speed_factor(text: str) -> float | None:
    """`--speed` as the lockstep's `speed`: a real-time factor > 0, or None for max/0/none
    (unpaced); a ValueError naming the option and the fix otherwise."""
    if str(text).lower() in UNPACED:
        return None
    try:
        speed = float(text)
    except ValueError:
        speed = float("nan")
    if not speed > 0 or speed == float("inf"):
        raise ValueError(f"--speed {text!r}: pass a real-time factor > 0 (1: real time, 4: four "
                         "times faster) or 'max' for unpaced lockstep")
    return speed


class Pacer:
    """Holds tick n back until `t0 + n * dt / speed` of wall time (speed None: no pacing).

    Falling more than `slack_s` behind (the autopilot stalled, a debugger paused) rebases the
    schedule instead of bursting to catch up; so does a change of speed.
    """

    def __init__(self, dt_us: int, *, slack_s: float = 0.25) -> None:
        self.dt = dt_us * 1e-6
        self.slack_s = slack_s
        self._t0 = time.monotonic()
        self._n0 = 0
        self._speed: float | None = None

    def start(self, n: int = 0) -> None:
        self._t0, self._n0 = time.monotonic(), n

    def wait(self, n: int, speed: float | None) -> None:
        if speed is None:
            self._speed = None
            return
        if speed != self._speed:
            self._speed = speed
            self.start(n)
            return
        target = self._t0 + (n - self._n0) * self.dt / speed
        now = time.monotonic()
        if target > now:
            time.sleep(target - now)
        elif now - target > self.slack_s:
            self.start(n)
