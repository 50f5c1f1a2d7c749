"""manta's SITL bridge: a manta Sim (or any FMI 2.0 FMU) as the physics of PX4 or ArduPilot SITL.

The layers, each replaceable:
- `core/`: the lockstep core (`scheduler`: clock, lockstep, per-autopilot sessions; `pacing`,
  `watchdog`, `link_base`: what every link shares, `report`, `autopilot`: what an autopilot
  supplies);
- `maps/`: signal maps (`signals`, `mapping`: signals -> fields, `convert`, `guess`);
- `transports/`: bytes (`tcp`, `udp`, `memory`);
- `steppers/`: what the scheduler advances (Sim, FMU);
- `observers/`: the flight log, the status line, a Rerun recording;
- `px4/`, `ardupilot/`: the autopilots (wire, codec, link, assembly), one `Autopilot` object each
  (`bridge.autopilots`: `PX4`, `ARDUPILOT`); `fleet` (each craft its own autopilot and port);
- `cli/`: `manta sitl` (its arguments; `cli/session.py`, the command itself).
`px4_lockstep()`, `ardupilot_lockstep()` and `fleet_lockstep()` assemble them. See docs/sitl.md.
"""
from . import _deprecated  # noqa: F401  (old names such as bridge.assemble, with a warning)
from .autopilots import ARDUPILOT, PX4, Autopilot
from .core.scheduler import Lockstep, LockstepOptions, SessionSummary, close
from .core.watchdog import LockstepStalled
from .fleet import Pilot, fleet_lockstep
from .maps.convert import Home
from .maps.mapping import CraftMapping, MappingError, infer_mapping, infer_mappings, load_map
from .px4.assemble import px4_lockstep
from .px4.codec import Px4Options
from .steppers import FmuStepper, SimStepper, Stepper
from .transports.base import PeerGone
from .transports.memory import MemoryTransport
from .transports.tcp import TcpServer

__all__ = ["close", "px4_lockstep", "fleet_lockstep", "Pilot", "Home", "CraftMapping", "MappingError", "infer_mapping",
           "infer_mappings", "load_map", "Px4Options", "Lockstep", "LockstepOptions",
           "SessionSummary", "FmuStepper", "SimStepper", "Stepper", "MemoryTransport", "PeerGone",
           "TcpServer", "LockstepStalled", "Autopilot", "PX4", "ARDUPILOT"]
