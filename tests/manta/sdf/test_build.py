"""SDF vehicles as parts: the motor model as Thrusters, LiftDrag plugins as LiftDrag panels (on Servos
for control joints), collisions as Colliders, the actuator map, the report, strict."""
from __future__ import annotations

import math

import numpy as np
import pytest

import manta
from manta.parts import IMU, Collider, LiftDrag, RevoluteJoint, Servo, Thruster
from manta.sdf import SdfNotModelled, import_sdf, load_sdf
from manta.sdf.build import GRAVITY, GROUND_CLEARANCE

from . import conftest as kit
from .conftest import inertial


def test_motor_model_becomes_thrusters(write):
    m = import_sdf(write("quad.sdf", kit.quad_text()))
    F = kit.K * kit.W_MAX ** 2
    for i, (x, y, d) in enumerate(kit.ROTORS):
        t = m.craft.part(f"rotor_{i}")
        assert isinstance(t, Thruster)
        spin = 1 if d == "ccw" else -1
        assert t.transform == pytest.approx((x, y, 0.02))
        assert t.force_quadratic == pytest.approx((0, 0, F))
        # the reaction torque: -turningDirection momentConstant F about the rotor's z
        assert t.torque_quadratic == pytest.approx((0, 0, -spin * kit.KM * F))
        assert (t.spin_up_time, t.spin_down_time, t.zero_thrust_speed) == (0.0125, 0.025, 25.0)
    # rotors and the locked IMU joint roll up into the body
    assert m.body.mass == pytest.approx(kit.BODY_MASS + 4 * kit.ROTOR_MASS + 0.015)
    assert not any(isinstance(p, RevoluteJoint) for p in m.craft.parts())


def test_control_channels_are_the_actuator_map(write):
    m = import_sdf(write("quad.sdf", kit.quad_text()))
    amap = m.actuator_map()
    assert sorted(amap) == ["0", "1", "2", "3"]
    # rotor speed = (u + offset) scaling + zero_armed; throttle = speed / maxRotVelocity
    assert amap["2"] == {"input": "quad.rotor_2.throttle", "min": 0.0, "max": 1.0,
                         "scale": pytest.approx(kit.SCALE / kit.W_MAX),
                         "offset": pytest.approx(kit.ZERO_ARMED / kit.W_MAX)}
    assert 'craft = "quad"' in m.actuator_toml() and '0 = { input = "quad.rotor_0.' in \
        m.actuator_toml()


def test_imu_noise_and_place(write):
    m = import_sdf(write("quad.sdf", kit.quad_text()), dt=0.004)
    imu = m.craft.part("imu")
    assert isinstance(imu, IMU) and imu.transform == pytest.approx((0, 0, 0.02))
    assert imu.gyro_noise_sigma == pytest.approx(0.0003394 / math.sqrt(0.004))
    assert imu.accel_bias_sigma == pytest.approx(0.006)


def test_box_collision_corners_and_the_ground(write):
    m = import_sdf(write("quad.sdf", kit.quad_text()))
    corners = sorted(p.transform for p in m.craft.parts() if isinstance(p, Collider))
    assert corners == sorted((sx * 0.2, sy * 0.2, sz * 0.05) for sx in (1, -1)
                             for sy in (1, -1) for sz in (1, -1))
    from manta.fields import CollisionField
    plane = m.world.fields[CollisionField].planes[0]
    assert plane.point[2] == pytest.approx(-0.05 - GROUND_CLEARANCE)


def wing_text(*, rad_to_cl: float = -0.3, channel: bool = True, axis: str = "0 1 0") -> str:
    ch = ("""<plugin name='mavlink_interface' filename='libgazebo_mavlink_interface.so'>
        <control_channels><channel name='aileron'><input_index>5</input_index>
        <input_offset>0</input_offset><input_scaling>0.5</input_scaling>
        <zero_position_disarmed>0</zero_position_disarmed>
        <zero_position_armed>0.1</zero_position_armed>
        <joint_control_type>position</joint_control_type><joint_name>flap_joint</joint_name>
        </channel></control_channels></plugin>""" if channel else "")
    return f"""<sdf version='1.6'><model name='w'>
      <link name='base_link'>{inertial(1.5, 0.2, 0.15, 0.15)}</link>
      <link name='flap'><pose>-0.1 0.4 0 0 0 0</pose>{inertial(1e-8, 1e-9, 1e-9, 1e-9)}</link>
      <joint name='flap_joint' type='revolute'><parent>base_link</parent><child>flap</child>
        <axis><xyz>{axis}</xyz><limit><lower>-0.4</lower><upper>0.5</upper></limit></axis></joint>
      <plugin name='wing' filename='libLiftDragPlugin.so'><link_name>base_link</link_name>
        <a0>0.06</a0><cla>4.75</cla><cda>0.64</cda><alpha_stall>0.34</alpha_stall>
        <cp>-0.05 0.45 0.05</cp><area>0.6</area><forward>1 0 0</forward><upward>0 0 1</upward>
        <control_joint_name>flap_joint</control_joint_name>
        <control_joint_rad_to_cl>{rad_to_cl}</control_joint_rad_to_cl></plugin>
      {ch}
    </model></sdf>"""


