"""Thruster: force and reaction torque polynomial (linear + quadratic) in its throttle, with an
optional first-order motor lag (separate spin-up and spin-down time constants) and an optional
thrust lapse with the airspeed along its axis."""
from __future__ import annotations

import math
from typing import Any

import casadi as ca

from ...fields import FlowField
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

    Thrust lapse. With `zero_thrust_speed` V0 > 0 the force (not the reaction torque) is
    scaled by clamp(1 - |w . f_hat| / V0, 0, 1), w the air's velocity past the mount point
    (its velocity less the FlowField's, craft frame) and f_hat the force's direction (that of
    `force + force_quadratic`, the full-throttle force): PX4's Gazebo motor model ("at 25 m/s the rotor will not
    produce any force anymore"), which keeps a propeller's craft from accelerating without
    bound. 0 (the default): no lapse.

    Rotor drag. `rotor_drag` (lambda, N per m/s) and `rolling_moment` (mu, N m per m/s), both at
    full rotor speed (s = 1), add PX4's Gazebo motor model's edgewise terms (Martin and Salaun,
    "The True Role of Accelerometer Feedback in Quadrotor Control", ICRA 2010):

        F_drag = -|s| rotor_drag w_perp          (at the mount)
        tau_roll = -|s| rolling_moment w_perp

    w_perp the air's velocity past the mount (as for the lapse) less its part along the
    full-throttle force's axis: Gazebo's -|omega| rotorDragCoefficient V_perp and
    -|omega| rollingMomentCoefficient V_perp with omega = s maxRotVelocity, so rotor_drag =
    rotorDragCoefficient * maxRotVelocity. Neither is scaled by the lapse or `thrust_fraction`
    (Gazebo's are not). 0 (the default): no term, and the tick is what it was without them.

    Thrust fraction. `thrust_fraction` (default 1) scales the force and the reaction torque
    (not their noise): a motor fault, 0 for a motor out. Promote it
    (`parameters=["quad.m1.thrust_fraction"]`) to fail a motor during a flight with
    `sim.set_parameters({"quad.m1.thrust_fraction": 0.0})`.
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
    zero_thrust_speed = Parameter(0.0, unit="m/s", description="axial airspeed at which the "
                                  "thrust has lapsed to 0 (0: no lapse)")
    rotor_drag = Parameter(0.0, unit="N s/m", description="edgewise rotor drag per m/s of "
                           "airspeed across the rotor axis, at full rotor speed")
    rolling_moment = Parameter(0.0, unit="N s", description="rolling moment per m/s of airspeed "
                               "across the rotor axis, at full rotor speed")
    thrust_fraction = Parameter(1.0, manifold="R1", unit="1", description="the fraction of "
                                "its force and torque the motor delivers (a fault: 0 = out)")
    throttle = Input(0.0, unit="1", description="throttle command")
    spin = State(0.0, unit="1", description="rotor speed as a fraction of full (motor lag)")
    force_noise = WhiteNoise("R3", unit="N", description="white force noise (process)")
    torque_noise = WhiteNoise("R3", unit="N m", description="white torque noise (process)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        for k in ("force", "torque", "force_quadratic", "torque_quadratic"):
            setattr(self, k, vec3_param(getattr(self, k), who=self.who, what=k))
        self.set_motor_lag(spin_up_time=self.spin_up_time, spin_down_time=self.spin_down_time)
        self.zero_thrust_speed = positive(self.zero_thrust_speed, who=self.who,
                                          what="zero_thrust_speed")
        self._lapsing = self.zero_thrust_speed > 0.0      # decided once: the tick's shape
        self.rotor_drag = positive(self.rotor_drag, who=self.who, what="rotor_drag")
        self.rolling_moment = positive(self.rolling_moment, who=self.who, what="rolling_moment")
        self._dragging = self.rotor_drag > 0.0 or self.rolling_moment > 0.0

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
        k = Scalar.coerce(self.thrust_fraction)
        f = V.coerce(self.force) * s + V.coerce(self.force_quadratic) * s2
        if self._lapsing:
            f = f * self._lapse(ctx)
        f = f * k + self.force_noise
        t = (V.coerce(self.torque) * s + V.coerce(self.torque_quadratic) * s2) * k \
            + self.torque_noise
        if self._dragging:
            across = self._across(ctx) * Scalar(ca.fabs(s.sx))
            f = f - across * Scalar.coerce(self.rotor_drag)
            t = t - across * Scalar.coerce(self.rolling_moment)
        if not self.lagged:
            return Wrench(f, t)
        keep_up, keep_down = (_kept(tau, ctx.dt) for tau in (self.spin_up_time,
                                                             self.spin_down_time))
        keep = ca.if_else(u.sx > s.sx, keep_up, keep_down)
        return PartUpdate(Wrench(f, t), new_state={"spin": Scalar(u.sx + (s.sx - u.sx) * keep)})

    def _air(self, ctx: Any) -> Any:
        """The air's velocity past the mount point, craft frame."""
        return ctx.to_craft(ctx.part_velocity - ctx.field(FlowField).at(ctx.part_position))

    def _across(self, ctx: Any) -> Any:
        """The air's velocity past the mount less its part along the rotor's axis (the
        full-throttle force's direction), craft frame."""
        V = Vec3[CraftFrame]  # type: ignore[type-arg]  # the metaclass's frame-tagged class
        full = V.coerce(self.force) + V.coerce(self.force_quadratic)
        axis = full / full.safe_norm()
        w = self._air(ctx)
        return w - axis * w.dot(axis)

    def _lapse(self, ctx: Any) -> Scalar:
        """clamp(1 - |w . f_hat| / zero_thrust_speed, 0, 1) at the mount point (f_hat: the
        full-throttle force's direction; the parameters may be symbolic, as in an FMU)."""
        V = Vec3[CraftFrame]  # type: ignore[type-arg]  # the metaclass's frame-tagged class
        full = V.coerce(self.force) + V.coerce(self.force_quadratic)
        w = self._air(ctx)
        along = ca.fabs(full.dot(w).sx) / full.safe_norm().sx
        v0 = Scalar.coerce(self.zero_thrust_speed).sx
        return Scalar(ca.fmin(ca.fmax(1.0 - along / v0, 0.0), 1.0))


def _kept(tau: float, dt: float) -> float:
    """The fraction of the gap a first-order lag keeps over one tick: exp(-dt / tau)."""
    return math.exp(-dt / tau) if tau > 0.0 else 0.0
