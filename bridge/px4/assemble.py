"""PX4's pieces put together: one PX4 link per craft (`px4_links`), `px4_lockstep()`, a world
flown by PX4 alone (a fleet of PX4 and ArduPilot: `bridge.fleet.fleet_lockstep`), and `PX4`, the
one object that says all the bridge needs to know of PX4 (bridge.core.autopilot)."""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from ..core.autopilot import Assembly, Autopilot, Defaults, MapRules
from ..core.report import Reporter, default_reporter
from ..core.scheduler import Lockstep, LockstepOptions, Observer, close
from ..maps.mapping import CraftMapping, infer_mappings
from ..steppers.base import Stepper
from ..transports.base import Transport
from ..transports.tcp import TcpServer
from .codec import Px4Codec, Px4Options
from .link import Px4Link

DEFAULT_PORT = 4560         # PX4 instance i (px4 -i i) connects to 4560 + i
DEFAULT_TICK_US = 4000      # 250 Hz: PX4's IMU rate

__all__ = ["PX4", "px4_lockstep", "px4_links", "close", "DEFAULT_PORT", "DEFAULT_TICK_US"]


def px4_lockstep(stepper: Stepper, *, mappings: Sequence[CraftMapping] | None = None,
                 host: str = "127.0.0.1", port: int = 4560,
                 transports: Sequence[Transport] | None = None, seed: int = 0,
                 px4: Px4Options = Px4Options(), lockstep: LockstepOptions = LockstepOptions(),
                 reporter: Reporter | None = None,
                 observers: Sequence[Observer] = ()) -> Lockstep:
    """A Lockstep serving one PX4 per craft: craft i on `port + i` (PX4's `-i i`), or on
    `transports[i]` when given. `port=0` gives each craft a free port (see `.links`)."""
    report = reporter or default_reporter
    maps = list(mappings) if mappings is not None else infer_mappings(stepper.signals)
    stepper.select([n for m in maps for n in m.read_names()])
    if transports is None:
        transports = servers(host, port, len(maps))
    if len(transports) != len(maps):
        raise ValueError(f"px4_lockstep: {len(maps)} crafts but {len(transports)} transports; "
                         "pass one transport per craft")
    links = px4_links(maps, transports, dt_us=stepper.dt_us, seed=seed, px4=px4, reporter=report)
    return Lockstep(stepper, links, options=lockstep, reporter=report, observers=observers)


def px4_links(mappings: Sequence[CraftMapping], transports: Sequence[Transport], *, dt_us: int,
              seed: int = 0, px4: Px4Options = Px4Options(), reporter: Reporter | None = None,
              craft_indices: Sequence[int] | None = None) -> list[Px4Link]:
    """One PX4 link per craft: instance i on `transports[i]`, sensors every `dt_us`; the
    craft's index in the world (`craft_indices[i]`, default i) keys its synthesised noise."""
    report = reporter or default_reporter
    crafts = list(craft_indices) if craft_indices is not None else list(range(len(mappings)))
    return [Px4Link(t, _codec_factory(m, dt_us, seed, c, px4), index=i, reporter=report)
            for i, (m, t, c) in enumerate(zip(mappings, transports, crafts))]


def servers(host: str, port: int, count: int) -> list[TcpServer]:
    """`count` TCP servers on port, port + 1, ... (port 0: free ports); all or none."""
    out: list[TcpServer] = []
    try:
        for i in range(count):
            out.append(TcpServer(host, PX4.port(i, port)))
    except OSError:
        for s in out:
            s.close()
        raise
    return out


def _codec_factory(mapping: CraftMapping, dt_us: int, seed: int, index: int,
                   options: Px4Options):
    return lambda: Px4Codec(mapping, dt_us=dt_us, seed=seed, craft_index=index, options=options)



def _mappings(signals: Mapping[str, Any], overrides: Mapping[Any, Mapping[str, Any]] | None = None,
              *, crafts: list[str] | None = None) -> list[CraftMapping]:
    return infer_mappings(signals, crafts, overrides=overrides)


def _fleet_links(mappings: Sequence[CraftMapping], transports: Sequence[Transport], *,
                 frame_us: int, tick_us: int, seed: int = 0, options: Px4Options = Px4Options(),
                 reporter: Reporter | None = None,
                 craft_indices: Sequence[int] | None = None) -> list[Px4Link]:
    return px4_links(mappings, transports, dt_us=frame_us, seed=seed, px4=options,
                     reporter=reporter, craft_indices=craft_indices)


def _frame_ticks(tick_us: int, *, frame_rate: float | None = None, shared: bool = False) -> int:
    """PX4 alone steps at the model's tick; beside another autopilot, at its 4000 us IMU step."""
    if not shared:
        return 1
    if DEFAULT_TICK_US % tick_us:
        raise ValueError(f"PX4 and ArduPilot in one world: PX4's {DEFAULT_TICK_US} us sensor "
                         f"step is not a whole number of the model's {tick_us} us "
                         "ticks. Use a tick dividing it (--dt-us 1000, 500 or 250).")
    return DEFAULT_TICK_US // tick_us


def _describe(links: Sequence[Px4Link], host: str) -> tuple[list[str], list[str]]:
    ports = ", ".join(link.transport.address for link in links)
    return [], [f"waiting for PX4 on {ports} (PX4_SIM_MODEL=none_iris; Ctrl-C stops)"]


#: PX4 SITL over MAVLink HIL: TCP 4560 + i, a 4000 us step, commands u in [min, max]
PX4 = Autopilot(
    name="px4", title="PX4", codec=Px4Codec, link=Px4Link, transport=TcpServer,
    assembly=Assembly(lockstep=px4_lockstep, mappings=_mappings, links=_fleet_links,
                      frame_ticks=_frame_ticks),
    defaults=Defaults(port=DEFAULT_PORT, port_step=1, tick_us=DEFAULT_TICK_US,
                      options=Px4Options),
    maps=MapRules(reads_pwm=False, needs=("gps_position",)),
    describe=_describe)
