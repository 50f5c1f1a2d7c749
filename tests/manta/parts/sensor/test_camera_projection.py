"""Camera projection against independent references: the bounding box against a brute-force
projection of the ellipsoid's surface, the centroid against the pinhole projection of the
centre, visibility, the intrinsics from hfov, the axis convention, and a gimbal mount."""
from __future__ import annotations

import math

import numpy as np
import pytest

from camera_probe import brute_force_box, matrix, outputs_at, pixel, random_quat, world_with
from manta.parts import BBoxCamera, CentroidCamera, RevoluteJoint
from manta.parts import Mass

W, H = 640.0, 480.0


def _random_scene(rng, *, spread):
    """Rig and drone attitudes/positions with the drone 6..15 m ahead of the camera."""
    q_rig, q_drone = random_quat(rng), random_quat(rng)
    d = rng.uniform(6.0, 15.0)
    lateral = rng.uniform(-spread, spread, size=2) * d
    p_cam = np.array([d, lateral[0], lateral[1]])
    rig_pos = rng.uniform(-3, 3, size=3)
    return q_rig, q_drone, rig_pos, p_cam


def _scene_state(q_rig, q_drone, rig_pos, cam_offset, p_cam):
    R_rig = matrix(q_rig)
    cam_pos = rig_pos + R_rig @ cam_offset
    drone_pos = cam_pos + R_rig @ p_cam
    state = {"rig.position": rig_pos, "rig.attitude": q_rig, "drone.position": drone_pos,
             "drone.attitude": q_drone}
    return state, cam_pos, R_rig, drone_pos


@pytest.fixture(scope="module")
def bbox_tick():
    cam = BBoxCamera("cam", width=W, height=H, hfov_deg=70.0, cx=300.0, cy=250.0, fy=420.0,
                     transform=(0.2, -0.1, 0.05))
    return world_with(cam, semi_axes=(0.9, 0.5, 0.3)).compile(0.01), cam


def test_camera_bbox_matches_brute_force_projection(bbox_tick):
    tick, cam = bbox_tick
    intr = (cam.fx, cam.fy, cam.cx, cam.cy)
    rng = np.random.default_rng(7)
    worst, clamped = 0.0, 0
    for _ in range(12):
        q_rig, q_drone, rig_pos, p_cam = _random_scene(rng, spread=0.9)
        state, cam_pos, R_cam, centre = _scene_state(q_rig, q_drone, rig_pos,
                                                     np.array(cam.transform), p_cam)
        y = outputs_at(tick, state)
        ref = brute_force_box(centre, matrix(q_drone), (0.9, 0.5, 0.3), cam_pos, R_cam, intr)
        ref = np.clip(ref, 0.0, [W, H, W, H])
        got = np.array([y[f"rig.cam.drone_body_{k}"] for k in ("xmin", "ymin", "xmax", "ymax")])
        clamped += int(np.any((ref == 0.0) | (ref == W) | (ref == H)))
        worst = max(worst, float(np.max(np.abs(got - ref))))
        assert y["rig.cam.drone_body_vis"] == 1.0
    assert worst < 1e-6, f"bounding box off the brute-force projection by {worst:.3g} px"
    assert 0 < clamped < 12, "the scenes should include boxes inside and clamped at the border"


def test_camera_bbox_of_sphere_on_axis_closed_form():
    # A sphere of radius r at distance d on the optical axis subtends tan(t) = r / sqrt(d^2-r^2).
    r, d = 0.5, 4.0
    cam = BBoxCamera("cam", width=W, height=H, hfov_deg=90.0)
    tick = world_with(cam, semi_axes=(r, r, r), target_position=(d, 0, 0)).compile(0.01)
    y = outputs_at(tick, {})
    half = cam.fx * r / math.sqrt(d * d - r * r)
    assert y["rig.cam.drone_body_xmin"] == pytest.approx(W / 2 - half, abs=1e-9)
    assert y["rig.cam.drone_body_xmax"] == pytest.approx(W / 2 + half, abs=1e-9)
    assert y["rig.cam.drone_body_ymin"] == pytest.approx(H / 2 - half, abs=1e-9)
    assert y["rig.cam.drone_body_ymax"] == pytest.approx(H / 2 + half, abs=1e-9)


@pytest.fixture(scope="module")
def centroid_tick():
    cam = CentroidCamera("cc", width=1280, height=720, hfov_deg=40.0, cx=650.0,
                         transform=(0.1, 0.3, -0.2))
    return world_with(cam, semi_axes=(2.0, 0.5, 0.3)).compile(0.01), cam


