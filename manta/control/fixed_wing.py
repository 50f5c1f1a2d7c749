"""A fixed-wing controller in the tick: total-energy speed and height (TECS), then attitude and
rates, in the structure of PX4's fixed-wing controllers (TECS, fw_att_control's roll/pitch
attitude loops and rate controllers).

- **TECS**: height and speed errors become a climb-rate and an acceleration setpoint
  (`hdot_sp = K_h (h_sp - h)`, `vdot_sp = K_V (V_sp - V)`, limited). The specific total
  energy rate `STE' = g hdot + V vdot` is the throttle's (PI about `throttle_trim`), the energy
  balance rate `SEB' = g hdot - V vdot` the pitch's (PI about `pitch_trim`), each error
  normalised by `g V_trim`; an integral stops while its command is saturated in the error's
  direction. `vdot` is the airspeed's rate read from the accelerometer (`accelerometer`, an
  output: `v . (R f + g) / V`).
- **heading -> roll**: a coordinated turn at the rate `K_psi (psi_sp - psi)` (wrapped):
  `roll_sp = atan(V psi_rate / g)`, limited to `max_roll`.
- **attitude**: body-rate setpoints `(att_sp - att) / time_constant` for roll and pitch (PX4's
  FW_R_TC, FW_P_TC), yaw rate 0 (a yaw damper).
- **rates**: each surface `scaler (K_ff w_sp + K_p e) + integral`, the integral of
  `scaler K_i e` limited, with PX4's airspeed scaler `V_trim / V`; deflections clipped to
  `max_deflection`.

Angles are the aviation ones (roll right-wing-down, pitch nose-up positive, heading counter-
clockwise from east in ENU) and so are the surfaces' commands: `elevator` nose up, `aileron`
roll right, `rudder` nose right, each a tuple of (input name, sign) so a pair of ailerons is
`(("plane.left_aileron.deflection_cmd", -1.0), ("plane.right_aileron.deflection_cmd", 1.0))`.
Speed is the craft's speed over the ground (no wind field).
"""
from __future__ import annotations

from typing import Any

import casadi as ca

from ..ir.values import quat_to_matrix
from ..parts import Input, Parameter, State
from ..parts.control import ControlContext, ControlPart, ControlUpdate, sx

G = 9.81


