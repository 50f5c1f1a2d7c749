"""Thruster: force and reaction torque polynomial (linear + quadratic) in its throttle, with an
optional first-order motor lag (separate spin-up and spin-down time constants)."""
from __future__ import annotations

import math
from typing import Any

import casadi as ca

from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Input, Parameter, PartUpdate, State, WhiteNoise
from .._util import positive, vec3_param
from ..base import Part


class Thruster(Part):
    """Polynomial-in-throttle thruster, coefficients as 3-vectors in the thruster's own frame:

        F   = force * s + force_quadratic * s^2 + force_noise           (N)
        tau = torque * s + torque_quadratic * s^2 + torque_noise        (N m, about the mount)

    On the craft root that frame is CraftFrame: `Thruster("t", force=(0, 0, 1))` pushes +z.
    `throttle` (u) is the input. `force_noise`/`torque_noise` are per-tick white process noise
    (sigma 0 = a clean actuator); the EKF builds Q from them.

    Motor lag. With `spin_up_time` and `spin_down_time` both 0 (the default) s = u: the thrust
    follows the command at once. Otherwise s is the State `spin` (the rotor's speed as a fraction
    of full, the fraction a command u settles to), a first-order lag toward u with time constant
    `spin_up_time` while the rotor speeds up (u > s) and `spin_down_time` while it slows down,
    as PX4's Gazebo motor model (`timeConstantUp` / `timeConstantDown`, 0.0125 s / 0.025 s for
    its Iris). It advances once a tick, exactly for a command held over the tick:

        s' = u + (s - u) exp(-dt / tau),    tau = spin_up_time if u > s else spin_down_time

    so a step from rest reads s = 1 - exp(-k dt / tau) after k ticks (0 stays instantaneous in
    that direction).
    """

    force = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N",
                      description="force per unit throttle")
    torque = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N m",
                       description="torque per unit throttle")
    force_quadratic = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N",
                                description="force per unit throttle squared")
    torque_quadratic = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N m",
                                 description="torque per unit throttle squared")
    spin_up_time = Parameter(0.0, unit="s", description="motor lag time constant, speeding up")
    spin_down_time = Parameter(0.0, unit="s",
                               description="motor lag time constant, slowing down")
    throttle = Input(0.0, unit="1", description="throttle command")
    spin = State(0.0, unit="1", description="rotor speed as a fraction of full (motor lag)")
    force_noise = WhiteNoise("R3", unit="N", description="white force noise (process)")
    torque_noise = WhiteNoise("R3", unit="N m", description="white torque noise (process)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        for k in ("force", "torque", "force_quadratic", "torque_quadratic"):
            setattr(self, k, vec3_param(getattr(self, k), who=self.who, what=k))
        self.set_motor_lag(spin_up_time=self.spin_up_time, spin_down_time=self.spin_down_time)

    def set_motor_lag(self, *, spin_up_time: float, spin_down_time: float) -> "Thruster":
        """Set the motor lag's time constants (s, >= 0; both 0: none) before the world is
        compiled, e.g. on the thrusters of a craft an example builds; returns the thruster."""
        up = positive(spin_up_time, who=self.who, what="spin_up_time")
        down = positive(spin_down_time, who=self.who, what="spin_down_time")
        self.spin_up_time, self.spin_down_time = up, down
        return self

    @property
    def lagged(self) -> bool:
        """Whether the motor lag is on (the State `spin` exists)."""
        return self.spin_up_time > 0.0 or self.spin_down_time > 0.0

    def state_declarations(self) -> dict[str, State]:
        decls = super().state_declarations()
        if not self.lagged:
            decls.pop("spin", None)     # no lag, no state: the tick is what it always was
        return decls

    def update(self, ctx: Any) -> Any:
        u = Scalar.coerce(self.throttle)
        s = Scalar.coerce(self.spin) if self.lagged else u
        V = Vec3[CraftFrame]  # type: ignore[type-arg]  # the metaclass's frame-tagged class
        s2 = s * s
        f = V.coerce(self.force) * s + V.coerce(self.force_quadratic) * s2 + self.force_noise
        t = V.coerce(self.torque) * s + V.coerce(self.torque_quadratic) * s2 + self.torque_noise
        if not self.lagged:
            return Wrench(f, t)
        keep_up, keep_down = (_kept(tau, ctx.dt) for tau in (self.spin_up_time,
                                                             self.spin_down_time))
        keep = ca.if_else(u.sx > s.sx, keep_up, keep_down)
        return PartUpdate(Wrench(f, t), new_state={"spin": Scalar(u.sx + (s.sx - u.sx) * keep)})


def _kept(tau: float, dt: float) -> float:
    """The fraction of the gap a first-order lag keeps over one tick: exp(-dt / tau)."""
    return math.exp(-dt / tau) if tau > 0.0 else 0.0
