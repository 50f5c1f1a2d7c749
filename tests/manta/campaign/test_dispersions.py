"""Dispersions: one class per distribution, each drawing its own closed form."""
from __future__ import annotations

import numpy as np
import pytest

from manta.campaign import normal, uniform


def test_dispersions_are_one_class_per_distribution_drawing_their_closed_form():
    """normal/uniform make Normal/Uniform (no kind string to compare); each draws its own
    distribution from the generator: the same numbers numpy's own draws give, per component."""
    from manta.campaign import Dispersion, Normal, Uniform
    n, u = normal([1.0, 2.0], 0.5), uniform(-1.0, [1.0, 3.0])
    assert isinstance(n, Normal) and isinstance(u, Uniform) and isinstance(n, Dispersion)
    assert not hasattr(n, "kind")
    got = n.sample(np.random.default_rng(5), 1000)
    assert got.shape == (1000, 2)
    np.testing.assert_array_equal(got, np.random.default_rng(5).normal([1, 2], 0.5, (1000, 2)))
    np.testing.assert_allclose(got.mean(axis=0), [1.0, 2.0], atol=4 * 0.5 / np.sqrt(1000))
    v = u.sample(np.random.default_rng(6), 1000)
    assert v.shape == (1000, 2) and np.all(v >= -1) and np.all(v < [1.0, 3.0])
    for bad in (lambda: Normal(0.0, -1.0), lambda: normal(0.0, -1.0)):
        with pytest.raises(ValueError, match="sigma must be >= 0"):
            bad()
    with pytest.raises(ValueError, match="need low <= high"):
        Uniform(2.0, 1.0)


def test_a_dispersion_of_ones_own_is_a_subclass():
    """A distribution manta lacks: subclass Dispersion with `sample`; the campaign draws it."""
    from dataclasses import dataclass

    from manta.campaign import Dispersion
    from manta.campaign.dispersions import draw

    @dataclass(frozen=True)
    class Choice(Dispersion):
        values: tuple

        def sample(self, gen, runs):
            return gen.choice(self.values, size=(runs, 1))

    got = draw(Choice((1.4, 1.6)), np.random.default_rng(0), 50, "quad.body.mass")
    assert got.shape == (50, 1) and set(got[:, 0]) == {1.4, 1.6}