class FixedWingTECS(ControlPart):
    """TECS speed/height, heading, attitude and rate control of a fixed-wing (see the module
    docstring). Inputs: `airspeed_setpoint` (m/s), `altitude_setpoint` (m, world z),
    `heading_setpoint` (rad)."""

    throttle = Parameter("", description="throttle input name (0..1)")
    elevator = Parameter((), description="((input, sign), ...): positive pitches nose up")
    aileron = Parameter((), description="((input, sign), ...): positive rolls right")
    rudder = Parameter((), description="((input, sign), ...): positive yaws nose right")
    accelerometer = Parameter("", description="specific-force output (body FLU, m/s^2)")
    trim_speed = Parameter(15.0, unit="m/s")
    throttle_trim = Parameter(0.3)
    pitch_trim = Parameter(0.0, unit="rad")
    height_gain = Parameter(0.3, unit="1/s")
    speed_gain = Parameter(0.4, unit="1/s")
    max_climb = Parameter(3.0, unit="m/s")
    max_sink = Parameter(3.0, unit="m/s")
    max_accel = Parameter(2.0, unit="m/s^2")
    throttle_gain = Parameter(1.0)
    throttle_integral_gain = Parameter(0.3, unit="1/s")
    pitch_gain = Parameter(1.0, unit="rad")
    pitch_integral_gain = Parameter(0.2, unit="rad/s")
    max_pitch = Parameter(0.4, unit="rad")
    heading_gain = Parameter(0.5, unit="1/s")
    max_roll = Parameter(0.6, unit="rad")
    roll_time_constant = Parameter(0.5, unit="s")
    pitch_time_constant = Parameter(0.5, unit="s")
    rate_gain = Parameter((0.05, 0.08, 0.05), description="P per (roll, pitch, yaw) rate, rad/(rad/s)")
    rate_integral_gain = Parameter((0.1, 0.1, 0.0), unit="1/s")
    rate_feedforward = Parameter((0.2, 0.3, 0.0), unit="s")
    rate_integral_limit = Parameter(0.2, unit="rad")
    max_deflection = Parameter(0.5, unit="rad")

    airspeed_setpoint = Input(15.0, unit="m/s")
    altitude_setpoint = Input(0.0, unit="m")
    heading_setpoint = Input(0.0, unit="rad")

    throttle_integral = State(0.0)
    pitch_integral = State(0.0, unit="rad")
    rate_integral = State((0.0, 0.0, 0.0), "R3", unit="rad")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        problems = []
        if not isinstance(self.throttle, str) or not self.throttle:
            problems.append("throttle must name the throttle input")
        if not isinstance(self.accelerometer, str) or not self.accelerometer:
            problems.append("accelerometer must name a specific-force output "
                            "(e.g. 'plane.imu.accel')")
        for channel in ("elevator", "aileron", "rudder"):
            try:
                ok = all(isinstance(n, str) and float(s) in (1.0, -1.0)
                         for n, s in getattr(self, channel))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                problems.append(f"{channel} must be ((input name, +1 or -1), ...), got "
                                f"{getattr(self, channel)!r}")
        if problems:
            raise ValueError(f"{self.who}: " + "; ".join(problems))

    def control(self, ctx: ControlContext) -> ControlUpdate:
        dt = ctx.dt
        v = ctx.state("velocity")
        R = quat_to_matrix(ctx.state("attitude"))
        w = ctx.state("angular_velocity")
        f = ctx.output(self.accelerometer)
        speed = ca.fmax(ca.norm_2(v), 1.0)
        a_world = ca.mtimes(R, f) + ca.vertcat(0.0, 0.0, -G)
        vdot = ca.dot(v, a_world) / speed
        h, hdot = ctx.state("position")[2], v[2]
        thr, pitch_sp, thr_int, pitch_int = self._tecs(speed, h, hdot, vdot, dt)
        roll = ca.atan2(R[2, 1], R[2, 2])
        pitch = ca.asin(ca.fmin(ca.fmax(R[2, 0], -1.0), 1.0))
        heading = ca.atan2(R[1, 0], R[0, 0])
        err = sx(self.heading_setpoint) - heading
        err = ca.atan2(ca.sin(err), ca.cos(err))            # wrapped to (-pi, pi]
        max_roll = float(self.max_roll)
        # a heading rate counter-clockwise needs the left wing down: roll right negative
        roll_sp = ca.fmin(ca.fmax(ca.atan(-float(self.heading_gain) * err * speed / G),
                                  -max_roll), max_roll)
        rate_sp = ca.vertcat((roll_sp - roll) / float(self.roll_time_constant),
                             (pitch_sp - pitch) / float(self.pitch_time_constant), 0.0)
        # body rates in the aviation sense: roll right, pitch up, yaw right
        rates = ca.vertcat(w[0], -w[1], -w[2])
        surfaces, rate_int = self._rates(rate_sp, rates, speed, dt)
        commands: dict[str, Any] = {self.throttle: thr}
        for channel, value in zip(("aileron", "elevator", "rudder"), surfaces):
            for name, sign in getattr(self, channel):
                commands[name] = float(sign) * value
        return ControlUpdate(commands, {"throttle_integral": thr_int,
                                        "pitch_integral": pitch_int, "rate_integral": rate_int})

    def _tecs(self, speed: Any, h: Any, hdot: Any, vdot: Any, dt: float) -> tuple:
        hdot_sp = ca.fmin(ca.fmax(float(self.height_gain) * (sx(self.altitude_setpoint) - h),
                                  -float(self.max_sink)), float(self.max_climb))
        vdot_sp = ca.fmin(ca.fmax(float(self.speed_gain) * (sx(self.airspeed_setpoint) - speed),
                                  -float(self.max_accel)), float(self.max_accel))
        norm = 1.0 / (G * float(self.trim_speed))
        e_total = ((G * hdot_sp + speed * vdot_sp) - (G * hdot + speed * vdot)) * norm
        e_balance = ((G * hdot_sp - speed * vdot_sp) - (G * hdot - speed * vdot)) * norm
        thr_int, pitch_int = sx(self.throttle_integral), sx(self.pitch_integral)
        thr_free = float(self.throttle_trim) + float(self.throttle_gain) * e_total + thr_int
        thr = ca.fmin(ca.fmax(thr_free, 0.0), 1.0)
        pmax = float(self.max_pitch)
        pitch_free = float(self.pitch_trim) + float(self.pitch_gain) * e_balance + pitch_int
        pitch_sp = ca.fmin(ca.fmax(pitch_free, -pmax), pmax)
        thr_int = thr_int + ca.if_else(_saturated(thr_free, 0.0, 1.0, e_total), 0.0,
                                       float(self.throttle_integral_gain) * e_total * dt)
        pitch_int = pitch_int + ca.if_else(_saturated(pitch_free, -pmax, pmax, e_balance), 0.0,
                                           float(self.pitch_integral_gain) * e_balance * dt)
        return thr, pitch_sp, thr_int, pitch_int

    def _rates(self, rate_sp: Any, rates: Any, speed: Any, dt: float) -> tuple[list, Any]:
        scaler = float(self.trim_speed) / speed
        kp, ki, kff = sx(self.rate_gain), sx(self.rate_integral_gain), sx(self.rate_feedforward)
        lim, dmax = float(self.rate_integral_limit), float(self.max_deflection)
        integral = sx(self.rate_integral)
        err = rate_sp - rates
        out, nxt = [], []
        for j in range(3):
            free = scaler * (kff[j] * rate_sp[j] + kp[j] * err[j]) + integral[j]
            out.append(ca.fmin(ca.fmax(free, -dmax), dmax))
            step = ca.if_else(_saturated(free, -dmax, dmax, err[j]), 0.0,
                              scaler * ki[j] * err[j] * dt)
            nxt.append(ca.fmin(ca.fmax(integral[j] + step, -lim), lim))
        return out, ca.vertcat(*nxt)


def _saturated(free: Any, lo: float, hi: float, error: Any) -> Any:
    """A command past a limit with the error pushing it further (integration stops)."""
    return ca.logic_or(ca.logic_and(free >= hi, error > 0), ca.logic_and(free <= lo, error < 0))

