"""Noise channels: white-noise sigma, random-walk growth sigma*sqrt(t), graph identity at 0."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.runtime import rng
from manta.parts import IMU, Mass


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

    X, RATIO, R, SALT = rng._ZIG_X, rng._ZIG_RATIO, 3.6541528853610088, 0x5A16C0FFEE5EED01

    def normal(seed, c):
        key = mix(seed % 2**64)
        b = mix(key ^ mix(c))
        for a in range(100):
            i, u = b & 255, 2.0 * U(b) - 1.0
            if abs(u) < RATIO[i]:
                return u * X[i], a
            ka = mix(key ^ mix((SALT + a) & mask))
            u1, u2 = U(mix(ka ^ mix((4 * c + 1) & mask))), U(mix(ka ^ mix((4 * c + 2) & mask)))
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
            b = mix(ka ^ mix((4 * c + 3) & mask))
        raise AssertionError("no draw in 100 attempts")

    paths = set()
    for seed in (0, 7, 2**40 + 5, -3):
        got = rng.normals(seed, 0, 3000)
        for c in range(3000):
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
