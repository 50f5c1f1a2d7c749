"""The C form of the noise generator equals the numpy form (same algorithm, same libm)."""
from __future__ import annotations

import numpy as np
import pytest

from manta.runtime import backend, rng


def test_c_generator_matches_numpy():
    if backend.compiler() is None:
        pytest.skip("no C compiler, only the numpy generator exists here: apt-get install gcc")
    assert rng._c_fill() is not None, "a C compiler exists but manta_rng_fill.c did not build"
    a = rng.normals_blocks(123, 7, 5000, 13)   # ~800 draws through the ziggurat's slow path
    b = rng.normals_blocks_numpy(123, 7, 5000, 13)
    assert np.allclose(a, b, rtol=1e-14, atol=1e-15)
    assert np.mean(a == b) > 0.999   # bit for bit but for libm's last-digit rounding
    batch = rng.normals_batch(np.array([5, 6, 7]), 11, 4)
    for i, seed in enumerate((5, 6, 7)):
        assert np.allclose(batch[i], rng.normals_blocks_numpy(seed, 11, 1, 4)[0], rtol=1e-14)


def test_normals_are_standard():
    from scipy import stats
    z = rng.normals_blocks(1, 0, 400000, 5).ravel()
    assert abs(z.mean()) < 0.005 and abs(z.std() - 1) < 0.005
    assert stats.kstest(z, "norm").pvalue > 1e-3
    # the ziggurat's tail beyond R = 3.654 (its base layer's own sampler) has the normal mass
    tail = np.mean(np.abs(z) > 3.6541528853610088)
    expected = 2 * stats.norm.sf(3.6541528853610088)
    assert abs(tail - expected) < 5 * np.sqrt(expected / z.size)
    assert np.abs(z).max() > 4.0


def test_the_wedge_test_rounds_alike_in_c_and_numpy():
    """The wedge test's exp is a polynomial in + and * (manta_rng_exp_small, numpy's
    `_exp_small`): within 3e-15 of exp where the test uses it, and the wedge draws of the C and
    the numpy generator equal bit for bit (no libm in between)."""
    a = np.linspace(-0.73, 0.73, 100_001)
    assert np.max(np.abs(rng._exp_small(a) / np.exp(a) - 1.0)) < 3e-15
    if backend.compiler() is None:
        pytest.skip("no C compiler, only the numpy generator exists here: apt-get install gcc")
    first, count, nw = 7, 5000, 13
    c = rng.normals_blocks(123, first, count, nw).ravel()
    twin = rng.normals_blocks_numpy(123, first, count, nw).ravel()
    counters = np.arange(first * nw, (first + count) * nw, dtype=np.uint64)
    bits = rng._bits(rng.seed_key(123), counters)
    layer = (bits & np.uint64(255)).astype(np.intp)
    u = 2.0 * rng._u(bits) - 1.0
    wedge = (np.abs(u) >= rng._ZIG_RATIO[layer]) & (layer > 0)
    assert wedge.sum() > 500
    assert np.array_equal(c[wedge], twin[wedge])
