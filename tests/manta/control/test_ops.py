"""manta.control.ops: each operation gives the same numbers on numpy values (with a batch axis)
as traced on casadi symbols and evaluated."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from manta.control import ops

A = np.array([-1.7, -0.2, 0.0, 0.3, 0.9])
B = np.array([0.5, -2.0, 1.5, 0.25, -0.75])
UNARY = [ops.sqrt, ops.arcsin, ops.arccos, ops.sin, ops.cos, ops.tanh, ops.abs]
BINARY = [ops.minimum, ops.maximum, ops.arctan2, ops.hypot]


def _traced(fn, *args):
    syms = [ca.SX.sym(f"a{i}") for i in range(len(args))]
    f = ca.Function("f", syms, [fn(*syms)])
    return np.array([float(f(*vals)) for vals in zip(*args)])


@pytest.mark.parametrize("fn", UNARY, ids=lambda f: f.__name__)
def test_unary_numbers_and_symbols_agree(fn):
    x = np.abs(A) if fn is ops.sqrt else A / 2 if fn in (ops.arcsin, ops.arccos) else A
    assert np.all(np.isfinite(fn(x)))
    np.testing.assert_allclose(fn(x), _traced(fn, x), rtol=0, atol=1e-15)


@pytest.mark.parametrize("fn", BINARY, ids=lambda f: f.__name__)
def test_binary_numbers_and_symbols_agree(fn):
    np.testing.assert_allclose(fn(A, B), _traced(fn, A, B), rtol=0, atol=1e-15)


def _ulps(got, want):
    return np.max(np.abs(got - want) / np.spacing(np.abs(want)))


def test_the_angles_are_within_2_ulp_of_libm_and_the_same_bits_traced():
    """ops.arctan2 / arcsin / arccos are manta's branch-free ones (no libm call in the tick):
    within 2 ulp of numpy's (libm's) over 9 decades and every octant, with the signed zeros
    and NaN of C's; traced and evaluated by casadi they give the same bits."""
    gen = np.random.default_rng(3)
    y = gen.standard_normal(20000) * 10.0 ** gen.uniform(-4, 5, 20000)
    x = gen.standard_normal(20000) * 10.0 ** gen.uniform(-4, 5, 20000)
    a = np.concatenate([gen.uniform(-1, 1, 20000), 1 - 10.0 ** -gen.uniform(1, 15, 200), [1, -1]])
    assert _ulps(ops.arctan2(y, x), np.arctan2(y, x)) <= 1.0
    assert _ulps(ops.arcsin(a), np.arcsin(a)) <= 2.0
    assert _ulps(ops.arccos(a), np.arccos(a)) <= 2.0
    sy, sx = ca.SX.sym("y"), ca.SX.sym("x")
    f = ca.Function("f", [sy, sx], [ops.arctan2(sy, sx), ops.arcsin(sy)]).map(2000)
    got = [np.array(v).ravel() for v in f(a[None, :2000], x[None, :2000])]
    np.testing.assert_array_equal(got[0], ops.arctan2(a[:2000], x[:2000]))
    np.testing.assert_array_equal(got[1], ops.arcsin(a[:2000]))
    for yy, xx in [(0.0, -0.0), (-0.0, -0.0), (-0.0, 1.0), (0.0, 0.0), (1.0, 0.0), (-2.0, -0.0)]:
        assert str(ops.arctan2(yy, xx)) == str(np.arctan2(yy, xx)), (yy, xx)
    assert np.isnan(ops.arctan2(np.nan, 1.0)) and np.isnan(ops.arctan2(1.0, np.nan))
    assert np.isnan(ops.arcsin(1.5)) and isinstance(ops.arctan2(1.0, 2.0), np.float64)


def test_clip_where_and_component():
    np.testing.assert_array_equal(ops.clip(A, -0.5, 0.5),
                                  _traced(lambda a: ops.clip(a, -0.5, 0.5), A))
    np.testing.assert_array_equal(ops.where(A > 0, A, B),
                                  _traced(lambda a, b: ops.where(a > 0, a, b), A, B))
    v = np.arange(6.0).reshape(2, 3)
    np.testing.assert_array_equal(ops.component(v, 2), [2.0, 5.0])
    s = ca.SX.sym("v", 3)
    assert str(ops.component(s, 1)) == "v_1"
    assert ops.is_symbolic(1.0, s) and not ops.is_symbolic(1.0, v)
