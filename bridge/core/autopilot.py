"""What an autopilot supplies to the bridge: one `Autopilot` object per autopilot, each capability
a field, and the registry that finds one by the name a user writes.

Modelled on MAVSDK's `System` (one object per remote system, one plugin per capability): the
lockstep core, the signal maps, the fleet and the CLI ask an autopilot's object what they need
(its transport, its default port, how a signal map's PWM band reads, how many model ticks one of
its steps lasts), never its name. The objects are made by the autopilots' own packages
(`bridge/px4/assemble.py`: `PX4`, `bridge/ardupilot/assemble.py`: `ARDUPILOT`) and registered by
`bridge.autopilots`, which `import bridge` runs; `named("px4")` looks one up, with an error that
names the known ones. Adding an autopilot is one package and one line there.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence


@dataclass(frozen=True)
class Defaults:
    """What an autopilot's sessions use unless told otherwise."""

    port: int                   # instance 0's port
    port_step: int              # instance i listens on port + port_step * i
    tick_us: int                # the model tick a session compiles a MODEL.py at
    options: type               # its options class (Px4Options, ArduPilotOptions)
    fmu_at_own_step: bool = False   # an FMU is stepped at its own step, not at tick_us


@dataclass(frozen=True)
class MapRules:
    """What an autopilot asks of a signal map (bridge/maps/).

    reads_pwm: the autopilot commands PWM pulses and its own channel table reads an
      `[actuators]` entry's pwm_min/pwm_max (ArduPilot); otherwise it commands u in [min, max]
      and a PWM band makes the model's input take a pulse, pwm_min..pwm_max (PX4).
    needs: the fields, beyond the attitude and the IMU, a model without manta names must have
      guessed for this autopilot to fly it.
    """

    reads_pwm: bool
    needs: tuple[str, ...]


@dataclass(frozen=True)
class Assembly:
    """How an autopilot's links and lockstep are put together.

    lockstep(stepper, *, mappings, host, port, reporter, lockstep, observers, ...): a world
      flown by this autopilot alone (`px4_lockstep`, `ardupilot_lockstep`).
    mappings(signals, overrides, *, crafts): one mapping per craft, its `read_names()` the
      signals its codec reads and its `.craft` the craft's `CraftMapping`.
    links(mappings, transports, *, frame_us, tick_us, seed, options, reporter, craft_indices):
      one link per craft in a fleet, stepped every `frame_us` (a world of `tick_us` ticks).
    frame_ticks(tick_us, *, frame_rate, shared): model ticks per step of this autopilot
      (`shared`: other autopilots fly in the same world); ValueError when they do not fit.
    first_tick_at_zero: the world's tick 0 is sim time 0 (ArduPilot: the answer to frame k is
      at k + 1); otherwise one tick (PX4 wants a time > 0).
    follower(world, options): a stepper following the autopilot's own rate (ArduPilot's
      frame_rate), for a MODEL.py flown by it alone; None where the autopilot has none.
    """

    lockstep: Callable[..., Any]
    mappings: Callable[..., list]
    links: Callable[..., list]
    frame_ticks: Callable[..., int]
    first_tick_at_zero: bool = False
    follower: Callable[..., Any] | None = None


@dataclass(frozen=True, eq=False)
class Autopilot:
    """One autopilot: its name (as `--autopilot` and a map file's `autopilot = ...` write it),
    its protocol (codec, link, transport) and its capabilities, one plugin each."""

    name: str                   # "px4", "ardupilot"
    title: str                  # as messages write it: "PX4", "ArduPilot"
    codec: type                 # manta values <-> the autopilot's messages
    link: type                  # one autopilot process on its transport
    transport: Callable[[str, int], Any]    # (host, port) -> the listening transport
    assembly: Assembly
    defaults: Defaults
    maps: MapRules
    #: (its links in a session, the host) -> the printout's lines: frames, then where it waits
    describe: Callable[[Sequence[Any], str], tuple[list[str], list[str]]]

    def __repr__(self) -> str:
        return f"Autopilot({self.name!r})"

    def port(self, instance: int, base: int | None = None) -> int:
        """Instance `instance`'s port from `base` (default the autopilot's own; 0: a free
        port)."""
        base = self.defaults.port if base is None else base
        return base + self.defaults.port_step * instance if base else 0


#: name -> Autopilot, in registration order (bridge.autopilots registers PX4, then ArduPilot)
AUTOPILOTS: dict[str, Autopilot] = {}


def register(autopilot: Autopilot) -> Autopilot:
    """Make `autopilot` known by its name (bridge/autopilots.py registers the stock ones)."""
    known = AUTOPILOTS.get(autopilot.name)
    if known is not None and known is not autopilot:
        raise ValueError(f"bridge: an autopilot named {autopilot.name!r} is registered already")
    AUTOPILOTS[autopilot.name] = autopilot
    return autopilot


def named(autopilot: Autopilot | str, *, who: str = "") -> Autopilot:
    """The autopilot of that name (an Autopilot is returned as it is); ValueError naming the
    known ones. `who` (a craft, a map file) starts the message."""
    if isinstance(autopilot, Autopilot):
        return autopilot
    found = AUTOPILOTS.get(autopilot) if isinstance(autopilot, str) else None
    if found is None:
        known = ", ".join(AUTOPILOTS)
        raise ValueError(f"{who + ': ' if who else ''}autopilot {autopilot!r} is not one of "
                         f"{known}; pass one of them (--autopilot, or autopilot = \"px4\" in "
                         "the map file)")
    return found
