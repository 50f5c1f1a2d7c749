"""The one SITL session of `manta sitl`, for every autopilot: load the model, give each craft its
autopilot and port (`--autopilot`, or per craft in the map file), assemble the fleet, print what
flies where, serve sessions until done, Ctrl-C or SIGTERM. `bridge/cli.py` only declares the
arguments; what is protocol-specific lives in `bridge/px4/` and `bridge/ardupilot/`.
"""
from __future__ import annotations

import argparse
import signal
import sys
from dataclasses import replace
from pathlib import Path

from . import convert
from .ardupilot import assemble as ap
from .ardupilot.link import ArduPilotLink
from .fleet import Pilot, fleet_lockstep, load_pilots, plan_pilots
from .map_cli import print_model, write_map
from .mapping import MappingError, crafts_of, load_map, resolve_model
from .models import load_stepper
from .observe import FlightLog, StatusLine
from .observe_rerun import rerun_observers
from .px4 import assemble as px4
from .px4.codec import Px4Options
from .scheduler import Lockstep, LockstepOptions, close
from .watchdog import LockstepStalled

UNPACED = ("max", "0", "none")


class UsageError(ValueError):
    """A command-line value that cannot be used; exit status 2 with the message."""


def parse_speed(text: str) -> float | None:
    """`--speed`: a real-time factor > 0, or max/0/none for unpaced lockstep."""
    if str(text).lower() in UNPACED:
        return None
    try:
        speed = float(text)
    except ValueError:
        speed = float("nan")
    if not speed > 0 or speed == float("inf"):
        raise UsageError(f"--speed {text!r}: pass a real-time factor > 0 (1: real time, 4: four "
                         "times faster) or 'max' for unpaced lockstep")
    return speed


def parse_home(text: str | None) -> convert.Home:
    """`--home lat,lon,alt` (default PX4's)."""
    if not text:
        return convert.Home()
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
    except ValueError:
        raise UsageError(f"--home {text!r}: pass lat,lon,alt, e.g. 47.397742,8.545594,488") \
            from None
    return convert.Home(lat, lon, alt)


