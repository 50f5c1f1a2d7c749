"""ardupilot_gazebo's models (manta/sdf/ardupilot.py): the body axes ArduPilotPlugin's
`<modelXYZToAirplaneXForwardZDown>` gives (the Zephyr's model frame is x left, y back, z up),
a mesh collision resting on its link's inertia box, and the blade propeller whose thrust the
inflow along its axis lowers (liftdrag_plugin.cpp's angle of attack), against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

import manta
from manta.parts import IMU, Collider, Thruster
from manta.sdf import import_sdf
from manta.sdf.ardupilot import BladeThruster, blade_fractions

from .conftest import inertial

A0, CLA, CDA, AREA, RHO, R, W = 0.3, 4.25, 0.10, 0.02, 1.2041, 0.074205, 838.0


def zephyr_like(mesh: bool = False, axes: str = "0 0 0 180 0 -90") -> str:
    """A flying wing laid out as the Zephyr: nose along the model's -y, a pusher propeller on
    a joint about -y at the back, two blades with their cp at +-R along the propeller's z."""
    wing = ("<collision name='body'><geometry><mesh><uri>wing.dae</uri></mesh></geometry>"
            "</collision>" if mesh else "")
    blades = "".join(f"""
      <plugin name='blade{k}' filename='gz-sim-lift-drag-system'><link_name>propeller</link_name>
        <a0>{A0}</a0><cla>{CLA}</cla><cda>{CDA}</cda><alpha_stall>1.4</alpha_stall>
        <cla_stall>-0.025</cla_stall><cda_stall>0</cda_stall><area>{AREA}</area>
        <air_density>{RHO}</air_density><cp>0 0 {s * R}</cp><forward>{-s} 0 0</forward>
        <upward>0 -1 0</upward></plugin>""" for k, s in enumerate((1, -1)))
    return f"""<sdf version='1.9'><model name='z'>
      <link name='wing'>{inertial(1.5, 0.08, 0.39, 0.46, pose='0 -0.12 0 0 0 0')}{wing}
        <collision name='nose'><pose>0 -0.4 0 0 0 0</pose><geometry><box>
          <size>0.1 0.1 0.02</size></box></geometry></collision></link>
      <link name='propeller'><pose degrees='true'>0 0.07 0.008 0 90 0</pose>
        {inertial(0.05, 1e-4, 1e-4, 1e-4)}</link>
      <joint name='propeller_joint' type='revolute'><parent>wing</parent>
        <child>propeller</child><axis><xyz>0 -1 0</xyz></axis></joint>
      <link name='imu_link'>{inertial(0.15, 1e-4, 1e-4, 1e-4)}
        <sensor name='imu_sensor' type='imu'><pose degrees='true'>0 0 0 180 0 -90</pose>
          <update_rate>1000</update_rate></sensor></link>
      <joint name='imu_joint' type='revolute'><parent>wing</parent><child>imu_link</child>
        <axis><xyz>0 0 1</xyz><limit><lower>0</lower><upper>0</upper></limit></axis></joint>
      {blades}
      <plugin name='ArduPilotPlugin' filename='ArduPilotPlugin'>
        <modelXYZToAirplaneXForwardZDown degrees='true'>{axes}</modelXYZToAirplaneXForwardZDown>
        <imuName>imu_link::imu_sensor</imuName>
        <control channel='2'><jointName>propeller_joint</jointName><multiplier>{W}</multiplier>
          <servo_min>1100</servo_min><servo_max>1900</servo_max><type>VELOCITY</type></control>
      </plugin>
    </model></sdf>"""


def test_the_body_axes_are_the_plugins_airplane_frame_turned_to_forward_left_up(write):
    m = import_sdf(write("z.sdf", zephyr_like()))
    # body forward = model -y, left = model +x, up = +z: the nose box (model y -0.4) is ahead
    nose = [p.transform for p in m.craft.parts() if isinstance(p, Collider) and "nose" in p.name]
    assert max(t[0] for t in nose) == pytest.approx(0.45)
    assert {round(t[1], 9) for t in nose} == {-0.05, 0.05}
    # the wing's Iyy (about the model's y, the roll axis) is the body's Ixx
    assert m.body.inertia[0, 0] == pytest.approx(0.39, abs=0.01)
    assert m.body.inertia[1, 1] == pytest.approx(0.08, abs=0.01)
    # the craft starts yawed -90 deg: its forward along the world's -y
    w, x, y, z = m.craft.attitude
    assert (w, x, y, z) == pytest.approx((math.sqrt(0.5), 0, 0, -math.sqrt(0.5)))
    prop = m.craft.part("propeller")
    assert prop.force_quadratic[0] > 0 and abs(prop.force_quadratic[1]) < 1e-9   # pushes ahead
    # the IMU's sensor pose is forward-right-down, as ArduPilotPlugin takes it: no skip
    assert isinstance(m.craft.part("imu"), IMU)
    assert not any("rotated relative to the body" in e.why for e in m.report.not_modelled)
    assert any("forward-right-down, as ArduPilotPlugin" in e.why for e in m.report.approximated)


