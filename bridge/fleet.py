"""A fleet: one world whose crafts each fly with their own autopilot (PX4 or ArduPilot) on their
own port, every autopilot in its own lockstep protocol, all on one sim clock.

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
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from typing import Any, Mapping, Sequence

from .ardupilot import assemble as ap
from .ardupilot.channels import infer_ardupilot_mappings
from .ardupilot.codec import ArduPilotOptions
from .ardupilot.transport import UdpEndpoint
from .mapping import MappingError, crafts_of, infer_mappings
from .px4 import assemble as px4
from .px4.codec import Px4Options
from .report import Reporter, default_reporter
from .scheduler import Lockstep, LockstepOptions, Observer
from .steppers.base import Stepper
from .transport import TcpServer

AUTOPILOTS = ("px4", "ardupilot")
PX4_FRAME_US = px4.DEFAULT_TICK_US      # PX4's sensor step in a world shared with ArduPilot
FLEET_KEYS = ("autopilot", "port")      # the map file's keys read here, not by bridge.mapping


@dataclass(frozen=True)
class Pilot:
    """Which autopilot flies craft `craft`, on which port (None: its protocol's default)."""

    craft: str
    autopilot: str = "px4"
    port: int | None = None

    def __post_init__(self) -> None:
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f"craft {self.craft!r}: autopilot {self.autopilot!r} is not one of "
                             f"{', '.join(AUTOPILOTS)}; set autopilot = \"px4\" or \"ardupilot\"")
        if self.port is not None and not (isinstance(self.port, int) and 0 <= self.port < 65536):
            raise ValueError(f"craft {self.craft!r}: port {self.port!r} is not a port number "
                             "0..65535 (0: a free port)")


def load_pilots(path: str) -> dict[str | None, dict[str, Any]]:
    """The `autopilot` / `port` keys of each craft of a map file (key None: the file's only
    craft, as in `bridge.mapping.load_map`)."""
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    tables = doc.get("crafts") or {doc.get("craft"): doc}
    return {(c or None): {k: t[k] for k in FLEET_KEYS if k in t} for c, t in tables.items()}


