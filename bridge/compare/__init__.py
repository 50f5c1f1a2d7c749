"""The estimator against the truth: after a SITL flight, an autopilot's own estimate (PX4's
ULog, ArduPilot's DataFlash log) beside manta's truth (the bridge's flight CSV).

    cmp = compare("log.ulg", "out/sitl/flight_1.csv", home=Home())
    print(cmp.table()); cmp.plot("out/sitl/compare_1.png")

or `python -m bridge.compare LOG CSV`, or `manta sitl ... --compare-log LOG`.

Frames. PX4's vehicle_local_position and ArduPilot's XKF1 are NED about the EKF origin (set
where the craft first had a GPS fix); manta's truth is ENU about its world origin, which the
bridge puts at `--home`. The truth is turned to NED ((e, n, u) -> (n, e, -u)); the EKF origin
is put in manta's world from its latitude, longitude and altitude on the tangent plane at the
home (`origin="origin"`), or, where the log has no origin or no home is known, so that the
first estimate inside the flight matches the truth (`origin="first"`). Attitudes are compared
as rotations of the FRD body against NED (the total angle, and roll, pitch, yaw).

ArduPilot's JSON backend places the craft about ArduPilot's own SITL home (its `--home`, not
manta's), so for a DataFlash log `origin="auto"` takes the first sample; `origin="origin"` with
`home=` ArduPilot's SITL home uses its ORGN record.

Clocks. In PX4's lockstep its clock is manta's sim time (the ULog's timestamps are the
HIL_SENSOR times the bridge sent), so PX4's offset is 0; ArduPilot's clock starts at its
boot, so its offset is found by correlating the vertical velocities (`time_offset="auto"`).
Pass a number to override either.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from .errors import Comparison, Stat, compare_estimate
from .estimate import Estimate, Series
from .truth import CompareError, Truth, read_truth

#: log suffix -> (reader module, default clock offset, what origin="auto" means)
_KINDS: dict[str, tuple[str, float | str, str]] = {
    ".ulg": ("px4", 0.0, "auto"), ".bin": ("ardupilot", "auto", "first"),
    ".log": ("ardupilot", "auto", "first")}


def read_estimate(path: str | Path) -> Estimate:
    """PX4's (.ulg) or ArduPilot's (.bin, .log) estimate from its log."""
    path = Path(path)
    kind = _KINDS.get(path.suffix.lower())
    if kind is None:
        raise CompareError(f"{path}: unknown log kind {path.suffix!r}; pass a PX4 ULog (.ulg) "
                           f"or an ArduPilot DataFlash log (.bin, or a text .log).")
    if not path.is_file():
        raise CompareError(f"{path}: no such log file; pass the log of the flight (PX4: the "
                           f".ulg under its instance's log/ folder; ArduPilot: logs/*.BIN).")
    if kind[0] == "px4":
        from .px4 import read_ulog
        return read_ulog(path)
    from .ardupilot import read_dataflash
    return read_dataflash(path)


def compare(log: str | Path, csv: str | Path, *, craft: str | None = None, home: Any = None,
            time_offset: float | str | None = None, origin: str = "auto") -> Comparison:
    """The estimate in `log` beside the truth of `craft` in the flight CSV `csv` (see the
    module docstring for `home`, `time_offset` and `origin`)."""
    est = read_estimate(log)
    _, clock, auto_origin = _KINDS[Path(log).suffix.lower()]
    return compare_estimate(est, read_truth(csv, craft), home=home,
                            time_offset=clock if time_offset is None else time_offset,
                            origin=auto_origin if origin == "auto" else origin)


__all__ = ["compare", "read_estimate", "read_truth", "compare_estimate", "Comparison", "Stat",
           "Estimate", "Series", "Truth", "CompareError"]
