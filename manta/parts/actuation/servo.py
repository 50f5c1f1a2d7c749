"""Servo: a RevoluteJoint driven to a commanded deflection by a real servo's position loop."""
from __future__ import annotations

import math
from typing import Any

import casadi as ca

from ...ir.values import Scalar
from .._declarations import Input, Parameter, State
from .._util import positive
from ..articulation.joint import JointUpdate, RevoluteJoint


class Servo(RevoluteJoint):
    """A control-surface servo: a saturating RevoluteJoint whose `torque_cmd` comes from a
    position loop on a commanded deflection, with a real servo's bandwidth and rate limit.

    Input `deflection_cmd` (rad, about `axis`; clamped to +-`max_deflection`, the servo's
    travel). The servo's electronics turn it into a reference angle, the State `reference`,
    advanced once a tick by a first-order response of bandwidth `bandwidth` (Hz, -3 dB: time
    constant tau = 1 / (2 pi bandwidth)) whose speed is limited to `rate_limit` (rad/s, a hobby
    servo's "0.1 s / 60 deg" is 10.5 rad/s):

        r' = r + clamp((c - r) (1 - exp(-dt / tau)), -rate_limit dt, +rate_limit dt)

    so a small step settles as c (1 - exp(-t / tau)) and a large one ramps at rate_limit first.
    The motor then drives the joint to it: the joint's torque command is

        torque = torque_cmd + stiffness (r - angle)       (clamped to +-stall_torque)

    minus the joint's viscous `damping * rate` (the loop's damping). Pick stiffness and damping
    for the surface's inertia J about the hinge: sqrt(stiffness / J) well above 2 pi bandwidth
    and, for the explicit tick, below about 1 / dt; the tracking error of a ramp at rate_limit is
    then damping * rate_limit / stiffness. `torque_cmd` (default 0) adds a feed-forward torque.
    `mode` defaults to "saturating" ("passive": an unpowered servo, the surface floats).
    """

    mode = Parameter("saturating", description="'saturating' (powered) or 'passive'")
    deflection_cmd = Input(0.0, unit="rad", description="commanded deflection about the axis")
    max_deflection = Parameter(math.radians(30.0), unit="rad", description="servo travel, +-")
    bandwidth = Parameter(8.0, unit="Hz", description="servo response bandwidth (-3 dB)")
    rate_limit = Parameter(math.radians(60.0) / 0.1, unit="rad/s",
                           description="servo slew-rate limit")
    stiffness = Parameter(5.0, unit="N m/rad", description="position loop gain")
    reference = State(0.0, unit="rad", description="the servo's rate-limited reference angle")

    def __init__(self, name: str, **overrides: Any) -> None:
        overrides.setdefault("mode", "saturating")
        super().__init__(name, **overrides)
        problems = []
        for what in ("max_deflection", "bandwidth", "rate_limit", "stiffness"):
            try:
                setattr(self, what, positive(getattr(self, what), who=self.who, what=what,
                                             allow_zero=False))
            except ValueError as e:
                problems.append(str(e))
        if problems:
            raise ValueError("; ".join(problems) + ". Pass a positive number.")

    @property
    def time_constant(self) -> float:
        """tau = 1 / (2 pi bandwidth), s."""
        return 1.0 / (2.0 * math.pi * self.bandwidth)

    def applied_effort(self) -> Scalar:
        if self.mode != "saturating":
            return Scalar(0.0)
        loop = Scalar.coerce(self.torque_cmd).sx + self.stiffness * (
            Scalar.coerce(self.reference).sx - Scalar.coerce(self.angle).sx)
        lim = Scalar.coerce(self.stall_torque).sx
        return Scalar(ca.fmax(-lim, ca.fmin(lim, loop)))

    def update(self, ctx: Any) -> JointUpdate:
        upd = super().update(ctx)
        upd.new_state["reference"] = Scalar(self.next_reference(
            Scalar.coerce(self.reference).sx, Scalar.coerce(self.deflection_cmd).sx, ctx.dt))
        return upd

    def next_reference(self, r: Any, command: Any, dt: float) -> Any:
        """The reference one tick of `dt` s after `r` under `command` (casadi or numbers)."""
        travel = self.max_deflection
        c = ca.fmax(-travel, ca.fmin(travel, command))
        step = (c - r) * (1.0 - math.exp(-dt / self.time_constant))
        slew = self.rate_limit * dt
        return r + ca.fmax(-slew, ca.fmin(slew, step))
