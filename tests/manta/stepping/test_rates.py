"""The rate schedule's vectorised forms (manta/stepping/rates.py) against the scalar rule."""
from __future__ import annotations

import numpy as np
import pytest

from manta.stepping.rates import due, due_mask, due_range


@pytest.mark.parametrize("dt", [0.004, 0.001, 1 / 3, 0.0025, 0.02])
@pytest.mark.parametrize("rate", [None, 10.0, 7.0, 30.0, 1 / 3, 250.0, 333.3])
def test_due_range_is_due_mask_of_consecutive_ticks(dt, rate):
    for n0 in (0, 1, 5, 12345, 10**7 + 3):
        for count in (0, 1, 2, 400):
            got = due_range(n0, count, dt, rate)
            assert got.dtype == bool
            assert np.array_equal(got, due_mask(n0 + np.arange(count), dt, rate))
            assert got.tolist() == [due(n, dt, rate) for n in range(n0, n0 + count)]