def test_liftdrag_becomes_lift_drag_panels_with_a_servo_surface(write):
    m = import_sdf(write("w.sdf", wing_text()))
    fixed, servo = m.craft.part("wing"), m.craft.part("flap_joint")
    surface, base = m.craft.part("wing_surface"), m.craft.part("wing_surface_base")
    assert isinstance(fixed, LiftDrag) and isinstance(servo, Servo)
    assert isinstance(surface, LiftDrag) and surface in servo.children
    assert base in m.craft.root.children
    # the panel keeps all its area and coefficients
    assert fixed.area == 0.6
    assert (fixed.a0, fixed.cla, fixed.cda, fixed.alpha_stall) == (0.06, 4.75, 0.64, 0.34)
    # the control term: turning about +y pitches the panel's nose down (d alpha / d angle =
    # y.(x cross z) = -1), so the turned panel's cla is rad_to_cl / -1; the fixed one cancels
    # its alpha part; neither has drag, moment or stall
    assert surface.cla == pytest.approx(0.3) and base.cla == pytest.approx(-0.3)
    for panel in (surface, base):
        assert (panel.area, panel.a0, panel.cda, panel.cma) == (0.6, 0.0, 0.0, 0.0)
        assert panel.alpha_stall == pytest.approx(math.pi / 2)
    for panel in (fixed, surface, base):
        assert panel.forward == pytest.approx((1, 0, 0)) and panel.upward == pytest.approx(
            (0, 0, 1))
    # the servo turns about the joint axis through the centre of pressure (no hinge moment)
    assert servo.transform == pytest.approx((-0.05, 0.45, 0.05)) and surface.transform == \
        pytest.approx((0, 0, 0)) and base.transform == pytest.approx((-0.05, 0.45, 0.05))
    assert servo.axis == pytest.approx((0, 1, 0)) and servo.max_deflection == 0.4
    # the channel: deflection = (u + offset) scaling + zero_position_armed
    a = m.actuator_map()["5"]
    assert (a["input"], a["scale"], a["offset"], a["min"], a["max"]) == (
        "w.flap_joint.deflection_cmd", 0.5, 0.1, -1.0, 1.0)


def wing_lift(write, text: str, angle: float, V: float = 15.0, alpha: float = 0.0) -> float:
    """The vertical force (N) on the wing at `angle` of its control joint, flying at V with the
    body at angle of attack `alpha`: the traced dynamics, the centre of pressure on the centre
    line (no roll, so the origin accelerates as the centre of mass does)."""
    from parts_probe import accelerations
    text = text.replace("<cp>-0.05 0.45 0.05</cp>", "<cp>-0.05 0 0.05</cp>")
    m = import_sdf(write(f"w{angle}_{alpha}.sdf", text))
    state = {"w.velocity": (V * math.cos(alpha), 0.0, -V * math.sin(alpha)),
             "w.flap_joint.angle": angle, "w.flap_joint.reference": angle}
    acc, _ = accelerations(m.world, "w", state)
    mass = sum(float(p.mass) for p in m.craft.parts() if type(p).__name__ == "Mass")
    return acc[2] * mass + GRAVITY * mass      # the body and the servo's 5 g surface


