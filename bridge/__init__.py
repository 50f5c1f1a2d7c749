"""manta's SITL bridge: a manta Sim (or any FMI 2.0 FMU) as the physics of PX4 SITL.

Pieces, each replaceable: `transport` (bytes), `px4` (MAVLink wire, HIL codec, link),
`scheduler` (clock, lockstep, pacing, watchdog), `steppers` (Sim, FMU), `mapping` (signals ->
fields). `px4_lockstep()` assembles them; `manta sitl` is the command. See docs/sitl.md.
"""
from .assemble import close, px4_lockstep
from .convert import Home
from .mapping import CraftMapping, MappingError, infer_mapping, infer_mappings, load_map
from .px4.codec import Px4Options
from .scheduler import Lockstep, LockstepOptions, SessionSummary
from .steppers import FmuStepper, SimStepper, Stepper
from .transport import MemoryTransport, PeerGone, TcpServer
from .watchdog import LockstepStalled

__all__ = ["close", "px4_lockstep", "Home", "CraftMapping", "MappingError", "infer_mapping",
           "infer_mappings", "load_map", "Px4Options", "Lockstep", "LockstepOptions",
           "SessionSummary", "FmuStepper", "SimStepper", "Stepper", "MemoryTransport", "PeerGone",
           "TcpServer", "LockstepStalled"]
