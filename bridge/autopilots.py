"""The autopilots the bridge flies with, one object each (bridge.core.autopilot.Autopilot):
`PX4` (MAVLink HIL over TCP, bridge/px4/) and `ARDUPILOT` (the JSON physics backend over UDP,
bridge/ardupilot/), registered here by name so that `named("ardupilot")` (the CLI's
`--autopilot`, a map file's `autopilot = ...`, `Pilot("quad1", "ardupilot")`) finds them, with
an error naming the known ones. `import bridge` runs this module."""
from __future__ import annotations

from .ardupilot.assemble import ARDUPILOT
from .core.autopilot import AUTOPILOTS, Autopilot, named, register
from .px4.assemble import PX4

register(PX4)
register(ARDUPILOT)

__all__ = ["PX4", "ARDUPILOT", "AUTOPILOTS", "Autopilot", "named"]
