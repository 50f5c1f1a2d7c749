"""Noise channels: white-noise sigma, random-walk growth sigma*sqrt(t), graph identity at 0."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.ir import CraftFrame, Scalar, Wrench
from manta.parts import IMU, Mass, Output, Part, PartUpdate, WhiteNoise
from manta.runtime import rng
from manta.stepping.noise import noise_rates


def _imu_world(**imu) -> World:
    w = World()
    w.add(GravityField())
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.1, 0.1)))
    c.add(IMU("imu", **imu))
    return w


def test_white_noise_has_the_per_tick_sigma():
    sim = Sim(_imu_world(gyro_noise_sigma=0.02), 0.01, seed=1)
    g = np.array([sim.step()["c.imu.gyro"] for _ in range(20000)])
    assert np.allclose(g.std(axis=0), 0.02, rtol=0.03)
    assert np.abs(g.mean(axis=0)).max() < 4 * 0.02 / np.sqrt(20000)
    # white: successive samples uncorrelated
    r = np.corrcoef(g[:-1, 0], g[1:, 0])[0, 1]
    assert abs(r) < 0.03


def test_random_walk_variance_grows_as_sigma_squared_t():
    sigma, dt, T, runs = 0.05, 0.01, 2.0, 400
    finals = []
    sim = Sim(_imu_world(gyro_bias_sigma=sigma), dt)
    for seed in range(runs):
        sim.reseed(seed)
        traj = sim.run(T, record=["c.imu.gyro_bias"])
        finals.append(traj["c.imu.gyro_bias"][-1])
    finals = np.array(finals)
    expected = sigma * np.sqrt(T)
    assert np.allclose(finals.std(axis=0), expected, rtol=0.12)


def test_reseed_replays_a_seed_exactly():
    sim = Sim(_imu_world(gyro_noise_sigma=0.1), 0.01, seed=3)
    first = [sim.step()["c.imu.gyro"].copy() for _ in range(5)]
    sim.reseed(4)
    other = [sim.step()["c.imu.gyro"].copy() for _ in range(5)]
    sim.reseed(3)
    again = [sim.step()["c.imu.gyro"].copy() for _ in range(5)]
    assert np.array_equal(first, again) and not np.allclose(first, other)


def test_random_walk_adds_bias_state_and_zero_sigma_adds_nothing():
    on = Sim(_imu_world(gyro_bias_sigma=0.01), 0.01).tick
    off = Sim(_imu_world(), 0.01).tick
    assert "c.imu.gyro_bias" in on.state and "c.imu.gyro_bias_driver" in on.noise
    assert "c.imu.gyro_bias" not in off.state and off.noise.size == 0
    # sigma 0 on an explicit channel leaves the graph byte-identical
    zero = Sim(_imu_world(gyro_noise_sigma=0.0, accel_bias_sigma=0.0), 0.01).tick
    assert zero.step.serialize() == off.step.serialize()


def test_generator_is_the_documented_counter_based_algorithm():
    """A scalar, pure-Python reading of the algorithm in manta.runtime.rng's docstring (the 0.2.0
    ziggurat), against the vectorised generator, on draws that take every path."""
    import math
    mask = 2**64 - 1

    def mix(x):
        z = (x + 0x9E3779B97F4A7C15) & mask
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        return z ^ (z >> 31)

    def U(b):
        return ((b >> 11) + 0.5) * 2.0 ** -53

    def bits(k, c):
        return mix((k + c * 0x9E3779B97F4A7C15) & mask)

    X, RATIO, R, SALT = rng._ZIG_X, rng._ZIG_RATIO, 3.6541528853610088, 0x5A16C0FFEE5EED01

    def normal(seed, c):
        key = mix(seed % 2**64)
        b = bits(key, c)
        for a in range(100):
            i, u = b & 255, 2.0 * U(b) - 1.0
            if abs(u) < RATIO[i]:
                return u * X[i], a
            ka = mix(key ^ mix((SALT + a) & mask))
            u1, u2 = U(bits(ka, 4 * c + 1)), U(bits(ka, 4 * c + 2))
            if i == 0:
                x, y = -math.log(u1) / R, -math.log(u2)
                if y + y > x * x:
                    return (-(R + x) if u < 0 else R + x), a + 1
            else:
                xx = u * X[i]
                f0 = math.exp(-0.5 * (X[i] * X[i] - xx * xx))
                f1 = math.exp(-0.5 * (X[i + 1] * X[i + 1] - xx * xx))
                if f1 + u1 * (f0 - f1) < 1.0:
                    return xx, a + 1
            b = bits(ka, 4 * c + 3)
        raise AssertionError("no draw in 100 attempts")

    paths = set()
    for seed in (0, 7, 2**40 + 5, -3):
        got = rng.normals(seed, 0, 4100)
        for c in range(4100):
            want, attempts = normal(seed, c)
            paths.add(min(attempts, 2))
            assert got[c] == pytest.approx(want, abs=1e-15), (seed, c)
    assert paths == {0, 1, 2}   # the fast path, one slow attempt and a retry all checked


def test_noise_validation_errors():
    with pytest.raises(ValueError, match=r"IMU\('imu'\): gyro_noise_sigma must be a finite number >= 0"):
        IMU("imu", gyro_noise_sigma=-1.0)


def test_noise_R_from_declaration():
    imu = IMU("imu", gyro_noise_sigma=0.1)
    assert np.allclose(imu.noise_R("gyro_noise"), 0.01 * np.eye(3))
    with pytest.raises(KeyError, match=r"no Noise slot named 'nope'. Declared: \['accel_bias'"):
        imu.noise_R("nope")


class _Readers(Part):
    """Noise read by outputs of two rates (`both`), by a rated and an unrated output
    (`mixed`), by one 5 Hz output alone (`rated`), and by nothing (`unread`)."""

    held = Output()
    other = Output()
    live = Output()
    alone = Output()
    both = WhiteNoise("R1")
    mixed = WhiteNoise("R1")
    rated = WhiteNoise("R1")
    unread = WhiteNoise("R1")

    def update(self, ctx):
        both, mixed = Scalar.coerce(self.both), Scalar.coerce(self.mixed)
        return PartUpdate(Wrench.zero(CraftFrame),
                          outputs={"held": both + Scalar.coerce(self.rated), "other": both * 2.0,
                                   "live": mixed, "alone": mixed + 1.0},
                          rates={"held": 5.0, "other": 7.0, "alone": 5.0})


def _readers_world() -> World:
    w = _imu_world(gyro_noise_sigma=0.01, gyro_bias_sigma=0.001)
    w.craft("c").add(_Readers("r", both_sigma=0.1, mixed_sigma=0.2, rated_sigma=0.3,
                              unread_sigma=0.4))
    return w


def test_noise_rates_follow_the_graph():
    """Only a channel read by rated outputs of one rate alone is read at that rate: found from
    the step's sparsity (the IMU's bias driver feeds the state, its white noise an unrated
    output), not from the names."""
    tick = _readers_world().compile(0.01)
    rates = dict(zip(tick.noise.names, np.split(noise_rates(tick), np.cumsum(
        [s.size for s in tick.noise.slots])[:-1])))
    assert {k: v.tolist() for k, v in rates.items()} == {
        "c.imu.gyro_noise": [0.0] * 3, "c.imu.gyro_bias_driver": [0.0] * 3,
        "c.r.both": [0.0], "c.r.mixed": [0.0], "c.r.rated": [5.0], "c.r.unread": [0.0]}


def test_a_batch_drawing_rated_noise_at_its_rate_is_the_reference():
    """BatchSim's C tick draws `rated` only for its 5 Hz ticks: the same outputs and states as
    the reference Runtime, which draws every channel every tick."""
    world = _readers_world()
    c = Sim(world, 0.01, batch=9, seed=5, backend="simd")
    vm = Sim(world, 0.01, batch=9, seed=5, backend="vm")
    assert c.backend == "simd"
    for _ in range(60):
        yc, yv = c.step(), vm.step()
        assert all(np.array_equal(yc[k], yv[k]) for k in yv) and c.fresh == vm.fresh
    assert np.array_equal(c.state_vector, vm.state_vector)
