"""A plain-Python runner of a duck-typed tick with the semantics of docs/interfaces.md
(latched inputs, held outputs, noise block n at t_n): the spec the FMU is tested against while
the core's Sim is not available, and a cross-check of Sim itself."""
from __future__ import annotations

import numpy as np

from manta.runtime import rng
from manta.stepping.rates import due


def _per_component_rates(layout) -> np.ndarray:
    out = []
    for s in layout.slots:
        out += [s.rate] * s.size
    return np.array(out, dtype=object)


class Reference:
    def __init__(self, tick, *, seed: int = 0, noise: bool = True, params=None, state=None,
                 inputs=None, t0: float = 0.0) -> None:
        self.tick, self.seed, self.noise_on = tick, seed, noise
        self.dt = float(tick.dt)
        self.sigma = np.concatenate([np.broadcast_to(np.asarray(s.sigma, float).reshape(-1),
                                                     (s.size,)) for s in tick.noise.slots]) \
            if tick.noise.size else np.zeros(0)
        self.p = tick.params.pack(params or {})
        self.x = tick.state.pack(state or {})
        self.u = tick.inputs.pack(inputs or {})
        self.u_rates = _per_component_rates(tick.inputs)
        self.y_rates = _per_component_rates(tick.output)
        self.n, self.t0 = 0, t0
        self.u_lat = self.u.copy()
        self.y = self._eval(tick.outputs, t0, self.x, self._noise(0))[0]

    def _noise(self, block: int) -> np.ndarray:
        nw = self.tick.noise.size
        if not self.noise_on or nw == 0:
            return np.zeros(nw)
        return self.sigma * rng.normals(self.seed, block, nw)

    def _eval(self, f, t, x, w):
        res = f(t, x, self.u_lat, w, self.p)
        res = res if isinstance(res, (tuple, list)) else [res]
        return [np.array(r.full()).reshape(-1) for r in res]

    @property
    def t(self) -> float:
        return self.t0 + self.n * self.dt

    def set_inputs(self, values) -> None:
        self.u = self.tick.inputs.pack(values, base=self.u)

    def set_params(self, values) -> None:
        self.p = self.tick.params.pack(values, base=self.p)

    def step(self) -> np.ndarray:
        for j, rate in enumerate(self.u_rates):
            if due(self.n, self.dt, rate):
                self.u_lat[j] = self.u[j]
        x_next, y_fresh = self._eval(self.tick.step, self.t, self.x, self._noise(self.n + 1))
        self.x = x_next
        self.n += 1
        for j, rate in enumerate(self.y_rates):
            if due(self.n, self.dt, rate):
                self.y[j] = y_fresh[j]
        return self.y.copy()
