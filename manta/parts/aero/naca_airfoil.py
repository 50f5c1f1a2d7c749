"""Naca00xx: a symmetric airfoil panel with a closed-form lift and drag curve."""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ...fields import DensityField, FlowField
from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Parameter
from .._util import unit_axis
from ..base import Part

_EPS2 = 1e-18  # (m/s)^2: keeps 1/|w| finite in still air (every force term is O(|w|^2))


class Naca00xx(Part):
    """Symmetric airfoil (NACA 00xx family), one strip-theory panel.

    Parameters: `area` (m^2, > 0), planform area; `chord_axis` (default (1, 0, 0)) and
    `normal_axis` (default (0, 0, 1)), perpendicular body-frame unit vectors (normalised here;
    zero or non-perpendicular axes are refused); `CL_max` (peak lift coefficient, reached at
    alpha = 45 deg; ~1.0-1.3 for a NACA 0012); `CD_0` (>= 0, zero-lift drag, 0.005-0.015
    for a clean airfoil); `induced_k` (>= 0, lift-dependent drag).

    Model. The relative wind `w = flow - v` (v: the mount point's velocity, flow: the
    FlowField), in the part frame, is split along the chord c and the normal n:
    `w_c = w.c`, `w_n = w.n`; the spanwise part produces no force. With `V^2 = w_c^2 + w_n^2`
    the angle of attack is `alpha = atan2(w_n, w_c)` (wind from below, w_n > 0, is positive)
    and, with `q = rho V^2 / 2` (rho from the DensityField):

        CL = CL_max sin(2 alpha),           lift  = q area CL  along l = (-sin a c + cos a n)
        CD = CD_0 + induced_k sin^2(alpha), drag  = q area CD  along w / V

    so lift is perpendicular to the in-plane wind (along +n at small positive alpha) and drag
    is along it. The model is symmetric: flipping the chord or the normal changes nothing.
    The force acts at the mount point (the aerodynamic centre; no pitching moment).
    """

    area = Parameter(0.1, unit="m^2", description="planform area")
    chord_axis = Parameter((1.0, 0.0, 0.0), description="chord direction, body frame")
    normal_axis = Parameter((0.0, 0.0, 1.0), description="lifting normal, body frame")
    CL_max = Parameter(1.2, description="peak lift coefficient (at 45 deg)")
    CD_0 = Parameter(0.01, description="zero-lift drag coefficient")
    induced_k = Parameter(0.1, description="lift-dependent drag coefficient")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        problems = []
        values = {}
        for k in ("area", "CL_max", "CD_0", "induced_k"):
            try:
                values[k] = float(getattr(self, k))
            except (TypeError, ValueError):
                values[k] = float("nan")
                problems.append(f"{k} must be a number, got {getattr(self, k)!r}")
        if not values["area"] > 0.0:
            problems.append(f"area must be > 0, got {self.area!r}")
        if values["CD_0"] < 0.0 or values["induced_k"] < 0.0:
            problems.append(f"CD_0 and induced_k must be >= 0, got CD_0={self.CD_0!r}, "
                            f"induced_k={self.induced_k!r}")
        axes = {}
        for k in ("chord_axis", "normal_axis"):
            try:
                axes[k] = unit_axis(getattr(self, k), who=self.who, what=k)
            except ValueError as e:
                problems.append(str(e).split(": ", 1)[1].rstrip("."))
        if len(axes) == 2:
            dot = sum(c * n for c, n in zip(axes["chord_axis"], axes["normal_axis"]))
            if abs(dot) > 1e-6:
                problems.append(f"chord_axis and normal_axis must be perpendicular (unit-vector "
                                f"dot product is {dot:.3e})")
        if problems:
            raise ValueError(f"{self.who}: " + "; ".join(problems) + ".")
        for k, v in values.items():
            setattr(self, k, v)
        self.chord_axis, self.normal_axis = axes["chord_axis"], axes["normal_axis"]

    def coefficients(self, alpha: Any) -> tuple[Any, Any]:
        """(CL, CD) at angle of attack `alpha` (rad; numbers or arrays)."""
        a = np.asarray(alpha, dtype=float)
        return (self.CL_max * np.sin(2 * a), self.CD_0 + self.induced_k * np.sin(a) ** 2)

    def update(self, ctx: Any) -> Wrench:
        p = ctx.part_position
        rho = Scalar.coerce(ctx.field(DensityField).at(p)).sx
        w = ctx.to_craft(ctx.field(FlowField).at(p) - ctx.part_velocity)
        c = Vec3[CraftFrame].constant(self.chord_axis)
        n = Vec3[CraftFrame].constant(self.normal_axis)
        wc, wn = w.dot(c).sx, w.dot(n).sx
        V2 = wc * wc + wn * wn + _EPS2
        V = ca.sqrt(V2)
        # q CL = (rho V^2 / 2) CL_max 2 (wc wn / V^2), times the unit lift direction (-wn c +
        # wc n) / V; q CD = (rho / 2) (CD_0 V^2 + k wn^2), times the unit wind (wc c + wn n) / V.
        lift = (n * wc - c * wn) * (rho * self.area * self.CL_max * wc * wn / V)
        drag = (c * wc + n * wn) * (0.5 * rho * self.area * (self.CD_0 * V2
                                                             + self.induced_k * wn * wn) / V)
        return Wrench(lift + drag)
