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
