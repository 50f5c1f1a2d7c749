"""The codec's conversions against independent constructions (rotation matrices, closed forms)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge.maps import convert

ENU_TO_NED = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], float)
FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


def rotmat(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


unit_quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda v: sum(c * c for c in v) > 1e-3).map(lambda v: tuple(np.array(v) / np.linalg.norm(v)))


@settings(max_examples=200, deadline=None)
@given(unit_quats)
def test_attitude_frd_ned_matches_the_frame_changes(q):
    r_enu_flu = rotmat(q)
    expected = ENU_TO_NED @ r_enu_flu @ FLU_TO_FRD.T
    got = convert.quat_flu_enu_to_frd_ned(q)
    assert got[0] >= 0
    np.testing.assert_allclose(rotmat(got), expected, atol=1e-12)


def test_level_facing_east_is_px4_yaw_90():
    roll, pitch, yaw = convert.euler_frd_ned(convert.quat_flu_enu_to_frd_ned((1, 0, 0, 0)))
    assert roll == pytest.approx(0, abs=1e-12) and pitch == pytest.approx(0, abs=1e-12)
    assert yaw == pytest.approx(math.pi / 2)


def test_vectors_units_and_specific_force():
    assert convert.enu_to_ned((1, 2, 3)) == (2, 1, -3)
    assert convert.flu_to_frd((1, 2, 3)) == (1, -2, -3)
    assert convert.tesla_to_gauss((1e-4, 0, -2e-5)) == pytest.approx((1.0, 0.0, -0.2))
    assert convert.specific_force((0, 0, 0), (0, 0, -9.81)) == (0, 0, 9.81)
    assert convert.to_milli_g((0, 0, -convert.G0)) == (0, 0, -1000)
    assert convert.clamp_int(float("nan"), 0, 5) == 0 and convert.clamp_int(1e9, 0, 5) == 5


@settings(max_examples=100, deadline=None)
@given(st.floats(-2000, 2000), st.floats(-2000, 2000), st.floats(-100, 3000))
def test_tangent_plane_round_trip(e, n, u):
    plane = convert.TangentPlane()
    lat, lon, alt = plane.to_geodetic((e, n, u))
    np.testing.assert_allclose(plane.to_enu(lat, lon, alt), (e, n, u), atol=1e-6)


def test_tangent_plane_scale_at_home():
    plane = convert.TangentPlane()
    lat, lon, alt = plane.to_geodetic((0.0, 100.0, 0.0))
    assert (lat - 47.397742) * 111_200 == pytest.approx(100.0, rel=5e-3)   # ~111.2 km/deg
    assert plane.to_geodetic((0, 0, 0)) == pytest.approx((47.397742, 8.545594, 488.0))
    with pytest.raises(ValueError, match="lat"):
        convert.Home(lat=95.0)


def test_isa_atmosphere():
    assert convert.isa_pressure_pa(0.0) == pytest.approx(101325.0)
    assert convert.isa_pressure_pa(1000.0) == pytest.approx(89875.0, rel=1e-3)
    assert convert.isa_temperature_c(0.0) == pytest.approx(15.0)
    assert convert.isa_temperature_c(488.0) == pytest.approx(11.828)
    assert convert.isa_altitude(convert.isa_pressure_pa(488.0)) == pytest.approx(488.0)


def test_gps_velocity_and_course():
    vel, vn, ve, vd, cog = convert.gps_velocity((3.0, 4.0, -1.0))
    assert (vel, vn, ve, vd) == (500, 300, 400, -100)
    assert cog == round(math.degrees(math.atan2(4, 3)) * 100)
    assert convert.gps_velocity((0.0, -2.0, 0.0))[4] == 27000      # heading west
    assert convert.gps_velocity((0.0, 0.0, 0.0))[4] == 65535       # no course at rest
    assert convert.accuracy_cm(0.3) == 30 and convert.accuracy_cm(float("nan")) == 65535
