"""The command line's observers of a flight: the flight log, the live status line (unless
--quiet) and a Rerun recording (`--rrd FILE`, `--rerun-connect [URL]`)."""
from __future__ import annotations

import argparse
from typing import Any, Callable

from ..compare.cli import add_compare_arguments, compare_observers
from ..observers.log import FlightLog, StatusLine
from ..observers.rerun import RerunFlight


def add_rerun_arguments(p: argparse.ArgumentParser) -> None:
    """`--rrd FILE` and `--rerun-connect [URL]` for `manta sitl`, and the other observers'
    arguments (`--compare-log LOG`, bridge.compare.cli)."""
    add_compare_arguments(p)
    p.add_argument("--rrd", default=None, help="record the flight for Rerun's 3D viewer "
                   "(`rerun FILE` opens it; needs pip install 'manta-sim[view]')")
    p.add_argument("--rerun-connect", nargs="?", const="", default=None, metavar="URL",
                   help="stream the flight live to a running Rerun viewer (default: the one "
                        "`rerun` starts on this machine)")


def rerun_observers(args: argparse.Namespace, stepper: Any) -> list:
    """A RerunFlight when `--rrd` or `--rerun-connect` was given (with the MODEL.py's world
    when the stepper is a Sim), else nothing."""
    path, connect = getattr(args, "rrd", None), getattr(args, "rerun_connect", None)
    if path is None and connect is None:
        return []
    world = getattr(getattr(stepper, "sim", None), "world", None)
    try:
        return [RerunFlight(path, connect=connect, world=world)]
    except ImportError as e:
        raise SystemExit(f"manta sitl: {e}") from None


def observers(args: argparse.Namespace, stepper: Any, report: Callable[[str, str], None]
              ) -> list:
    """The flight log, the live status line (unless --quiet), a Rerun recording (--rrd,
    --rerun-connect) and the estimate's comparison after each session (--compare-log)."""
    out: list = [FlightLog(args.log, plot=not args.no_plot, report=report)]
    if not args.quiet:
        out.append(StatusLine())
    out += compare_observers(args, out)
    return out + rerun_observers(args, stepper)

