"""`manta sitl MODEL.py` / `manta sitl quad.fmu --map map.toml`: fly a model with PX4 or ArduPilot
SITL, one autopilot per craft (see docs/sitl.md).

`register(subparsers)` is found by manta's CLI through the `manta.commands` entry point;
`python -m bridge.cli sitl ...` runs the same command without it. The session itself (one for
every autopilot) is bridge/cli/session.py; the model it loads, bridge/cli/models.py.
"""
from __future__ import annotations

import argparse

from ..autopilots import AUTOPILOTS
from .maps import add_map_arguments
from .models import load_stepper, load_world, warn_if_no_ground  # noqa: F401 (importable here)
from .observers import add_rerun_arguments
from .session import run  # noqa: F401

EPILOG = """\
pacing: lockstep runs as fast as PX4 answers (often 10x real time or more). A ground station's
1 Hz heartbeat then arrives only every ten-odd seconds of PX4's (simulated) time and PX4 reports
the data link lost. So the default is real time (--speed 1); use --speed max for batch runs
without a ground station, or a factor (--speed 4) to watch a long flight faster.

PX4: make px4_sitl none_iris  (or PX4_SIM_MODEL=none_iris build/px4_sitl_default/bin/px4);
instance i connects to port 4560 + i (px4 -i i). QGroundControl listens on UDP 14550.

ArduPilot (--autopilot ardupilot): sim_vehicle.py -v ArduCopter -f JSON --model JSON:127.0.0.1
at its own defaults: a MODEL.py follows ArduPilot's frame rate (SIM_RATE_HZ, 1200 Hz by default;
--frame-rate or --dt-us pin it); UDP 9002 (+ 10 per instance).

one command: --px4 BUILD (PX4 SITL, PX4_SIM_MODEL=--airframe) or --ardupilot PATH/arducopter
(its JSON backend, --defaults a.parm,...) starts one autopilot per craft, instance numbers from
--instance K (ports as above), each in its own work folder (LOG/autopilots/), waits until they
are ready, and stops them on exit, Ctrl-C or when manta is killed.

fleets: each craft has its own autopilot session. One that exits leaves its craft with the
motors off while the others fly on; started again, it rejoins at the current sim time. The map
file may give a craft its autopilot and port ([crafts.quad1] autopilot = "ardupilot",
port = 9002): PX4 and ArduPilot then fly in one world on one clock.
"""


def register(subparsers) -> argparse.ArgumentParser:
    """Add the `sitl` subcommand to manta's CLI."""
    p = subparsers.add_parser("sitl", help="fly a model (MODEL.py or .fmu) with PX4 or "
                                           "ArduPilot SITL",
                              description=__doc__.splitlines()[0], epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(func=run)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="a Python file defining build() -> World, or an FMI 2.0 or 3.0 "
                                 "co-simulation .fmu")
    add_map_arguments(p)
    p.add_argument("--host", default="127.0.0.1", help="bind address (default loopback)")
    p.add_argument("--autopilot", choices=tuple(AUTOPILOTS), default=None,
                   help="px4 (MAVLink HIL over TCP, default) or ardupilot (JSON backend, UDP), "
                        "for every craft the map file gives no autopilot (--px4 / --ardupilot "
                        "say it)")
    p.add_argument("--port", type=int, default=None, help="port of instance 0 of --autopilot "
                   "(PX4: 4560, i: port + i; ArduPilot: 9002, i: + 10 i); 0: free ports for all")
    p.add_argument("--speed", default=None, help="real-time factor, or 'max' for unpaced "
                   "lockstep (default 1: real time; with --scenario, the scenario's own "
                   "`speed`, max where it gives none)")
    p.add_argument("--dt-us", type=int, default=None, help="tick in us (PX4: 4000, its IMU; "
                   "ArduPilot or PX4 with ArduPilot: 1000, or the FMU's step)")
    p.add_argument("--frame-rate", type=float, default=None, help="ArduPilot: pin the frame "
                   "rate it sends (its SIM_RATE_HZ), a whole number of ticks (default: a MODEL.py "
                   "flown by ArduPilot alone follows ArduPilot's rate; an FMU frames at its step)")
    p.add_argument("--seed", type=int, default=0)
    from manta.runtime.backend import choices as backends   # the one registry of names
    p.add_argument("--backend", choices=backends(), default="c",
                   help="a MODEL.py's tick: generated C (default; falls back to casadi's VM "
                        "with a warning where there is no C compiler) or the VM")
    p.add_argument("--no-noise", action="store_true", help="noise off (PX4 will not arm)")
    p.add_argument("--home", default=None, help="lat,lon,alt of the world origin "
                                                "(default PX4's 47.397742,8.545594,488)")
    p.add_argument("--sessions", type=int, default=None,
                   help="stop after N sessions (a session ends when every autopilot has gone)")
    p.add_argument("--max-time", type=float, default=None, help="end a session after S s")
    p.add_argument("--abort-after", type=float, default=None,
                   help="abort when an autopilot has not answered for S s of wall time")
    p.add_argument("--reset-on-reconnect", action="store_true",
                   help="one autopilot leaving ends the session for all; the next waits for "
                        "every autopilot and starts from the initial state")
    p.add_argument("--log", default="out/sitl", help="folder for flight_<k>.csv and .png")
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no live status line")
    add_rerun_arguments(p)
    from ..launch.command import add_arguments as add_launch_arguments
    add_launch_arguments(p)
    from ..scenario.cli import add_scenario_arguments     # --scenario (bridge/scenario)
    add_scenario_arguments(p)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="manta")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)
