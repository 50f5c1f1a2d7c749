"""AirspeedSensor: true airspeed along the pitot, and its pressure noise, against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, DensityField, Sim, World
from manta.fields import FlowField
from manta.parts import AirspeedSensor, Mass

RHO = 1.225


def flying(velocity, *, wind=(0.0, 0.0, 0.0), sigma=0.0, axis=(1.0, 0.0, 0.0)) -> Sim:
    world = World()
    world.add(DensityField(rho=RHO))
    world.add(FlowField(velocity=wind))
    craft = world.add(Craft("c", velocity=velocity))
    craft.add(Mass("body", mass=1.0, moi=(1.0, 1.0, 1.0)))
    craft.add(AirspeedSensor("pitot", axis=axis, pressure_noise_sigma=sigma))
    return Sim(world, dt=0.01, seed=3)


def readings(sim: Sim, n: int) -> np.ndarray:
    return np.array([float(sim.step()["c.pitot.airspeed"]) for _ in range(n)])


def test_airspeed_is_the_true_airspeed_along_the_pitot():
    assert readings(flying((10.0, 0.0, 0.0), wind=(-3.0, 0.0, 0.0)), 1)[0] == \
        pytest.approx(13.0, abs=2e-4)                               # 3 m/s headwind
    assert readings(flying((10.0, 4.0, 0.0)), 1)[0] == pytest.approx(10.0, abs=2e-4)
    assert readings(flying((-5.0, 0.0, 0.0)), 1)[0] == pytest.approx(-5.0, abs=2e-4)
    tilted = flying((10.0, 0.0, 0.0), axis=(1.0, 0.0, 1.0))        # 45 deg to the flow
    assert readings(tilted, 1)[0] == pytest.approx(10.0 / math.sqrt(2), abs=2e-4)


def test_pressure_noise_at_speed_is_sigma_over_rho_u():
    u, sigma = 15.0, 1.0
    got = readings(flying((u, 0.0, 0.0), sigma=sigma), 4000)
    assert got.mean() == pytest.approx(u, abs=0.005)
    assert got.std() == pytest.approx(sigma / (RHO * u), rel=0.06)


def test_at_rest_the_reading_is_the_square_root_of_the_pressure_noise():
    sigma = 1.0
    got = readings(flying((0.0, 0.0, 0.0), sigma=sigma), 4000)
    # |airspeed| = sqrt(2 sigma |z| / rho), z ~ N(0, 1): E sqrt|z| = 2^(1/4) Gamma(3/4) / sqrt(pi)
    e_sqrt = 2 ** 0.25 * math.gamma(0.75) / math.sqrt(math.pi)
    assert np.abs(got).mean() == pytest.approx(math.sqrt(2 * sigma / RHO) * e_sqrt, rel=0.04)
    assert abs(got.mean()) < 0.05, "symmetric about 0"


def test_a_zero_axis_is_refused_naming_the_sensor():
    with pytest.raises(ValueError, match="AirspeedSensor 'p'.*axis"):
        AirspeedSensor("p", axis=(0.0, 0.0, 0.0))