@pytest.mark.parametrize("angle", [0.1, 0.4])
def test_a_turned_surface_adds_the_plugins_lift(write, angle):
    """Turning the servo by d adds rad_to_cl d q area of lift, as the plugin's
    cl + control_joint_rad_to_cl * angle does, at any deflection: 0.4 rad takes a panel at
    a0 = 0.06 to alpha -0.34, its stall, where a turned copy of the panel would lose
    authority (the PX4 plane's elevator, a0 -0.2, stalled at 8 deg of its 30)."""
    V, rho = 15.0, 1.2041
    q = 0.5 * rho * V * V
    for alpha in (0.0, 0.2):                    # below and near the panel's own stall
        lift0 = wing_lift(write, wing_text(), 0.0, alpha=alpha)
        lift = wing_lift(write, wing_text(), angle, alpha=alpha)
        # (the drag has a vertical part at alpha: the turned term adds no drag; 0.5 %: the
        # servo's 5 g surface puts the centre of mass off the origin, which the pitching
        # moment at alpha 0.2 then accelerates)
        assert lift - lift0 == pytest.approx(-0.3 * angle * q * 0.6 * math.cos(alpha),
                                             rel=1e-3 if alpha == 0 else 5e-3)
    # and at zero deflection the panel's own lift, cla a0 q area
    assert wing_lift(write, wing_text(), 0.0) == pytest.approx(4.75 * 0.06 * q * 0.6,
                                                                rel=1e-3)


def test_undriven_control_joint_is_reported_and_either_sign_is_modelled(write):
    m = import_sdf(write("w1.sdf", wing_text(channel=False)))
    assert m.craft.part("wing").area == 0.6
    assert any("driven by no channel" in e.why for e in m.report.not_modelled)
    with pytest.raises(KeyError):
        m.craft.part("wing_surface")
    # a rad_to_cl of the other sign: the term the other way
    V, rho, d = 15.0, 1.2041, 0.2
    q = 0.5 * rho * V * V
    lift = [wing_lift(write, wing_text(rad_to_cl=0.3), a) for a in (0.0, d)]
    # (0.3 %: the servo's 5 g surface off the origin, as above)
    assert lift[1] - lift[0] == pytest.approx(0.3 * d * q * 0.6, rel=3e-3)


def test_passive_joints(write):
    p = write("arm.sdf", f"""<sdf version='1.7'><model name='a'>
      <link name='base_link'>{inertial(1.0, 0.01, 0.01, 0.01)}</link>
      <link name='pendulum'><pose>0 0 -0.3 0 0 0</pose>{inertial(0.2, 1e-3, 1e-3, 1e-3)}</link>
      <link name='feather'><pose>0 0 0.3 0 0 0</pose>{inertial(1e-6, 1e-9, 1e-9, 1e-9)}</link>
      <joint name='hinge' type='revolute'><parent>base_link</parent><child>pendulum</child>
        <pose>0 0 0.3 0 0 0</pose>
        <axis><xyz>1 0 0</xyz><limit><lower>-1</lower><upper>1</upper></limit>
        <dynamics><damping>0.05</damping><spring_stiffness>3</spring_stiffness></dynamics>
        </axis></joint>
      <joint name='loose' type='continuous'><parent>base_link</parent><child>feather</child>
        <axis><xyz>0 0 1</xyz></axis></joint>
    </model></sdf>""")
    m = import_sdf(p)
    hinge = m.craft.part("hinge")
    assert isinstance(hinge, RevoluteJoint) and hinge.mode == "passive"
    assert hinge.damping == 0.05 and hinge.transform == pytest.approx((0, 0, 0))
    bob = m.craft.part("pendulum_mass")
    assert bob in hinge.children and bob.transform == pytest.approx((0, 0, -0.3))
    why = "\n".join(e.why for e in m.report.not_modelled)
    assert "joint spring (stiffness 3" in why and "joint limits [-1, 1]" in why
    assert "'loose' carries 1e-06 kg" in why          # too light: joined rigidly
    assert m.body.mass == pytest.approx(1.0 + 1e-6)


def test_the_report_names_each_element_once_and_strict_refuses(write):
    p = write("x.sdf", kit.quad_text(extra="""
    <plugin name='ros' filename='libgazebo_ros_control.so'/>"""))
    m = import_sdf(p)
    entries = [e for e in m.report.not_modelled if "libgazebo_ros_control.so" in e.why]
    assert len(entries) == 1
    line = next(i for i, t in enumerate(p.read_text().splitlines(), 1) if "gazebo_ros" in t)
    assert entries[0].where == f"{p}:{line}"
    assert any(e.visual and e.element == "visual" for e in m.report.not_modelled)
    with pytest.raises(SdfNotModelled) as e:
        import_sdf(p, strict=True)
    assert "libgazebo_ros_control.so" in str(e.value) and "visual" not in str(e.value)
    import_sdf(write("ok.sdf", kit.quad_text()), strict=True)     # visual only: allowed


