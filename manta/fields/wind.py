"""Wind beyond a mean: 1-cosine gusts and Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797).

Both are parts of the `FlowField` (manta.fields.environment), which every aerodynamic part and
the airspeed sensor sample. This module holds their definitions and their arithmetic, written
on casadi nodes (numbers work too), so the field and the per-craft filter part
(`manta.parts.environment.WindState`) share one formula.

Gust (1-cosine, in time):

    v(t) = amplitude / 2 * (1 - cos(2 pi (t - start) / duration))   for start <= t <= start + duration
    v(t) = 0                                                        otherwise

MIL-F-8785C writes it in distance, v = v_m/2 (1 - cos(pi x / d_m)) for 0 <= x <= 2 d_m: at
airspeed V that is duration = 2 d_m / V.

Dryden turbulence. The forming filters (longitudinal u, lateral v, vertical w), T = L / V with V
the craft's airspeed (floored at `min_airspeed`):

    H_u(s) = sigma_u sqrt(2 T) / (1 + T s)
    H_v(s) = sigma_v sqrt(T) (1 + sqrt(3) T s) / (1 + T s)^2        (w alike with L_w, sigma_w)

for unit-intensity white noise, that is the spectra of MIL-F-8785C (Phi_u = sigma_u^2 2 L_u /
pi / (1 + (L_u Omega)^2), Phi_v = sigma_v^2 L_v / pi (1 + 3 (L_v Omega)^2) / (1 + (L_v
Omega)^2)^2), whose correlations are

    R_u(tau) = sigma_u^2 exp(-tau / T_u),   R_v(tau) = sigma_v^2 (1 - tau / (2 T_v)) exp(-tau / T_v)

(integral time scales T_u and T_v / 2). MIL-HDBK-1797 writes the lateral and vertical spectra
with 2 L_v, 2 L_w and halves those lengths: the same spectra. Each axis is two states
x1 = sqrt(2T)/(1+Ts) eta and x2 = x1/(1+Ts), both of stationary covariance
P = [[1, 1/2], [1/2, 1/2]] whatever T is, advanced exactly over a tick (transition Phi =
e^(-r) [[1, 0], [r, 1]], r = dt / T, and the noise covariance Q = P - Phi P Phi^T, drawn by its
Cholesky factor from two unit normals of manta's counter-based noise), so the variance is exact
at any tick and stays exact when V or the altitude change. The outputs are u = sigma_u x1 and
v = sigma_v (sqrt(3) x1 + (1 - sqrt(3)) x2) / sqrt(2).

Intensities and scale lengths (h the altitude above the ground plane z = 0, in feet, floored at
10 ft as common implementations do):
- below 1000 ft: L_u = L_v = h / (0.177 + 0.000823 h)^1.2, L_w = h; sigma_w = 0.1 W20,
  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 (W20: the wind at 20 ft; light,
  moderate and severe are 15, 30 and 45 kt);
- above 2000 ft: L_u = L_v = L_w = 1750 ft, and sigma_u = sigma_v = sigma_w read from
  MIL-F-8785C Figure 7 (MIL-HDBK-1797 Figure 266) at a probability of exceedance (light 1e-2,
  moderate 1e-3, severe 1e-5), linear in altitude between its points;
- between: each of sigma and L linear in h from its 1000 ft value to its 2000 ft value.
The components are taken in the turbulence axes: u along `heading` (a horizontal unit vector,
world ENU; default the mean wind's horizontal direction, or east in calm air), w up, v = w x u.
The angular components (p, q, r) of the specification are not modelled.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..ir.module import finite_vec3

FT = 0.3048                 # m per ft
KT = 1852.0 / 3600.0        # m/s per knot
SQRT3 = math.sqrt(3.0)

#: W20 (kt) and the high-altitude probability of exceedance of each severity.
SEVERITY = {"light": (15.0, 1e-2), "moderate": (30.0, 1e-3), "severe": (45.0, 1e-5)}

#: MIL-F-8785C Figure 7: RMS intensity (ft/s) against altitude (ft), per probability of
#: exceedance.
HIGH_ALTITUDE_FT = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0,
                    55000.0, 65000.0, 75000.0, 80000.0)
HIGH_ALTITUDE_SIGMA_FT_S = {
    2e-1: (3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    1e-1: (4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    1e-2: (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    1e-3: (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    1e-4: (11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1),
    1e-5: (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
    1e-6: (18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2),
}
HIGH_ALTITUDE_LENGTH_FT = 1750.0
LOW_ALTITUDE_TOP_FT, HIGH_ALTITUDE_BOTTOM_FT, MIN_ALTITUDE_FT = 1000.0, 2000.0, 10.0


def _finite(v: Any, who: str, what: str, *, positive: bool = False, minimum: float | None = None
            ) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        x = float("nan")
    if not math.isfinite(x) or (positive and x <= 0) or (minimum is not None and x < minimum):
        need = "> 0" if positive else (f">= {minimum}" if minimum is not None else "finite")
        raise ValueError(f"{who}: {what} must be a finite number {need}, got {v!r}.")
    return x


@dataclass(frozen=True)
class Gust:
    """A 1-cosine gust: from `start` (s, sim time) over `duration` (s) to a peak `amplitude`
    (m/s, world ENU) at its middle."""

    start: float
    duration: float
    amplitude: tuple[float, float, float]

    def __init__(self, *, start: float, duration: float, amplitude: Any) -> None:
        object.__setattr__(self, "start", _finite(start, "Gust", "start (s)"))
        object.__setattr__(self, "duration", _finite(duration, "Gust", "duration (s)",
                                                     positive=True))
        object.__setattr__(self, "amplitude", finite_vec3(amplitude, who="Gust",
                                                          what="amplitude", frame="world ENU"))


def one_minus_cosine(t: Any, start: Any, duration: Any) -> Any:
    """The gust's shape (0 .. 1 .. 0) at time t: (1 - cos(2 pi (t - start)/duration)) / 2
    inside [start, start + duration], 0 outside. A zero duration (a live gust not set) is 0."""
    start, duration = (ca.DM(x) if isinstance(x, (int, float)) else x for x in (start, duration))
    safe = ca.fmax(duration, 1e-9)
    phase = (t - start) / safe
    inside = ca.logic_and(ca.logic_and(phase >= 0, phase <= 1), duration > 0)
    return ca.if_else(inside, 0.5 * (1 - ca.cos(2 * math.pi * phase)), 0.0)


class Dryden:
    """Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797), see the module docstring.

    One of: `severity` ("light", "moderate", "severe"); or `w20` (m/s, the wind at 20 ft, for
    the low-altitude intensities) and `probability` (of exceedance, a row of Figure 7: 0.2,
    0.1, 1e-2 ... 1e-6, for the high-altitude ones); or fixed `sigma` (m/s) and `length` (m),
    each three numbers (u, v, w), whatever the altitude. `min_airspeed` (m/s, > 0) floors the
    V of the filters (a hovering craft); `heading` is the u axis (see the module docstring).
    """

    def __init__(self, *, severity: str | None = None, w20: float | None = None,
                 probability: float | None = None, sigma: Any = None, length: Any = None,
                 min_airspeed: float = 1.0, heading: Any = None) -> None:
        who = "Dryden"
        fixed = sigma is not None or length is not None
        if severity is not None:
            if severity not in SEVERITY:
                raise ValueError(f"{who}: severity {severity!r} is not one of "
                                 f"{sorted(SEVERITY)}; or give w20= and probability=, or "
                                 f"sigma= and length=.")
            if w20 is not None or probability is not None or fixed:
                raise ValueError(f"{who}: severity={severity!r} sets w20 and probability; give "
                                 f"either severity, or w20/probability, or sigma/length.")
            w20_kt, probability = SEVERITY[severity]
            w20 = w20_kt * KT
        if fixed:
            if sigma is None or length is None or w20 is not None or probability is not None:
                raise ValueError(f"{who}: fixed intensities need both sigma=(su, sv, sw) m/s and "
                                 f"length=(Lu, Lv, Lw) m, and neither w20 nor probability.")
            self.sigma: tuple[float, float, float] | None = tuple(  # type: ignore[assignment]
                _finite(s, who, "sigma", minimum=0.0) for s in _three(sigma, who, "sigma"))
            self.length: tuple[float, float, float] | None = tuple(  # type: ignore[assignment]
                _finite(s, who, "length", positive=True) for s in _three(length, who, "length"))
            self.w20, self.probability = None, None
        else:
            if w20 is None or probability is None:
                raise ValueError(f"{who}: give severity= ('light', 'moderate', 'severe'), or "
                                 f"w20= (m/s) and probability= (one of "
                                 f"{sorted(HIGH_ALTITUDE_SIGMA_FT_S)}), or sigma= and length=.")
            if float(probability) not in HIGH_ALTITUDE_SIGMA_FT_S:
                raise ValueError(f"{who}: probability={probability!r} is not a row of "
                                 f"MIL-F-8785C Figure 7; one of "
                                 f"{sorted(HIGH_ALTITUDE_SIGMA_FT_S)}.")
            self.w20 = _finite(w20, who, "w20 (m/s)", minimum=0.0)
            self.probability = float(probability)
            self.sigma, self.length = None, None
        self.severity = severity
        self.min_airspeed = _finite(min_airspeed, who, "min_airspeed (m/s)", positive=True)
        self.heading = None if heading is None else _horizontal(heading, who)

    def __repr__(self) -> str:
        if self.sigma is not None:
            return f"Dryden(sigma={self.sigma}, length={self.length})"
        if self.severity is not None:
            return f"Dryden(severity={self.severity!r})"
        return f"Dryden(w20={self.w20}, probability={self.probability})"

    def axes(self, mean: Any) -> np.ndarray:
        """Rows u, v, w of the turbulence axes (world ENU), from `heading` or the mean wind."""
        e_u = self.heading
        if e_u is None:
            m = np.array([float(mean[0]), float(mean[1]), 0.0])
            n = np.linalg.norm(m)
            e_u = m / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
        e_w = np.array([0.0, 0.0, 1.0])
        return np.array([e_u, np.cross(e_w, e_u), e_w])

    def intensities(self, altitude: Any) -> tuple[list[Any], list[Any]]:
        """([sigma_u, sigma_v, sigma_w] m/s, [L_u, L_v, L_w] m) at `altitude` (m above z = 0;
        a casadi node or a number)."""
        if self.sigma is not None and self.length is not None:
            return list(self.sigma), list(self.length)
        assert self.w20 is not None and self.probability is not None
        h = ca.fmax(altitude / FT, MIN_ALTITUDE_FT)
        s_lo, l_lo = _low_altitude(h, self.w20 / FT)
        s_lo1, l_lo1 = _low_altitude(LOW_ALTITUDE_TOP_FT, self.w20 / FT)
        s_hi = _table(h, self.probability)
        s_hi2 = _table(HIGH_ALTITUDE_BOTTOM_FT, self.probability)
        f = (h - LOW_ALTITUDE_TOP_FT) / (HIGH_ALTITUDE_BOTTOM_FT - LOW_ALTITUDE_TOP_FT)
        sig, lng = [], []
        for k in range(3):
            mid_s = s_lo1[k] + (s_hi2 - s_lo1[k]) * f
            mid_l = l_lo1[k] + (HIGH_ALTITUDE_LENGTH_FT - l_lo1[k]) * f
            sig.append(FT * ca.if_else(h <= LOW_ALTITUDE_TOP_FT, s_lo[k], ca.if_else(
                h >= HIGH_ALTITUDE_BOTTOM_FT, s_hi, mid_s)))
            lng.append(FT * ca.if_else(h <= LOW_ALTITUDE_TOP_FT, l_lo[k], ca.if_else(
                h >= HIGH_ALTITUDE_BOTTOM_FT, HIGH_ALTITUDE_LENGTH_FT, mid_l)))
        return sig, lng


def _three(v: Any, who: str, what: str) -> tuple:
    try:
        t = tuple(v)
    except TypeError:
        t = ()
    if len(t) != 3:
        raise ValueError(f"{who}: {what} takes three numbers (u, v, w), got {v!r}.")
    return t


def _horizontal(v: Any, who: str) -> np.ndarray:
    h = np.array(finite_vec3(v, who=who, what="heading", frame="world ENU"))
    h[2] = 0.0
    n = np.linalg.norm(h)
    if n < 1e-9:
        raise ValueError(f"{who}: heading {v!r} has no horizontal direction; give a horizontal "
                         f"vector such as (1, 0, 0) (east).")
    return h / n


def _low_altitude(h_ft: Any, w20_ft_s: float) -> tuple[list[Any], list[Any]]:
    """MIL-F-8785C's low-altitude model in feet: ([su, sv, sw] ft/s, [Lu, Lv, Lw] ft)."""
    d = 0.177 + 0.000823 * h_ft
    sw = 0.1 * w20_ft_s
    su = sw / d ** 0.4
    lu = h_ft / d ** 1.2
    return [su, su, sw], [lu, lu, h_ft]


