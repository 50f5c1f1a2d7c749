"""Sensors the bridge adds on the autopilot's behalf: barometer and GPS velocity noise.

Noise is drawn from manta's counter-based generator (`manta.runtime.rng`) keyed by (seed, tick), never
from a stateful generator, so the same seed gives the same stream bit for bit at any pacing
and whatever the order in which crafts are served.
"""
from __future__ import annotations

from dataclasses import dataclass

from manta.runtime import rng

from ..maps import convert

_CHANNELS = 5       # baro pressure, temperature, GPS vn, ve, vd
_STREAM = 0xB41D6E
_BATCH = 1024       # ticks of noise drawn at once (one numpy call instead of one per sample)


@dataclass(frozen=True)
class SynthOptions:
    """Noise of the bridge's own sensors (1-sigma per sample)."""

    baro_noise_pa: float = 1.5
    temperature_noise_c: float = 0.02
    gps_velocity_noise: float = 0.05     # m/s


class Synth:
    """Per-craft synthesised readings at tick n (pure functions of seed, n and the truth)."""

    def __init__(self, options: SynthOptions, *, seed: int, craft_index: int) -> None:
        self.options = options
        self.stream = (int(seed) * 4096 + craft_index) ^ _STREAM
        self._first = -1
        self._rows: list[list[float]] = []

    def _normals(self, n: int) -> list[float]:
        """Block n of this craft's stream (batched: the same numbers as rng.normals(n))."""
        k = n - self._first
        if self._first < 0 or not 0 <= k < _BATCH:
            self._first = n - n % _BATCH
            self._rows = rng.normals_blocks(self.stream, self._first, _BATCH, _CHANNELS).tolist()
            k = n - self._first
        return self._rows[k]

    def baro(self, n: int, alt_msl: float) -> tuple[float, float, float]:
        """(abs_pressure hPa, temperature degC, pressure altitude m) at tick n."""
        w = self._normals(n)
        pa = convert.isa_pressure_pa(alt_msl) + self.options.baro_noise_pa * w[0]
        temp = convert.isa_temperature_c(alt_msl) + self.options.temperature_noise_c * w[1]
        return pa * 0.01, temp, convert.isa_altitude(pa)

    def gps_velocity(self, n: int, v_ned) -> tuple[float, float, float]:
        w = self._normals(n)
        s = self.options.gps_velocity_noise
        return (v_ned[0] + s * w[2], v_ned[1] + s * w[3], v_ned[2] + s * w[4])
