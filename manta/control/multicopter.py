"""A multicopter cascade in the tick: position -> velocity -> attitude -> rate -> rotors.

The structure of PX4's multicopter controllers (mc_pos_control's PositionControl,
mc_att_control's AttitudeControl, mc_rate_control's RateControl), written in manta's frames
(world ENU, body FLU) with physical units (accelerations and torques, not normalised thrust):

- **position** (P): `v_sp = v_ff + K_pos (p_sp - p)`, the horizontal speed limited to
  `max_speed_xy` (direction kept), the vertical one to `[-max_speed_down, max_speed_up]`.
- **velocity** (PI): `a_sp = K_vel (v_sp - v) + integral`; the thrust vector `m (a_sp + g)`,
  its tilt limited to `max_tilt` (PX4's limitTilt) and its collective, which keeps the
  vertical component, to `[thrust_min, thrust_max]` of the craft's weight. Anti-windup as
  PX4's: vertically the integral stops while the collective is saturated in the error's
  direction; horizontally tracking anti-windup (the error minus the unachieved acceleration
  times 2 / K_vel).
- **attitude** (P on the quaternion error): the desired attitude from the thrust direction and
  `yaw_setpoint`, reduced-attitude first with yaw weighted by `yaw_weight` (PX4's mix), rate
  setpoint `2 sign(q_e.w) q_e.xyz * K_att` (yaw gain divided by the weight), each axis limited to
  `max_rate`.
- **rate** (PI): angular acceleration `K_rate (w_sp - w) + integral`, torque `I * that`; the
  integral is limited to `rate_integral_limit`, scaled by PX4's `1 - (e / 400 deg/s)^2` and
  stopped in the direction an axis's rotors are saturated (PX4's mixer saturation flags).
- **mixer**: each rotor's thrust from (collective, torques) through the pseudo-inverse of the
  allocation rows `[1, y, -x, -spin * km]` (FLU, spin +1 counter-clockwise seen from above),
  clipped to `[0, max_thrust]`; the throttle is `sqrt(thrust / max_thrust)` for a thrust
  quadratic in the throttle (`Thruster(force_quadratic=...)`), `thrust / max_thrust` for a
  linear one (`thrust_curve="linear"`).

Its States `velocity_integral` (world, m/s^2) and `rate_integral` (body, rad/s^2) and its Inputs
`position_setpoint` (world, m), `velocity_feedforward` (m/s) and `yaw_setpoint` (rad) are slots
of the tick like any part's. It reads the craft's state (position, velocity, attitude) and the
body rate from `gyro` (an output name; default: the true angular velocity).
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from ..ir.values import quat_mul
from ..parts import Input, Parameter, State
from ..parts.control import ControlContext, ControlPart, ControlUpdate, sx

G = 9.81


class MulticopterCascade(ControlPart):
    """PX4-structured position/velocity/attitude/rate cascade (see the module docstring).

    `rotors`: ((input name, x, y, spin), ...) in the craft's FLU frame (m), spin +1 for a
    counter-clockwise rotor seen from above; each input is a throttle in [0, 1]. `mass` (kg)
    and `inertia` (kg m^2, body axes) are the nominal airframe's. Gains per axis (x, y, z) or
    (roll, pitch, yaw); `mass` and the gains are promotable (`parameters=["quad.ctl.mass"]`:
    a campaign disperses them, `sim.set_parameters` tunes them without a rebuild)."""

    mass = Parameter(1.0, manifold="R1", unit="kg", description="nominal mass")
    inertia = Parameter((0.01, 0.01, 0.02), unit="kg m^2", description="nominal body inertia")
    rotors = Parameter((), description="((throttle input, x, y, spin), ...) FLU, spin +1 CCW")
    max_thrust = Parameter(5.0, unit="N", description="each rotor's thrust at throttle 1")
    km = Parameter(0.016, unit="m", description="reaction torque per newton of thrust")
    thrust_curve = Parameter("quadratic", description="'quadratic' or 'linear' in the throttle")
    gyro = Parameter("", description="output read as the body rate ('' = the true rate)")
    position_gain = Parameter((1.5, 1.5, 4.0), manifold="R3", unit="1/s")
    velocity_gain = Parameter((2.0, 2.0, 3.0), manifold="R3", unit="1/s")
    velocity_integral_gain = Parameter((0.4, 0.4, 1.0), manifold="R3", unit="1/s^2")
    max_speed_xy = Parameter(5.0, unit="m/s")
    max_speed_up = Parameter(3.0, unit="m/s")
    max_speed_down = Parameter(1.5, unit="m/s")
    max_tilt = Parameter(0.6, unit="rad", description="largest tilt of the thrust vector")
    thrust_min = Parameter(0.1, description="least collective, fraction of max total thrust")
    thrust_max = Parameter(0.9, description="largest collective, fraction of max total thrust")
    attitude_gain = Parameter((6.5, 6.5, 2.8), manifold="R3", unit="1/s")
    yaw_weight = Parameter(0.4, description="yaw's share in the attitude error (PX4 MC_YAW_WEIGHT)")
    max_rate = Parameter((3.8, 3.8, 3.5), unit="rad/s")
    rate_gain = Parameter((20.0, 20.0, 10.0), manifold="R3", unit="1/s")
    rate_integral_gain = Parameter((5.0, 5.0, 2.0), manifold="R3", unit="1/s^2")
    rate_integral_limit = Parameter((3.0, 3.0, 3.0), unit="rad/s^2")

    position_setpoint = Input((0.0, 0.0, 0.0), unit="m", description="world ENU")
    velocity_feedforward = Input((0.0, 0.0, 0.0), unit="m/s", description="world ENU")
    yaw_setpoint = Input(0.0, unit="rad", description="heading from east, counter-clockwise")

    velocity_integral = State((0.0, 0.0, 0.0), "R3", unit="m/s^2")
    rate_integral = State((0.0, 0.0, 0.0), "R3", unit="rad/s^2")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        self._allocation = _allocation(self)

    def control(self, ctx: ControlContext) -> ControlUpdate:
        dt = ctx.dt
        p, v = ctx.state("position"), ctx.state("velocity")
        q = ctx.state("attitude")
        w = ctx.output(self.gyro) if self.gyro else ctx.state("angular_velocity")
        a_sp, vel_err = self._position_velocity(p, v)
        body_z, collective, v_int_next = self._thrust(a_sp, vel_err, dt)
        rate_sp = self._attitude(q, body_z)
        torque, err = self._rate(rate_sp, w)
        thrusts, sat_pos, sat_neg = self._mix(collective, torque)
        rate_int_next = self._rate_integral(err, sat_pos, sat_neg, dt)
        commands = {name: self._throttle(f) for (name, *_), f in zip(self.rotors, thrusts)}
        return ControlUpdate(commands, {"velocity_integral": v_int_next,
                                        "rate_integral": rate_int_next})

    # -- position and velocity ----------------------------------------------------------
    def _position_velocity(self, p: Any, v: Any) -> tuple[Any, Any]:
        """The acceleration setpoint (world, m/s^2) and the velocity error."""
        kp, kv = _vec(self.position_gain), _vec(self.velocity_gain)
        v_sp = sx(self.velocity_feedforward) + kp * (sx(self.position_setpoint) - p)
        xy_speed = ca.sqrt(v_sp[0] ** 2 + v_sp[1] ** 2)
        scale = ca.fmin(1.0, float(self.max_speed_xy) / ca.fmax(xy_speed, 1e-9))
        v_sp = ca.vertcat(v_sp[0] * scale, v_sp[1] * scale,
                          ca.fmin(ca.fmax(v_sp[2], -float(self.max_speed_down)),
                                  float(self.max_speed_up)))
        err = v_sp - v
        return kv * err + sx(self.velocity_integral), err

    def _thrust(self, a_sp: Any, err: Any, dt: float) -> tuple[Any, Any, Any]:
        """Unit thrust direction (world), collective thrust (N), next velocity integral."""
        m = sx(self.mass)
        f = m * (a_sp + ca.vertcat(0.0, 0.0, G))
        f = ca.vertcat(f[0], f[1], ca.fmax(f[2], 1e-6 * m))  # never thrust downwards
        body_z = _limit_tilt(f / ca.norm_2(f), float(self.max_tilt))
        total = float(self.max_thrust) * len(self.rotors)
        lo, hi = float(self.thrust_min) * total, float(self.thrust_max) * total
        collective_free = f[2] / body_z[2]
        collective = ca.fmin(ca.fmax(collective_free, lo), hi)
        # vertical: no integration while saturated in the direction of the error
        stop_z = ca.logic_or(ca.logic_and(collective_free >= hi, err[2] >= 0),
                             ca.logic_and(collective_free <= lo, err[2] <= 0))
        err_z = ca.if_else(stop_z, 0.0, err[2])
        # horizontal: tracking anti-windup on the acceleration the thrust could not give
        kv = _vec(self.velocity_gain)
        achieved = body_z * collective / m
        err_x = err[0] - (a_sp[0] - achieved[0]) * (2.0 / kv[0])
        err_y = err[1] - (a_sp[1] - achieved[1]) * (2.0 / kv[1])
        ki = _vec(self.velocity_integral_gain)
        nxt = sx(self.velocity_integral) + ki * ca.vertcat(err_x, err_y, err_z) * dt
        return body_z, collective, nxt

    # -- attitude -----------------------------------------------------------------------
    def _attitude(self, q: Any, body_z: Any) -> Any:
        """Rate setpoint (body, rad/s) from the attitude q and the desired thrust axis."""
        yaw = sx(self.yaw_setpoint)
        q_yaw = ca.vertcat(ca.cos(yaw / 2), 0.0, 0.0, ca.sin(yaw / 2))
        qd = quat_mul(_between(ca.vertcat(0.0, 0.0, 1.0), body_z), q_yaw)
        e_z = _rotate(q, ca.vertcat(0.0, 0.0, 1.0))
        qd_red = quat_mul(_between(e_z, body_z), q)
        yw = min(max(float(self.yaw_weight), 0.0), 1.0)
        q_mix = quat_mul(_conj(qd_red), qd)
        q_mix = q_mix * ca.if_else(q_mix[0] >= 0, 1.0, -1.0)
        mw = ca.fmin(ca.fmax(q_mix[0], -1.0), 1.0)
        mz = ca.fmin(ca.fmax(q_mix[3], -1.0), 1.0)
        q_mix = ca.vertcat(ca.cos(yw * ca.acos(mw)), 0.0, 0.0, ca.sin(yw * ca.asin(mz)))
        qd = quat_mul(qd_red, q_mix)
        qe = quat_mul(_conj(q), qd)
        eq = 2.0 * ca.if_else(qe[0] >= 0, 1.0, -1.0) * qe[1:4]
        k = _vec(self.attitude_gain)
        if yw > 1e-4:
            k = ca.vertcat(k[0], k[1], k[2] / yw)
        rmax = _vec(self.max_rate)
        return ca.fmin(ca.fmax(k * eq, -rmax), rmax)

    # -- rates and the mixer -------------------------------------------------------------
    def _rate(self, rate_sp: Any, w: Any) -> tuple[Any, Any]:
        err = rate_sp - w
        ang_acc = _vec(self.rate_gain) * err + sx(self.rate_integral)
        return _vec(self.inertia) * ang_acc, err

    def _mix(self, collective: Any, torque: Any) -> tuple[list, list, list]:
        """Rotor thrusts (clipped) and, per axis, whether its rotors saturate positive /
        negative torque (PX4's saturation flags)."""
        M = self._allocation              # (n rotors, 4): thrusts from (T, tau_x, tau_y, tau_z)
        wrench = ca.vertcat(collective, torque)
        fmax = float(self.max_thrust)
        raw = [sum(float(M[i, j]) * wrench[j] for j in range(4)) for i in range(M.shape[0])]
        at_max = [f >= fmax for f in raw]
        at_min = [f <= 0.0 for f in raw]
        sat_pos, sat_neg = [], []
        for j in range(1, 4):
            pos, neg = ca.SX(0), ca.SX(0)
            for i in range(M.shape[0]):
                if M[i, j] > 1e-12:
                    pos, neg = ca.logic_or(pos, at_max[i]), ca.logic_or(neg, at_min[i])
                elif M[i, j] < -1e-12:
                    pos, neg = ca.logic_or(pos, at_min[i]), ca.logic_or(neg, at_max[i])
            sat_pos.append(pos)
            sat_neg.append(neg)
        return [ca.fmin(ca.fmax(f, 0.0), fmax) for f in raw], sat_pos, sat_neg

    def _rate_integral(self, err: Any, sat_pos: list, sat_neg: list, dt: float) -> Any:
        ki, lim = _vec(self.rate_integral_gain), _vec(self.rate_integral_limit)
        nxt = []
        integral = sx(self.rate_integral)
        for j in range(3):
            e = ca.if_else(sat_pos[j], ca.fmin(err[j], 0.0), err[j])
            e = ca.if_else(sat_neg[j], ca.fmax(e, 0.0), e)
            i_factor = ca.fmax(0.0, 1.0 - (err[j] / math.radians(400.0)) ** 2)
            nxt.append(ca.fmin(ca.fmax(integral[j] + i_factor * ki[j] * e * dt, -lim[j]), lim[j]))
        return ca.vertcat(*nxt)

    def _throttle(self, thrust: Any) -> Any:
        u = thrust * (1.0 / float(self.max_thrust))
        return ca.sqrt(u) if self.thrust_curve == "quadratic" else u


def _vec(v: Any) -> ca.SX:
    return sx(v)


def _allocation(part: MulticopterCascade) -> np.ndarray:
    """Pseudo-inverse of the rotors' (T, tau_x, tau_y, tau_z) rows; errors name the part."""
    problems = []
    rows = []
    try:
        rotors = [tuple(r) for r in part.rotors]
    except TypeError:
        rotors = []
    if not rotors:
        problems.append("rotors must list ((throttle input, x, y, spin), ...), e.g. "
                        "rotors=(('quad.m1.throttle', 0.15, -0.25, 1), ...)")
    for r in rotors:
        if len(r) != 4 or not isinstance(r[0], str) or r[3] not in (1, -1):
            problems.append(f"rotor {r!r} is not (input name, x, y, spin +1/-1)")
            continue
        rows.append([1.0, float(r[2]), -float(r[1]), -float(r[3]) * float(part.km)])
    if part.thrust_curve not in ("quadratic", "linear"):
        problems.append(f"thrust_curve={part.thrust_curve!r}; use 'quadratic' or 'linear'")
    if not float(part.max_thrust) > 0 or not float(part.mass) > 0:   # the declared values
        problems.append(f"mass ({part.mass!r}) and max_thrust ({part.max_thrust!r}) must be > 0")
    if rows and np.linalg.matrix_rank(np.array(rows)) < 4:
        problems.append("the rotors cannot give every torque (their allocation has rank < 4); "
                        "check their positions and spins")
    if problems:
        raise ValueError(f"{part.who}: " + "; ".join(problems))
    return np.linalg.pinv(np.array(rows).T)


def _limit_tilt(body_z: Any, max_tilt: float) -> Any:
    """PX4's limitTilt: the unit vector turned towards the vertical to at most `max_tilt`."""
    cos_tilt = body_z[2]
    xy = ca.vertcat(body_z[0], body_z[1], 0.0)
    n_xy = ca.fmax(ca.norm_2(xy), 1e-12)
    limited = ca.vertcat(0.0, 0.0, math.cos(max_tilt)) + math.sin(max_tilt) * xy / n_xy
    return ca.if_else(cos_tilt >= math.cos(max_tilt), body_z, limited)


def _between(a: Any, b: Any) -> Any:
    """The shortest rotation taking unit vector a to unit vector b (a quaternion)."""
    c = ca.cross(a, b)
    q = ca.vertcat(1.0 + ca.dot(a, b), c)
    return q / ca.norm_2(q)


def _rotate(q: Any, v: Any) -> Any:
    return quat_mul(quat_mul(q, ca.vertcat(0.0, v)), _conj(q))[1:4]


def _conj(q: Any) -> Any:
    return ca.vertcat(q[0], -q[1], -q[2], -q[3])
