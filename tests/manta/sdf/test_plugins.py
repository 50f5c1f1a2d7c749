"""Each plugin's parameters, its source's defaults, and its required parameters."""
from __future__ import annotations

import math

import pytest

from manta.sdf import SdfError, import_sdf
from manta.sdf.errors import Collector
from manta.sdf.plugins import imu_plugin, liftdrag, mag_plugin, motor
from manta.sdf.tree import PluginRef
from manta.sdf.xml import parse_text

from .conftest import inertial


def ref(xml: str) -> PluginRef:
    return PluginRef(parse_text(xml, file="p.sdf"), "")


def test_motor_model_parameters_and_defaults():
    problems = Collector()
    m = motor(ref("""<plugin name='m' filename='libgazebo_motor_model.so'>
        <jointName>j</jointName><linkName>l</linkName><turningDirection>cw</turningDirection>
        <motorNumber>3</motorNumber><maxRotVelocity>1000</maxRotVelocity></plugin>"""), problems)
    assert not problems.problems and m is not None
    assert (m.direction, m.motor_number, m.max_rot_velocity) == (-1, 3, 1000.0)
    # gazebo_motor_model.h's defaults
    assert (m.motor_constant, m.moment_constant, m.time_constant_up, m.time_constant_down,
            m.max_relative_airspeed) == (8.54858e-06, 0.016, 1 / 80, 1 / 40, 25.0)
    assert m.max_thrust == pytest.approx(8.54858e-06 * 1000 ** 2)


def test_motor_missing_required_parameters_name_file_and_line():
    problems = Collector()
    assert motor(ref("<plugin name='m' filename='libgazebo_motor_model.so'>\n"
                     "<linkName>l</linkName></plugin>"), problems) is None
    text = "\n".join(str(p) for p in problems.problems)
    for tag in ("jointName", "turningDirection", "motorNumber"):
        assert f"missing its required <{tag}>" in text
    assert all(str(p).startswith("p.sdf:1: <plugin>") for p in problems.problems)


def test_liftdrag_parameters_and_defaults():
    problems = Collector()
    s = liftdrag(ref("""<plugin name='w' filename='libLiftDragPlugin.so'><link_name>b</link_name>
        <a0>0.1</a0><cla>4</cla><forward>2 0 0</forward><upward>0 0 1</upward>
        <control_joint_name> flap </control_joint_name><control_joint_rad_to_cl>-0.5
        </control_joint_rad_to_cl></plugin>"""), problems)
    assert s is not None and not problems.problems
    assert (s.a0, s.cla, s.control_joint, s.rad_to_cl) == (0.1, 4.0, "flap", -0.5)
    assert list(s.forward) == [1, 0, 0]                      # normalised
    # liftdrag_plugin.cpp's constructor: cda 0.01, area 1, rho 1.2041, 90 deg stall
    assert (s.cda, s.area, s.air_density, s.alpha_stall) == (0.01, 1.0, 1.2041, math.pi / 2)
    assert liftdrag(ref("<plugin name='w' filename='libLiftDragPlugin.so'/>"), problems) is None
    assert "missing its required <link_name>" in str(problems.problems[-1])


def test_sensor_noise_in_manta_units():
    problems = Collector()
    imu = imu_plugin(ref("""<plugin name='i' filename='libgazebo_imu_plugin.so'><linkName>l
        </linkName><gyroscopeNoiseDensity>0.01</gyroscopeNoiseDensity>
        <accelerometerRandomWalk>0.2</accelerometerRandomWalk></plugin>"""), problems, dt=0.0025)
    assert imu is not None
    assert imu.params["gyro_noise_sigma"] == pytest.approx(0.01 / math.sqrt(0.0025))  # = 0.2
    assert imu.params["accel_noise_sigma"] == pytest.approx(0.00637 / 0.05)        # default
    assert imu.params["accel_bias_sigma"] == 0.2 and imu.params["gyro_bias_sigma"] == 0.0
    mag = mag_plugin(ref("""<plugin name='m' filename='libgazebo_magnetometer_plugin.so'>
        <pubRate>100</pubRate><noiseDensity>0.0004</noiseDensity></plugin>"""), problems)
    assert mag is not None and mag.rate == 100.0
    assert mag.params["B_noise_sigma"] == pytest.approx(0.0004 * 10 * 1e-4)     # gauss -> T


def test_a_parameter_gazebo_cannot_parse_keeps_its_default_and_is_reported(write):
    p = write("typo.sdf", f"""
        <sdf version='1.6'><model name='w'>
          <link name='base_link'>{inertial(1, 0.1, 0.1, 0.1)}</link>
          <plugin name='wing' filename='libLiftDragPlugin.so'><link_name>base_link</link_name>
            <cma>0.0.</cma></plugin>
        </model></sdf>""")
    m = import_sdf(p)       # PX4's standard_vtol has this very typo; Gazebo loads it
    entry = next(e for e in m.report.not_modelled if e.element == "cma")
    assert entry.where == f"{p}:4" and "'0.0.' is not a number" in entry.why
    with pytest.raises(SdfError, match="cma"):
        import_sdf(p, strict=True)