def test_the_standard_airplane_frame_leaves_the_body_as_the_root_link(write):
    m = import_sdf(write("z.sdf", zephyr_like(axes="0 0 0 180 0 0")))
    nose = [p.transform for p in m.craft.parts() if isinstance(p, Collider) and "nose" in p.name]
    assert min(t[1] for t in nose) == pytest.approx(-0.45)       # the model's axes as they are
    assert m.craft.attitude == pytest.approx((1, 0, 0, 0))


def test_a_mesh_collision_rests_on_the_box_of_its_links_inertia(write):
    m = import_sdf(write("z.sdf", zephyr_like(mesh=True)))
    # a uniform box of mass m with these moments has sides sqrt(6 (Ij + Ik - Ii) / m)
    Ix, Iy, Iz = 0.08, 0.39, 0.46
    sides = [math.sqrt(6 * (Iy + Iz - Ix) / 1.5), math.sqrt(6 * (Ix + Iz - Iy) / 1.5),
             math.sqrt(6 * (Ix + Iy - Iz) / 1.5)]
    body = sorted(p.transform for p in m.craft.parts() if isinstance(p, Collider)
                  and p.name.startswith("body"))
    assert len(body) == 8
    # in the body frame (forward = model -y): centred on the wing's centre of mass, model
    # (0, -0.12, 0) = body (0.12, 0, 0); the model's x side is the body's y
    xs, ys, zs = (sorted({round(t[k], 9) for t in body}) for k in range(3))
    assert xs == pytest.approx([0.12 - sides[1] / 2, 0.12 + sides[1] / 2])
    assert ys == pytest.approx([-sides[0] / 2, sides[0] / 2])
    assert zs == pytest.approx([-sides[2] / 2, sides[2] / 2])
    assert not any("mesh collision is not modelled" in e.why for e in m.report.not_modelled)
    assert any("box of its inertia" in e.why for e in m.report.approximated)
    # outside ArduPilot's models a mesh is still reported, not guessed
    plain = zephyr_like(mesh=True).split("<plugin name='ArduPilotPlugin'")[0] + \
        "</model></sdf>"
    assert any("mesh collision is not modelled" in e.why
               for e in import_sdf(write("p.sdf", plain)).report.not_modelled)


def liftdrag_blades(u: float, V: float) -> tuple[float, float]:
    """Two blades of liftdrag_plugin.cpp at their cp, spun at u W about the axis while the
    propeller moves at V along its thrust: relative speed (U, V), U = u W R, alpha = a0 -
    atan(V / U) (below the stall), lift across the relative wind, drag along it."""
    U = u * W * R
    phi = math.atan2(V, U)
    alpha = A0 - phi
    q = 0.5 * RHO * (U * U + V * V) * AREA
    lift, drag = q * CLA * alpha, q * abs(CDA * alpha)
    return (2 * (lift * math.cos(phi) - drag * math.sin(phi)),
            2 * (lift * math.sin(phi) + drag * math.cos(phi)) * R)


def test_the_blade_propeller_thrust_and_torque_follow_the_inflow(write):
    """The part's force and reaction torque in flight at V along the thrust (still air, a
    cruise, a sink), stepped by Sim from that state, against the blades' closed form."""
    m = import_sdf(write("z.sdf", zephyr_like()), noise=False)
    prop = m.craft.part("propeller")
    assert isinstance(prop, BladeThruster) and isinstance(prop, Thruster)
    full, _ = liftdrag_blades(1.0, 0.0)
    assert math.hypot(*prop.force_quadratic) == pytest.approx(full, rel=1e-9)
    # high above the ground, no wing lift: only the propeller pushes along the body's x (the
    # world's -y), so the forward acceleration over the first tick is T / m
    sim = manta.Sim(m.world, dt=1e-4, backend="vm")
    q = m.craft.name
    for u, V in [(1.0, 0.0), (0.8, 12.0), (0.5, -3.0), (1.0, 25.0)]:
        T, Q = liftdrag_blades(u, V)
        fT, fQ = blade_fractions(prop.coefficients, prop.tip_speed, u, V)
        assert fT * full == pytest.approx(T, rel=1e-9)
        assert fQ * math.hypot(*prop.torque_quadratic) == pytest.approx(Q, rel=1e-9)
        v0 = np.array([0.0, -V, 0.0])
        sim.reset({f"{q}.velocity": v0, f"{q}.position": np.array([0.0, 0.0, 100.0])})
        out = sim.run(1e-4, inputs={f"{q}.propeller.throttle": u})
        dv = (out[f"{q}.velocity"][-1] - v0) / 1e-4
        assert -dv[1] == pytest.approx(T / m.body.mass, rel=2e-3, abs=1e-3), (u, V)
    assert liftdrag_blades(1.0, 25.0)[0] < 0        # past a0 W R the blades brake the craft
