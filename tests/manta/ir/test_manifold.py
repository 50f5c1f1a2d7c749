"""Hypothesis properties of the SO3 manifold and quaternion normalisation."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from manta.ir import CraftFrame, SO3Manifold, WorldFrame
from manta.ir.values import quat_to_matrix

SO3 = SO3Manifold(from_frame=CraftFrame, to_frame=WorldFrame)
finite = st.floats(-1.0, 1.0, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)
quat = st.tuples(finite, finite, finite, finite).filter(
    lambda q: np.linalg.norm(q) > 1e-3).map(lambda q: np.array(q) / np.linalg.norm(q))


@settings(max_examples=200, deadline=None)
@given(quat, vec3)
def test_boxminus_inverts_boxplus(q, d):
    d = d * 3.0  # rotation vectors up to |d| ~ 5 rad < pi * 2
    if np.linalg.norm(d) >= np.pi:
        d = d / np.linalg.norm(d) * 3.0
    back = SO3.boxminus(SO3.boxplus(q, d), q)
    assert np.allclose(back, d, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(quat, quat)
def test_boxplus_of_boxminus_recovers_the_rotation(a, b):
    d = SO3.boxminus(a, b)
    c = SO3.boxplus(b, d)
    assert np.allclose(quat_to_matrix(c), quat_to_matrix(a), atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.tuples(finite, finite, finite, finite).filter(lambda q: np.linalg.norm(q) > 1e-3))
def test_normalize_gives_unit_rotation(q):
    n = SO3.normalize(np.array(q))
    assert abs(np.linalg.norm(n) - 1) < 1e-12
    R = quat_to_matrix(n)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