def test_load_sdf_and_load_world_return_the_world(write):
    p = write("quad.sdf", kit.quad_text())
    w = manta.load_sdf(p)
    assert isinstance(w, manta.World) and w.craft("quad") is not None
    assert isinstance(manta.load_world(p), manta.World)


def test_the_parse_is_cached_by_the_files_content(write):
    from manta.sdf import read_tree_cached
    p = write("quad.sdf", kit.quad_text())
    first = read_tree_cached(p)
    assert read_tree_cached(p) is first
    p.write_text(p.read_text().replace("name='quad'", "name='quad2'"))
    assert read_tree_cached(p).name == "quad2"


@pytest.mark.slow
def test_hover_at_the_closed_form_throttle(write):
    """The imported quad (no collisions: a free flight) holds its altitude at the PX4 command
    u = (sqrt(m g / (4 k)) - zero_position_armed) / input_scaling."""
    text = kit.quad_text().replace(
        "<collision name='frame'><geometry><box><size>0.4 0.4 0.1</size></box></geometry>"
        "</collision>", "")
    m = import_sdf(write("hover.sdf", text))
    mass = m.body.mass
    u = (math.sqrt(mass * GRAVITY / (4 * kit.K)) - kit.ZERO_ARMED) / kit.SCALE
    inputs = {e["input"]: e["offset"] + e["scale"] * u for e in m.actuator_map().values()}
    spun = {k.replace(".throttle", ".spin"): v for k, v in inputs.items()}   # rotors at speed
    sim = manta.Sim(m.world, dt=0.004)
    sim.reset(spun)
    traj = sim.run(1.0, inputs=inputs)
    v = traj["quad.velocity"][-1]
    assert abs(v[2]) < 1e-6 and np.linalg.norm(v[:2]) < 1e-6
    # 10 % more command: the thrust grows as the square of the rotor speed
    inputs = {e["input"]: e["offset"] + e["scale"] * 1.1 * u for e in m.actuator_map().values()}
    sim.reset(spun)
    traj = sim.run(0.5, inputs=inputs)
    w = (kit.ZERO_ARMED + kit.SCALE * 1.1 * u)
    thrust = 4 * kit.K * w ** 2
    # the motor model's thrust lapse, (1 - v / 25 m/s), makes the climb m v' = T (1 - v / 25)
    # - m g: v = a / b (1 - exp(-b t)), a = T / m - g, b = T / (25 m); the rotors' 0.0125 s
    # spin-up delays it by about that
    a, b = thrust / mass - GRAVITY, thrust / (25.0 * mass)
    expect = a / b * (1 - math.exp(-b * (0.5 - 0.0125)))
    assert traj["quad.velocity"][-1][2] == pytest.approx(expect, rel=0.01)


def test_ardupilot_controls_and_a_blade_propeller(write):
    p = write("ap.sdf", wing_text(channel=False).replace("</model>", f"""
      <link name='prop'><pose>0.3 0 0 0 0 0</pose>{inertial(0.01, 1e-5, 1e-5, 1e-5)}</link>
      <joint name='prop_joint' type='revolute'><parent>base_link</parent><child>prop</child>
        <axis><xyz>1 0 0</xyz></axis></joint>
      <plugin name='blade' filename='gz-sim-lift-drag-system'><link_name>prop</link_name>
        <forward>0 1 0</forward><upward>1 0 0</upward></plugin>
      <plugin name='ArduPilotPlugin' filename='ArduPilotPlugin'>
        <modelXYZToAirplaneXForwardZDown degrees='true'>0 0 0 180 0 0
        </modelXYZToAirplaneXForwardZDown>
        <control channel='1'><jointName>flap_joint</jointName><multiplier>0.524</multiplier>
          <offset>-0.5</offset><servo_min>1100</servo_min><servo_max>1900</servo_max>
          <type>POSITION</type></control>
        <control channel='2'><jointName>prop_joint</jointName><multiplier>838</multiplier>
          <type>VELOCITY</type></control>
      </plugin>
    </model>"""))
    m = import_sdf(p)
    # cmd = multiplier (raw + offset), raw in [0, 1] from [servo_min, servo_max]
    # ArduPilot's pulse: the band cmd(servo_min) .. cmd(servo_max), 0 with no pulse
    assert m.actuator_map() == {"1": {"input": "w.flap_joint.deflection_cmd",
                                      "min": pytest.approx(-0.262), "max": pytest.approx(0.262),
                                      "pwm_min": 1100.0, "pwm_max": 1900.0, "no_pulse": 0.0}}
    why = "\n".join(e.why for e in m.report.not_modelled)
    assert "LiftDrag on a blade of 'prop_joint'" in why and "'channel 2' spins" in why
    assert "axes are not x forward" not in why          # roll 180: FLU -> FRD, the standard
    assert not any(isinstance(x, RevoluteJoint) and x.name == "prop_joint"
                   for x in m.craft.parts())


