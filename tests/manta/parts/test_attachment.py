"""TrajectoryEndpoint gain behaviour against closed forms, TetherEndpoint, ProcessNoise frames
and statistics, and their validation errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import GravityField, Sim
from manta.ir import Vec3, WorldFrame
from manta.parts import (CompositePart, ProcessNoise, TetherEndpoint, TrajectoryEndpoint,
                         TrajectorySample)

from parts_probe import MOI, accelerations, body, quat_about, rotation_matrix, world_with

G = 9.81


def circle(R: float, W: float, z: float):
    """p = (R cos Wt, R sin Wt, z) with its velocity and acceleration, as IR of the clock."""
    def f(t):
        c, s = (t * W).cos(), (t * W).sin()
        V = Vec3[WorldFrame]
        return TrajectorySample(position=V([c * R, s * R, z]),
                                velocity=V([s * (-R * W), c * (R * W), 0.0]),
                                acceleration=V([c * (-R * W * W), s * (-R * W * W), 0.0]))
    return f


def test_with_feed_forward_the_error_decays_critically_damped():
    # m e'' + kd e' + kp e = 0 with kd = 2 sqrt(kp m): e(t) = e0 (1 + w t) exp(-w t), w = sqrt(kp/m).
    m, kp, R, W = 2.0, 50.0, 1.5, 0.8
    kd = 2 * math.sqrt(kp * m)
    e0 = np.array([0.3, -0.2, 0.1])
    w = world_with(GravityField())
    body(w, mass=m, parts=[TrajectoryEndpoint("tr", trajectory=circle(R, W, 1.0), kp_pos=kp,
                                              kd_pos=kd, mass=m)],
         position=tuple(np.array([R, 0, 1.0]) + e0), velocity=(0, R * W, 0))
    traj = Sim(w, 0.002).run(3.0)
    t = traj.t
    ref = np.stack([R * np.cos(W * t), R * np.sin(W * t), np.ones_like(t)], axis=1)
    wn = math.sqrt(kp / m)
    expected = np.outer((1 + wn * t) * np.exp(-wn * t), e0)
    np.testing.assert_allclose(traj["c.position"] - ref, expected, atol=2e-7)
    np.testing.assert_allclose(traj["c.tr.pos_error"], -expected, atol=2e-7)


def test_without_feed_forward_a_pure_spring_droops_m_g_over_kp():
    m, kp = 1.0, 40.0
    hold = lambda t: TrajectorySample(position=(0.0, 0.0, 2.0))      # noqa: E731
    w = world_with(GravityField())
    body(w, mass=m, parts=[TrajectoryEndpoint("tr", trajectory=hold, kp_pos=kp)],
         position=(0, 0, 2.0))
    traj = Sim(w, 0.01).run(10.0)
    assert traj["c.position"][-1, 2] == pytest.approx(2.0 - m * G / kp, abs=1e-6)


def test_spring_damper_tracks_a_circle_with_the_transfer_function_gain():
    # Zero gravity, no feed-forward: X / X_ref = (kp + i kd W) / (kp - m W^2 + i kd W).
    m, kp, kd, R, W = 1.0, 40.0, 12.0, 1.0, 2.0
    w = world_with()
    body(w, mass=m, parts=[TrajectoryEndpoint("tr", trajectory=circle(R, W, 0.0), kp_pos=kp,
                                              kd_pos=kd)])
    traj = Sim(w, 0.005).run(12.0)
    H = (kp + 1j * kd * W) / (kp - m * W * W + 1j * kd * W)
    late = traj.t > 8.0
    radius = np.linalg.norm(traj["c.position"][late, :2], axis=1)
    np.testing.assert_allclose(radius, R * abs(H), rtol=1e-5)
    phase = np.angle((traj["c.position"][late, 0] + 1j * traj["c.position"][late, 1])
                     * np.exp(-1j * W * traj.t[late]))
    np.testing.assert_allclose(phase, np.angle(H), atol=1e-5)


def test_attitude_spring_turns_the_craft_onto_the_reference_critically_damped():
    I, kp = MOI[2], 8.0
    kd = 2 * math.sqrt(kp * I)
    yaw = 0.6
    q_ref = tuple(quat_about((0, 0, 1), yaw))
    ref = lambda t: TrajectorySample(position=(0, 0, 0), attitude=q_ref)   # noqa: E731
    w = world_with()
    body(w, parts=[TrajectoryEndpoint("tr", trajectory=ref, kp_att=kp, kd_att=kd)])
    traj = Sim(w, 0.002).run(2.0)
    q = traj["c.attitude"]
    angle = 2 * np.arctan2(q[:, 3], q[:, 0])
    wn = math.sqrt(kp / I)
    np.testing.assert_allclose(yaw - angle, yaw * (1 + wn * traj.t) * np.exp(-wn * traj.t),
                               atol=2e-6)
    np.testing.assert_allclose(q[:, 1:3], 0.0, atol=1e-12)


def test_trajectory_endpoint_defaults_follow_the_reference():
    tr = TrajectoryEndpoint("tr", trajectory=lambda t: TrajectorySample(position=(0, 0, 0)))
    assert (tr.kp_pos, tr.kd_pos, tr.kp_att, tr.kd_att, tr.mass) == (40.0, 12.0, 8.0, 4.0, 0.0)


@pytest.mark.parametrize("kwargs, match", [
    ({}, r"`trajectory` must be a callable f\(t\) -> TrajectorySample, got None"),
    ({"trajectory": (0, 0, 1)}, r"`trajectory` must be a callable"),
    ({"trajectory": lambda t: None, "mass": -1.0}, r"mass must be >= 0, got -1.0"),
    ({"trajectory": lambda t: None, "kp_pos": -1.0}, r"kp_pos must be >= 0"),
])
def test_trajectory_endpoint_validation(kwargs, match):
    with pytest.raises(ValueError, match=r"TrajectoryEndpoint\('tr'\): .*" + match):
        TrajectoryEndpoint("tr", **kwargs)


def test_trajectory_must_return_a_sample():
    w = world_with()
    body(w, parts=[TrajectoryEndpoint("tr", trajectory=lambda t: (0.0, 0.0, 1.0))])
    with pytest.raises(TypeError, match=r"TrajectoryEndpoint 'tr': trajectory\(t\) must return "
                                        r"a TrajectorySample, got tuple"):
        w.compile(0.01)


def test_trajectory_endpoint_must_sit_on_the_root_at_the_origin():
    ref = lambda t: TrajectorySample(position=(0, 0, 0))   # noqa: E731
    w = world_with()
    body(w, parts=[TrajectoryEndpoint("tr", trajectory=ref, transform=(0.1, 0, 0))])
    with pytest.raises(ValueError, match=r"mount it on the craft root at the origin"):
        w.finalize()
    w = world_with()
    c = body(w)
    c.add(CompositePart("frame")).add(TrajectoryEndpoint("tr", trajectory=ref))
    with pytest.raises(ValueError, match=r"got parent 'frame'"):
        w.finalize()


# -- TetherEndpoint ------------------------------------------------------------------------------
def test_tether_endpoint_is_a_marker_without_wrench():
    w = world_with(GravityField())
    body(w, parts=[TetherEndpoint("end", transform=(0, 0, -0.5))], velocity=(1.0, 0, 0))
    a, alpha = accelerations(w)
    np.testing.assert_allclose(a, [0, 0, -G], atol=1e-15)
    np.testing.assert_allclose(alpha, 0.0, atol=1e-15)
    assert w.craft("c").part("end").transform == (0.0, 0.0, -0.5)


# -- ProcessNoise --------------------------------------------------------------------------------
def test_process_noise_channels_resolve_to_the_world_frame():
    dt, m = 0.01, 2.0
    q = quat_about((0, 0, 1), 0.5 * math.pi)
    w = world_with()
    body(w, mass=m, parts=[ProcessNoise("pn", force_noise_sigma=0.1, torque_noise_sigma=0.01)],
         attitude=q)
    tick = w.compile(dt)
    assert tick.noise["c.pn.force_noise"].frame == "WorldFrame"
    assert tick.noise["c.pn.torque_noise"].frame == "WorldFrame"
    # A unit world-x force and world-z torque, whatever the craft's heading.
    noise = tick.noise.pack({"c.pn.force_noise": [1.0, 0, 0], "c.pn.torque_noise": [0, 0, 1.0]})
    x0 = tick.state.defaults()
    x1, _ = tick.step(0.0, x0, tick.inputs.defaults(), noise, tick.params.defaults())
    x1 = tick.state.unpack(np.array(x1).ravel())
    np.testing.assert_allclose(x1["c.velocity"], [dt / m, 0, 0], atol=1e-15)
    tau_body = rotation_matrix(q).T @ [0, 0, 1.0]
    np.testing.assert_allclose(x1["c.angular_velocity"], dt * tau_body / np.array(MOI),
                               rtol=1e-9, atol=1e-15)


def test_disturbance_channels_are_declared_unresolved_and_resolve_by_owner():
    from manta.ir import CraftFrame
    from manta.parts import IMU
    decl = ProcessNoise("pn").noise_declarations()["force_noise"]
    assert decl.signal_manifold.frame is None
    assert ProcessNoise.noise_frame is WorldFrame
    assert decl.resolved_signal_manifold(default_frame=ProcessNoise.noise_frame).frame is WorldFrame
    imu_decl = IMU("imu").noise_declarations()["gyro_noise"]
    assert imu_decl.resolved_signal_manifold(default_frame=CraftFrame).frame is CraftFrame


def test_process_noise_drives_velocity_increments_of_sigma_dt_over_m():
    dt, m, sigma = 0.01, 2.0, 3.0
    w = world_with()
    body(w, mass=m, parts=[ProcessNoise("pn", force_noise_sigma=sigma)])
    traj = Sim(w, dt, seed=4).run(100.0, record=["c.velocity"])
    dv = np.diff(traj["c.velocity"], axis=0)
    np.testing.assert_allclose(dv.std(axis=0), sigma * dt / m, rtol=0.05)


def test_process_noise_at_sigma_zero_adds_nothing():
    w = world_with()
    body(w, parts=[ProcessNoise("pn")])
    assert w.compile(0.01).noise.size == 0
    with pytest.raises(ValueError, match=r"force_noise_sigma must be a finite number >= 0"):
        ProcessNoise("pn", force_noise_sigma=-1.0)
