"""The noise generator's normals are standard normal and independent, by statistical tests on
10**6 draws (manta.runtime.rng: SplitMix64 per draw, 256-layer ziggurat).

The draws are deterministic (fixed seeds), so these tests never flake; each bound is 5 standard
errors of its statistic, wide enough for any good generator and narrow enough that a biased
layer table, a broken tail or wedge, correlated channels or correlated seeds fail.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from manta.runtime import rng

N_CHANNELS = 18               # the example quadrotor's noise block
N_BLOCKS = 1_000_000 // N_CHANNELS + 1


@pytest.fixture(scope="module")
def draws() -> np.ndarray:
    """(N_BLOCKS, 18) normals of seed 0, the blocks a long quadrotor run reads."""
    return rng.normals_blocks(0, 0, N_BLOCKS, N_CHANNELS)


def _within(value: float, expected: float, standard_error: float, what: str) -> None:
    assert abs(value - expected) < 5 * standard_error, \
        f"{what} = {value:.6g}, expected {expected} +- 5 x {standard_error:.3g}"


def test_moments_are_the_standard_normals(draws):
    x = draws.reshape(-1)
    n = x.size
    _within(x.mean(), 0.0, 1 / np.sqrt(n), "mean")
    _within(x.var(), 1.0, np.sqrt(2 / n), "variance")
    _within(stats.skew(x), 0.0, np.sqrt(6 / n), "skewness")
    _within(stats.kurtosis(x), 0.0, np.sqrt(24 / n), "excess kurtosis")


def test_kolmogorov_smirnov_against_the_normal_cdf(draws):
    x = draws.reshape(-1)
    result = stats.kstest(x, "norm")
    # p is uniform on (0, 1) for a correct generator: 1e-4 fails one good generator in 10**4
    assert result.pvalue > 1e-4, result


@pytest.mark.parametrize("k", [2.0, 3.0, 3.6541528853610088, 4.0])
def test_tail_frequencies(draws, k):
    """P(|x| > k) including beyond the ziggurat's base layer R = 3.654 (the tail path)."""
    x = draws.reshape(-1)
    p = 2 * stats.norm.sf(k)
    got = np.mean(np.abs(x) > k)
    _within(got, p, np.sqrt(p * (1 - p) / x.size), f"P(|x| > {k})")


def test_every_channel_of_a_block_is_standard_normal(draws):
    n = draws.shape[0]
    for j in range(N_CHANNELS):
        _within(draws[:, j].mean(), 0.0, 1 / np.sqrt(n), f"channel {j} mean")
        _within(draws[:, j].var(), 1.0, np.sqrt(2 / n), f"channel {j} variance")


def test_no_correlation_between_draws_channels_or_seeds(draws):
    x = draws.reshape(-1)
    n = x.size
    for lag in (1, 2, N_CHANNELS):     # consecutive draws, channels, the next block's channel
        r = np.corrcoef(x[:-lag], x[lag:])[0, 1]
        _within(r, 0.0, 1 / np.sqrt(n), f"lag-{lag} autocorrelation")
    # batch copy i reads stream seed + i: adjacent seeds must be independent streams
    other = rng.normals_blocks(1, 0, N_BLOCKS, N_CHANNELS).reshape(-1)
    _within(np.corrcoef(x, other)[0, 1], 0.0, 1 / np.sqrt(n), "correlation of seeds 0 and 1")
    # squares too: a shared layer index would correlate |x| across seeds
    _within(np.corrcoef(x * x, other * other)[0, 1], 0.0, 1 / np.sqrt(n),
            "correlation of squares of seeds 0 and 1")


def test_the_numpy_twin_draws_the_same_numbers(draws):
    """normals_blocks may run in C; its pure-numpy form gives the same numbers."""
    twin = rng.normals_blocks_numpy(0, 0, 2000, N_CHANNELS)
    np.testing.assert_allclose(twin, draws[:2000], rtol=4e-16, atol=0)  # libm rounding at most
