"""`manta sitl MODEL --scenario s.toml`: fly one scenario and exit 0 (every criterion passed) or
1 (one failed), 2 on bad input (the scenario, the model, the map: before anything starts).
It writes `<--log>/<name>.junit.xml`, the flight CSV and plot (`flight_1.csv`, `.png`) and,
with `--rrd`, the 3D recording. With `--px4 BUILD` / `--ardupilot PATH` (the launcher,
bridge/launch) the autopilot is started for it; without, it waits for a hand-started one
(instance `--instance`, default 0)."""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from .parse import ScenarioError, load_scenario


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default=None, metavar="S.toml",
                   help="fly a scenario (mission, wind, faults, pass criteria; `manta docs scenarios`)"
                        " and exit 0 when it passes, 1 when it fails")


def run_scenario(args: argparse.Namespace) -> int:
    """The `--scenario` form of `manta sitl`."""
    from .flight import Flight, FlightOptions
    from .physics import PhysicsError
    try:
        scenario = load_scenario(args.scenario, model=args.model)
        given = [a for a in ("px4", "ardupilot") if getattr(args, a, None)]
        if given:
            scenario = replace(scenario, autopilot=given[0])
        elif args.autopilot not in (None, "px4"):
            scenario = replace(scenario, autopilot=args.autopilot)
        if args.seed:
            scenario = replace(scenario, seed=args.seed)
        if getattr(args, "speed", None) is not None:   # --speed wins over the scenario's
            scenario = replace(scenario, speed=_speed(args.speed))
        instance = _instance(args, scenario.autopilot)
        options = FlightOptions(instance=instance, port=args.port, host=args.host,
                                launch=_launch(args, scenario, instance), log=args.log,
                                plot=not args.no_plot, rrd=args.rrd, quiet=args.quiet,
                                backend=getattr(args, "backend", "c"),
                                ready_timeout_s=getattr(args, "ready_timeout", None) or 180.0,
                                reporter=None if not args.quiet else _quiet)
        flight = Flight(scenario, options).build()
    except (ScenarioError, PhysicsError, ValueError, FileNotFoundError, KeyError, OSError) as e:
        print(f"manta sitl: {e}", file=sys.stderr)
        return 2
    try:
        flight.start()
        result = flight.wait()
    except KeyboardInterrupt:
        result = flight.finish()
    finally:
        flight.close()
    print(result.summary())
    for what, path in (("JUnit XML", result.junit), ("flight log", result.csv),
                       ("plot", result.plot), ("recording", result.rrd)):
        if path:
            print(f"  {what}: {path}")
    return 0 if result.passed else 1


def _speed(text: str) -> str:
    """`--speed` as a scenario's `speed` ("max" or a factor's text), or a ValueError naming
    the option and the fix."""
    from ..core.pacing import speed_factor
    speed = speed_factor(text)
    return "max" if speed is None else str(speed)


def _instance(args: argparse.Namespace, autopilot: str) -> int:
    inst = getattr(args, "instance", None)
    if inst is not None:
        return int(inst)
    if args.port:                       # a hand-started autopilot on another instance's port
        base, step = (4560, 1) if autopilot == "px4" else (9002, 10)
        if (args.port - base) % step == 0 and args.port >= base:
            return (args.port - base) // step
    return 0


def _launch(args: argparse.Namespace, scenario: Any, instance: int) -> Any:
    """B's launcher for `--px4 BUILD` / `--ardupilot PATH`, None for a hand-started one."""
    from .flight import make_launch
    build, binary = getattr(args, "px4", None), getattr(args, "ardupilot", None)
    if not build and not binary:
        return None
    airframe = getattr(args, "airframe", None)
    if airframe in (None, "none_iris"):         # the option's default: the scenario's wins
        airframe = scenario.airframe or airframe
    defaults = getattr(args, "defaults", None) or scenario.defaults
    work = getattr(args, "autopilot_log", None) or Path(args.log) / "autopilots"
    return make_launch(scenario.autopilot, str(build or binary), instance=instance,
                       airframe=airframe, defaults=defaults, host=args.host, work=work,
                       speed=scenario.speed, speedup=getattr(args, "speedup", None),
                       home=scenario.home)


def _quiet(kind: str, message: str) -> None:
    if kind in ("watchdog", "warning", "error"):
        print(f"[{kind}] {message}", file=sys.stderr, flush=True)
