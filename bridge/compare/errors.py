"""The estimate against the truth: time and origin alignment, errors, their RMS and maximum."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .estimate import Estimate, Series
from .frames import angle_between, enu_to_ned, quat_to_euler, wrap
from .truth import CompareError, Truth

#: Grid (s) on which the vertical velocities are cross-correlated to find the clocks' offset.
_GRID_S = 0.02


@dataclass
class Stat:
    rms: float
    max: float

    @classmethod
    def of(cls, x: np.ndarray) -> "Stat":
        x = np.abs(np.asarray(x, dtype=float))
        return cls(float(np.sqrt(np.mean(x * x))), float(np.max(x))) if x.size else \
            cls(float("nan"), float("nan"))


@dataclass
class Comparison:
    """Errors of the estimate (estimate - truth, NED), each against the estimate's samples.

    `time_offset` (s) is added to the autopilot's clock to read manta's; `origin` says how
    the EKF origin was placed in manta's world; `stats` maps a row name to its Stat.
    """

    source: str
    craft: str
    time_offset: float
    origin: str
    t_position: np.ndarray
    position_error: np.ndarray
    t_velocity: np.ndarray
    velocity_error: np.ndarray
    t_attitude: np.ndarray
    attitude_error: np.ndarray          # (n, 4): total angle, roll, pitch, yaw (rad)
    innovations: dict[str, Series] = field(default_factory=dict)
    stats: dict[str, Stat] = field(default_factory=dict)

    def table(self) -> str:
        """The printed report: one row per error, RMS and max."""
        span = self.t_position[-1] - self.t_position[0] if self.t_position.size else 0.0
        lines = [f"{self.source} estimate vs manta truth, craft {self.craft!r}: "
                 f"{self.t_position.size} position samples over {span:.1f} s",
                 f"  clocks: autopilot time + {self.time_offset:.3f} s = manta time; "
                 f"origins: {self.origin}",
                 f"  {'error':<26}{'RMS':>10}{'max':>10}"]
        for name, s in self.stats.items():
            lines.append(f"  {name:<26}{s.rms:>10.4g}{s.max:>10.4g}")
        if self.innovations:
            lines.append(f"  {'innovation':<26}{'RMS':>10}{'max':>10}")
            for name, ser in self.innovations.items():
                s = Stat.of(ser.values[:, 0])
                lines.append(f"  {name:<26}{s.rms:>10.4g}{s.max:>10.4g}")
        return "\n".join(lines)

    def plot(self, path: Any) -> Any:
        """Write the errors (and innovations) against manta time to a PNG; returns its path,
        None without matplotlib."""
        from .plot import plot_comparison
        return plot_comparison(self, path)


def align_clock(est: Estimate, truth: Truth, time_offset: float | str) -> float:
    """The offset (s) from the autopilot's clock to manta's: a number as given, or "auto":
    the lag that best correlates the estimate's vertical velocity with the truth's (0 when
    the craft never moved vertically)."""
    if time_offset != "auto":
        return float(time_offset)
    vt, ve = truth.velocity[:, 2], est.velocity.values[:, 2]
    if vt.size < 4 or ve.size < 4 or np.std(vt) < 0.05 or np.std(ve) < 0.05:
        return 0.0
    t0 = min(truth.t[0], est.velocity.t[0])
    t1 = max(truth.t[-1], est.velocity.t[-1])
    grid = np.arange(t0, t1, _GRID_S)
    a = np.interp(grid, truth.t, vt, left=0.0, right=0.0)
    b = np.interp(grid, est.velocity.t, ve, left=0.0, right=0.0)
    n = 1 << int(np.ceil(np.log2(2 * grid.size)))
    xc = np.fft.irfft(np.fft.rfft(a - a.mean(), n) * np.conj(np.fft.rfft(b - b.mean(), n)), n)
    lag = int(np.argmax(xc))
    if lag > n // 2:
        lag -= n
    return lag * _GRID_S


def place_origin(est: Estimate, truth: Truth, t_offset: float, home: Any, mode: str
                 ) -> tuple[np.ndarray, str]:
    """The EKF origin in manta's world (NED, m) and a sentence saying how it was found.

    "origin": the log's EKF origin (lat, lon, alt) put on manta's tangent plane at `home`
    (the `--home` of the flight; the two planes' tilt, under 1e-4 rad within 600 m, is
    neglected). "first": the truth minus the estimate at the estimate's first sample inside
    the flight (the craft at rest before take-off). "auto": "origin" where the log has it and
    a home is known, else "first".
    """
    if mode not in ("auto", "origin", "first"):
        raise CompareError(f"origin alignment {mode!r}: use 'auto', 'origin' or 'first'.")
    if mode in ("auto", "origin") and est.origin is not None and home is not None:
        from ..maps.convert import TangentPlane
        lat, lon, alt = est.origin
        enu = np.array([TangentPlane(home).to_enu(lat, lon, alt)])
        return enu_to_ned(enu)[0], (f"EKF origin {lat:.7f}, {lon:.7f}, {alt:.2f} m at NED "
                                    f"{np.round(enu_to_ned(enu)[0], 3).tolist()} m of manta's "
                                    f"origin (home {home.lat}, {home.lon}, {home.alt})")
    if mode == "origin":
        why = "the log has no EKF origin" if est.origin is None else "no home was given"
        raise CompareError(f"origin alignment 'origin': {why}; use 'first' (or pass --home).")
    t = est.position.t + t_offset
    inside = np.flatnonzero((t >= truth.t[0]) & (t <= truth.t[-1]))
    if inside.size == 0:
        raise CompareError(_no_overlap(est, truth, t_offset))
    i = inside[0]
    at = np.array([np.interp(t[i], truth.t, truth.position[:, k]) for k in range(3)])
    return at - est.position.values[i], (f"EKF origin placed so the first estimate "
                                         f"(t = {t[i]:.2f} s) matches the truth")


def _no_overlap(est: Estimate, truth: Truth, t_offset: float) -> str:
    return (f"the estimate ({est.position.t[0] + t_offset:.1f} .. "
            f"{est.position.t[-1] + t_offset:.1f} s, manta time) and the truth "
            f"({truth.t[0]:.1f} .. {truth.t[-1]:.1f} s) do not overlap; pass the log and the "
            f"CSV of the same flight, or --time-offset S.")


def _at(truth_t: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t, truth_t, values[:, k]) for k in range(values.shape[1])],
                    axis=1)


def _inside(series: Series, truth: Truth, t_offset: float) -> tuple[np.ndarray, np.ndarray]:
    t = series.t + t_offset
    keep = (t >= truth.t[0]) & (t <= truth.t[-1])
    return t[keep], series.values[keep]


def _quat_at(truth: Truth, t: np.ndarray) -> np.ndarray:
    """The truth's attitude at t: the neighbours' normalised linear blend (sign-aligned)."""
    j = np.clip(np.searchsorted(truth.t, t) - 1, 0, truth.t.size - 2)
    f = ((t - truth.t[j]) / (truth.t[j + 1] - truth.t[j]))[:, None]
    qa, qb = truth.attitude[j], truth.attitude[j + 1]
    qb = qb * np.sign(np.sum(qa * qb, axis=1, keepdims=True) + 1e-300)
    q = qa * (1 - f) + qb * f
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def compare_estimate(est: Estimate, truth: Truth, *, home: Any = None,
                     time_offset: float | str = "auto", origin: str = "auto") -> Comparison:
    """Put the estimate beside the truth and measure the errors (estimate - truth)."""
    off = align_clock(est, truth, time_offset)
    origin_ned, how = place_origin(est, truth, off, home, origin)
    tp, p = _inside(est.position, truth, off)
    tv, v = _inside(est.velocity, truth, off)
    ta, q = _inside(est.attitude, truth, off)
    if tp.size == 0:
        raise CompareError(_no_overlap(est, truth, off))
    pe = p + origin_ned - _at(truth.t, truth.position, tp)
    ve = v - _at(truth.t, truth.velocity, tv)
    qt = _quat_at(truth, ta)
    ae = np.column_stack([angle_between(q, qt), wrap(quat_to_euler(q) - quat_to_euler(qt))])
    cmp = Comparison(est.source, truth.craft, off, how, tp, pe, tv, ve, ta, ae,
                     innovations=est.innovations)
    deg = np.degrees
    cmp.stats = {
        "position (m)": Stat.of(np.linalg.norm(pe, axis=1)),
        "  horizontal (m)": Stat.of(np.linalg.norm(pe[:, :2], axis=1)),
        "  vertical (m)": Stat.of(pe[:, 2]),
        "velocity (m/s)": Stat.of(np.linalg.norm(ve, axis=1)),
        "  horizontal (m/s)": Stat.of(np.linalg.norm(ve[:, :2], axis=1)),
        "  vertical (m/s)": Stat.of(ve[:, 2]),
        "attitude (deg)": Stat.of(deg(ae[:, 0])),
        "  roll (deg)": Stat.of(deg(ae[:, 1])),
        "  pitch (deg)": Stat.of(deg(ae[:, 2])),
        "  yaw (deg)": Stat.of(deg(ae[:, 3])),
    }
    return cmp
