"""Poses against closed forms: fixed-axis roll-pitch-yaw, degrees, quaternions, composition."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta.sdf import SdfError
from manta.sdf.poses import Pose, matrix_quat, parse_pose, quat_matrix, rpy_matrix
from manta.sdf.xml import Node


def pose(text: str, **attrib: str) -> Pose:
    return parse_pose(Node("pose", dict(attrib), "p.sdf", 3, text))


def test_yaw_turns_x_into_y_and_rpy_is_fixed_axis():
    R = pose("0 0 0 0 0 1.5707963267948966").R
    assert R @ np.array([1.0, 0, 0]) == pytest.approx([0, 1, 0], abs=1e-12)
    r, p, y = 0.3, -0.4, 1.1
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    assert rpy_matrix(r, p, y) == pytest.approx(Rz @ Ry @ Rx)


def test_degrees_and_quaternion_forms():
    assert pose("1 2 3 0 0 90", degrees="true").R == pytest.approx(rpy_matrix(0, 0, math.pi / 2))
    s = math.sqrt(0.5)
    q = pose("1 2 3 0 0 0.7071067811865476 0.7071067811865476", rotation_format="quat_xyzw")
    assert q.R == pytest.approx(rpy_matrix(0, 0, math.pi / 2)) and q.p == pytest.approx([1, 2, 3])
    assert matrix_quat(quat_matrix(s, 0, 0, s)) == pytest.approx((s, 0, 0, s))


def test_composition_and_inverse():
    a, b = pose("1 0 0 0 0 1.5707963267948966"), pose("1 0 0 0 0 0")
    c = a @ b                       # b's origin is 1 m along a's x, which is world y
    assert c.p == pytest.approx([1, 1, 0])
    assert (c @ c.inverse()).p == pytest.approx([0, 0, 0], abs=1e-12)


def test_bad_pose_names_file_and_line():
    with pytest.raises(SdfError, match=r"p\.sdf:3: <pose>: a pose .* 6 numbers"):
        pose("1 2 3")
