"""UUVHydrodynamics against gazebo_uuv_plugin.cpp's formulas, evaluated by hand: the damping,
the added mass's Coriolis terms and the buoyancy with its surface fade."""
from __future__ import annotations

import numpy as np
import pytest

from manta import GravityField
from manta.parts import UUVHydrodynamics
from parts_probe import accelerations, body, world_with

M, I = 2.0, 0.1
AM_LIN, AM_ANG = (1.11, 2.8, 2.8), (0.00451, 0.0163, 0.0163)
D_LIN, D_ANG = (5.39, 17.36, 17.36), (0.00114, 0.007, 0.007)


def plugin_wrench(vel: np.ndarray, om: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """gazebo_uuv_plugin's UpdateForcesAndMoments, body frame."""
    u, v, w = vel
    p, q, r = om
    xu, yv, zw = AM_LIN
    kp, mq, nr = AM_ANG
    c_f = np.array([[0, zw * w, -yv * v], [-zw * w, 0, xu * u], [yv * v, -xu * u, 0]])
    c_t = np.array([[0, nr * r, -mq * q], [-nr * r, 0, kp * p], [mq * q, -kp * p, 0]])
    return -np.array(D_LIN) * vel + c_f @ om, -np.array(D_ANG) * om + c_f @ vel + c_t @ om


def hull(**kw):
    w = world_with()
    body(w, mass=M, moi=(I, I, I), parts=[UUVHydrodynamics(
        "uuv", added_mass_linear=AM_LIN, added_mass_angular=AM_ANG, damping_linear=D_LIN,
        damping_angular=D_ANG, **kw)], position=(0.0, 0.0, -5.0))
    return w


def test_damping_and_added_mass_coriolis_are_the_plugins():
    vel, om = np.array([0.8, -0.3, 0.2]), np.array([0.1, -0.2, 0.3])
    acc, alpha = accelerations(hull(), "c", {"c.velocity": tuple(vel),
                                             "c.angular_velocity": tuple(om)})
    force, torque = plugin_wrench(vel, om)
    # the body's own Euler term, om x (I om), is zero for a spherical inertia
    assert acc == pytest.approx(force / M, rel=1e-9, abs=1e-12)
    assert alpha == pytest.approx(torque / I, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("z, scale", [(-5.0, 1.0), (-0.05, 0.75), (0.0, 0.5), (0.05, 0.25),
                                      (0.2, 0.0)])
def test_buoyancy_fades_through_the_surface_as_the_plugin_does(z, scale):
    """compensation x m g up at the centre of buoyancy, times |z - h| / 2h clamped to [0, 1]
    (0 above h = 0.1 m), with gravity the force is (scale 1.1 - 1) m g."""
    w = world_with(GravityField(g=(0.0, 0.0, -9.8)))
    body(w, mass=M, moi=(I, I, I), parts=[UUVHydrodynamics(
        "uuv", buoyancy=1.1 * M * 9.8, cob=(0.0, 0.0, 0.01), height_scale_limit=0.1)],
        position=(0.0, 0.0, z - 0.01))
    acc, alpha = accelerations(w, "c")
    assert acc == pytest.approx((0.0, 0.0, 9.8 * (1.1 * scale - 1.0)), abs=1e-9)
    assert alpha == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_a_rolled_hull_is_righted_by_its_buoyancy_above_the_centre_of_mass():
    """Rolled by phi about x, the buoyancy B at cob (0, 0, c) pitches it back: torque
    -B c sin(phi) about x (body)."""
    phi, B, c = 0.3, 20.0, 0.05
    w = world_with()
    body(w, mass=M, moi=(I, I, I), parts=[UUVHydrodynamics("uuv", buoyancy=B, cob=(0, 0, c))],
         position=(0.0, 0.0, -5.0),
         attitude=(float(np.cos(phi / 2)), float(np.sin(phi / 2)), 0.0, 0.0))
    _, alpha = accelerations(w, "c")
    assert alpha == pytest.approx((-B * c * np.sin(phi) / I, 0.0, 0.0), abs=1e-9)


def test_bad_parameters_are_refused_naming_the_part():
    with pytest.raises(ValueError, match="uuv.*damping_linear must be 3 numbers"):
        UUVHydrodynamics("uuv", damping_linear=(1.0, 2.0))
    with pytest.raises(ValueError, match="height_scale_limit must be non-zero"):
        UUVHydrodynamics("uuv", height_scale_limit=0.0)
