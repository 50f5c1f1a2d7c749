"""NoiseDriver: samples every active noise channel from manta's counter-based generator."""
from __future__ import annotations

import numpy as np

from ..runtime import rng
from ..trace.layout import Layout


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
        """The per-tick sigma of every noise channel of `layout`, in layout order."""
        return np.concatenate([s.sigma for s in layout.slots]) if layout.size else np.zeros(0)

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
