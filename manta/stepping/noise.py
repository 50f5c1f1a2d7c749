"""NoiseDriver: samples every active noise channel from manta's counter-based generator;
`noise_rates`: which ticks read each channel."""
from __future__ import annotations

import numpy as np

from typing import TYPE_CHECKING

from ..runtime import rng
from ..trace.layout import Layout

if TYPE_CHECKING:
    from ..trace.tick import Tick


class NoiseDriver:
    """Noise values (already scaled by each channel's per-tick sigma) for noise block n.

    Block n belongs to time t_n (see `manta.runtime.rng`). Blocks are generated in vectorised chunks
    and cached, so a step costs an index, not a draw. `enabled=False` gives zeros.
    """

    def __init__(self, layout: Layout, *, seed: int = 0, enabled: bool = True,
                 chunk: int = 2048) -> None:
        self.layout = layout
        self.seed = int(seed)
        self.enabled = bool(enabled) and layout.size > 0
        self.sigma = self.sigmas(layout)
        self.chunk = chunk
        self._start = -1
        self._cache = np.zeros((0, layout.size))
        self._zero = np.zeros(layout.size)

    @staticmethod
    def sigmas(layout: Layout) -> np.ndarray:
        """The per-tick sigma of every noise channel of `layout`, in layout order
        (`Layout.component_sigmas`, which the FMU's table reads too)."""
        return layout.component_sigmas()

    def block(self, n: int) -> np.ndarray:
        if not self.enabled:
            return self._zero
        if not (0 <= self._start <= n < self._start + self.chunk):
            self._start = n
            self._cache = self.blocks(n, self.chunk)
        return self._cache[n - self._start]

    def blocks(self, first: int, count: int) -> np.ndarray:
        """(count, nw) noise values for blocks first .. first + count - 1."""
        if not self.enabled:
            return np.zeros((count, self.layout.size))
        return rng.normals_blocks(self.seed, first, count, self.layout.size, sigma=self.sigma)


def noise_rates(tick: Tick) -> np.ndarray:
    """Per noise channel of `tick`, the rate (Hz) of the ticks whose step reads it, 0 for every
    tick: a channel that no new state and no unrated output depends on (in the graph of
    `tick.step`, from casadi's sparsity), and whose dependent outputs share one rate, is read
    only at that rate's publishing ticks, because the held value replaces the output otherwise
    (the 10 Hz GPS's position noise). Noise block n's channel j is then needed only where
    `due(n, dt, rate[j])`: a counter-based number not drawn changes no other number."""
    import casadi as ca

    nw = tick.noise.size
    rates = np.zeros(nw)
    if nw == 0 or tick.output.size == 0:
        return rates
    by_state = np.asarray(np.array(ca.DM(tick.step.sparsity_jac(3, 0), 1)).any(axis=0))
    by_output = np.array(ca.DM(tick.step.sparsity_jac(3, 1), 1)) != 0
    out_rate = tick.output.component_rates()
    for j in range(nw):
        readers = set(out_rate[by_output[:, j]].tolist())
        if not by_state[j] and len(readers) == 1 and 0.0 not in readers:
            rates[j] = readers.pop()
    return rates
