"""A fleet: one world whose crafts each fly with their own autopilot (PX4 or ArduPilot) on their
own port, every autopilot in its own lockstep protocol, all on one sim clock. The fleet knows
each autopilot through its object (bridge.core.autopilot: `PX4`, `ARDUPILOT`), never its name.

How two lockstep protocols compose (docs/sitl.md, "Fleets"): the world steps at one model
tick; each autopilot is served every p ticks, p = its frame over the tick (PX4: its 4000 us
IMU step; ArduPilot: 1 / its frame rate). At a tick where it is due, an autopilot gets the
world at that tick (PX4: HIL_SENSOR; ArduPilot: the answer to its pending frame) and the world
does not step until it has answered (PX4: HIL_ACTUATOR_CONTROLS; ArduPilot: its next frame);
its command is then held for its p ticks. Each protocol sees exactly its own lockstep; the
world waits for whichever autopilot is slower, so the slower one paces the clock.

The map file (`--map`) may give each craft its autopilot and port, next to its signals:

    [crafts.quad0]
    autopilot = "px4"          # or "ardupilot"; default: --autopilot
    port = 4560                # default: 4560 + i for the i-th PX4, 9002 + 10 j for ArduPilot
    [crafts.quad1]
    autopilot = "ardupilot"
    frame_rate = 500           # ArduPilot: this craft's own frame rate, Hz (its SIM_RATE_HZ);
                               # default --frame-rate, else one frame per model tick

Each ArduPilot frames at its own rate: the world's tick is the longest that every autopilot's
step is a whole number of (PX4 at 4000 us, one ArduPilot at 1000 Hz and another at 400 Hz: a
500 us world, PX4 every 8 ticks, the ArduPilots every 2 and 5).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

from manta import _deprecated as deprecated

from .ardupilot.codec import ArduPilotOptions
from .autopilots import ARDUPILOT, PX4
from .core.autopilot import AUTOPILOTS as _REGISTERED, Autopilot, named
from .core.report import Reporter, default_reporter
from .core.scheduler import Lockstep, LockstepOptions, Observer
from .maps.mapping import MappingError, crafts_of
from .px4.codec import Px4Options
from .steppers.base import Stepper
from .steppers.substeps import Substeps

__getattr__ = deprecated.module_getattr(__name__)     # AUTOPILOTS: bridge.autopilots

PX4_FRAME_US = PX4.defaults.tick_us     # PX4's sensor step in a world shared with ArduPilot
FLEET_KEYS = ("autopilot", "port", "frame_rate")   # the map's keys read here, not by maps.mapping


@dataclass(frozen=True)
class Pilot:
    """Which autopilot flies craft `craft`, on which port (None: its protocol's default), at
    which frame rate (an autopilot that frames at its own rate, ArduPilot: None for the fleet's
    `frame_rate`). `autopilot` is an Autopilot or its name ("px4", "ardupilot"), looked up once
    here."""

    craft: str
    autopilot: Autopilot = field(default_factory=lambda: named("px4"))
    port: int | None = None
    frame_rate: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "autopilot", named(self.autopilot, who=f"craft {self.craft!r}"))
        if self.port is not None and not (isinstance(self.port, int) and 0 <= self.port < 65536):
            raise ValueError(f"craft {self.craft!r}: port {self.port!r} is not a port number "
                             "0..65535 (0: a free port)")
        if self.frame_rate is not None:
            if self.autopilot.assembly.follower is None:
                raise ValueError(f"craft {self.craft!r}: frame_rate is for an autopilot that "
                                 f"frames at its own rate (ArduPilot); {self.autopilot.title} "
                                 f"steps at its own {self.autopilot.defaults.tick_us} us: leave "
                                 "frame_rate out of its table")
            if (isinstance(self.frame_rate, bool) or not isinstance(self.frame_rate, int)
                    or not 1 <= self.frame_rate <= 65535):
                raise ValueError(f"craft {self.craft!r}: frame_rate {self.frame_rate!r}: a "
                                 "whole number of Hz in 1..65535 (ArduPilot's SIM_RATE_HZ)")


def load_pilots(path: str) -> dict[str | None, dict[str, Any]]:
    """The `autopilot` / `port` keys of each craft of a map file (key None: the file's only
    craft, as in `bridge.maps.mapping.load_map`)."""
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    tables = doc.get("crafts") or {doc.get("craft"): doc}
    return {(c or None): {k: t[k] for k in FLEET_KEYS if k in t} for c, t in tables.items()}


def plan_pilots(crafts: Sequence[str], *, autopilot: Autopilot | str = "px4",
                given: Mapping[str | None, Mapping[str, Any]] | None = None) -> list[Pilot]:
    """One Pilot per craft: the map's `autopilot` and `port` where given, else `autopilot`."""
    given = dict(given or {})
    if None in given:
        if len(crafts) != 1:
            raise MappingError([f"the map names no craft but {len(crafts)} crafts {list(crafts)} "
                                "fly; use one [crafts.<name>] table per craft"])
        given[crafts[0]] = given.pop(None)
    unknown = [c for c in given if c not in crafts]
    if unknown:
        raise MappingError([f"the map names crafts {unknown} that are not flown {list(crafts)}"])
    return [Pilot(c, named(given.get(c, {}).get("autopilot", autopilot), who=f"craft {c!r}"),
                  given.get(c, {}).get("port"), given.get(c, {}).get("frame_rate"))
            for c in crafts]


@dataclass(frozen=True)
class Frames:
    """The world's tick and each autopilot's period in it (`crafts`: the crafts framed at a
    rate of their own, `Pilot.frame_rate`)."""

    tick_us: int                 # the scheduler's tick (a whole number of model ticks)
    substeps: int                # model ticks per scheduler tick
    periods: dict[str, int]      # autopilot name -> scheduler ticks per step of it
    crafts: dict[str, int] = field(default_factory=dict)   # craft -> its own period

    def period(self, pilot: Pilot) -> int:
        """Scheduler ticks per step of `pilot`'s autopilot."""
        own = self.crafts.get(pilot.craft)
        return own if own is not None else self.periods[pilot.autopilot.name]

    def frame_us(self, autopilot: Autopilot, craft: str | None = None) -> int:
        """One step of `autopilot` (PX4's sensor step, an ArduPilot frame), in us; `craft`:
        that craft's, where it frames at a rate of its own."""
        own = self.crafts.get(craft) if craft is not None else None
        return (own if own is not None else self.periods[autopilot.name]) * self.tick_us


def kinds_of(pilots: Sequence[Pilot]) -> list[Autopilot]:
    """The autopilots flying, in registry order."""
    flying = {p.autopilot for p in pilots}
    return [a for a in _REGISTERED.values() if a in flying]


def frames_for(model_tick_us: int, pilots: Sequence[Pilot], frame_rate: float | None) -> Frames:
    """The frame plan; ValueError naming the ticks and rates (and the craft) when they do not
    fit. A pilot with a `frame_rate` of its own frames at it; the others at `frame_rate`."""
    kinds = kinds_of(pilots)
    shared = len(kinds) > 1 or len({p.frame_rate for p in pilots}) > 1
    uses_default = {p.autopilot for p in pilots if p.frame_rate is None}
    ticks = {a.name: a.assembly.frame_ticks(model_tick_us, frame_rate=frame_rate,
                                            shared=shared) for a in kinds if a in uses_default}
    own: dict[str, int] = {}
    for p in pilots:
        if p.frame_rate is not None:
            try:
                own[p.craft] = p.autopilot.assembly.frame_ticks(
                    model_tick_us, frame_rate=p.frame_rate, shared=shared)
            except ValueError as e:
                raise ValueError(f"craft {p.craft!r} (frame_rate {p.frame_rate}): {e}") from None
    # The scheduler's tick: the longest that every period is a whole number of.
    g = math.gcd(*ticks.values(), *own.values())
    return Frames(model_tick_us * g, g, {name: k // g for name, k in ticks.items()},
                  {c: k // g for c, k in own.items()})


def fleet_lockstep(stepper: Stepper, *, pilots: Sequence[Pilot] | None = None,
                   autopilot: Autopilot | str = "px4",
                   overrides: Mapping[Any, Mapping[str, Any]] | None = None,
                   host: str = "127.0.0.1", px4_port: int = PX4.defaults.port,
                   ardupilot_port: int = ARDUPILOT.defaults.port, frame_rate: float | None = None,
                   seed: int = 0, px4_options: Px4Options = Px4Options(),
                   ardupilot_options: ArduPilotOptions = ArduPilotOptions(),
                   lockstep: LockstepOptions = LockstepOptions(), reporter: Reporter | None = None,
                   observers: Sequence[Observer] = (),
                   ports: Mapping[Autopilot | str, int] | None = None) -> Lockstep:
    """A Lockstep serving each craft with its own autopilot: `pilots` (default: every craft
    with `autopilot`). A pilot without a port gets its protocol's next instance port (PX4:
    `px4_port + i`, ArduPilot: `ardupilot_port + 10 j`; a base of 0: free ports); `ports`
    gives the base port by autopilot (or its name), over px4_port and ardupilot_port."""
    report = reporter or default_reporter
    crafts = crafts_of(stepper.signals)
    pilots = list(pilots) if pilots is not None else [Pilot(c, named(autopilot)) for c in crafts]
    frames = frames_for(stepper.dt_us, pilots, frame_rate)
    kinds = kinds_of(pilots)
    base = {PX4: px4_port, ARDUPILOT: ardupilot_port}
    base.update((named(a), port) for a, port in dict(ports or {}).items())
    options = {PX4: px4_options, ARDUPILOT: ardupilot_options}
    flown = {a: [p for p in pilots if p.autopilot is a] for a in kinds}
    maps = {a: a.assembly.mappings(stepper.signals, _for(overrides, flown[a], crafts),
                                   crafts=[p.craft for p in flown[a]]) for a in kinds}
    stepper.select([n for a in kinds for m in maps[a] for n in m.read_names()])
    transports = _open(host, flown, base)
    index = {c: k for k, c in enumerate(crafts)}
    links: list[Any] = []
    periods: list[int] = []
    for a in kinds:
        # the pilots of one period together (ArduPilots framed at rates of their own apart)
        groups: dict[int, list[int]] = {}
        for k, p in enumerate(flown[a]):
            groups.setdefault(frames.period(p), []).append(k)
        for period, ks in groups.items():
            made = a.assembly.links(
                [maps[a][k] for k in ks], [transports[a][k] for k in ks],
                frame_us=period * frames.tick_us, tick_us=stepper.dt_us, seed=seed,
                options=options.get(a, a.defaults.options()), reporter=report,
                craft_indices=[index[flown[a][k].craft] for k in ks])
            for link, k in zip(made, ks):
                _renumber(link, k)
            links += made
            periods += [period] * len(ks)
    if lockstep.start_us is None and all(a.assembly.first_tick_at_zero for a in kinds):
        lockstep = replace(lockstep, start_us=0)    # ArduPilot: the answer to frame k is at k+1
    world: Any = Substeps(stepper, frames.substeps) if frames.substeps > 1 else stepper
    order = {p.craft: k for k, p in enumerate(pilots)}
    ranked = sorted(range(len(links)), key=lambda k: order[links[k].mapping.craft])
    return Lockstep(world, [links[k] for k in ranked], options=lockstep, reporter=report,
                    observers=observers, periods=[periods[k] for k in ranked])


def _renumber(link: Any, k: int) -> None:
    """Make `link` its autopilot's k-th in the fleet (its `index` and name), where its group
    of one frame period numbered it from 0."""
    old = getattr(link, "index", k)
    if old != k:
        link.name = link.name.replace(f"instance {old} ", f"instance {k} ", 1)
        link.index = k


def _open(host: str, flown: Mapping[Autopilot, Sequence[Pilot]], base: Mapping[Autopilot, int]
          ) -> dict[Autopilot, list[Any]]:
    """Each pilot's transport (its port, else its autopilot's instance port); all or none."""
    out: dict[Autopilot, list[Any]] = {a: [] for a in flown}
    try:
        for a, pilots in flown.items():
            for i, p in enumerate(pilots):
                port = p.port if p.port is not None else a.port(i, base.get(a))
                out[a].append(a.transport(host, port))
    except OSError:
        for opened in out.values():
            for t in opened:
                t.close()
        raise
    return out


def _for(overrides, pilots: Sequence[Pilot], crafts: Sequence[str]) -> dict:
    """The signal overrides of these pilots' crafts (the fleet keys taken out); a table for
    a craft that is not flown, or one naming no craft in a world of several, is an error."""
    overrides = dict(overrides or {})
    if None in overrides and len(crafts) != 1:
        raise MappingError([f"the map names no craft but {len(crafts)} crafts {list(crafts)} "
                            "fly; use one [crafts.<name>] table per craft"])
    unknown = [c for c in overrides if c is not None and c not in crafts]
    if unknown:
        raise MappingError([f"overrides name crafts {unknown} that are not flown {list(crafts)}"])
    out: dict = {}
    names = {p.craft for p in pilots}
    for c, table in overrides.items():
        craft = c if c is not None else crafts[0]
        if craft in names:
            out[craft] = {k: v for k, v in table.items() if k not in FLEET_KEYS}
    return out
