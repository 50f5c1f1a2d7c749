"""manta's pytest plugin (`pytest11` entry point `manta = "manta.testing.plugin"`): fixtures that
fly a manta model with a real PX4 or ArduPilot for a test and clean up after it, even when the
test fails (docs/testing.md).

- `manta_flight`: a factory, `manta_flight(scenario_or_path, model=..., autopilot="px4",
  instance=20, dispersion=..., record=(...))` -> a started Flight: `flight.vehicle` (pymavlink),
  `flight.truth("quad.position")`, `flight.apply({...})`, `flight.wait()` -> the verdict;
- `manta_autopilots`: the binaries `--manta-px4=BUILD` / `--manta-ardupilot=PATH` picked
  (else MANTA_PX4_BUILD, MANTA_ARDUCOPTER / MANTA_ARDUPLANE);
- `dispersions(model, runs=N)`: a model's `dispersions` drawn once, as pytest params.

manta never imports the bridge: the flight machinery is found through the `manta.flights`
entry point group (`registry.flight_machinery`), which the bridge registers.
"""
from .dispersions import dispersions
from .registry import FlightMachineryMissing, flight_machinery

__all__ = ["FlightMachineryMissing", "dispersions", "flight_machinery"]
