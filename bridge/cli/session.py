"""The one SITL session of `manta sitl`, for every autopilot: load the model, give each craft its
autopilot and port (`--autopilot`, or per craft in the map file), assemble the fleet, print what
flies where, serve sessions until done, Ctrl-C or SIGTERM. `bridge/cli/__init__.py` only declares
the arguments; what is protocol-specific lives in `bridge/px4/` and `bridge/ardupilot/`, and the
session asks it of each autopilot's object (`bridge.autopilots`), looked up once by the name
`--autopilot` or the map file gives.
"""
from __future__ import annotations

import argparse
import signal
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping

from ..ardupilot.follow import FollowOptions
from ..autopilots import AUTOPILOTS, Autopilot, named
from ..core.pacing import UNPACED, speed_factor  # noqa: F401 (UNPACED: importable here)
from ..core.scheduler import Lockstep, LockstepOptions, close
from ..core.watchdog import LockstepStalled
from ..fleet import Pilot, fleet_lockstep, load_pilots, plan_pilots
from ..maps import convert
from ..maps.mapping import MappingError, crafts_of, load_map, resolve_model
from ..px4.codec import Px4Options
from .maps import print_model, write_map
from .models import (load_stepper, load_world, model_exists, use_sdf_actuator_map,
                     warn_if_no_ground)
from .observers import observers as _observers


class UsageError(ValueError):
    """A command-line value that cannot be used; exit status 2 with the message."""


