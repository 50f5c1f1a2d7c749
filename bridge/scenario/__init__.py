"""Scenarios: a mission, the environment and faults on a timeline, and pass criteria judged on
manta's truth, flown with a real autopilot (`manta sitl MODEL --scenario s.toml`; docs/scenarios.md).

- `spec`: the scenario as data (`Scenario`, `MissionItem`, `Event`, `Criteria`);
- `parse`: a TOML file -> Scenario, or one ScenarioError with every problem;
- `mission`: the ground station (pymavlink): mission protocol, mode, arming, watching;
- `faults`: sensor faults on what the autopilot is told; `physics`: motor, wind, parameters;
- `criteria`: the truth recorded and judged; `junit`: the verdict as JUnit XML;
- `flight`: one flight put together (`Flight`, `fly`), also the pytest plugin's machinery
  (`manta.testing` finds it through the `manta.flights` entry point);
- `cli`: `--scenario` for `manta sitl`.
"""
from typing import TYPE_CHECKING, Any

from .parse import ScenarioError, load_scenario, scenario_from_dict
from .spec import Criteria, Event, MissionItem, Scenario

if TYPE_CHECKING:
    from .flight import Flight, FlightOptions, FlightResult, fly, open_flight

_FLIGHT = ("Flight", "FlightOptions", "FlightResult", "fly", "open_flight")


def __getattr__(name: str) -> Any:
    """The flight machinery, imported at first use: it brings pymavlink (a fifth of a second),
    and `manta sitl --help` or a scenario's parse needs none of it."""
    if name in _FLIGHT:
        from . import flight
        return getattr(flight, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["Criteria", "Event", "Flight", "FlightOptions", "FlightResult", "MissionItem",
           "Scenario", "ScenarioError", "fly", "load_scenario", "open_flight",
           "scenario_from_dict"]
