"""LiftDrag: Gazebo's lift/drag panel (liftdrag_plugin.cpp, gz-sim's LiftDrag system) as a
part: lift, drag and pitching moment linear in the angle of attack up to a stall angle, their
post-stall slopes beyond it."""
from __future__ import annotations

import math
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

_EPS2 = 1e-18     # (m/s)^2: keeps 1/V finite in still air
_V_MIN2 = 1e-4    # (m/s)^2: the plugin applies nothing below 0.01 m/s


class LiftDrag(Part):
    """A lifting panel exactly as Gazebo's LiftDrag plugin computes it.

    Parameters (the plugin's, same names and defaults): `area` (m^2), `forward` and `upward`
    (perpendicular body-frame unit vectors: the chord's forward direction and the lift's at
    zero angle of attack), `a0` (rad, the zero-lift angle offset), `cla`, `cda`, `cma` (per
    rad, below `alpha_stall`), `cla_stall`, `cda_stall`, `cma_stall` (per rad, beyond it).

    Model (liftdrag_plugin.cpp). With `w` the air's velocity relative to the mount point,
    span s = forward x upward, the in-plane wind w_in = w - (w.s) s of speed V_in, and
    cos(sweep) = V_in / |w|: alpha = a0 + atan2(w.upward, -w.forward) (air from below
    positive; wrapped into [-pi/2, pi/2]),

        cl = cla alpha                                   |alpha| <= alpha_stall
           = +-(cla alpha_stall) + cla_stall (alpha -+ alpha_stall), clamped to keep its sign
        cd = |cda alpha| (beyond the stall |+-cda alpha_stall + cda_stall (alpha -+ ...)|)
        cm = like cl with cma, cma_stall

    each times cos(sweep); with q = rho V_in^2 / 2 the lift q area cl acts along s x (-w_in),
    the drag q area cd along w_in, the moment q area cm about s, at the mount point (the
    plugin's `cp`). As in the plugin, nothing acts while the air comes from behind
    (w.forward >= 0) or the wind is below 0.01 m/s.
    """

    area = Parameter(1.0, unit="m^2", description="panel area")
    forward = Parameter((1.0, 0.0, 0.0), description="chord forward, body frame")
    upward = Parameter((0.0, 0.0, 1.0), description="lift direction at zero alpha, body frame")
    a0 = Parameter(0.0, unit="rad", description="zero-lift angle of attack offset")
    cla = Parameter(1.0, unit="1/rad", description="lift slope")
    cda = Parameter(0.01, unit="1/rad", description="drag slope")
    cma = Parameter(0.0, unit="1/rad", description="pitching moment slope")
    alpha_stall = Parameter(0.5 * math.pi, unit="rad", description="stall angle")
    cla_stall = Parameter(0.0, unit="1/rad", description="lift slope after stall")
    cda_stall = Parameter(1.0, unit="1/rad", description="drag slope after stall")
    cma_stall = Parameter(0.0, unit="1/rad", description="moment slope after stall")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        problems = []
        if not float(self.area) > 0.0:
            problems.append(f"area must be > 0 m^2, got {self.area!r}")
        if not float(self.alpha_stall) > 0.0:
            problems.append(f"alpha_stall must be > 0 rad, got {self.alpha_stall!r}")
        axes = {}
        for what in ("forward", "upward"):
            try:
                axes[what] = unit_axis(getattr(self, what), who=self.who, what=what)
            except ValueError as e:
                problems.append(str(e).split(": ", 1)[1].rstrip("."))
        if len(axes) == 2 and abs(float(np.dot(axes["forward"], axes["upward"]))) > 1e-6:
            problems.append("forward and upward must be perpendicular")
        if problems:
            raise ValueError(f"{self.who}: " + "; ".join(problems) + ".")
        self.forward, self.upward = axes["forward"], axes["upward"]
        for what in ("a0", "cla", "cda", "cma", "cla_stall", "cda_stall", "cma_stall",
                     "alpha_stall", "area"):
            setattr(self, what, float(getattr(self, what)))

    def coefficients(self, alpha: Any) -> tuple[Any, Any, Any]:
        """(cl, cd, cm) at angle of attack `alpha` (rad, a0 included; no sweep): numbers."""
        a = float(alpha)
        return (self._piece(a, self.cla, self.cla_stall, clamp=True),
                abs(self._piece(a, self.cda, self.cda_stall, clamp=False)),
                self._piece(a, self.cma, self.cma_stall, clamp=True))

    def _piece(self, a: Any, slope: float, stall_slope: float, *, clamp: bool) -> Any:
        s = self.alpha_stall
        if a > s:
            v = slope * s + stall_slope * (a - s)
            return max(0.0, v) if clamp else v
        if a < -s:
            v = -slope * s + stall_slope * (a + s)
            return min(0.0, v) if clamp else v
        return slope * a

    def _piece_sx(self, a: Any, slope: float, stall_slope: float, *, clamp: bool) -> Any:
        s = self.alpha_stall
        hi = slope * s + stall_slope * (a - s)
        lo = -slope * s + stall_slope * (a + s)
        if clamp:
            hi, lo = ca.fmax(0.0, hi), ca.fmin(0.0, lo)
        return ca.if_else(a > s, hi, ca.if_else(a < -s, lo, slope * a))

    def update(self, ctx: Any) -> Wrench:
        p = ctx.part_position
        rho = Scalar.coerce(ctx.field(DensityField).at(p)).sx
        w = ctx.to_craft(ctx.field(FlowField).at(p) - ctx.part_velocity)
        f = Vec3[CraftFrame].constant(self.forward)
        u = Vec3[CraftFrame].constant(self.upward)
        s = Vec3[CraftFrame].constant(tuple(np.cross(self.forward, self.upward)))
        wf, wu, ws = w.dot(f).sx, w.dot(u).sx, w.dot(s).sx
        vin2 = wf * wf + wu * wu
        vin = ca.sqrt(vin2 + _EPS2)
        cos_sweep = vin / ca.sqrt(vin2 + ws * ws + _EPS2)
        alpha = self.a0 + ca.atan2(wu, -wf)
        alpha = ca.if_else(alpha > math.pi / 2, alpha - math.pi,
                           ca.if_else(alpha < -math.pi / 2, alpha + math.pi, alpha))
        cl = self._piece_sx(alpha, self.cla, self.cla_stall, clamp=True) * cos_sweep
        cd = ca.fabs(self._piece_sx(alpha, self.cda, self.cda_stall, clamp=False) * cos_sweep)
        cm = self._piece_sx(alpha, self.cma, self.cma_stall, clamp=True) * cos_sweep
        on = ca.if_else(ca.logic_and(wf < 0, vin2 + ws * ws > _V_MIN2), 1.0, 0.0)
        qa = 0.5 * rho * self.area * on
        # lift along s x (-w_in) / V_in and drag along w_in / V_in, each q area c: q / V_in
        # = rho V_in / 2, so the forces stay smooth as V_in -> 0
        w_in = f * wf + u * wu
        lift = w_in.cross(s) * (qa * cl * vin2 / vin)
        drag = w_in * (qa * cd * vin2 / vin)
        torque = s * (qa * cm * vin2)
        return Wrench(lift + drag, torque)
