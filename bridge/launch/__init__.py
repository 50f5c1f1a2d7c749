"""The autopilot launcher: `manta sitl MODEL --px4 BUILD` / `--ardupilot PATH` start the
autopilots themselves, with the right environment, instance numbers, work folders and ports,
wait until they are ready, and stop them (each its own process group) on exit, Ctrl-C, and
when manta is killed (kill -9 included: a sentinel process notices).

    specs = px4_specs(build, airframe="none_iris", instances=(10, 11))
    specs = ardupilot_specs("build/sitl/bin/arducopter", instances=(10,), defaults=("a.parm",))
    with Launch(specs, work="out/sitl/autopilots") as launch:   # start(); stop() on exit
        ...serve the Lockstep (a thread)...
        launch.wait_ready(timeout_s=120)

`spec.py` says what each autopilot is started with and the ports it takes; `launcher.py` the
`Launch` (checks, start, readiness, stop); `groups.py` and `sentinel.py` the process groups
that die with manta; `ground.py` the launcher's MAVLink link (the ground-station heartbeat).
"""
from __future__ import annotations

from .launcher import Instance, Launch, LaunchError, port_free
from .spec import AutopilotSpec, Port, ardupilot_specs, px4_airframe, px4_specs

__all__ = ["Launch", "LaunchError", "Instance", "AutopilotSpec", "Port", "px4_specs",
           "ardupilot_specs", "px4_airframe", "port_free"]
