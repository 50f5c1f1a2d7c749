"""Dispersions: the per-run random values of a campaign, drawn once on the client from its seed.

A dispersion is a `Dispersion` (one class per distribution: `Normal`, `Uniform`; made by
`normal(...)`, `uniform(...)`), a scipy.stats frozen distribution, a callable `f(gen, runs)` or
an array of per-run values.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np


@dataclass(frozen=True)
class Dispersion(ABC):
    """A per-run random value: `sample(gen, runs)` -> (runs, size) array."""

    @abstractmethod
    def sample(self, gen: np.random.Generator, runs: int) -> np.ndarray:
        """(runs, size) values drawn from `gen`."""


def _columns(a: Any, b: Any, runs: int) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """The two parameters as float arrays and the (runs, size) shape they give."""
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    return a, b, (runs, np.broadcast(a, b).size)


@dataclass(frozen=True)
class Normal(Dispersion):
    """Gaussian: `mean` and `sigma` (scalars or one value per component)."""

    mean: Any
    sigma: Any

    def __post_init__(self) -> None:
        if np.any(np.asarray(self.sigma, float) < 0):
            raise ValueError(f"campaign.normal: sigma must be >= 0, got {self.sigma!r}")

    def sample(self, gen: np.random.Generator, runs: int) -> np.ndarray:
        mean, sigma, shape = _columns(self.mean, self.sigma, runs)
        return gen.normal(mean, sigma, size=shape)


@dataclass(frozen=True)
class Uniform(Dispersion):
    """Uniform on [low, high) (scalars or one value per component)."""

    low: Any
    high: Any

    def __post_init__(self) -> None:
        if np.any(np.asarray(self.high, float) < np.asarray(self.low, float)):
            raise ValueError(f"campaign.uniform: need low <= high, got {self.low!r}, "
                             f"{self.high!r}")

    def sample(self, gen: np.random.Generator, runs: int) -> np.ndarray:
        low, high, shape = _columns(self.low, self.high, runs)
        return gen.uniform(low, high, size=shape)


def normal(mean: Any, sigma: Any) -> Normal:
    """Gaussian dispersion (scalars or one value per component)."""
    return Normal(mean, sigma)


def uniform(low: Any, high: Any) -> Uniform:
    """Uniform dispersion on [low, high) (scalars or one value per component)."""
    return Uniform(low, high)


def draw(spec: Any, gen: np.random.Generator, runs: int, name: str) -> np.ndarray:
    """(runs, size) values from a Dispersion, a scipy.stats frozen distribution, a callable
    `f(gen, runs)` or an array of `runs` values."""
    if isinstance(spec, Dispersion):
        v = spec.sample(gen, runs)
    elif hasattr(spec, "rvs"):
        v = spec.rvs(size=runs, random_state=gen)
    elif callable(spec):
        v = spec(gen, runs)
    else:
        v = spec
    a = np.asarray(v, dtype=float)
    rows = a.reshape(runs, -1) if a.ndim >= 1 and a.size and a.shape[0] == runs else None
    if rows is None or not np.all(np.isfinite(rows)):
        raise ValueError(f"campaign: dispersion {name!r} must give {runs} finite values (one per "
                         f"run, shape ({runs},) or ({runs}, size)); got {spec!r}")
    return rows


def promoted(world: Any, dispersions: Mapping[str, Any]) -> tuple:
    """The dispersed names that are parameters (not states) of `world`, to promote."""
    known = set(world.initial_state()) if dispersions else set()
    return tuple(k for k in dispersions if k not in known)


def dispersed_values(build: Callable, dispersions: Mapping[str, Any], runs: int,
                     seed: int, world: Any = None) -> tuple[dict, tuple]:
    """Draw every dispersion once, here, from the campaign seed (the table records them): the
    values by name, and the names that are parameters (not states) to promote (`world`:
    `build()`'s, where the caller has it)."""
    if not dispersions:
        return {}, ()
    world = build() if world is None else world
    parameters = promoted(world, dispersions)
    gen = np.random.default_rng(np.random.SeedSequence([int(seed) % 2 ** 63, 0x6D616E7461]))
    values = {k: draw(spec, gen, runs, k) for k, spec in dispersions.items()}
    if parameters:  # check the names now, with one message, not on every worker
        tick = world.compile(1.0, parameters=parameters)
        layouts = {s.name: s for lay in (tick.state, tick.inputs, tick.params) for s in lay.slots}
        bad = [f"{k!r} takes {layouts[k].size} value(s) per run, got {v.shape[1]}"
               for k, v in values.items() if k in layouts and layouts[k].size != v.shape[1]]
        if bad:
            raise ValueError("campaign: dispersions: " + "; ".join(bad))
    return values, parameters
