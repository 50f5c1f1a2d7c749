"""Craft.initial_state(): the source of every seeded slot (the seed's contract), and
World.initial_state() and the tick's slot defaults built from it."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.ir import CraftFrame, Wrench
from manta.parts import (IMU, Input, Mass, Part, PartUpdate, RandomWalkNoise, State, Thruster,
                         WhiteNoise)


class _Dial(Part):
    """A State, an Input, an engaged and an inert random walk and a white channel."""

    level = State(0.25)
    knob = Input(0.5)
    drift = RandomWalkNoise("R1", sigma=0.1)
    idle = RandomWalkNoise("R3")                 # sigma 0: inert
    hiss = WhiteNoise("R1", sigma=1.0)

    def update(self, ctx):
        return Wrench.zero(CraftFrame)


def _world(*parts, **craft):
    w = World()
    c = w.add(Craft("c", **craft))
    c.add(Mass("body", mass=2.0, moi=(1.0, 1.0, 1.0)))
    for p in parts:
        c.add(p)
    return w, c


def test_craft_initial_state_seeds_every_slot_that_starts_from_a_value():
    w, c = _world(_Dial("d", level=1.5, knob=-2.0), position=(1.0, 2.0, 3.0),
                  attitude=(2.0, 0.0, 0.0, 0.0))
    seed = c.initial_state()
    assert set(seed) == {"c.position", "c.velocity", "c.attitude", "c.angular_velocity",
                         "c.d.level", "c.d.knob", "c.d.drift"}
    assert np.array_equal(seed["c.position"], [1.0, 2.0, 3.0])
    assert np.array_equal(seed["c.attitude"], [1.0, 0.0, 0.0, 0.0])     # normalised
    assert seed["c.d.level"] == 1.5 and seed["c.d.knob"] == -2.0         # the overrides
    assert isinstance(seed["c.d.level"], np.float64) and seed["c.d.drift"] == 0.0


def test_inputs_seed_at_their_declared_default_or_the_override():
    _, c = _world(_Dial("d"), Thruster("t", throttle=0.3), Thruster("u"))
    seed = c.initial_state()
    assert (seed["c.d.knob"], seed["c.t.throttle"], seed["c.u.throttle"]) == (0.5, 0.3, 0.0)


def test_the_tick_and_the_world_start_from_the_crafts_seeds():
    w, c = _world(_Dial("d", level=1.5), IMU("imu", gyro_bias_sigma=0.01, accel_noise_sigma=0.1))
    other = w.add(Craft("o", velocity=(0.0, 1.0, 0.0)))
    other.add(Mass("m", mass=1.0, moi=(0.1, 0.1, 0.1)))
    w.add(GravityField())
    tick = w.compile(0.01)
    seeds = {**c.initial_state(), **other.initial_state()}
    assert "c.imu.gyro_bias" in seeds and "c.imu.accel_noise" not in seeds
    from_tick = {**tick.state.unpack(tick.state.defaults()),
                 **tick.inputs.unpack(tick.inputs.defaults())}
    world = w.initial_state()
    assert set(world) == set(from_tick) == set(seeds)
    for k in seeds:
        assert np.array_equal(world[k], seeds[k]) and np.array_equal(from_tick[k], seeds[k]), k


def test_an_input_override_is_applied_from_the_first_step():
    # 4 N at throttle 0.5 on 2 kg, no gravity: x = (F / m) t^2 / 2
    w, _ = _world(Thruster("t", force=(8.0, 0.0, 0.0), throttle=0.5))
    sim = Sim(w, 0.01)
    sim.run(1.0)
    assert sim.state["c.position"][0] == pytest.approx(0.5 * (4.0 / 2.0) * 1.0 ** 2, rel=1e-9)


class _OffsetWalk(RandomWalkNoise):
    """A random walk whose bias starts at `start`: the seed comes from initial_state_entries."""

    def __init__(self, *args, start, **kw):
        super().__init__(*args, **kw)
        self.start = start

    def initial_state_entries(self, name, owner):
        return {name: self.start} if self.is_active(owner, name) else {}


class _Biased(Part):
    bias = _OffsetWalk("R1", sigma=0.2, start=0.75)

    def update(self, ctx):
        return Wrench.zero(CraftFrame)


def test_noise_initial_state_entries_is_the_seed_of_the_bias_state():
    w, c = _world(_Biased("b"))
    assert c.initial_state()["c.b.bias"] == 0.75
    tick = w.compile(0.01)
    assert tick.state["c.b.bias"].default.tolist() == [0.75]
    sim = Sim(w, 0.01, noise=False)            # zero driver: the bias stays where it starts
    sim.run(0.5)
    assert sim.state["c.b.bias"] == 0.75
    inert = _Biased("q", bias_sigma=0.0)
    assert inert.noise_declarations()["bias"].initial_state_entries("bias", inert) == {}


class _Forgetful(RandomWalkNoise):
    def initial_state_entries(self, name, owner):
        return {}


class _Chatty(WhiteNoise):
    def initial_state_entries(self, name, owner):
        return {name: 0.0}


def test_a_noise_channel_that_seeds_the_wrong_slots_is_explained():
    class Lost(Part):
        wander = _Forgetful("R1", sigma=1.0)

        def update(self, ctx):
            return Wrench.zero(CraftFrame)

    class Extra(Part):
        hum = _Chatty("R1", sigma=1.0)

        def update(self, ctx):
            return Wrench.zero(CraftFrame)
    with pytest.raises(ValueError, match=r"Lost 'l': noise channel 'wander' \(_Forgetful\) "
                                         r"synthesizes the state 'c.l.wander' but its "
                                         r"initial_state_entries\(\) does not seed it"):
        _world(Lost("l"))[0].compile(0.01)
    with pytest.raises(ValueError, match=r"Craft 'c': initial_state\(\) seeds \['c.x.hum'\], "
                                         r"which are not state or input slots"):
        _world(Extra("x"))[0].compile(0.01)


def test_a_seed_that_is_not_a_number_names_the_part_and_the_fix():
    class Odd(Part):
        mode = Input(None)

        def update(self, ctx):
            return PartUpdate(Wrench.zero(CraftFrame))
    with pytest.raises(ValueError, match=r"Odd 'o': input 'mode' seeds None, which is not a "
                                         r"finite number or vector. Pass mode=<number>"):
        _world(Odd("o"))[1].initial_state()
