"""The roll-up against closed forms: parallel axis, rotated inertials, and Mass parts that
carry a tensor with products of inertia exactly."""
from __future__ import annotations

import numpy as np
import pytest

from manta.sdf.rigid import RigidBody, as_masses, combine, inertia_of
from manta.sdf.tree import read_tree

from .conftest import inertial


def box(m: float, a: float, b: float, c: float) -> np.ndarray:
    """A solid box's inertia about its centre, sides a, b, c along x, y, z."""
    return m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def test_two_boxes_end_to_end_make_one_long_box():
    # two 1 x 1 x 1 m, 1 kg cubes at x = +-0.5 are one 2 x 1 x 1 m, 2 kg box
    body = combine([(1.0, np.array([-0.5, 0, 0]), box(1, 1, 1, 1)),
                    (1.0, np.array([0.5, 0, 0]), box(1, 1, 1, 1))])
    assert body.mass == 2.0 and body.com == pytest.approx([0, 0, 0])
    assert body.inertia == pytest.approx(box(2, 2, 1, 1))


def test_offset_point_mass_products_of_inertia():
    # m at (x, y, 0) about the common centre: Ixy = -m x y (reduced by the two-body split)
    m1, m2, p = 2.0, 1.0, np.array([0.3, 0.6, 0.0])
    body = combine([(m1, np.zeros(3), np.zeros((3, 3))), (m2, p, np.zeros((3, 3)))])
    mu = m1 * m2 / (m1 + m2)                       # the reduced mass
    assert body.com == pytest.approx(m2 * p / (m1 + m2))
    assert body.inertia[0, 1] == pytest.approx(-mu * p[0] * p[1])
    assert body.inertia[2, 2] == pytest.approx(mu * (p @ p))


def test_mass_parts_carry_a_full_tensor_exactly():
    R = np.array([[np.cos(0.4), -np.sin(0.4), 0], [np.sin(0.4), np.cos(0.4), 0], [0, 0, 1]])
    I = R @ np.diag([0.02, 0.05, 0.06]) @ R.T           # products of inertia ~0.01
    body = RigidBody(1.2, np.array([0.1, -0.2, 0.3]), I)
    masses = as_masses(body)
    assert len(masses) == 7
    back = inertia_of(masses)
    assert back.mass == pytest.approx(1.2) and back.com == pytest.approx(body.com)
    assert back.inertia == pytest.approx(I, abs=1e-15)


def test_small_products_are_dropped_into_one_mass():
    I = np.diag([0.03, 0.03, 0.055])
    I[0, 2] = I[2, 0] = 2.9e-5                      # PX4's iris: its GPS puck, 1e-3 of Izz
    masses = as_masses(RigidBody(1.55, np.zeros(3), I))
    assert len(masses) == 1 and masses[0][2] == pytest.approx((0.03, 0.03, 0.055))


def test_fixed_joint_links_roll_up_as_parallel_axis(write):
    """A read model's links (one of them rotated) against the closed form."""
    from manta.sdf import import_sdf
    p = write("r.sdf", f"""
        <sdf version='1.9'><model name='r'>
          <link name='base_link'>{inertial(1.0, 0.01, 0.02, 0.03)}</link>
          <link name='arm'><pose>0.5 0 0 0 0 1.5707963267948966</pose>
            {inertial(0.5, 0.001, 0.004, 0.005)}</link>
          <joint name='j' type='fixed'><parent>base_link</parent><child>arm</child></joint>
        </model></sdf>""")
    body = import_sdf(p).body
    c = 0.5 * 0.5 / 1.5
    expect = np.diag([0.01, 0.02, 0.03]) + np.diag([0.004, 0.001, 0.005])   # arm turned
    expect += 1.0 * c ** 2 * np.diag([0, 1, 1]) + 0.5 * (0.5 - c) ** 2 * np.diag([0, 1, 1])
    assert body.mass == 1.5 and body.com == pytest.approx([c, 0, 0])
    assert body.inertia == pytest.approx(expect)
    assert read_tree(p).links["arm"].inertial.mass == 0.5
