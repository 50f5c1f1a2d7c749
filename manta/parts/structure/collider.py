"""Collider: a point contact element pressing against the world's CollisionField."""
from __future__ import annotations

from typing import Any

import casadi as ca

from ...fields import CollisionField
from ...ir.values import Scalar
from ...ir.wrench import Wrench
from .._declarations import Parameter
from .._util import positive
from ..base import Part


_ROLLING_SMOOTHING = 0.05      # m/s: below it the rolling resistance fades in, as viscous


def softplus(x: Any) -> Any:
    """log(1 + e^x), evaluated without overflow for large |x| (smooth everywhere)."""
    return ca.fmax(x, 0) + ca.log1p(ca.exp(-ca.fabs(x)))


def sigmoid(x: Any) -> Any:
    """1 / (1 + e^-x): the derivative of softplus, a smooth 0 -> 1 step."""
    return 0.5 * (1 + ca.tanh(0.5 * x))


class Collider(Part):
    """Point contact element backed by the registered CollisionField.

    Parameters: `stiffness` (N/m, default 5e3), `damping` (N s/m, default 50), `friction`
    (N s/m, default 0), `rolling_resistance` (the dimensionless coefficient C_rr of a wheel,
    default 0: none). For each surface of the CollisionField, with signed distance d and
    outward normal n at the mount point, smoothing length s (the field's `smoothing`) and the
    mount point's velocity v (the surfaces are static):

        delta = s softplus(-d / s)                  smoothed penetration (~max(-d, 0))
        gate  = sigmoid(-d / s)                     ~1 in contact, ~0 out of it
        N     = stiffness delta - damping gate (v.n)
        F_n   = N sigmoid(N / N_s),  N_s = stiffness s / 10     (~max(N, 0): pushes, never pulls)
        v_t   = v - (v.n) n                                          (the sliding velocity)
        F     = F_n n - friction gate v_t - C_rr F_n v_t / sqrt(|v_t|^2 + v_s^2)

    The spring and the normal damper act along the outward normal; the damper and the viscous
    tangential friction act only while in contact (the gate), a smooth, EKF-friendly stand-in
    for Coulomb friction that grips a resting contact against sliding. The rolling resistance is
    a wheel's: C_rr times the load against the rolling direction, the same at any speed (a
    Coulomb force, smoothed below v_s = 0.05 m/s so that a wheel at rest stays at rest), so a
    craft rolling on it alone decelerates at C_rr g and stops within v^2 / (2 C_rr g). The
    normal force is
    smoothly kept non-negative, so a fast separation does not stick. The force acts at the
    mount point (so a collider under a ball makes it roll). Without a CollisionField nothing
    collides. At rest under a load W >> N_s the penetration solves
    `stiffness s softplus(delta / s) = W`.
    """

    stiffness = Parameter(5e3, manifold="R1", unit="N/m", description="contact stiffness")
    damping = Parameter(50.0, manifold="R1", unit="N s/m", description="normal damping")
    friction = Parameter(0.0, manifold="R1", unit="N s/m", description="viscous friction")
    rolling_resistance = Parameter(0.0, unit="1", description="rolling resistance C_rr")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        problems = []
        for k in ("stiffness", "damping", "friction"):
            try:
                setattr(self, k, positive(getattr(self, k), who=self.who, what=k))
            except ValueError:
                problems.append(f"{k} must be a finite number >= 0, got {getattr(self, k)!r}")
        try:
            self.rolling_resistance = positive(self.rolling_resistance, who=self.who,
                                               what="rolling_resistance")
        except ValueError:
            problems.append("rolling_resistance must be a finite number >= 0 (a wheel's C_rr, "
                            f"e.g. 0.03), got {self.rolling_resistance!r}")
        if problems:
            raise ValueError(f"{self.who}: " + "; ".join(problems) + ".")

    def update(self, ctx: Any) -> Wrench:
        field = ctx.field(CollisionField)
        p, v = ctx.part_position, ctx.part_velocity
        k, c, mu = (Scalar.coerce(getattr(self, a)).sx for a in ("stiffness", "damping",
                                                                  "friction"))
        s = field.smoothing
        total = type(v).zero()
        for d, n in field.at(p):
            x = -d.sx / s
            delta, gate = s * softplus(x), sigmoid(x)
            vn = v.dot(n).sx
            v_t = v - n * vn
            # Push-only clamp, smooth: N sigmoid(N / N_s) is ~N when pushing, ~0 when the damper
            # would pull (the largest pull left is 0.28 N_s), and exactly 0 at N = 0.
            N = k * delta - c * gate * vn
            push = N * sigmoid(N / (0.1 * k * s + 1e-12))
            total = total + n * push - v_t * (mu * gate)
            if self.rolling_resistance > 0:     # (none: the tick stays as it was)
                rolling = self.rolling_resistance * push / ca.sqrt(v_t.dot(v_t).sx
                                                                  + _ROLLING_SMOOTHING ** 2)
                total = total - v_t * rolling
        return Wrench(ctx.to_craft(total))
