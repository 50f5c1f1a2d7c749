"""An autopilot's own estimate, as the log readers hand it over (one shape for PX4 and
ArduPilot)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Series:
    """Samples against time: t (s, the autopilot's clock), values (n, k)."""

    t: np.ndarray
    values: np.ndarray


@dataclass
class Estimate:
    """What the estimator believed, NED about its EKF origin.

    `position`, `velocity` (m, m/s; NED) and `attitude` (quaternion w, x, y, z, FRD -> NED)
    are Series; `origin` is the EKF origin (lat deg, lon deg, alt m AMSL) where the log has
    it; `innovations` are the EKF's innovation channels by name (each a Series of one
    column), for the table beside the errors.
    """

    source: str
    position: Series
    velocity: Series
    attitude: Series
    origin: tuple[float, float, float] | None = None
    innovations: dict[str, Series] = field(default_factory=dict)
