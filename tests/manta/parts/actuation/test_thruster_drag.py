"""Thruster's rotor drag and rolling moment (`rotor_drag`, `rolling_moment`) against the closed
form of PX4's Gazebo motor model (gazebo_motor_model.cpp): with omega = s maxRotVelocity,

    F_drag   = -|omega| rotorDragCoefficient V_perp      = -|s| rotor_drag V_perp
    tau_roll = -|omega| rollingMomentCoefficient V_perp  = -|s| rolling_moment V_perp

V_perp the air's velocity past the rotor less its part along the rotor axis."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, DensityField, FlowField, Sim, World
from manta.ir.values import quat_to_matrix
from manta.parts import IMU, Mass, Thruster

F0, KM, MASS, MOI = 8.0, 0.4, 2.0, 0.5
LAMBDA, MU = 0.0887, 1.1e-3          # PX4's iris x 1100 rad/s: 8.06e-5 and 1e-6 per rad/s


def rig(*, rotor_drag: float = LAMBDA, rolling_moment: float = MU, axis=(0.0, 0.0, 1.0),
        wind=(0.0, 0.0, 0.0)) -> Sim:
    """A craft (no gravity) with an IMU at its centre of mass and one rotor there, its thrust
    along `axis`; the IMU reads the rotor's force over the mass."""
    world = World()
    world.add(DensityField(rho=1.225))
    if any(wind):
        world.add(FlowField(velocity=wind))
    craft = world.add(Craft("c"))
    craft.add(Mass("m", mass=MASS, moi=(MOI, MOI, MOI)))
    a = np.asarray(axis, float)
    craft.add(Thruster("t", force_quadratic=tuple(F0 * a), torque_quadratic=tuple(KM * a),
                       rotor_drag=rotor_drag, rolling_moment=rolling_moment))
    craft.add(IMU("imu"))
    return Sim(world, dt=0.004)


def turned(sim: Sim, axis) -> np.ndarray:
    """`axis` (body) in the world axes at the sim's state."""
    return np.asarray(quat_to_matrix(sim.state["c.attitude"]), float) @ np.asarray(axis, float)


def one_tick(sim: Sim, velocity, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(force the IMU reads after one tick (world axes) at throttle s, the velocity it was read at, the
    angular acceleration the tick gave)."""
    sim.reset({"c.velocity": velocity})
    sim.set_inputs({"c.t.throttle": s})
    sim.step()
    R = np.asarray(quat_to_matrix(sim.state["c.attitude"]), float)      # body -> world
    force = R @ np.asarray(sim.outputs["c.imu.accel"], float) * MASS
    return (force, np.asarray(sim.state["c.velocity"], float),
            np.asarray(sim.state["c.angular_velocity"], float) / 0.004)


@pytest.mark.parametrize("s", [0.0, 0.35, 0.7, 1.0])
def test_the_drag_and_rolling_moment_are_linear_in_spin_and_the_edgewise_airspeed(s):
    v0 = (3.0, -2.0, 4.0)
    sim = rig()
    force, v, alpha = one_tick(sim, v0, s)
    # at the tick's new state: the body turned (< 1e-6 rad) by the rolling moment
    axis = turned(sim, (0.0, 0.0, 1.0))
    perp = v - (v @ axis) * axis
    assert force == pytest.approx(F0 * s * s * axis - s * LAMBDA * perp, abs=1e-9)
    # the torque the tick applied: at the velocity it started from (its own drag barely moves
    # the craft in 4 ms), the reaction torque along the axis plus the rolling moment
    torque = np.array([0.0, 0.0, KM * s * s]) - s * MU * np.array([v0[0], v0[1], 0.0])
    assert alpha * MOI == pytest.approx(torque, rel=2e-3, abs=1e-12)


def test_only_the_airspeed_across_the_axis_drags_and_a_tilted_axis_is_followed():
    axis = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    sim = rig(axis=tuple(axis))
    force, v, _ = one_tick(sim, tuple(5.0 * axis), 1.0)            # along the axis: none
    assert force == pytest.approx(F0 * axis, abs=1e-9)
    side = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0)               # across it: all of it
    force, v, _ = one_tick(sim, tuple(5.0 * side), 1.0)
    now = turned(sim, axis)
    perp = v - (v @ now) * now
    assert force == pytest.approx(F0 * now - LAMBDA * perp, abs=1e-9)
    assert np.linalg.norm(perp) == pytest.approx(5.0, rel=1e-3)


def test_the_drag_is_on_the_air_not_the_ground_speed():
    """In a 4 m/s wind from the west a rotor at rest feels 4 m/s from the west: it is pushed
    east; one moving with the wind feels nothing."""
    sim = rig(wind=(4.0, 0.0, 0.0))
    for v0 in ((0.0, 0.0, 0.0), (4.0, 0.0, 0.0)):
        force, v, _ = one_tick(sim, v0, 1.0)
        axis = turned(sim, (0.0, 0.0, 1.0))
        air = v - np.array([4.0, 0.0, 0.0])
        assert force == pytest.approx(F0 * axis - LAMBDA * (air - (air @ axis) * axis),
                                      abs=1e-9)
    assert abs(force[0]) < 1e-6, "moving with the wind: no drag"


def test_off_by_default_and_a_negative_coefficient_is_refused():
    force, _, _ = one_tick(rig(rotor_drag=0.0, rolling_moment=0.0), (3.0, -2.0, 0.0), 1.0)
    assert force == pytest.approx((0.0, 0.0, F0), abs=1e-12)
    assert Thruster("t").rotor_drag == 0.0 and Thruster("t").rolling_moment == 0.0
    for what in ("rotor_drag", "rolling_moment"):
        with pytest.raises(ValueError, match=f"'t': {what} must be a finite number >= 0"):
            Thruster("t", force_quadratic=(0.0, 0.0, F0), **{what: -1.0})
