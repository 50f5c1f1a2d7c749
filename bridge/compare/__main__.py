"""`python -m bridge.compare LOG CSV`: an autopilot's estimate against manta's truth."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import CompareError, compare
from .cli import home_of


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bridge.compare", description=__doc__)
    p.add_argument("log", help="PX4 ULog (.ulg) or ArduPilot DataFlash log (.bin / .log)")
    p.add_argument("csv", help="the flight CSV `manta sitl --log DIR` wrote (flight_<k>.csv)")
    p.add_argument("--craft", default=None, help="the craft to compare (default: the only one)")
    p.add_argument("--home", default=None, help="lat,lon,alt of manta's world origin, as given "
                   "to `manta sitl --home` (default PX4's)")
    p.add_argument("--origin", choices=("auto", "origin", "first"), default="auto",
                   help="how the EKF origin is placed in manta's world (see the docs)")
    p.add_argument("--time-offset", default=None,
                   help="seconds added to the autopilot's clock, or 'auto'")
    p.add_argument("--plot", default=None, help="PNG to write (default: beside the CSV)")
    args = p.parse_args(argv)
    return run(args.log, args.csv, craft=args.craft, home=args.home, origin=args.origin,
               time_offset=args.time_offset, plot=args.plot)


def run(log: str, csv: str, *, craft: str | None = None, home: str | None = None,
        origin: str = "auto", time_offset: str | None = None, plot: str | None = None) -> int:
    """Print the table and write the plot: 0, or 2 with one line on a bad input."""
    try:
        where = home_of(home)
        off = None if time_offset is None else (
            "auto" if time_offset == "auto" else float(time_offset))
        cmp = compare(log, csv, craft=craft, home=where, time_offset=off, origin=origin)
    except (CompareError, ValueError) as e:
        print(f"compare: {e}", file=sys.stderr)
        return 2
    print(cmp.table())
    png = cmp.plot(plot or Path(csv).with_name(Path(csv).stem + "_estimate.png"))
    if png is not None:
        print(f"  plot: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
