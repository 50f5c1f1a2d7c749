"""Where the flight machinery lives: the `manta.flights` entry point group (as `manta.commands`
holds the subcommands). The bridge registers `flight = "bridge.scenario.flight:open_flight"`:
`open_flight(scenario=None, *, model=None, **options) -> Flight` (not started). manta imports
no bridge module by name, so the import graph keeps bridge -> manta only."""
from __future__ import annotations

from functools import lru_cache
from importlib.metadata import entry_points
from typing import Any, Callable

GROUP = "manta.flights"


class FlightMachineryMissing(LookupError):
    """No package registered a `manta.flights` entry point named `flight`."""


@lru_cache(maxsize=None)
def flight_machinery(name: str = "flight") -> Callable[..., Any]:
    """The registered flight factory `name` of the `manta.flights` group."""
    found = [ep for ep in entry_points(group=GROUP) if ep.name == name]
    if not found:
        raise FlightMachineryMissing(
            f"no {GROUP!r} entry point named {name!r}: the SITL bridge registers it. Install "
            "manta-sim with its bridge (pip install manta-sim; in a checkout, pip install -e .) "
            "so that its entry points are registered")
    return found[0].load()
