"""manta's SITL bridge: a manta Sim (or any FMI 2.0 FMU) as the physics of PX4 or ArduPilot SITL.

Pieces, each replaceable: `transport` (bytes), `px4` (MAVLink wire, HIL codec, link, assembly),
`ardupilot` (JSON backend), `link_base` (what every link shares), `scheduler` (clock, lockstep,
per-autopilot sessions, pacing, watchdog), `steppers` (Sim, FMU), `mapping` (signals -> fields),
`fleet` (each craft its own autopilot and port). `px4_lockstep()`, `ardupilot_lockstep()` and
`fleet_lockstep()` assemble them; `manta sitl` (bridge/session.py) is the command. See
docs/sitl.md.
"""
from . import _deprecated  # noqa: F401  (old names such as bridge.assemble, with a warning)
from .fleet import Pilot, fleet_lockstep
from .px4.assemble import px4_lockstep
from .scheduler import close
from .convert import Home
from .mapping import CraftMapping, MappingError, infer_mapping, infer_mappings, load_map
from .px4.codec import Px4Options
from .scheduler import Lockstep, LockstepOptions, SessionSummary
from .steppers import FmuStepper, SimStepper, Stepper
from .transport import MemoryTransport, PeerGone, TcpServer
from .watchdog import LockstepStalled

__all__ = ["close", "px4_lockstep", "fleet_lockstep", "Pilot", "Home", "CraftMapping", "MappingError", "infer_mapping",
           "infer_mappings", "load_map", "Px4Options", "Lockstep", "LockstepOptions",
           "SessionSummary", "FmuStepper", "SimStepper", "Stepper", "MemoryTransport", "PeerGone",
           "TcpServer", "LockstepStalled"]
