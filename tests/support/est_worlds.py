"""Worlds and helpers shared by the estimation tests (the example quadrotor and friends)."""
from __future__ import annotations

import numpy as np

import quadrotor as quadmodel
from manta import Craft, GravityField, World
from manta.estimation import tangent as tg
from manta.parts import Mass, PositionSensor, Thruster

DT = 0.01
ALTITUDE = 10.0  # m: where the quadrotor tests fly, clear of any ground the example may model
ROTOR_INPUTS = [f"quad.{n}.throttle" for n, *_ in quadmodel.ROTORS]

#: Tangent-space initial uncertainty of the EKF tests (standard deviations).
P0_STD = {"quad.position": 0.5, "quad.velocity": 0.2, "quad.attitude": 0.03,
          "quad.angular_velocity": 0.02, "quad.imu.gyro_bias": 0.005,
          "quad.imu.accel_bias": 0.05}


def quad_world(*, noise: bool = True) -> World:
    """The example quadrotor, starting ALTITUDE metres up."""
    world = quadmodel.build(noise=noise)
    world.craft("quad").position = (0.0, 0.0, ALTITUDE)
    return world


def p0() -> dict[str, float]:
    return {k: v ** 2 for k, v in P0_STD.items()}


def draw_truth(tick, P0: np.ndarray, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """A state drawn from N(initial state, P0) on the tangent space."""
    d = rng.multivariate_normal(np.zeros(P0.shape[0]), P0)
    x = tg.boxplus(tick.state, tick.state.defaults(), d)
    return tick.state.unpack(x)


def double_integrator(*, mass: float = 2.0) -> World:
    """A free body (no gravity) pushed along x, y and z by three unit thrusters at its centre."""
    world = World()
    world.add(GravityField(g=(0.0, 0.0, 0.0)))
    c = world.add(Craft("box"))
    c.add(Mass("body", mass=mass, moi=(1.0, 1.0, 1.0)))
    for name, axis in (("tx", (1, 0, 0)), ("ty", (0, 1, 0)), ("tz", (0, 0, 1))):
        c.add(Thruster(name, force=axis))
    c.add(PositionSensor("gps"))  # sigma 0: a noise-free sensor (no R to take)
    return world
