"""IMU, DVL, Magnetometer and PositionSensor: readings against closed forms, noise statistics
(Allan-deviation slopes for the IMU), rates and validation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import DensityField, FlowField, GravityField, MagneticField, Sim
from manta.parts import DVL, IMU, Magnetometer, MagneticSource, PointBuoy, PositionSensor

from parts_probe import body, quat_about, rotation_matrix, world_with

G = 9.81
MU0_4PI = 1e-7


def initial_outputs(world, **kw):
    return Sim(world, kw.pop("dt", 0.01), noise=False).outputs


# -- IMU -----------------------------------------------------------------------------------------
def test_imu_reads_specific_force_free_fall_zero_supported_minus_g():
    q = quat_about((1, -2, 0.5), 1.1)
    w = world_with(GravityField())
    body(w, parts=[IMU("imu")], attitude=q)
    y = initial_outputs(w)
    np.testing.assert_allclose(y["c.imu.accel"], 0.0, atol=1e-12)        # free fall
    np.testing.assert_allclose(y["c.imu.gyro"], 0.0, atol=1e-15)
    # Held by neutral buoyancy: the accelerometer reads the support, R^T (0, 0, +g).
    w = world_with(GravityField(), DensityField(rho=1000.0))
    body(w, mass=1.0, parts=[IMU("imu"), PointBuoy("buoy", volume=1e-3)], attitude=q)
    np.testing.assert_allclose(initial_outputs(w)["c.imu.accel"],
                               rotation_matrix(q).T @ [0, 0, G], atol=1e-12)


def test_imu_off_centre_on_a_spinning_craft_reads_the_centripetal_term():
    omega, r = np.array([0.0, 0.0, 3.0]), np.array([0.2, 0.1, 0.0])
    w = world_with()
    body(w, parts=[IMU("imu", transform=tuple(r))], angular_velocity=tuple(omega))
    y = initial_outputs(w)
    np.testing.assert_allclose(y["c.imu.accel"], np.cross(omega, np.cross(omega, r)),
                               atol=1e-12)
    np.testing.assert_allclose(y["c.imu.gyro"], omega, atol=1e-15)


def test_imu_sigma_zero_adds_nothing_and_random_walks_add_bias_states():
    w0 = world_with()
    body(w0, parts=[IMU("imu")])
    t0 = w0.compile(0.01)
    assert t0.noise.size == 0
    assert not [s for s in t0.state.slots if s.part == "c.imu"]
    w1 = world_with()
    body(w1, parts=[IMU("imu", gyro_bias_sigma=1e-4, accel_noise_sigma=0.02)])
    t1 = w1.compile(0.01)
    assert [s.name for s in t1.state.slots if s.part == "c.imu"] == ["c.imu.gyro_bias"]
    assert t1.state["c.imu.gyro_bias"].kind == "R3"
    assert set(t1.noise.names) == {"c.imu.accel_noise", "c.imu.gyro_bias_driver"}
    assert t1.noise["c.imu.gyro_bias_driver"].frame == "CraftFrame"
    imu = w1.craft("c").part("imu")
    np.testing.assert_allclose(imu.noise_R("accel_noise"), 0.02 ** 2 * np.eye(3))


def allan_deviation(y: np.ndarray, m: int) -> float:
    """Overlapping Allan deviation of samples `y` (one axis) at cluster size m."""
    c = np.concatenate([[0.0], np.cumsum(y)])
    avg = (c[m:] - c[:-m]) / m
    d = avg[m:] - avg[:-m]
    return math.sqrt(0.5 * np.mean(d * d))


def test_imu_allan_deviation_slopes_white_noise_and_random_walk():
    # White (per-tick sigma_w): sigma_A(tau) = sigma_w sqrt(dt / tau), slope -1/2.
    # Random walk (density sigma_b): sigma_A(tau) = sigma_b sqrt(tau / 3), slope +1/2.
    dt, sw, sb = 0.01, 0.05, 2e-3
    w = world_with()
    body(w, parts=[IMU("imu", gyro_noise_sigma=sw, accel_bias_sigma=sb)])
    traj = Sim(w, dt, seed=11).run(3000.0, record=["c.imu.gyro", "c.imu.accel"])
    gyro, accel = traj["c.imu.gyro"][1:], traj["c.imu.accel"][1:]
    ms = np.array([1, 4, 16, 64, 256])
    for axis in range(3):
        ad = np.array([allan_deviation(gyro[:, axis], m) for m in ms])
        slope = np.polyfit(np.log(ms), np.log(ad), 1)[0]
        assert slope == pytest.approx(-0.5, abs=0.03)
        np.testing.assert_allclose(ad, sw * np.sqrt(1.0 / ms), rtol=0.05)
    ms = np.array([64, 128, 256, 512, 1024])
    slopes = []
    for axis in range(3):
        ad = np.array([allan_deviation(accel[:, axis], m) for m in ms])
        slopes.append(np.polyfit(np.log(ms), np.log(ad), 1)[0])
        np.testing.assert_allclose(ad, sb * np.sqrt(ms * dt / 3), rtol=0.3)
    assert np.mean(slopes) == pytest.approx(0.5, abs=0.08)


def test_imu_rate_is_validated():
    with pytest.raises(ValueError, match=r"IMU 'imu': rate must be a positive number of Hz"):
        IMU("imu", rate=0.0)
    with pytest.raises(ValueError, match=r"gyro_noise_sigma must be a finite number >= 0"):
        IMU("imu", gyro_noise_sigma=-1.0)


# -- DVL -----------------------------------------------------------------------------------------
def test_dvl_reads_body_frame_ground_velocity_of_its_mount_point():
    q = quat_about((0.2, 1, -0.4), 0.8)
    v, omega, r = np.array([1.0, -2.0, 0.5]), np.array([0.3, -0.2, 0.9]), np.array([0.4, 0, -0.2])
    w = world_with(FlowField(velocity=(0.5, 0.5, 0.0)))     # a current does not enter
    body(w, parts=[DVL("dvl", transform=tuple(r))], attitude=q, velocity=tuple(v),
         angular_velocity=tuple(omega))
    y = initial_outputs(w)
    np.testing.assert_allclose(y["c.dvl.velocity"],
                               rotation_matrix(q).T @ v + np.cross(omega, r), atol=1e-12)


def test_dvl_and_position_noise_have_the_declared_sigma():
    w = world_with()
    body(w, parts=[DVL("dvl", velocity_noise_sigma=0.03),
                   PositionSensor("gps", position_noise_sigma=0.5)],
         attitude=quat_about((1, 1, 1), 0.5), position=(1.0, 2.0, 3.0))
    traj = Sim(w, 0.01, seed=5).run(200.0, record=["c.dvl.velocity", "c.gps.position"])
    dv = traj["c.dvl.velocity"][1:]
    dp = traj["c.gps.position"][1:] - [1.0, 2.0, 3.0]
    np.testing.assert_allclose(dv.std(axis=0), 0.03, rtol=0.04)
    np.testing.assert_allclose(dp.std(axis=0), 0.5, rtol=0.04)
    assert np.all(np.abs(dv.mean(axis=0)) < 4 * 0.03 / math.sqrt(len(dv)))
    assert np.all(np.abs(np.corrcoef(dp.T) - np.eye(3)) < 0.05)
    dvl = w.craft("c").part("dvl")
    np.testing.assert_allclose(dvl.noise_R("velocity_noise"), 0.03 ** 2 * np.eye(3))
    assert Sim(w, 0.01).tick.noise["c.gps.position_noise"].frame == "WorldFrame"


# -- Magnetometer --------------------------------------------------------------------------------
def test_magnetometer_reads_the_rotated_world_field():
    B = (1e-5, 2e-5, -4e-5)
    q = quat_about((0, 0, 1), 2.0)
    w = world_with(MagneticField(B=B))
    body(w, parts=[Magnetometer("mag")], attitude=q)
    np.testing.assert_allclose(initial_outputs(w)["c.mag.B"], rotation_matrix(q).T @ B,
                               atol=1e-18)


def dipole(m_world, r, eps):
    r2 = r @ r + eps * eps
    return MU0_4PI * (3 * r * (m_world @ r) / r2 ** 2.5 - m_world / r2 ** 1.5)


def test_magnetometer_adds_every_magnetic_source_dipole():
    B0 = np.array([0.0, 2.1e-5, -4.3e-5])
    qa, qb = quat_about((1, 0, 1), 0.7), quat_about((0, 1, 0), -0.4)
    m1, m2 = np.array([0.05, -0.02, 0.1]), np.array([0.0, 0.0, 0.02])
    pa, pb, s1, s2 = (np.array(x, float) for x in ((0.3, 0.1, 0.0), (0.0, 0.0, 0.2),
                                                   (0.05, 0.0, 0.0), (0.0, -0.1, 0.0)))
    r_mag = np.array([0.0, 0.05, 0.0])
    w = world_with(MagneticField(B=tuple(B0)))
    body(w, "a", parts=[MagneticSource("m1", moment=tuple(m1), eps=0.05, transform=tuple(s1)),
                        MagneticSource("m2", moment=tuple(m2), transform=tuple(s2))],
         position=tuple(pa), attitude=qa)
    body(w, "b", parts=[Magnetometer("mag", transform=tuple(r_mag))], position=tuple(pb),
         attitude=qb)
    Ra, Rb = rotation_matrix(qa), rotation_matrix(qb)
    p_sensor = pb + Rb @ r_mag
    expected = B0 + dipole(Ra @ m1, p_sensor - (pa + Ra @ s1), 0.05) \
        + dipole(Ra @ m2, p_sensor - (pa + Ra @ s2), 1e-3)
    np.testing.assert_allclose(initial_outputs(w)["b.mag.B"], Rb.T @ expected, rtol=1e-10,
                               atol=1e-20)


def test_a_magnet_on_the_same_craft_is_a_fixed_body_frame_offset():
    m, s = np.array([0.0, 0.0, 0.01]), np.array([0.1, 0.0, 0.0])
    readings = []
    for q in (quat_about((0, 0, 1), 0.0), quat_about((1, 2, 3), 1.3)):
        w = world_with()                                      # no MagneticField: only the dipole
        body(w, parts=[Magnetometer("mag"), MagneticSource("motor", moment=tuple(m),
                                                           transform=tuple(s))], attitude=q)
        readings.append(initial_outputs(w)["c.mag.B"])
    np.testing.assert_allclose(readings[0], dipole(m, -s, 1e-3), rtol=1e-12)
    np.testing.assert_allclose(readings[1], readings[0], rtol=1e-9, atol=1e-18)
    np.testing.assert_allclose(readings[0], [0, 0, -1e-6], rtol=1e-3, atol=1e-18)  # ~ -mu0/4pi m/r^3


def test_magnetometer_noise_and_rate_validation():
    w = world_with(MagneticField(B=(0.0, 0.0, 0.0)))
    body(w, parts=[Magnetometer("mag", B_noise_sigma=1e-7)])
    traj = Sim(w, 0.01, seed=2).run(50.0, record=["c.mag.B"])
    np.testing.assert_allclose(traj["c.mag.B"][1:].std(axis=0), 1e-7, rtol=0.06)
    with pytest.raises(ValueError, match=r"Magnetometer 'mag': rate must be a positive"):
        Magnetometer("mag", rate=-5)


def test_magnetic_source_validation():
    with pytest.raises(ValueError, match=r"MagneticSource 'm': moment must be a finite 3-vector"):
        MagneticSource("m", moment=(1, 2))
    with pytest.raises(ValueError, match=r"MagneticSource 'm': eps \(m\) must be a finite"):
        MagneticSource("m", eps=-1.0)


# -- PositionSensor ------------------------------------------------------------------------------
def test_position_sensor_reads_its_mount_point_in_the_world():
    q, p, r = quat_about((1, 0, 0), 0.6), np.array([3.0, -1.0, 2.0]), np.array([0, 0.2, -0.1])
    w = world_with()
    body(w, parts=[PositionSensor("gps", transform=tuple(r))], position=tuple(p), attitude=q)
    np.testing.assert_allclose(initial_outputs(w)["c.gps.position"], p + rotation_matrix(q) @ r,
                               atol=1e-12)


def test_position_sensor_rate_samples_and_holds():
    dt, rate, v = 0.01, 10.0, np.array([1.0, 0.5, 0.0])
    w = world_with()
    body(w, parts=[PositionSensor("gps", rate=rate)], velocity=tuple(v))
    traj = Sim(w, dt).run(1.0)
    n = np.arange(len(traj.t))
    fix = (n // 10) * 10                                       # the last 10 Hz fix at or before n
    np.testing.assert_allclose(traj["c.gps.position"], np.outer(fix * dt, v), atol=1e-12)
    np.testing.assert_array_equal(traj.fresh["c.gps.position"], n % 10 == 0)
    assert Sim(w, dt).tick.output["c.gps.position"].rate == rate


@pytest.mark.parametrize("rate", [0.0, -1.0, "fast", float("inf")])
def test_position_sensor_rate_validation(rate):
    with pytest.raises(ValueError, match=r"PositionSensor 'gps': rate must be a positive number "
                                         r"of Hz or None"):
        PositionSensor("gps", rate=rate)
