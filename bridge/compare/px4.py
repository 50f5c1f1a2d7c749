"""PX4's estimate from its ULog (pyulog): vehicle_local_position (NED about the EKF origin,
`ref_lat`/`ref_lon`/`ref_alt`), vehicle_attitude (`q`, FRD -> NED) and the EKF2 innovations
(estimator_innovations and estimator_innovation_test_ratios of instance 0, each channel a
column: PX4's logger writes every estimator* topic, at 2 Hz by default)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .estimate import Estimate, Series
from .truth import CompareError

TOPICS = ["vehicle_local_position", "vehicle_attitude", "estimator_innovations",
          "estimator_innovation_test_ratios"]
_HINT = "pip install 'manta-sim[compare]' (or, in a checkout, pip install -e '.[compare]')"


def read_ulog(path: str | Path) -> Estimate:
    """The estimate of instance 0 of each topic in a PX4 ULog."""
    try:
        from pyulog import ULog
        from pyulog.exceptions import ULogException
    except ImportError:
        raise CompareError(f"reading a PX4 ULog needs pyulog: {_HINT}") from None
    path = Path(path)
    try:
        log = ULog(str(path), TOPICS)
    except (ULogException, OSError, ValueError, IndexError, TypeError) as e:
        raise CompareError(f"{path}: not a readable ULog ({e}); pass the .ulg PX4 wrote "
                           f"(its log/ folder of the instance's work folder).") from None
    topics = {(d.name, d.multi_id): d.data for d in log.data_list}
    missing = [t for t in TOPICS[:2] if (t, 0) not in topics]
    if missing:
        raise CompareError(f"{path}: the ULog has no {missing}; have PX4 log them (SDLOG_PROFILE "
                           f"default logs both).")
    lp, att = topics[("vehicle_local_position", 0)], topics[("vehicle_attitude", 0)]
    t = lp["timestamp"] * 1e-6
    p = np.stack([lp["x"], lp["y"], lp["z"]], axis=1)
    v = np.stack([lp["vx"], lp["vy"], lp["vz"]], axis=1)
    keep = _valid(lp, "xy_valid") & _valid(lp, "z_valid") & np.isfinite(p).all(axis=1)
    keep_v = _valid(lp, "v_xy_valid") & _valid(lp, "v_z_valid") & np.isfinite(v).all(axis=1)
    if not keep.any():
        raise CompareError(f"{path}: vehicle_local_position was never valid (no GPS fix or "
                           f"no height); nothing to compare.")
    pos, vel = Series(t[keep], p[keep]), Series(t[keep_v], v[keep_v])
    q = Series(att["timestamp"] * 1e-6, np.stack([att[f"q[{k}]"] for k in range(4)], axis=1))
    innovations = _innovations(topics.get(("estimator_innovations", 0)))
    ratios = _innovations(topics.get(("estimator_innovation_test_ratios", 0)))
    innovations.update({f"test ratio {k}": v for k, v in ratios.items()})
    return Estimate("PX4 ULog", pos, vel, q, origin=_origin(lp), innovations=innovations)


def _valid(d: dict, name: str) -> np.ndarray:
    n = len(d["timestamp"])
    return np.asarray(d[name], dtype=bool) if name in d else np.ones(n, dtype=bool)


def _origin(lp: dict) -> tuple[float, float, float] | None:
    """The EKF origin from the last sample that has one (xy_global and z_global)."""
    if not all(k in lp for k in ("ref_lat", "ref_lon", "ref_alt")):
        return None
    ok = _valid(lp, "xy_global") & _valid(lp, "z_global")
    ok &= np.isfinite(lp["ref_lat"]) & np.isfinite(lp["ref_lon"])
    if not ok.any():
        return None
    i = np.flatnonzero(ok)[-1]
    return float(lp["ref_lat"][i]), float(lp["ref_lon"][i]), float(lp["ref_alt"][i])


def _innovations(d: Any) -> dict[str, Series]:
    """Every float channel of estimator_innovations that was ever non-zero and finite."""
    if d is None:
        return {}
    t = d["timestamp"] * 1e-6
    out = {}
    for name, v in d.items():
        if name == "timestamp" or name.startswith("_padding") or not np.issubdtype(
                np.asarray(v).dtype, np.floating):
            continue
        v = np.asarray(v, dtype=float)
        finite = np.isfinite(v)
        if finite.any() and np.any(v[finite] != 0):
            out[name] = Series(t[finite], v[finite][:, None])
    return out