def test_camera_centroid_is_projection_of_centre(centroid_tick):
    tick, cam = centroid_tick
    rng = np.random.default_rng(11)
    for _ in range(10):
        q_rig, q_drone, rig_pos, p_cam = _random_scene(rng, spread=0.3)
        state, *_ = _scene_state(q_rig, q_drone, rig_pos, np.array(cam.transform), p_cam)
        y = outputs_at(tick, state)
        u, v = pixel(p_cam, cam.fx, cam.fy, cam.cx, cam.cy)
        assert y["rig.cc.drone_body_u"] == pytest.approx(u, abs=1e-8)
        assert y["rig.cc.drone_body_v"] == pytest.approx(v, abs=1e-8)
        assert y["rig.cc.drone_body_vis"] == 1.0


def test_camera_convention_axes(centroid_tick):
    tick, cam = centroid_tick
    off = np.array(cam.transform)
    at = lambda p: outputs_at(tick, {"drone.position": off + np.asarray(p, float)})  # noqa: E731
    y = at((8.0, 0.0, 0.0))
    assert (y["rig.cc.drone_body_u"], y["rig.cc.drone_body_v"]) == pytest.approx((cam.cx, cam.cy))
    left, up = at((8.0, 1.0, 0.0)), at((8.0, 0.0, 1.0))
    assert left["rig.cc.drone_body_u"] == pytest.approx(cam.cx - cam.fx / 8.0)  # +y: left
    assert left["rig.cc.drone_body_v"] == pytest.approx(cam.cy)
    assert up["rig.cc.drone_body_v"] == pytest.approx(cam.cy - cam.fy / 8.0)    # +z: up
    assert up["rig.cc.drone_body_u"] == pytest.approx(cam.cx)


@pytest.mark.parametrize("where", [(-10.0, 0.0, 0.0), (-5.0, 3.0, -1.0), (0.5, 4.0, 0.0),
                                   (0.1, 0.0, 0.0)])
def test_camera_target_behind_or_straddling_is_invisible(where):
    """Behind the camera, or crossing the camera plane (no real image ellipse): vis 0, and every
    component reads 0."""
    bb, cc = BBoxCamera("bb"), CentroidCamera("cc", transform=(0.0, 0.0, 0.0))
    w = world_with(bb, semi_axes=(0.6, 0.6, 0.6), target_position=where)
    w.craft("rig").add(cc)
    y = outputs_at(w.compile(0.01), {})
    for cam, comps in (("bb", ("xmin", "ymin", "xmax", "ymax")), ("cc", ("u", "v"))):
        assert y[f"rig.{cam}.drone_body_vis"] == 0.0
        for c in comps:
            assert y[f"rig.{cam}.drone_body_{c}"] == 0.0


def test_camera_visibility_edge_is_the_camera_plane():
    """vis flips where the ellipsoid's nearest point crosses x = 0 (semi-axis a along x)."""
    a = 0.6
    for x, vis in ((a + 1e-6, 1.0), (a - 1e-6, 0.0)):
        tick = world_with(BBoxCamera("bb"), semi_axes=(a, 0.2, 0.2),
                          target_position=(x, 0, 0)).compile(0.01)
        assert outputs_at(tick, {})["rig.bb.drone_body_vis"] == vis


def test_camera_intrinsics_from_hfov():
    cam = CentroidCamera("c", width=1280, height=720, hfov_deg=40.0)
    f = 640.0 / math.tan(math.radians(20.0))
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == pytest.approx((f, f, 640.0, 360.0))
    assert cam.hfov_deg == pytest.approx(40.0)
    # A point on the edge of the field of view lands on the image border.
    tick = world_with(cam, target_position=(5.0, 5.0 * math.tan(math.radians(20.0)), 0)
                      ).compile(0.01)
    assert outputs_at(tick, {})["rig.c.drone_body_u"] == pytest.approx(0.0, abs=1e-9)
    explicit = BBoxCamera("b", fx=500.0, cx=100.0, cy=90.0)
    assert (explicit.fx, explicit.fy, explicit.cx, explicit.cy) == (500.0, 500.0, 100.0, 90.0)
    assert BBoxCamera("b2", fx=500.0, fy=450.0).fy == 450.0


