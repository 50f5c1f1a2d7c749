"""FixedWingTECS on the example plane (examples/px4_plane.py): TECS climbs to and holds a new
height and speed, the heading loop turns onto a new heading, and a turn at the roll limit is a
coordinated one (heading rate g tan(roll) / V)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import px4_plane as plane
from manta import Sim
from manta.control import FixedWingTECS, start

DT = 0.004


def fly(duration: float, **setpoints):
    world = plane.build(noise=False)
    world.craft("plane").add(FixedWingTECS(
        "ctl", throttle="plane.propeller.throttle", accelerometer="plane.imu.accel",
        elevator=(("plane.elevator.deflection_cmd", 1.0),),
        aileron=(("plane.left_aileron.deflection_cmd", -1.0),
                 ("plane.right_aileron.deflection_cmd", 1.0)),
        rudder=(("plane.rudder.deflection_cmd", 1.0),), **setpoints))
    sim = Sim(world, DT, backend="vm")
    start(sim, plane.launch(height=100.0, speed=15.0))
    traj = sim.run(duration)
    return traj, plane.flight_angles(traj)


def test_tecs_climbs_to_and_holds_a_new_height_speed_and_heading():
    traj, a = fly(45.0, altitude_setpoint=110.0, airspeed_setpoint=18.0, heading_setpoint=1.0)
    late = traj.t >= 35.0
    assert np.abs(traj["plane.position"][late, 2] - 110.0).max() < 0.1
    assert np.abs(a["speed"][late] - 18.0).max() < 0.1
    assert np.abs(a["yaw"][late] - 1.0).max() < 0.01
    assert np.abs(a["roll"][late]).max() < 0.01               # wings level again
    thr = traj["plane.ctl.propeller_throttle"]
    assert 0.0 <= thr.min() and thr.max() <= 1.0


def test_a_turn_at_the_roll_limit_is_coordinated():
    traj, a = fly(5.0, altitude_setpoint=100.0, heading_setpoint=-2.5)  # a right turn
    mid = (traj.t >= 3.0) & (traj.t <= 4.5)
    assert np.all((a["roll"][mid] > 0.57) & (a["roll"][mid] < 0.67))    # max_roll 0.6
    heading_rate = np.gradient(np.unwrap(a["yaw"]), traj.t)[mid]
    coordinated = -9.81 * np.tan(a["roll"][mid]) / a["speed"][mid]      # ENU: right is minus
    assert np.abs(heading_rate - coordinated).max() < 0.02
    assert heading_rate.mean() == pytest.approx(-9.81 * math.tan(0.6) / 15.0, rel=0.15)


def test_bad_configuration_is_refused_naming_the_part():
    with pytest.raises(ValueError, match="FixedWingTECS 'c': throttle must name.*accelerometer"
                                         ".*elevator must be"):
        FixedWingTECS("c", elevator=(("plane.elevator.deflection_cmd", 2.0),))
