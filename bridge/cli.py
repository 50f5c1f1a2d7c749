"""`manta sitl MODEL.py` / `manta sitl quad.fmu --map map.toml`: fly a model with PX4 or ArduPilot
SITL (ArduPilot: `--autopilot ardupilot`, see bridge/ardupilot/cli.py).

`register(subparsers)` is found by manta's CLI through the `manta.commands` entry point;
`python -m bridge.cli sitl ...` runs the same command without it.
"""
from __future__ import annotations

import argparse
import importlib.util
import signal
import sys
from pathlib import Path

from . import convert
from .assemble import close, px4_lockstep
from .map_cli import add_map_arguments, print_model, write_map
from .mapping import MappingError, infer_mappings, resolve_model
from .observe import FlightLog, StatusLine
from .px4.codec import Px4Options
from .scheduler import LockstepOptions
from .watchdog import LockstepStalled

EPILOG = """\
pacing: lockstep runs as fast as PX4 answers (often 10x real time or more). A ground station's
1 Hz heartbeat then arrives only every ten-odd seconds of PX4's (simulated) time and PX4 reports
the data link lost. So the default is real time (--speed 1); use --speed max for batch runs
without a ground station, or a factor (--speed 4) to watch a long flight faster.

PX4: make px4_sitl none_iris  (or PX4_SIM_MODEL=none_iris build/px4_sitl_default/bin/px4);
instance i connects to port 4560 + i (px4 -i i). QGroundControl listens on UDP 14550.

ArduPilot (--autopilot ardupilot): sim_vehicle.py -v ArduCopter -f JSON --model JSON:127.0.0.1
with SIM_RATE_HZ set to the bridge's frame rate (default 1000); UDP 9002 (+ 10 per instance).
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
    p.add_argument("model", help="a Python file defining build() -> World, or an FMI 2.0 CS .fmu")
    add_map_arguments(p)
    p.add_argument("--host", default="127.0.0.1", help="bind address (default loopback)")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4",
                   help="px4 (MAVLink HIL over TCP, default) or ardupilot (JSON backend, UDP)")
    p.add_argument("--port", type=int, default=None, help="port of instance 0 (PX4: 4560, "
                                                         "i: port + i; ArduPilot: 9002, i: + 10 i)")
    p.add_argument("--speed", default="1", help="real-time factor, or 'max' for unpaced "
                                                "lockstep (default 1: real time)")
    p.add_argument("--dt-us", type=int, default=None, help="tick in us (PX4: 4000, its IMU; "
                                                          "ArduPilot: 1000, or the FMU's step)")
    p.add_argument("--frame-rate", type=float, default=None, help="ArduPilot: the frame rate "
                   "it sends (its SIM_RATE_HZ; default 1e6 / tick), a whole number of ticks")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--backend", choices=("c", "vm"), default="c",
                   help="a MODEL.py's tick: generated C (default; falls back to casadi's VM "
                        "with a warning where there is no C compiler) or the VM")
    p.add_argument("--no-noise", action="store_true", help="noise off (PX4 will not arm)")
    p.add_argument("--home", default=None, help="lat,lon,alt of the world origin "
                                                "(default PX4's 47.397742,8.545594,488)")
    p.add_argument("--sessions", type=int, default=None, help="stop after N PX4 sessions")
    p.add_argument("--max-time", type=float, default=None, help="end a session after S s")
    p.add_argument("--abort-after", type=float, default=None,
                   help="abort when PX4 has not answered for S s of wall time")
    p.add_argument("--log", default="out/sitl", help="folder for flight_<k>.csv and .png")
    p.add_argument("--no-plot", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no live status line")


def run(args: argparse.Namespace) -> int:
    if args.autopilot == "ardupilot":
        from .ardupilot.cli import run as run_ardupilot
        return run_ardupilot(args)
    args.port = 4560 if args.port is None else args.port
    args.dt_us = 4000 if args.dt_us is None else args.dt_us
    try:
        stepper = load_stepper(args)
        if args.write_map:
            return write_map(stepper, args.model)
        stepper, overrides = resolve_model(stepper, map_path=args.map, autopilot="px4",
                                           home=_home(args.home))
        mappings = infer_mappings(stepper.signals, overrides=overrides)
    except (MappingError, ValueError, FileNotFoundError, KeyError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    print_model(stepper)
    for m in mappings:
        print("\n".join(m.describe()))
    speed = None if str(args.speed).lower() in ("max", "0", "none") else float(args.speed)
    max_ticks = None if args.max_time is None else round(args.max_time * 1e6 / stepper.dt_us)
    lock = LockstepOptions(speed=speed, max_ticks=max_ticks, abort_after_s=args.abort_after)
    observers = [FlightLog(args.log, plot=not args.no_plot, report=_print)]
    if not args.quiet:
        observers.append(StatusLine())
    try:
        ls = px4_lockstep(stepper, mappings=mappings, host=args.host, port=args.port,
                          seed=args.seed, px4=Px4Options(home=_home(args.home)), lockstep=lock,
                          reporter=_print, observers=observers)
    except OSError as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    ports = ", ".join(link.transport.address for link in ls.links)
    print(f"waiting for PX4 on {ports} (PX4_SIM_MODEL=none_iris; Ctrl-C stops)", flush=True)
    return serve_sessions(ls, args.sessions)


def serve_sessions(ls, sessions) -> int:
    """Serve autopilot sessions until done, Ctrl-C or SIGTERM; 1 when --abort-after fired."""
    signal.signal(signal.SIGTERM, lambda *_: ls.stop.set())
    try:
        ls.serve(sessions)
    except KeyboardInterrupt:
        ls.stop.set()
    except LockstepStalled as e:        # --abort-after: the log and plot are already written
        print(f"manta sitl: {e}", file=sys.stderr)
        return 1
    finally:
        close(ls)
    return 0


def _print(kind: str, message: str) -> None:
    print(f"\n[{kind}] {message}" if kind in ("watchdog", "session") else f"[{kind}] {message}",
          file=sys.stderr, flush=True)


def _home(text: str | None) -> convert.Home:
    if not text:
        return convert.Home()
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
    except ValueError:
        raise SystemExit(f"manta sitl: --home {text!r}: pass lat,lon,alt, e.g. "
                         "47.397742,8.545594,488") from None
    return convert.Home(lat, lon, alt)


def load_stepper(args: argparse.Namespace):
    path = Path(args.model)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such model file. Pass a .py with build() or a .fmu")
    if path.suffix == ".fmu":
        from .steppers import FmuStepper
        start = {"noise_seed": args.seed} if args.seed else {}
        if args.no_noise:
            start["noise_enabled"] = 0
        return FmuStepper(str(path), dt_us=args.dt_us, start_values=start)
    from .steppers import SimStepper
    world = load_world(path, noise=not args.no_noise)
    _warn_if_no_ground(world, path)
    return SimStepper.from_world(world, dt_us=args.dt_us, seed=args.seed,
                                 backend=getattr(args, "backend", "vm"))


def _warn_if_no_ground(world, path: Path) -> None:
    """An autopilot boots disarmed with the motors off: without ground the craft free-falls."""
    from manta.fields import CollisionField
    if CollisionField not in world.fields:
        print(f"note: {path} has no ground (no CollisionField): while the autopilot boots with the "
              f"motors off the craft free-falls and it will not arm. Add a CollisionField and "
              f"Colliders (see examples/px4_quadrotor.py).", file=sys.stderr)


def load_world(path: Path, *, noise: bool = True):
    """`build()` of a model file (called as build(noise=False) for --no-noise)."""
    spec = importlib.util.spec_from_file_location(f"manta_model_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ValueError(f"{path}: not a Python file")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    build = getattr(mod, "build", None)
    if build is None:
        raise ValueError(f"{path}: defines no build() -> World. Add one returning your World.")
    return build() if noise else build(noise=False)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="manta")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())