def run(args: argparse.Namespace) -> int:
    """`manta sitl`: 0 when done, 1 when --abort-after fired, 2 on a usage or model error."""
    try:
        speed = parse_speed(args.speed)
        home = parse_home(args.home)
        given = load_pilots(args.map) if args.map else {}
        if _follows_ardupilot(args, given):     # ArduPilot alone at its own rate: follow.py
            served = _serve_following(args, speed)
            if served is not None:
                return served
        if args.dt_us is None:          # an FMU flown by ArduPilot steps at its own dt
            ardupilot = args.autopilot == "ardupilot" or any(
                t.get("autopilot") == "ardupilot" for t in given.values())
            fmu = Path(args.model).suffix == ".fmu"
            args.dt_us = (None if fmu else ap.DEFAULT_TICK_US) if ardupilot \
                else px4.DEFAULT_TICK_US
        stepper = load_stepper(args)
        if args.write_map:
            return write_map(stepper, args.model)
        stepper, overrides = resolve_model(stepper, map_path=args.map, home=home,
                                           autopilot=_one_autopilot(args.autopilot, given))
        pilots = plan_pilots(crafts_of(stepper.signals), autopilot=args.autopilot, given=given)
        ls = build(args, stepper, pilots, overrides, speed, home)
    except (UsageError, MappingError, ValueError, FileNotFoundError, KeyError, OSError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    print_model(stepper)
    describe(ls, args.host)
    return serve(ls, args.sessions)


def _one_autopilot(default: str, given) -> str:
    """The autopilot a signal map's actuators are read for (PWM bands differ): the map's own
    where all its crafts name the same one, else --autopilot."""
    kinds = {t["autopilot"] for t in given.values() if t.get("autopilot")}
    return kinds.pop() if len(kinds) == 1 else default


def _follows_ardupilot(args: argparse.Namespace, given) -> bool:
    """A MODEL.py flown by ArduPilot alone, with no --dt-us or --frame-rate: its tick follows
    ArduPilot's frame rate (bridge/ardupilot/follow.py)."""
    return (args.autopilot == "ardupilot" and args.dt_us is None and args.frame_rate is None
            and Path(args.model).suffix != ".fmu" and Path(args.model).exists()
            and not any(t.get("autopilot") not in (None, "ardupilot") for t in given.values()))


def _serve_following(args: argparse.Namespace, speed) -> int | None:
    """Serve one ArduPilot at its own frame rate; None for a world of several crafts (a fleet
    shares one pinned clock)."""
    from .ardupilot.channels import infer_ardupilot_mappings
    from .ardupilot.follow import following_stepper
    try:
        stepper = following_stepper(args)
        overrides = load_map(args.map) if args.map else {}
        mappings = infer_ardupilot_mappings(stepper.signals, overrides)
        if len(mappings) != 1:
            return None
        observers = _observers(args, stepper)
        max_ticks = None if args.max_time is None else round(args.max_time * stepper.rate)
        ls = ap.ardupilot_lockstep(
            stepper, mappings=mappings, host=args.host,
            port=ap.DEFAULT_PORT if args.port is None else args.port, reporter=report,
            lockstep=LockstepOptions(speed=speed, max_ticks=max_ticks,
                                     abort_after_s=args.abort_after,
                                     reset_on_reconnect=args.reset_on_reconnect),
            observers=observers)
    except (UsageError, MappingError, ValueError, FileNotFoundError, KeyError, OSError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    describe(ls, args.host)
    return serve(ls, args.sessions)


def build(args: argparse.Namespace, stepper, pilots: list[Pilot], overrides, speed,
          home: convert.Home) -> Lockstep:
    ports = {"px4": px4.DEFAULT_PORT, "ardupilot": ap.DEFAULT_PORT}
    if args.port is not None:           # --port: instance 0 of --autopilot; 0: free ports for all
        ports = {k: 0 for k in ports} if args.port == 0 else {**ports, args.autopilot: args.port}
    lock = LockstepOptions(speed=speed, abort_after_s=args.abort_after,
                           reset_on_reconnect=args.reset_on_reconnect)
    observers = _observers(args, stepper)
    ls = fleet_lockstep(stepper, pilots=pilots, overrides=overrides, host=args.host,
                        px4_port=ports["px4"], ardupilot_port=ports["ardupilot"],
                        frame_rate=args.frame_rate, seed=args.seed,
                        px4_options=Px4Options(home=home), lockstep=lock, reporter=report,
                        observers=observers)
    if args.max_time is not None:       # in the world's tick, known once the fleet is planned
        ls.options = replace(ls.options, max_ticks=round(args.max_time * 1e6 / ls.dt_us))
    return ls


def _observers(args: argparse.Namespace, stepper) -> list:
    """The flight log, the live status line (unless --quiet) and a Rerun recording (--rrd,
    --rerun-connect)."""
    observers: list = [FlightLog(args.log, plot=not args.no_plot, report=report)]
    if not args.quiet:
        observers.append(StatusLine())
    return observers + rerun_observers(args, stepper)


def describe(ls: Lockstep, host: str) -> None:
    """What flies where: each craft's mapping, ArduPilot's frame rate, the ports."""
    for link in ls.links:
        print("\n".join(link.codec.mapping.describe()))
    px4_links = [link for link in ls.links if not isinstance(link, ArduPilotLink)]
    ap_links = [link for link in ls.links if isinstance(link, ArduPilotLink)]
    if ap_links and ap_links[0].follower is not None:
        print("frames: following ArduPilot's frame_rate (its SIM_RATE_HZ, 1200 Hz by default): "
              "the model's tick is compiled at 1 / that rate (--frame-rate or --dt-us pins it)")
    elif ap_links:
        a = ap_links[0]
        print(f"frames: {a.frame_rate} Hz ({a.frame_us} us = {a.frame_us // a.tick_us} model "
              f"tick(s) of {a.tick_us} us); set ArduPilot's SIM_RATE_HZ to {a.frame_rate}")
    if px4_links and ap_links:
        print(f"one clock: world tick {ls.dt_us} us; PX4 every {px4_links[0].codec.dt_us} us, "
              f"ArduPilot every {ap_links[0].frame_us} us; the slower autopilot paces")
    if px4_links:
        ports = ", ".join(link.transport.address for link in px4_links)
        print(f"waiting for PX4 on {ports} (PX4_SIM_MODEL=none_iris; Ctrl-C stops)", flush=True)
    if ap_links:
        where = ", ".join(f"UDP {link.transport.address}" for link in ap_links)
        print(f"waiting for ArduPilot on {where} (--model JSON:{host}; Ctrl-C stops)",
              flush=True)


def serve(ls: Lockstep, sessions: int | None) -> int:
    """Serve sessions until done, Ctrl-C or SIGTERM; 1 when --abort-after fired."""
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


def report(kind: str, message: str) -> None:
    """The command's reporter: session and watchdog news on a line of their own."""
    print(f"\n[{kind}] {message}" if kind in ("watchdog", "session") else f"[{kind}] {message}",
          file=sys.stderr, flush=True)

