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
from .flight import Flight, FlightOptions, FlightResult, fly, open_flight
from .parse import ScenarioError, load_scenario, scenario_from_dict
from .spec import Criteria, Event, MissionItem, Scenario

__all__ = ["Criteria", "Event", "Flight", "FlightOptions", "FlightResult", "MissionItem",
           "Scenario", "ScenarioError", "fly", "load_scenario", "open_flight",
           "scenario_from_dict"]
