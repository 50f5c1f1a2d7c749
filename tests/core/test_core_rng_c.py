"""The C form of the noise generator equals the numpy form (same algorithm, same libm)."""
from __future__ import annotations

import numpy as np
import pytest

from manta import rng


def test_c_generator_matches_numpy():
    if rng._c_fill() is None:
        pytest.skip("no C compiler: only the numpy generator exists here")
    a = rng.normals_blocks(123, 7, 500, 13)
    b = rng.normals_blocks_numpy(123, 7, 500, 13)
    assert np.allclose(a, b, rtol=1e-14, atol=1e-15)
    batch = rng.normals_batch(np.array([5, 6, 7]), 11, 4)
    for i, seed in enumerate((5, 6, 7)):
        assert np.allclose(batch[i], rng.normals_blocks_numpy(seed, 11, 1, 4)[0], rtol=1e-14)


def test_normals_are_standard():
    z = rng.normals_blocks(1, 0, 20000, 5).ravel()
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01
    # tails present but bounded (Box-Muller with U in (0, 1): |z| < 8.6)
    assert 3.5 < np.abs(z).max() < 8.6