def parse_speed(text: str) -> float | None:
    """`--speed`: a real-time factor > 0, or max/0/none for unpaced lockstep."""
    try:
        return speed_factor(text)
    except ValueError as e:
        raise UsageError(str(e)) from None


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
    """`manta sitl`: 0 when done, 1 when --abort-after fired, 2 on a usage or model error
    (`--scenario`: 0 passed, 1 failed; bridge/scenario/cli.py)."""
    if getattr(args, "scenario", None):
        from ..scenario.cli import run_scenario
        return run_scenario(args)
    exposed = exposure_warning(args.host)
    if exposed:
        print(f"manta sitl: warning: {exposed}", file=sys.stderr, flush=True)
    try:
        speed = parse_speed(args.speed if args.speed is not None else "1")
        home = parse_home(args.home)
        launching = _launch_plan(args, speed)   # --px4 / --ardupilot: checked before loading
        autopilot = named(args.autopilot)
        use_sdf_actuator_map(args)      # an SDF vehicle's own channel list, unless --map
        given = _given(load_pilots(args.map) if args.map else {}, args.map)
        following = _follower(args, autopilot, given)
        if following is not None:       # an autopilot alone at its own rate (ArduPilot's)
            served = _serve_following(args, following, speed, launching)
            if served is not None:
                return served
        if args.dt_us is None:
            args.dt_us = _default_tick(args.model, {autopilot, *_named(given)})
        stepper = load_stepper(args)
        if args.write_map:
            return write_map(stepper, args.model)
        stepper, overrides = resolve_model(stepper, map_path=args.map, home=home,
                                           autopilot=_one_autopilot(autopilot, given))
        pilots = plan_pilots(crafts_of(stepper.signals), autopilot=autopilot, given=given)
        ls = build(args, stepper, pilots, overrides, speed, home)
    except (UsageError, MappingError, ValueError, FileNotFoundError, KeyError, OSError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    print_model(stepper)
    describe(ls, args.host)
    return _serve(ls, args, launching)


def _launch_plan(args: argparse.Namespace, speed: float | None):
    """`--px4` / `--ardupilot`: the autopilots to start (bridge/launch/command.py), else None
    (manta waits for autopilots started by hand)."""
    from ..launch.command import plan
    launching = plan(args, speed)
    if getattr(args, "autopilot", None) is None:
        args.autopilot = "px4"
    return launching


def _serve(ls: Lockstep, args: argparse.Namespace, launching) -> int:
    """Serve the lockstep; with started autopilots, until they have all exited (one session
    unless --sessions), stopping them however it ends."""
    if launching is None:
        return serve(ls, args.sessions)
    from ..launch.command import serve_launched
    sessions = 1 if args.sessions is None else args.sessions
    return serve_launched(ls, launching, lambda: serve(ls, sessions), report)


def exposure_warning(host: str) -> str | None:
    """What `--host` exposes: None for a loopback address (the default), else the warning that
    anyone who can reach it can drive the vehicle."""
    import ipaddress
    import socket
    try:
        if ipaddress.ip_address(host).is_loopback:
            return None
    except ValueError:                  # a name: loopback only if every address it has is
        try:
            addrs = {a[4][0] for a in socket.getaddrinfo(host, None)}
        except OSError:
            addrs = set()
        if addrs and all(ipaddress.ip_address(str(a).split("%")[0]).is_loopback
                         for a in addrs):
            return None
    return (f"--host {host} listens beyond this machine: anyone on the network who can reach "
            "the port can send actuator commands and drive the vehicle. Use the default "
            "--host 127.0.0.1 unless you mean it.")


def _given(given: Mapping[Any, Mapping[str, Any]], path: str | None) -> dict[Any, dict]:
    """The map file's fleet keys, each craft's `autopilot` looked up once (an error names the
    file, the craft and the known autopilots)."""
    out = {}
    for craft, table in given.items():
        table = dict(table)
        if "autopilot" in table:
            table["autopilot"] = named(table["autopilot"], who=f"{path}: " + (
                f"craft {craft!r}" if craft else "the craft"))
        out[craft] = table
    return out


def _named(given: Mapping[Any, Mapping[str, Any]]) -> list[Autopilot]:
    """The autopilots the map file names."""
    return [t["autopilot"] for t in given.values() if t.get("autopilot") is not None]


def _default_tick(model: str, flying: set[Autopilot]) -> int | None:
    """The model's tick unless --dt-us: the finest default tick among the autopilots flying;
    None (an FMU's own step) for an FMU where that autopilot steps FMUs at their own step."""
    finest = min((a for a in AUTOPILOTS.values() if a in flying),
                 key=lambda a: a.defaults.tick_us)
    fmu = Path(model).suffix == ".fmu"
    return None if fmu and finest.defaults.fmu_at_own_step else finest.defaults.tick_us


def _one_autopilot(default: Autopilot, given) -> Autopilot:
    """The autopilot a signal map's actuators are read for (PWM bands differ): the map's own
    where all its crafts name the same one, else --autopilot."""
    kinds = set(_named(given))
    return kinds.pop() if len(kinds) == 1 else default


def _follower(args: argparse.Namespace, autopilot: Autopilot, given) -> Autopilot | None:
    """The autopilot whose rate a MODEL.py's tick follows: one with a follower (ArduPilot's
    frame rate, bridge/ardupilot/follow.py) flying every craft, with no --dt-us or
    --frame-rate; else None."""
    follows = (autopilot.assembly.follower is not None and args.dt_us is None
               and args.frame_rate is None and Path(args.model).suffix != ".fmu"
               and model_exists(args.model)
               and all(a is autopilot for a in _named(given))
               and not any("frame_rate" in t for t in given.values()))   # a craft's own pins
    return autopilot if follows else None


def _serve_following(args: argparse.Namespace, autopilot: Autopilot, speed,
                     launching=None) -> int | None:
    """Serve one autopilot at its own rate; None for a world of several crafts (a fleet
    shares one pinned clock)."""
    follower = autopilot.assembly.follower
    assert follower is not None         # _follower chose this autopilot for it
    try:
        path = Path(args.model)
        world = load_world(args.model, noise=not args.no_noise)
        warn_if_no_ground(world, path)
        stepper = follower(world, FollowOptions(seed=args.seed, noise=not args.no_noise,
                                                backend=getattr(args, "backend", "vm")))
        overrides = load_map(args.map) if args.map else {}
        mappings = autopilot.assembly.mappings(stepper.signals, overrides)
        if len(mappings) != 1:
            return None
        observers = _observers(args, stepper, report)
        max_ticks = None if args.max_time is None else round(args.max_time * stepper.rate)
        ls = autopilot.assembly.lockstep(
            stepper, mappings=mappings, host=args.host,
            port=autopilot.defaults.port if args.port is None else args.port, reporter=report,
            lockstep=LockstepOptions(speed=speed, max_ticks=max_ticks,
                                     abort_after_s=args.abort_after,
                                     reset_on_reconnect=args.reset_on_reconnect),
            observers=observers)
    except (UsageError, MappingError, ValueError, FileNotFoundError, KeyError, OSError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    describe(ls, args.host)
    return _serve(ls, args, launching)


def build(args: argparse.Namespace, stepper, pilots: list[Pilot], overrides, speed,
          home: convert.Home) -> Lockstep:
    ports: dict[Autopilot | str, int] = {a: a.defaults.port for a in AUTOPILOTS.values()}
    if args.port is not None:           # --port: instance 0 of --autopilot; 0: free ports for all
        ports = {a: 0 for a in ports} if args.port == 0 else {**ports,
                                                              named(args.autopilot): args.port}
    for kind, port in (getattr(args, "autopilot_ports", None) or {}).items():
        ports[named(kind)] = port       # --px4 with --ardupilot: each kind's first instance
    lock = LockstepOptions(speed=speed, abort_after_s=args.abort_after,
                           reset_on_reconnect=args.reset_on_reconnect)
    observers = _observers(args, stepper, report)
    ls = fleet_lockstep(stepper, pilots=pilots, overrides=overrides, host=args.host,
                        ports=ports, frame_rate=args.frame_rate, seed=args.seed,
                        px4_options=Px4Options(home=home), lockstep=lock, reporter=report,
                        observers=observers)
    if args.max_time is not None:       # in the world's tick, known once the fleet is planned
        ls.options = replace(ls.options, max_ticks=round(args.max_time * 1e6 / ls.dt_us))
    return ls


def describe(ls: Lockstep, host: str) -> None:
    """What flies where: each craft's mapping, each autopilot's frames (ArduPilot's frame
    rate), the one clock of a mixed fleet, the ports."""
    for link in ls.links:
        print("\n".join(link.codec.mapping.describe()))
    flying = [(a, mine) for a in AUTOPILOTS.values()
              if (mine := [link for link in ls.links if isinstance(link, a.link)])]
    frames, waiting = [], []
    for a, mine in flying:
        f, w = a.describe(mine, host)
        frames += f
        waiting += w
    for line in frames:
        print(line)
    if len(flying) > 1:
        every = ", ".join(f"{a.title} every {mine[0].frame_us} us" for a, mine in flying)
        print(f"one clock: world tick {ls.dt_us} us; {every}; the slower autopilot paces")
    for line in waiting:
        print(line, flush=True)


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