def test_camera_on_gimbal_turns_with_the_joint():
    """A camera on a tilt joint: the optical axis follows the joint angle (pitch down by
    theta about +y sends the axis to (cos, 0, -sin) in the body)."""
    theta = 0.4
    tilt = RevoluteJoint("tilt", axis=(0, 1, 0), transform=(0.3, 0.0, -0.1))
    tilt.add(Mass("gm", mass=0.2, moi=(0.01, 0.01, 0.01)))
    cam = CentroidCamera("cc", transform=(0.1, 0.0, 0.0))
    w = world_with(cam, mount=tilt)
    tick = w.compile(0.01)
    R = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0],
                  [-math.sin(theta), 0, math.cos(theta)]])
    cam_pos = np.array([0.3, 0.0, -0.1]) + R @ np.array([0.1, 0.0, 0.0])
    p_cam = np.array([7.0, 0.8, -0.5])
    y = outputs_at(tick, {"rig.tilt.angle": theta, "drone.position": cam_pos + R @ p_cam})
    u, v = pixel(p_cam, cam.fx, cam.fy, cam.cx, cam.cy)
    assert (y["rig.cc.drone_body_u"], y["rig.cc.drone_body_v"]) == pytest.approx((u, v),
                                                                                  abs=1e-8)


def test_camera_sees_only_other_crafts():
    """An OpticalSource on the camera's own craft is not a target; finalize is idempotent."""
    from manta.parts import OpticalSource
    cam = BBoxCamera("bb")
    w = world_with(cam)
    w.craft("rig").add(OpticalSource("self_box", semi_axes=(1, 1, 1)))
    w.finalize()
    w.finalize()
    assert [e.name for e in cam.targets] == ["drone_body"]
    assert [e.label for e in cam.targets] == [3]


def test_camera_rejects_bad_configuration_listing_every_problem():
    with pytest.raises(ValueError) as e:
        BBoxCamera("bad", width=-1, hfov_deg=200, bbox_sigma=-2.0)
    msg = str(e.value)
    assert "'bad'" in msg and "width" in msg and "hfov_deg" in msg and "sigma" in msg
    with pytest.raises(TypeError, match="pixel_sigma"):
        CentroidCamera("c", noise_sigma=1.0)
    with pytest.raises(ValueError, match="rate"):
        CentroidCamera("c", rate=-3.0)


def test_camera_measures_every_target_by_name():
    from manta import Craft
    from manta.parts import OpticalSource, ProjectiveCamera
    cam, vis_only = CentroidCamera("cc"), ProjectiveCamera("pc")
    w = world_with(cam, target_position=(10.0, 1.0, 0.0))
    w.craft("rig").add(vis_only)
    other = w.add(Craft("blimp", position=(-20.0, 0.0, 5.0)))
    other.add(Mass("m", mass=1.0, moi=(0.1, 0.1, 0.1)))
    other.add(OpticalSource("envelope", semi_axes=(4.0, 1.5, 1.5), label=9))
    y = outputs_at(w.compile(0.01), {})
    assert [e.name for e in cam.targets] == ["drone_body", "blimp_envelope"]
    assert y["rig.cc.drone_body_vis"] == 1.0 and y["rig.cc.blimp_envelope_vis"] == 0.0
    assert y["rig.cc.drone_body_u"] == pytest.approx(cam.cx - cam.fx * 0.1)
    assert sorted(k for k in y if k.startswith("rig.pc.")) == [
        "rig.pc.blimp_envelope_vis", "rig.pc.drone_body_vis"]


def test_camera_jacobian_matches_finite_differences(bbox_tick):
    """The box and centroid are smooth away from the image border and the visibility edge:
    the tick's exact Jacobian (what the EKF linearises with) agrees with central differences."""
    import casadi as ca
    tick, cam = bbox_tick
    rng = np.random.default_rng(3)
    q_rig, q_drone, rig_pos, _ = _random_scene(rng, spread=0.0)
    state, *_ = _scene_state(q_rig, q_drone, rig_pos, np.array(cam.transform),
                             np.array([8.0, 0.4, -0.3]))
    x0 = tick.state.pack(state, base=tick.state.defaults())
    xs = ca.SX.sym("x", tick.state.size)
    y = tick.outputs(0.0, xs, tick.inputs.defaults(), np.zeros(tick.noise.size),
                     tick.params.defaults())
    J = np.array(ca.Function("J", [xs], [ca.jacobian(y, xs)])(x0))
    f = ca.Function("y", [xs], [y])
    h = 1e-6
    fd = np.column_stack([(np.array(f(x0 + h * e)) - np.array(f(x0 - h * e))).ravel() / (2 * h)
                          for e in np.eye(tick.state.size)])
    assert np.all(np.isfinite(J))
    assert np.abs(J).max() > 1.0  # the box moves with the states
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-4)