def test_a_blade_propeller_is_a_thruster_at_the_liftdrag_closed_form(write):
    """ardupilot_gazebo's propellers: a link spun by a VELOCITY channel with LiftDrag on its two
    blades. In still air each blade's cp moves at w r along its forward (angle of attack a0):
    lift rho (w r)^2 / 2 A cla a0 along upward, drag the same with cda a0 against the motion."""
    a0, cla, cda, area, rho, r, w = 0.3, 4.25, 0.10, 0.002, 1.2041, 0.1, 838.0
    blades = "".join(f"""
      <plugin name='blade{k}' filename='gz-sim-lift-drag-system'><link_name>prop</link_name>
        <a0>{a0}</a0><cla>{cla}</cla><cda>{cda}</cda><alpha_stall>1.4</alpha_stall>
        <area>{area}</area><air_density>{rho}</air_density><cp>0 {sy * r} 0</cp>
        <forward>0 0 {sy}</forward><upward>1 0 0</upward></plugin>""" for k, sy in enumerate((1, -1)))
    p = write("ap.sdf", wing_text(channel=False).replace("</model>", f"""
      <link name='prop'><pose>0.3 0 0 0 0 0</pose>{inertial(0.01, 1e-5, 1e-5, 1e-5)}</link>
      <joint name='prop_joint' type='revolute'><parent>base_link</parent><child>prop</child>
        <axis><xyz>1 0 0</xyz></axis></joint>{blades}
      <plugin name='ArduPilotPlugin' filename='ArduPilotPlugin'>
        <control channel='2'><jointName>prop_joint</jointName><multiplier>{w}</multiplier>
          <servo_min>1100</servo_min><servo_max>1900</servo_max><type>VELOCITY</type></control>
      </plugin>
    </model>"""))
    m = import_sdf(p)
    t = m.craft.part("prop")
    assert isinstance(t, Thruster)
    q = 0.5 * rho * (w * r) ** 2 * area
    assert t.force_quadratic == pytest.approx((2 * q * cla * a0, 0, 0))      # 15.2 N
    # the blades' drag at r resists the spin (+x): the reaction on the body is about -x
    assert t.torque_quadratic == pytest.approx((-2 * q * cda * a0 * r, 0, 0))
    assert m.actuator_map()["2"] == {"input": "w.prop.throttle", "min": 0.0, "max": 1.0,
                                     "pwm_min": 1100.0, "pwm_max": 1900.0, "no_pulse": 0.0}
    assert not any("blade" in e.why for e in m.report.not_modelled)
    # a blade whose cp sits on the axis has no speed: reported, no thrust from it
    lone = write("lone.sdf", p.read_text().replace(f"<cp>0 {-r} 0</cp>", "<cp>0 0 0</cp>"))
    t1 = import_sdf(lone).craft.part("prop")
    assert t1.force_quadratic == pytest.approx((q * cla * a0, 0, 0))
    assert any("does not move along its forward" in e.why
               for e in import_sdf(lone).report.not_modelled)


def test_gz_sensors_with_their_noise_and_pose(write):
    p = write("gz.sdf", f"""<sdf version='1.9'><model name='g'>
      <link name='base_link'>{inertial(2.0, 0.02, 0.02, 0.04)}
        <sensor name='imu_sensor' type='imu'><pose>0.1 0 0.05 0 0 0</pose>
          <update_rate>250</update_rate>
          <imu><angular_velocity><x><noise type='gaussian'><stddev>0.0008</stddev></noise></x>
            <y><noise type='gaussian'><stddev>0.0009</stddev></noise></y></angular_velocity>
            <linear_acceleration><z><noise type='gaussian'><stddev>0.02</stddev></noise></z>
            </linear_acceleration></imu></sensor>
        <sensor name='mag' type='magnetometer'><update_rate>100</update_rate><magnetometer>
          <x><noise type='gaussian'><stddev>1e-7</stddev></noise></x></magnetometer></sensor>
        <sensor name='baro' type='air_pressure'/>
        <sensor name='cam' type='camera'/>
      </link></model></sdf>""")
    m = import_sdf(p)
    imu, mag = m.craft.part("imu"), m.craft.part("mag")
    assert imu.transform == pytest.approx((0.1, 0, 0.05)) and imu.rate == 250.0
    # per published sample: the largest axis' stddev
    assert (imu.gyro_noise_sigma, imu.accel_noise_sigma) == (0.0009, 0.02)
    assert mag.B_noise_sigma == 1e-7 and mag.rate == 100.0
    why = "\n".join(e.why for e in m.report.not_modelled)
    assert "barometer" in why and "a camera sensor is not modelled" in why


