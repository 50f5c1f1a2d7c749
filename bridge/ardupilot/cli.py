"""`manta sitl MODEL.py --autopilot ardupilot` (or `quad.fmu --autopilot ardupilot`): fly a
model with ArduPilot SITL through its JSON backend (see docs/sitl.md). The arguments are the
PX4 command's (bridge/cli.py); this is the ArduPilot branch of its `run()`."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..cli import _home, _print, load_stepper as _load_stepper, serve_sessions
from ..map_cli import print_model, write_map
from ..mapping import MappingError, resolve_model
from ..observe import FlightLog, StatusLine
from ..scheduler import LockstepOptions
from .assemble import ardupilot_lockstep, frame_plan
from .channels import infer_ardupilot_mappings

DEFAULT_TICK_US = 1000      # 1 kHz: above ArduCopter's 400 Hz loop, as SIM_RATE_HZ should be


def run(args: argparse.Namespace) -> int:
    try:
        stepper = load_stepper(args)
        if args.write_map:
            return write_map(stepper, args.model)
        rate, frame_us, k = frame_plan(stepper.dt_us, args.frame_rate)
        stepper, overrides = resolve_model(stepper, map_path=args.map, autopilot="ardupilot",
                                           home=_home(args.home))
        mappings = infer_ardupilot_mappings(stepper.signals, overrides)
    except (MappingError, ValueError, FileNotFoundError, KeyError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    print_model(stepper)
    for m in mappings:
        print("\n".join(m.describe()))
    print(f"frames: {rate} Hz ({frame_us} us = {k} model tick(s) of {stepper.dt_us} us); set "
          f"ArduPilot's SIM_RATE_HZ to {rate}")
    speed = None if str(args.speed).lower() in ("max", "0", "none") else float(args.speed)
    max_ticks = None if args.max_time is None else round(args.max_time * 1e6 / frame_us)
    lock = LockstepOptions(speed=speed, max_ticks=max_ticks, abort_after_s=args.abort_after)
    observers: list = [FlightLog(args.log, plot=not args.no_plot, report=_print)]
    if not args.quiet:
        observers.append(StatusLine())
    port = 9002 if args.port is None else args.port
    try:
        ls = ardupilot_lockstep(stepper, mappings=mappings, host=args.host, port=port,
                                frame_rate=rate, lockstep=lock, reporter=_print,
                                observers=observers)
    except (OSError, ValueError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    where = ", ".join(f"UDP {link.transport.address}" for link in ls.links)
    print(f"waiting for ArduPilot on {where} (--model JSON:{args.host}; Ctrl-C stops)",
          flush=True)
    return serve_sessions(ls, args.sessions)



def load_stepper(args: argparse.Namespace):
    """The model at `--dt-us` (default 1000 us for a .py, the FMU's own step for an .fmu)."""
    if args.dt_us is None and Path(args.model).suffix != ".fmu":
        args.dt_us = DEFAULT_TICK_US
    return _load_stepper(args)
