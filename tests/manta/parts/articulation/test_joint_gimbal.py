"""Parts on a rotor live in the rotor frame: a gimballed thruster pushes along R(angle) axis
(one joint, and a pan-tilt chain of two), a magnetometer reads R^T B, an IMU on a spinning rotor
reads the rotor's rate and the centripetal specific force in its own frame."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, MagneticField, Sim, World
from manta.parts import IMU, Magnetometer, Mass, RevoluteJoint, Thruster

THRUST = 10.0
M_TOTAL = 2.0 + 0.1 + 0.1


def _rot(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _gimbal_world() -> World:
    """Zero gravity. The thrust line passes through both joint axes and the body centre, so
    neither the gimbal nor the body turns: the craft accelerates along the thrust."""
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=2.0, moi=(0.1, 0.1, 0.1)))
    pan = c.add(RevoluteJoint("pan", axis=(0, 0, 1)))
    pan.add(Mass("yoke", mass=0.1, moi=(1e-3, 1e-3, 1e-3)))
    tilt = pan.add(RevoluteJoint("tilt", axis=(0, 1, 0)))
    tilt.add(Mass("bell", mass=0.1, moi=(1e-3, 1e-3, 1e-3)))
    tilt.add(Thruster("engine", force=(0.0, 0.0, THRUST), throttle=1.0))
    return w


@pytest.mark.parametrize("pan,tilt", [(0.0, 0.4), (0.0, -1.2), (0.7, 0.4), (-2.5, 1.0)])
def test_gimballed_thrust_direction_is_rotated_axis(pan, tilt):
    sim = Sim(_gimbal_world(), 1e-3)
    sim.reset({"c.pan.angle": pan, "c.tilt.angle": tilt})
    sim.run(0.2)
    expect = _rot((0, 0, 1), pan) @ _rot((0, 1, 0), tilt) @ np.array([0.0, 0.0, 1.0])
    v = sim.state["c.velocity"]
    assert np.allclose(v, expect * THRUST / M_TOTAL * 0.2, atol=1e-12)
    assert float(sim.state["c.tilt.angle"]) == pytest.approx(tilt, abs=1e-12)
    assert np.allclose(sim.state["c.angular_velocity"], 0.0, atol=1e-12)


def test_magnetometer_on_a_rotor_reads_in_the_rotor_frame():
    B = np.array([2e-5, -1e-5, -4e-5])
    w = World()
    w.add(MagneticField(B=tuple(B)))
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.1, 0.1)))
    c.add(Magnetometer("mag_body"))
    j = c.add(RevoluteJoint("hinge", axis=(1, 1, 0), angle=0.9))
    j.add(Mass("rotor", mass=0.1, moi=(1e-3, 1e-3, 1e-3)))
    j.add(Magnetometer("mag"))
    sim = Sim(w, 1e-3)
    y = sim.outputs
    assert np.allclose(y["c.mag_body.B"], B, atol=1e-18)
    assert np.allclose(y["c.mag.B"], _rot((1, 1, 0), 0.9).T @ B, atol=1e-18)


def test_imu_on_a_spinning_rotor():
    """A balanced rotor spinning at 10 rad/s about body z; the IMU 0.1 m off the axis reads
    the rotor rate (its frame) and the centripetal specific force -r w^2 towards the axis."""
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.1, 0.1)))
    j = c.add(RevoluteJoint("spin", axis=(0, 0, 1), rate=10.0))
    j.add(Mass("rotor", mass=0.5, moi=(1e-3, 1e-3, 2e-3)))
    j.add(IMU("imu", transform=(0.1, 0.0, 0.0)))
    sim = Sim(w, 1e-3)
    y = sim.step()
    assert np.allclose(y["c.imu.gyro"], [0.0, 0.0, 10.0], atol=1e-12)
    assert np.allclose(y["c.imu.accel"], [-0.1 * 100.0, 0.0, 0.0], atol=1e-9)


def test_camera_on_a_pan_joint_looks_where_the_joint_points():
    """A CentroidCamera (optical axis +x) on a pan joint at angle psi sees a target 5 m ahead at
    the bearing -psi in its own frame: u = cx - fx * y_cam / x_cam."""
    from manta.fields import OpticalField
    from manta.parts import CentroidCamera, OpticalSource
    psi = 0.3
    w = World()
    w.add(OpticalField())
    target = w.add(Craft("target", position=(5.0, 0.0, 0.0)))
    target.add(Mass("m", mass=1.0, moi=(0.1, 0.1, 0.1)))
    target.add(OpticalSource("shape", semi_axes=(0.2, 0.2, 0.2)))
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.1, 0.1)))
    pan = c.add(RevoluteJoint("pan", axis=(0, 0, 1), angle=psi))
    pan.add(Mass("yoke", mass=0.1, moi=(1e-3, 1e-3, 1e-3)))
    cam = pan.add(CentroidCamera("cam", width=640.0, height=480.0, hfov_deg=90.0))
    y = Sim(w, 1e-3).outputs
    p_cam = _rot((0, 0, 1), psi).T @ np.array([5.0, 0.0, 0.0])
    assert float(y["c.cam.target_shape_vis"]) == 1.0
    assert float(y["c.cam.target_shape_u"]) == pytest.approx(
        cam.cx - cam.fx * p_cam[1] / p_cam[0], abs=1e-9)
    assert float(y["c.cam.target_shape_v"]) == pytest.approx(cam.cy, abs=1e-9)
