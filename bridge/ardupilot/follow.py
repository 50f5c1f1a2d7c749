"""Following ArduPilot's frame rate: the model's tick compiled at 1 / frame_rate, per rate.

ArduPilot's JSON backend runs its scheduler at `SIM_RATE_HZ` (1200 Hz by default) and announces
that rate in every servo frame's `frame_rate`; every other JSON physics back end steps its world
at that rate. `RateFollower` does the same for a manta world: a Stepper whose tick is one frame,
compiled at dt = 1 / rate the first time a rate is seen and cached (a later ArduPilot process at
a rate seen before costs nothing). `follow(rate)` switches to another rate mid-flight carrying
the state over by name, and the clock is exact: the seconds at the last switch (a `Fraction`)
plus frames / rate since (1200 Hz frames are 833.33... us: the JSON timestamp is seconds, so
that is fine there), read per frame in whole nanoseconds by integer arithmetic.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, Sequence

from ..steppers.sim import SimStepper

if TYPE_CHECKING:
    from manta.stepping.sim import Sim
    from manta.world import World

#: A real ArduPilot re-derives its rate from the physics (SIM_JSON.cpp: 1 / the step between
#: the last two answers' timestamps, in float, moved at most 1 Hz toward SIM_RATE_HZ, truncated
#: to whole Hz in the frame): stepped at R Hz it says R - 2 .. R + 1 (a step a hair longer than
#: 1 / R, from the timestamps' rounding, truncates R - 1 to R - 2). A frame within this many Hz
#: of the followed (or pinned) rate is that rate, not a new one.
RATE_SLACK_HZ = 2

#: The frames it takes to tell which way ArduPilot's SIM_RATE_HZ lies from the rate it is framed
#: at (pinned): stepped at R Hz it says R + 1 in every frame when its SIM_RATE_HZ is higher, R - 1
#: or R - 2 when lower, R when equal (its 1 Hz nudge toward SIM_RATE_HZ after re-deriving R
#: from the timestamps). `ArduPilotLink.lean` is that side once this many judged frames agree.
LEAN_FRAMES = 200


class RateFollower:
    """A manta world as a Stepper stepped one ArduPilot frame (1 / rate s) per `step`.

    `dt_us` is the present frame in whole microseconds (rounded: for pacing and logs only; the
    link's clock is `clock`, exact). `on_retime` callbacks get (n, rate) after each switch.
    """

    def __init__(self, world: World, *, rate: int = 1200, seed: int = 0, noise: bool = True,
                 backend: str = "vm", parameters: Sequence[str] = ()) -> None:
        self.world, self.seed, self.noise, self.backend = world, seed, noise, backend
        self.parameters = tuple(parameters)     # promoted at every rate (sim.set_parameters)
        self._cache: dict[int, SimStepper] = {}
        self._selected: list[str] | None = None
        self.on_retime: list[Callable[[int, int], None]] = []
        self.rate = check_rate(rate)
        self.inner = self._stepper(self.rate)
        self.signals = self.inner.signals
        self.n = 0
        self._base, self._frames = Fraction(0), 0     # clock = base + frames / rate

    @property
    def clock(self) -> Fraction:
        """Sim time, s, exact."""
        return self._base + Fraction(self._frames, self.rate)

    def clock_ns(self) -> int:
        """Sim time in whole nanoseconds (rounded): integer arithmetic, cheap per frame."""
        p, q = self._base.numerator, self._base.denominator
        den = q * self.rate
        return (2 * (p * self.rate + self._frames * q) * 1_000_000_000 + den) // (2 * den)

    @property
    def dt_us(self) -> int:
        return round(1_000_000 / self.rate)

    def _stepper(self, rate: int) -> SimStepper:
        """The world compiled at 1 / rate s (once per rate)."""
        stepper = self._cache.get(rate)
        if stepper is None:
            from manta import Sim
            sim = Sim(self.world, 1.0 / rate, seed=self.seed, noise=self.noise,
                      backend=self.backend, parameters=self.parameters)
            stepper = self._cache[rate] = SimStepper(sim, dt_us=round(1_000_000 / rate))
            if self._selected is not None:
                stepper.select(self._selected)
        return stepper

    def follow(self, rate: int) -> bool:
        """Step at `rate` Hz from the next step on (state carried over); False when `rate` is
        within RATE_SLACK_HZ of the present rate (ArduPilot's derivation of it: kept)."""
        rate = check_rate(rate)
        if abs(rate - self.rate) <= RATE_SLACK_HZ:
            return False
        old, new = self.inner, self._stepper(rate)
        new.sim.reset(_carried(old.sim))
        new.sim.runtime.t0 = old.sim.t      # the world's clock goes on where it was
        self._base, self._frames = self.clock, 0
        new.n, self.inner, self.rate = old.n, new, rate
        for callback in self.on_retime:
            callback(self.n, rate)
        return True

    # -- the Stepper protocol ------------------------------------------------------------------
    def select(self, names: Iterable[str]) -> None:
        self._selected = list(names)
        for stepper in self._cache.values():
            stepper.select(self._selected)

    def reset(self) -> None:
        self.inner.reset()
        self.n = 0
        self._base, self._frames = Fraction(0), 0

    def step(self, inputs: Mapping[str, float]) -> None:
        self.inner.step(inputs)
        self.n += 1
        self._frames += 1

    def values(self) -> Mapping[str, Sequence[float]]:
        return self.inner.values()


def check_rate(rate: Any) -> int:
    """A frame rate ArduPilot can announce: a whole number of Hz in 1..65535 (its uint16)."""
    try:
        r = int(rate)
    except (TypeError, ValueError):
        r = -1
    if r != rate or not 1 <= r <= 65535:
        raise ValueError(f"frame rate {rate!r} Hz: ArduPilot's frame_rate is a whole number of "
                         "Hz in 1..65535 (its SIM_RATE_HZ)")
    return r


def _carried(sim: Sim) -> dict[str, Any]:
    """Everything a Sim at another dt takes over: the state, the inputs and the promoted
    parameters now, by name."""
    out = dict(sim.state)
    out.update(sim.inputs)
    out.update(sim.parameters)
    return out


def keep_lockstep_in_time(lockstep: Any, follower: RateFollower) -> None:
    """After each switch of rate, the scheduler's tick (pacing, flight-log time) is the new
    frame, and its clock `start_us + n * dt_us` reads the follower's exact clock at tick n."""
    def retimed(n: int, rate: int) -> None:
        lockstep.dt_us = follower.dt_us
        lockstep.start_us = round(follower.clock * 1_000_000) - n * follower.dt_us
        lockstep.pacer.dt = follower.dt_us * 1e-6
        lockstep.pacer.start(n)

    follower.on_retime.append(retimed)


@dataclass(frozen=True)
class FollowOptions:
    """How a followed world is compiled: first at `rate` Hz (ArduPilot's default SIM_RATE_HZ),
    with manta's noise keyed by `seed` (off with `noise=False`), its tick run by `backend`
    (manta's backend name: "c" or "vm")."""

    rate: int = 1200
    seed: int = 0
    noise: bool = True
    backend: str = "vm"


def following_stepper(world: World, options: FollowOptions = FollowOptions()) -> RateFollower:
    """A MODEL.py's world flown by ArduPilot alone, following ArduPilot's frame rate (the CLI
    loads the world: `manta sitl MODEL.py --autopilot ardupilot`)."""
    return RateFollower(world, rate=options.rate, seed=options.seed, noise=options.noise,
                        backend=options.backend)
