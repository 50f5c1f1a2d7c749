"""Multicopter paths of the SDF import: the motor model's rotor drag and rolling moment as the
Thruster's, landing gear on position channels joined rigidly with its collisions as feet, and
the joints a gimbal controller plugin holds joined rigidly (PX4's typhoon_h480)."""
from __future__ import annotations

import pytest

from manta.parts import Collider, RevoluteJoint, Servo, Thruster
from manta.sdf import import_sdf
from manta.sdf.build import GROUND_CLEARANCE

from . import conftest as kit
from .conftest import inertial

LEG = f"""
    <link name='leg'>{inertial(0.1, 1e-3, 1e-3, 1e-3, pose='0 -0.1 -0.15 0 0 0')}
      <collision name='foot'><pose>0 -0.1 -0.2 0 0 0</pose>
        <geometry><box><size>0.3 0.02 0.02</size></box></geometry></collision>
    </link>
    <joint name='leg_joint' type='revolute'><child>leg</child><parent>base_link</parent>
      <pose>0 -0.04 -0.05 0 0 0</pose>
      <axis><xyz>-1 0 0</xyz><limit><lower>0</lower><upper>1</upper></limit></axis></joint>
    <link name='cam'><pose>0 0 -0.08 0 0 0</pose>{inertial(0.1, 1e-3, 1e-3, 1e-3)}
      <collision name='lens'><geometry><sphere><radius>0.03</radius></sphere></geometry>
      </collision>
    </link>
    <joint name='cam_joint' type='revolute'><child>cam</child><parent>base_link</parent>
      <axis><xyz>0 1 0</xyz></axis></joint>
    <plugin name='gimbal_controller' filename='libgazebo_gimbal_controller_plugin.so'>
      <joint_pitch>quad::cam_joint</joint_pitch>
    </plugin>"""

CHANNEL = """
        <channel name='leg'><input_index>9</input_index><input_offset>1</input_offset>
          <input_scaling>0.5</input_scaling><zero_position_disarmed>0</zero_position_disarmed>
          <zero_position_armed>0</zero_position_armed>
          <joint_control_type>position</joint_control_type><joint_name>leg_joint</joint_name>
        </channel>
        <channel name='gimbal_pitch'><input_index>7</input_index><input_offset>0</input_offset>
          <input_scaling>-3.1415</input_scaling><zero_position_disarmed>0</zero_position_disarmed>
          <zero_position_armed>0</zero_position_armed>
          <joint_control_type>position_gztopic</joint_control_type>
          <joint_name>quad::cam_joint</joint_name></channel>
      </control_channels>"""


def test_the_rotor_drag_and_rolling_moment_are_the_plugins_times_max_rot_velocity(write):
    """gazebo_motor_model.cpp: F = -|omega| rotorDragCoefficient V_perp, tau = -|omega|
    rollingMomentCoefficient V_perp, omega = throttle maxRotVelocity: at full throttle the
    Thruster's rotor_drag and rolling_moment are the coefficients times maxRotVelocity."""
    m = import_sdf(write("quad.sdf", kit.quad_text()))
    for i in range(4):
        t = m.craft.part(f"rotor_{i}")
        assert isinstance(t, Thruster)
        assert t.rotor_drag == pytest.approx(0.000175 * kit.W_MAX)
        assert t.rolling_moment == pytest.approx(1e-6 * kit.W_MAX)
    why = " ".join(i.why for i in m.report.not_modelled + m.report.approximated)
    assert "rotor_drag 0.1925 N s/m" in why and "not modelled; rotorVelocity" not in why


def test_landing_gear_and_a_held_gimbal_are_joined_rigidly_with_their_feet(write):
    text = kit.quad_text(extra=LEG).replace("\n      </control_channels>", CHANNEL, 1)
    m = import_sdf(write("quad.sdf", text))
    parts = list(m.craft.parts())
    assert not any(isinstance(p, (Servo, RevoluteJoint)) for p in parts), \
        "gear and gimbal on the body"
    # the leg's foot (a box 0.2 m below the link's frame, the body's) is Colliders of the body
    # (the camera's sphere too, where it is on the hull); the ground lies under the foot
    colliders = [p.transform for p in parts if isinstance(p, Collider)]
    lowest = min(z for _, _, z in colliders)
    assert lowest == pytest.approx(-0.2 - 0.01)
    assert any(c == pytest.approx((0.15, -0.11, -0.21)) for c in colliders), "a foot corner"
    assert m.body.mass == pytest.approx(kit.BODY_MASS + 4 * kit.ROTOR_MASS + 0.015 + 0.2)
    # the gear's and the gimbal's outputs drive nothing, and say so
    assert sorted(m.actuator_map()) == ["0", "1", "2", "3"]
    skipped = " ".join(i.why for i in m.report.not_modelled + m.report.approximated)
    assert "channel 'leg' (output 9) drives 'leg_joint', the landing gear" in skipped
    assert "'gimbal_pitch' (output 7) drives 'cam_joint', a joint the gimbal controller " \
           "holds" in skipped
    assert "(landing gear): joined rigidly at its zero angle" in skipped
    from manta.fields import CollisionField
    start = m.craft.position[2]
    assert m.world.fields[CollisionField].planes[0].point[2] == pytest.approx(start + lowest - GROUND_CLEARANCE)
