"""Noise channels: white-noise sigma, random-walk growth sigma*sqrt(t), graph identity at 0."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta import rng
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
    # splitmix64 reference values computed by hand for seed 0, draw 0
    def mix(x):
        x = (x + 0x9E3779B97F4A7C15) & (2**64 - 1)
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & (2**64 - 1)
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & (2**64 - 1)
        return z ^ (z >> 31)

    def uniform(seed, c):
        return ((mix(mix(seed) ^ mix(c)) >> 11) + 0.5) * 2.0 ** -53

    import math
    for seed, n in [(0, 0), (7, 3), (2**40 + 5, 123456)]:
        # since 0.2.0 both Box-Muller outputs: number n is pair n // 2's cos (even) or sin (odd)
        k = n // 2
        u1, u2 = uniform(seed, 2 * k), uniform(seed, 2 * k + 1)
        trig = math.sin if n % 2 else math.cos
        z = math.sqrt(-2 * math.log(u1)) * trig(2 * math.pi * u2)
        got = rng.normals(seed, n, 1)[0]
        assert got == pytest.approx(z, abs=1e-15)


def test_noise_validation_errors():
    with pytest.raises(ValueError, match=r"IMU\('imu'\): gyro_noise_sigma must be a finite number >= 0"):
        IMU("imu", gyro_noise_sigma=-1.0)


def test_noise_R_from_declaration():
    imu = IMU("imu", gyro_noise_sigma=0.1)
    assert np.allclose(imu.noise_R("gyro_noise"), 0.01 * np.eye(3))
    with pytest.raises(KeyError, match=r"no Noise slot named 'nope'. Declared: \['accel_bias'"):
        imu.noise_R("nope")
