"""PointBuoy and Collider against closed forms; their validation errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import DensityField, GravityField, Sim
from manta.fields import CollisionField, Plane, Sphere
from manta.parts import Collider, DragSurface, PointBuoy

from parts_probe import MOI, accelerations, body, quat_about, rotation_matrix, world_with

G = 9.81
RHO = 1000.0


# -- PointBuoy -----------------------------------------------------------------------------------
def test_buoy_force_and_torque_at_offset_match_archimedes():
    q = quat_about((1, 1, 0), 0.4)
    r = np.array([0.3, 0.0, 0.2])
    w = world_with(GravityField(), DensityField(rho=RHO))
    body(w, mass=1.0, parts=[PointBuoy("b", volume=2e-3, transform=tuple(r))], attitude=q)
    a, alpha = accelerations(w)
    F_world = np.array([0, 0, RHO * 2e-3 * G])              # -rho V g, g = -G z
    np.testing.assert_allclose(a, F_world / 1.0 + [0, 0, -G], rtol=1e-6, atol=1e-6)
    F_body = rotation_matrix(q).T @ F_world
    np.testing.assert_allclose(alpha, np.cross(r, F_body) / np.array(MOI), rtol=1e-5, atol=1e-6)


def test_neutral_buoyancy_holds_depth():
    V = 2.5e-3
    w = world_with(GravityField(), DensityField(rho=RHO))
    body(w, mass=RHO * V, parts=[PointBuoy("b", volume=V)], position=(0, 0, -3.0))
    traj = Sim(w, 0.01).run(5.0)
    assert np.max(np.abs(traj["c.position"][:, 2] + 3.0)) < 1e-9


def test_buoy_floats_where_displaced_water_balances_weight():
    # Free surface at z = 0 blended over h: rho(z) = rho_w + (rho_a - rho_w)(1 + tanh(z/h))/2.
    # A point buoy of volume V and mass m rests where rho(z*) V = m.
    h, V, m, rho_a = 0.2, 1e-3, 0.6, 1.225
    z_star = h * math.atanh(2 * (RHO - m / V) / (RHO - rho_a) - 1)
    w = world_with(GravityField(), DensityField(rho=RHO, surface=0.0, thickness=h,
                                                rho_above=rho_a))
    body(w, mass=m, parts=[PointBuoy("b", volume=V),
                           DragSurface("damper", force=(-0.01, -0.01, -0.01))],
         position=(0, 0, -0.5))
    traj = Sim(w, 0.01).run(20.0)
    assert traj["c.position"][-1, 2] == pytest.approx(z_star, abs=1e-4)
    assert abs(traj["c.velocity"][-1, 2]) < 1e-4


def test_buoy_volume_must_be_non_negative():
    with pytest.raises(ValueError, match=r"PointBuoy 'b': volume must be >= 0, got -0.001"):
        PointBuoy("b", volume=-1e-3)


# -- Collider ------------------------------------------------------------------------------------
def rest_penetration(m: float, k: float = 5e3, s: float = 1e-4) -> float:
    """k s softplus(delta / s) = m g solved for delta."""
    return s * math.log(math.expm1(m * G / (k * s)))


def ball_world(*, m: float = 0.5, field: CollisionField | None = None, collider=None, **state):
    w = world_with(GravityField(), field or CollisionField())
    body(w, mass=m, parts=[collider or Collider("foot")], **state)
    return w


@pytest.mark.parametrize("dt", [0.002, 0.005])
def test_dropped_ball_comes_to_rest_on_the_plane_without_tunnelling(dt):
    m, h = 0.5, 1.0
    traj = Sim(ball_world(m=m, position=(0, 0, h)), dt).run(4.0)
    z, vz = traj["c.position"][:, 2], traj["c.velocity"][:, 2]
    v_impact = math.sqrt(2 * G * h)
    # An undamped spring bounds the deepest penetration: v sqrt(m / k).
    assert z.min() > -v_impact * math.sqrt(m / 5e3)
    assert z[-1] == pytest.approx(-rest_penetration(m), abs=1e-6)
    assert abs(vz[-1]) < 1e-5
    # The contact dissipates: the first rebound stays below the drop height.
    after = z[np.argmin(z):]
    assert after.max() < 0.5 * h


def test_ball_comes_to_rest_on_a_sphere():
    m = 0.5
    field = CollisionField(planes=[], spheres=[Sphere((0.0, 0.0, 0.0), 1.0)])
    traj = Sim(ball_world(m=m, field=field, position=(0, 0, 2.0)), 0.002).run(4.0)
    np.testing.assert_allclose(traj["c.position"][-1], [0, 0, 1.0 - rest_penetration(m)],
                               atol=1e-6)


def test_viscous_friction_stops_a_sliding_block_exponentially():
    # Resting on the plane, sliding at v0: m dv/dt = -friction v, so v = v0 exp(-friction t / m).
    m, mu, v0 = 0.5, 2.0, 2.0
    w = ball_world(m=m, collider=Collider("foot", friction=mu),
                   position=(0, 0, -rest_penetration(m)), velocity=(v0, 0, 0))
    traj = Sim(w, 0.002).run(1.0)
    expected = v0 * np.exp(-mu * traj.t / m)
    np.testing.assert_allclose(traj["c.velocity"][:, 0], expected, rtol=2e-3, atol=1e-6)
    assert traj["c.velocity"][-1, 0] < 0.05 * v0


def test_rolling_resistance_decelerates_at_c_rr_g_and_stops_in_the_closed_form_distance():
    # A Coulomb force C_rr m g against the motion: v = v0 - C_rr g t, stopping after
    # v0^2 / (2 C_rr g); at rest it stays put (the smoothing fades it in below 0.05 m/s).
    m, crr, v0 = 0.5, 0.05, 2.0
    w = ball_world(m=m, collider=Collider("foot", rolling_resistance=crr),
                   position=(0, 0, -rest_penetration(m)), velocity=(v0, 0, 0))
    traj = Sim(w, 0.002).run(6.0)
    v, x = traj["c.velocity"][:, 0], traj["c.position"][:, 0]
    t_stop = v0 / (crr * G)
    early = traj.t < 0.5 * t_stop                  # above 1 m/s: the smoothing is < 0.2 %
    np.testing.assert_allclose(v[early], v0 - crr * G * traj.t[early], atol=2e-3)
    assert x[-1] == pytest.approx(v0 ** 2 / (2 * crr * G), rel=0.01)
    assert abs(v[-1]) < 1e-3 and np.ptp(x[-100:]) < 1e-4
    # sideways too: the force is along the sliding velocity, whatever its direction
    w = ball_world(m=m, collider=Collider("foot", rolling_resistance=crr),
                   position=(0, 0, -rest_penetration(m)), velocity=(v0 * 0.6, v0 * 0.8, 0))
    traj = Sim(w, 0.002).run(1.0)
    np.testing.assert_allclose(traj["c.velocity"][-1, :2], (v0 - crr * G) * np.array([0.6, 0.8]),
                               atol=2e-3)


def test_frictionless_contact_keeps_sliding():
    m = 0.5
    w = ball_world(m=m, position=(0, 0, -rest_penetration(m)), velocity=(1.0, 0, 0))
    traj = Sim(w, 0.002).run(1.0)
    assert traj["c.velocity"][-1, 0] == pytest.approx(1.0, rel=1e-9)


def test_sliding_sphere_ends_rolling_at_five_sevenths():
    # Angular momentum about the contact point is conserved: v_end = v0 / (1 + I / (m r^2)).
    # The collider is a body-fixed point, so grip hard and look once the slip has died out
    # (rate friction (1/m + r^2/I) = 1400/s), before the foot has turned away from the ground.
    m, r, v0 = 0.5, 0.1, 1.0
    I = 0.4 * m * r * r
    w = world_with(GravityField(), CollisionField())
    body(w, mass=m, moi=(I, I, I), parts=[Collider("foot", friction=200.0, transform=(0, 0, -r))],
         position=(0, 0, r - rest_penetration(m)), velocity=(v0, 0, 0))
    traj = Sim(w, 2e-4).run(0.01)
    v, wy = traj["c.velocity"][-1, 0], traj["c.angular_velocity"][-1, 1]
    assert v == pytest.approx(5.0 / 7.0 * v0, rel=3e-3)   # the foot has turned ~0.07 rad
    assert wy * r == pytest.approx(v, rel=3e-3)          # rolling: no slip at the contact


def test_no_force_at_a_distance_and_no_pull_on_separation():
    m = 0.5
    w = ball_world(m=m, position=(0, 0, 0.01))                 # 1 cm above the ground
    a, _ = accelerations(w)
    np.testing.assert_allclose(a, [0, 0, -G], atol=1e-12)
    # Leaving the surface fast, the damper alone would pull with damping * v / 2 = 125 N; the
    # contact only pushes (what is left is below 0.28 of the 0.05 N clamp scale).
    w = ball_world(m=m, position=(0, 0, 0.0), velocity=(0, 0, 5.0))
    a, _ = accelerations(w)
    assert m * (a[2] + G) > -0.28 * 0.1 * 5e3 * 1e-4
    # Pressing in, the damper adds to the spring.
    w = ball_world(m=m, position=(0, 0, -0.01), velocity=(0, 0, -1.0))
    a, _ = accelerations(w)
    assert m * (a[2] + G) == pytest.approx(5e3 * 0.01 + 50.0 * 1.0, rel=1e-6)


def test_no_collision_field_means_free_fall():
    w = world_with(GravityField())
    body(w, parts=[Collider("foot")], position=(0, 0, -1.0))
    a, _ = accelerations(w)
    np.testing.assert_allclose(a, [0, 0, -G], atol=1e-6)


def test_collider_validation_collects_every_problem():
    with pytest.raises(ValueError) as e:
        Collider("foot", stiffness=-1.0, damping=float("nan"), friction="x",
                 rolling_resistance=-0.1)
    msg = str(e.value)
    assert msg.startswith("Collider 'foot': ")
    for k in ("stiffness", "damping", "friction", "rolling_resistance"):
        assert f"{k} must be a finite number >= 0" in msg


@pytest.mark.parametrize("kwargs, match", [
    ({"planes": ["ground"]}, r"planes\[0\] must be a Plane"),
    ({"spheres": [(0, 0, 0)]}, r"spheres\[0\] must be a Sphere"),
    ({"smoothing": 0.0}, r"smoothing must be a finite length > 0"),
])
def test_collision_field_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CollisionField(**kwargs)


def test_plane_and_sphere_validation():
    with pytest.raises(ValueError, match=r"Plane: normal must be non-zero"):
        Plane((0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match=r"Plane: point must be a finite"):
        Plane((0, 0), (0, 0, 1))
    with pytest.raises(ValueError, match=r"Sphere: radius must be a finite number > 0"):
        Sphere((0, 0, 0), -1.0)
    assert Plane((0, 0, 0), (0, 0, 2.0)).normal == (0.0, 0.0, 1.0)
