"""`manta sitl ... --compare-log LOG`: after each session, the autopilot's estimate in LOG
beside the truth the session's flight CSV holds (printed, and plotted beside the CSV as
`flight_<k>_estimate.png`).

LOG is a log file (PX4 .ulg, ArduPilot .bin) or a folder: the newest log under it written
since the session started (PX4 dates its logs: `<work folder>/log/<date>/<time>.ulg`; ArduPilot
writes `logs/NNNNNNNN.BIN`).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from .truth import CompareError

SUFFIXES = (".ulg", ".bin", ".log")


def add_compare_arguments(p: argparse.ArgumentParser) -> None:
    """`--compare-log LOG` for `manta sitl`."""
    p.add_argument("--compare-log", default=None, metavar="LOG",
                   help="after each session, compare the autopilot's estimate in LOG (a PX4 "
                        ".ulg, an ArduPilot .bin, or a folder: its newest log) with manta's "
                        "truth: position, velocity and attitude errors (RMS, max) and a plot")


def newest_log(where: Path, since: float = 0.0) -> Path:
    """`where` itself, or the newest log file under the folder `where` modified after
    `since` (a time.time())."""
    if where.is_file():
        return where
    if not where.is_dir():
        raise CompareError(f"--compare-log {where}: no such file or folder; pass the "
                           f"autopilot's log file or its log folder.")
    logs = [p for p in where.rglob("*") if p.suffix.lower() in SUFFIXES and p.is_file()
            and p.stat().st_mtime >= since]
    if not logs:
        raise CompareError(f"--compare-log {where}: no .ulg or .bin log written under it "
                           f"during the session; is it the autopilot's log folder (PX4: "
                           f"<work folder>/log, ArduPilot: logs)?")
    return max(logs, key=lambda p: p.stat().st_mtime)


class CompareAfterFlight:
    """An observer of `manta sitl`: after the flight log of a session is written (it comes
    after the FlightLog in the observers), compare the autopilot's log with it."""

    def __init__(self, log: str | Path, flight_log: Any, *, home: Any = None,
                 stream: Any = None) -> None:
        self.log, self.flight_log, self.home = Path(log), flight_log, home
        self.stream = stream if stream is not None else sys.stdout
        self.results: list[Any] = []
        self._since = 0.0

    def on_session_start(self, links: Any, dt_us: int) -> None:
        self._since = time.time() - 1.0

    def on_tick(self, n: int, time_us: int, values: Any, links: Any) -> None:
        pass

    def on_session_end(self, summary: Any) -> None:
        from . import compare
        if not self.flight_log.paths:
            return
        csv = self.flight_log.paths[-1]
        try:
            cmp = compare(newest_log(self.log, self._since), csv, home=self.home)
        except CompareError as e:
            print(f"manta sitl: --compare-log: {e}", file=sys.stderr, flush=True)
            return
        self.results.append(cmp)
        print(cmp.table(), file=self.stream, flush=True)
        png = cmp.plot(csv.with_name(csv.stem + "_estimate.png"))
        if png is not None:
            print(f"  plot: {png}", file=self.stream, flush=True)


def compare_observers(args: argparse.Namespace, observers: list) -> list:
    """A CompareAfterFlight after the FlightLog when `--compare-log` was given (the EKF
    origin is placed with the flight's `--home`)."""
    log = getattr(args, "compare_log", None)
    if log is None:
        return []
    from ..observers.log import FlightLog
    flight = next(o for o in observers if isinstance(o, FlightLog))
    return [CompareAfterFlight(log, flight, home=home_of(getattr(args, "home", None)))]


def home_of(text: str | None) -> Any:
    """The world origin of `--home lat,lon,alt` (default PX4's), as `manta sitl` reads it."""
    from ..maps.convert import Home
    if not text:
        return Home()
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
        return Home(lat, lon, alt)
    except ValueError:
        raise CompareError(f"--home {text!r}: pass lat,lon,alt, e.g. 47.397742,8.545594,488") \
            from None
