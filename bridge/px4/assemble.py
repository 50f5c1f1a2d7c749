"""PX4's pieces put together: one PX4 link per craft (`px4_links`), and `px4_lockstep()`, a
world flown by PX4 alone (a fleet of PX4 and ArduPilot: `bridge.fleet.fleet_lockstep`)."""
from __future__ import annotations

from typing import Sequence

from ..mapping import CraftMapping, infer_mappings
from ..report import Reporter, default_reporter
from ..scheduler import Lockstep, LockstepOptions, Observer, close
from ..steppers.base import Stepper
from ..transport import TcpServer, Transport
from .codec import Px4Codec, Px4Options
from .link import Px4Link

DEFAULT_PORT = 4560         # PX4 instance i (px4 -i i) connects to 4560 + i
DEFAULT_TICK_US = 4000      # 250 Hz: PX4's IMU rate

__all__ = ["px4_lockstep", "px4_links", "close", "DEFAULT_PORT", "DEFAULT_TICK_US"]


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
    select = getattr(stepper, "select", None)
    if select is not None:
        select([n for m in maps for n in m.read_names()])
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
            out.append(TcpServer(host, port + i if port else 0))
    except OSError:
        for s in out:
            s.close()
        raise
    return out


def _codec_factory(mapping: CraftMapping, dt_us: int, seed: int, index: int,
                   options: Px4Options):
    return lambda: Px4Codec(mapping, dt_us=dt_us, seed=seed, craft_index=index, options=options)