def _table(h_ft: Any, probability: float) -> Any:
    """Figure 7's intensity (ft/s) at h (ft), linear between its points, held beyond them."""
    xs, ys = HIGH_ALTITUDE_FT, HIGH_ALTITUDE_SIGMA_FT_S[probability]
    out: Any = ys[-1]
    for i in range(len(xs) - 2, -1, -1):
        seg = ys[i] + (ys[i + 1] - ys[i]) * (h_ft - xs[i]) / (xs[i + 1] - xs[i])
        out = ca.if_else(h_ft < xs[i + 1], seg, out)
    return ca.if_else(h_ft <= xs[0], ys[0], out)


def filter_step(x1: Any, x2: Any, n1: Any, n2: Any, r: Any) -> tuple[Any, Any]:
    """One exact tick of an axis's two filter states (stationary covariance [[1, 1/2],
    [1/2, 1/2]]) for r = dt / T, driven by two unit normals n1, n2."""
    a = ca.exp(-r)
    a2 = a * a
    q11 = -ca.expm1(-2 * r)
    q12 = 0.5 * q11 - r * a2
    q22 = 0.5 * q11 - a2 * (r * r + r)
    l11 = ca.sqrt(ca.fmax(q11, 1e-300))
    l21 = q12 / l11
    l22 = ca.sqrt(ca.fmax(q22 - l21 * l21, 0.0))
    return a * x1 + l11 * n1, a * (r * x1 + x2) + l21 * n1 + l22 * n2


def filter_output(x1: Any, x2: Any, axis: int) -> Any:
    """The unit-variance output of axis 0 (u: first order) or 1, 2 (v, w: the Dryden
    transverse form) from its two filter states."""
    if axis == 0:
        return x1
    return (SQRT3 * x1 + (1 - SQRT3) * x2) / math.sqrt(2.0)


__all__ = ["Gust", "Dryden", "one_minus_cosine", "filter_step", "filter_output", "SEVERITY",
           "HIGH_ALTITUDE_FT", "HIGH_ALTITUDE_SIGMA_FT_S", "FT", "KT"]
