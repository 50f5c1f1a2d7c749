"""Putting the pieces together: a stepper, one PX4 link per craft, and the scheduler."""
from __future__ import annotations

from typing import Sequence

from .mapping import CraftMapping, infer_mappings
from .px4.codec import Px4Codec, Px4Options
from .px4.link import Px4Link
from .report import Reporter, default_reporter
from .scheduler import Lockstep, LockstepOptions, Observer
from .steppers.base import Stepper
from .transport import TcpServer, Transport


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
        transports = _servers(host, port, len(maps))
    if len(transports) != len(maps):
        raise ValueError(f"px4_lockstep: {len(maps)} crafts but {len(transports)} transports; "
                         "pass one transport per craft")
    links = [Px4Link(t, _codec_factory(m, stepper.dt_us, seed, i, px4), index=i, reporter=report)
             for i, (m, t) in enumerate(zip(maps, transports))]
    return Lockstep(stepper, links, options=lockstep, reporter=report, observers=observers)


def _servers(host: str, port: int, count: int) -> list[TcpServer]:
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


def close(lockstep: Lockstep) -> None:
    """Close every link's transport (listening sockets included)."""
    for link in lockstep.links:
        link.transport.close()