def plan_pilots(crafts: Sequence[str], *, autopilot: str = "px4",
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
    return [Pilot(c, given.get(c, {}).get("autopilot", autopilot), given.get(c, {}).get("port"))
            for c in crafts]


@dataclass(frozen=True)
class Frames:
    """The world's tick and each autopilot's period in it."""

    tick_us: int                 # the scheduler's tick (a whole number of model ticks)
    substeps: int                # model ticks per scheduler tick
    px4_period: int              # scheduler ticks per PX4 sensor step
    ap_period: int               # scheduler ticks per ArduPilot frame
    ap_rate: int                 # ArduPilot's frame rate (Hz)


def frames_for(model_tick_us: int, pilots: Sequence[Pilot], frame_rate: float | None) -> Frames:
    """The frame plan; ValueError naming the ticks and rates when they do not fit."""
    kinds = {p.autopilot for p in pilots}
    ap_rate, ap_k = 0, 1
    if "ardupilot" in kinds:
        ap_rate, _, ap_k = ap.frame_plan(model_tick_us, frame_rate)
    px4_k = 1
    if "px4" in kinds and "ardupilot" in kinds:
        if PX4_FRAME_US % model_tick_us:
            raise ValueError(f"PX4 and ArduPilot in one world: PX4's {PX4_FRAME_US} us sensor "
                             f"step is not a whole number of the model's {model_tick_us} us "
                             "ticks. Use a tick dividing it (--dt-us 1000, 500 or 250).")
        px4_k = PX4_FRAME_US // model_tick_us
    # The scheduler's tick: the longest that both periods are whole numbers of.
    g = math.gcd(px4_k, ap_k) if "px4" in kinds else ap_k
    return Frames(model_tick_us * g, g, px4_k // g if "px4" in kinds else 1, ap_k // g, ap_rate)


def fleet_lockstep(stepper: Stepper, *, pilots: Sequence[Pilot] | None = None,
                   autopilot: str = "px4", overrides: Mapping[Any, Mapping[str, Any]] | None = None,
                   host: str = "127.0.0.1", px4_port: int = px4.DEFAULT_PORT,
                   ardupilot_port: int = ap.DEFAULT_PORT, frame_rate: float | None = None,
                   seed: int = 0, px4_options: Px4Options = Px4Options(),
                   ardupilot_options: ArduPilotOptions = ArduPilotOptions(),
                   lockstep: LockstepOptions = LockstepOptions(), reporter: Reporter | None = None,
                   observers: Sequence[Observer] = ()) -> Lockstep:
    """A Lockstep serving each craft with its own autopilot: `pilots` (default: every craft
    with `autopilot`). A pilot without a port gets its protocol's next instance port (PX4:
    `px4_port + i`, ArduPilot: `ardupilot_port + 10 j`; a base of 0: free ports)."""
    report = reporter or default_reporter
    crafts = crafts_of(stepper.signals)
    pilots = list(pilots) if pilots is not None else [Pilot(c, autopilot) for c in crafts]
    frames = frames_for(stepper.dt_us, pilots, frame_rate)
    by_kind = {k: [p for p in pilots if p.autopilot == k] for k in AUTOPILOTS}
    px4_maps = (infer_mappings(stepper.signals, [p.craft for p in by_kind["px4"]],
                               overrides=_for(overrides, by_kind["px4"], crafts))
                if by_kind["px4"] else [])
    ap_maps = (infer_ardupilot_mappings(stepper.signals, _for(overrides, by_kind["ardupilot"],
                                                              crafts),
                                        crafts=[p.craft for p in by_kind["ardupilot"]])
               if by_kind["ardupilot"] else [])
    select = getattr(stepper, "select", None)
    if select is not None:
        select([n for m in (*px4_maps, *(a.craft for a in ap_maps)) for n in m.read_names()])
    sockets: list[Any] = []
    try:
        for i, p in enumerate(by_kind["px4"]):
            sockets.append(TcpServer(host, _port(p, px4_port, i, 1)))
        for j, p in enumerate(by_kind["ardupilot"]):
            sockets.append(UdpEndpoint(host, _port(p, ardupilot_port, j, ap.INSTANCE_PORT_STEP)))
    except OSError:
        for s in sockets:
            s.close()
        raise
    n_px4 = len(px4_maps)
    index = {c: k for k, c in enumerate(crafts)}
    links: list[Any] = px4.px4_links(
        px4_maps, sockets[:n_px4], dt_us=frames.px4_period * frames.tick_us, seed=seed,
        px4=px4_options, reporter=report, craft_indices=[index[m.craft] for m in px4_maps])
    if ap_maps:
        links += ap.ardupilot_links(ap_maps, sockets[n_px4:], frame_rate=frames.ap_rate,
                                    tick_us=stepper.dt_us, options=ardupilot_options,
                                    reporter=report)
    periods = [frames.px4_period] * n_px4 + [frames.ap_period] * len(ap_maps)
    if lockstep.start_us is None and not px4_maps:
        lockstep = replace(lockstep, start_us=0)    # ArduPilot: the answer to frame k is at k+1
    world: Any = ap.Substeps(stepper, frames.substeps) if frames.substeps > 1 else stepper
    order = {p.craft: k for k, p in enumerate(pilots)}
    ranked = sorted(range(len(links)), key=lambda k: order[links[k].mapping.craft])
    return Lockstep(world, [links[k] for k in ranked], options=lockstep, reporter=report,
                    observers=observers, periods=[periods[k] for k in ranked])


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


def _port(pilot: Pilot, base: int, instance: int, step: int) -> int:
    if pilot.port is not None:
        return pilot.port
    return base + step * instance if base else 0