def test_the_ground_is_under_a_posed_model(write):
    from manta.fields import CollisionField
    text = kit.quad_text().replace("<model name='quad'>",
                                   "<model name='quad'><pose>0 0 1 0 1.5707963267948966 0</pose>")
    m = import_sdf(write("posed.sdf", text))
    # pitched 90 deg: the box's 0.4 m side is now vertical, its lowest corner 0.2 m down
    assert m.world.fields[CollisionField].planes[0].point[2] == pytest.approx(
        1.0 - 0.2 - GROUND_CLEARANCE)
    assert m.craft.position == pytest.approx((0, 0, 1))
    assert m.craft.attitude == pytest.approx((math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0))


def test_sphere_and_cylinder_contact_points(write):
    p = write("shapes.sdf", f"""<sdf version='1.9'><model name='s'>
      <link name='base_link'>{inertial(1.0, 0.01, 0.01, 0.01)}
        <collision name='ball'><pose>0 0 -0.3 0 0 0</pose><geometry><sphere><radius>0.1</radius>
          </sphere></geometry></collision>
      </link>
      <link name='slider'><pose>0 0 0.5 0 0 0</pose>{inertial(0.3, 1e-3, 1e-3, 1e-3)}
        <collision name='drum'><pose>0.5 0 0 1.5707963267948966 0 0</pose><geometry><cylinder>
          <radius>0.2</radius><length>0.1</length></cylinder></geometry></collision>
      </link>
      <joint name='rail' type='prismatic'><parent>base_link</parent><child>slider</child>
        <axis><xyz>0 0 1</xyz><dynamics><damping>2</damping></dynamics></axis></joint>
    </model></sdf>""")
    m = import_sdf(p)
    from manta.parts import PrismaticJoint
    rail = m.craft.part("rail")
    assert isinstance(rail, PrismaticJoint) and rail.damping == 2.0 and rail.axis == (0, 0, 1)

    def points(parts):
        return np.array(sorted(tuple(round(float(x), 9) for x in c.transform) for c in parts
                               if isinstance(c, Collider)))
    # the ball's 6 poles on the body; the drum's 8 rim points (turned 90 deg about x: its axis
    # along y) on the slider, relative to the joint (at the slider's origin)
    ball = [(0, 0, -0.4), (0, 0, -0.2), (0.1, 0, -0.3), (-0.1, 0, -0.3), (0, 0.1, -0.3),
            (0, -0.1, -0.3)]
    drum = [(0.5 + dx, sy * 0.05, dz) for sy in (1, -1)
            for dx, dz in ((0.2, 0), (-0.2, 0), (0, 0.2), (0, -0.2))]
    np.testing.assert_allclose(points(m.craft.root.children), np.array(sorted(ball)),
                               atol=1e-9)
    np.testing.assert_allclose(points(rail.children), np.array(sorted(drum)), atol=1e-9)


def test_noise_off_as_a_model_files_build(write):
    p = write("quad.sdf", kit.quad_text())
    imu = manta.load_world(p, noise=False).craft("quad").part("imu")
    assert (imu.gyro_noise_sigma, imu.accel_noise_sigma, imu.gyro_bias_sigma) == (0.0, 0.0, 0.0)
    assert manta.load_sdf(p).craft("quad").part("imu").gyro_noise_sigma > 0


def test_a_plugin_naming_a_missing_link_is_an_error(write):
    from manta.sdf import SdfError
    p = write("ghost.sdf", kit.quad_text().replace("<linkName>rotor_2</linkName>",
                                                   "<linkName>rotor_9</linkName>"))
    with pytest.raises(SdfError) as e:
        import_sdf(p)
    assert len(e.value.problems) == 1
    assert "libgazebo_motor_model.so 'motor_2': no link 'rotor_9'" in str(e.value)
    assert str(e.value.problems[0]).startswith(f"{p}:")
