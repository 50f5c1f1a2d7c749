"""The physical events on a real Sim: a motor's thrust fraction (against the closed form of the
vertical acceleration it leaves), put back at its end; the live wind; the errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from bridge.scenario.parse import scenario_from_dict
from bridge.scenario.physics import (Physics, PhysicsError, calm_turbulence, prepare_wind,
                                     promoted_names)
from manta import Sim
from px4_testkit import load_example


def hovering(scenario):
    """The example quadrotor (no ground) at its hover throttle, with the scenario's
    parameters promoted; (sim, physics, hover throttle)."""
    mod, world = load_example()
    prepare_wind(scenario, world)
    sim = Sim(world, 0.004, noise=False, backend="vm",
              parameters=promoted_names(scenario, world, "quad"))
    motors = {i + 1: f"quad.{name}.throttle" for i, (name, *_) in enumerate(mod.ROTORS)}
    u = mod.hover_throttle()
    sim.set_inputs({name: u for name in motors.values()})
    return sim, Physics(scenario.events, world=world, craft="quad", motors=motors), mod


def test_a_motor_out_leaves_three_quarters_of_the_weight_and_comes_back():
    sc = scenario_from_dict({"model": "m.py", "events": [
        {"kind": "motor", "at": 1.0, "until": 2.0, "motor": 2, "fraction": 0.0}]})
    sim, physics, mod = hovering(sc)
    update = lambda t: physics.update(t, sim.set_parameters, lambda: sim.parameters)  # noqa
    assert update(0.5) == [] and float(sim.parameters["quad.m2.thrust_fraction"]) == 1.0
    sim.step()
    v0 = sim.state["quad.velocity"][2]
    assert abs(v0) < 1e-6                               # hovering
    assert [e.kind for e in update(1.0)] == ["motor"]
    assert float(sim.parameters["quad.m2.thrust_fraction"]) == 0.0
    sim.step()
    # three rotors of four at hover: m a = 3/4 m g - m g (the drag is nil at rest)
    a = (sim.state["quad.velocity"][2] - v0) / 0.004
    assert a == pytest.approx(-mod.G / 4, rel=0.01)
    update(2.0)                                          # its `until`: put back
    assert float(sim.parameters["quad.m2.thrust_fraction"]) == 1.0


def test_a_motor_the_craft_lacks_is_an_error_before_flying():
    sc = scenario_from_dict({"model": "m.py", "events": [
        {"kind": "motor", "at": 1.0, "motor": 5, "fraction": 0.5}]})
    _, world = load_example()
    with pytest.raises(PhysicsError, match="motor 5 drives nothing; the craft's motors are "
                                           r"\[1, 2, 3, 4\]"):
        Physics(sc.events, world=world, craft="quad",
                motors={i: f"quad.m{i}.throttle" for i in range(1, 5)})


def test_the_wind_is_live_from_its_event_and_turbulence_waits_for_its_own():
    sc = scenario_from_dict({"model": "m.py", "events": [
        {"kind": "wind", "at": 0, "mean": [3.0, -4.0, 0.0]},
        {"kind": "wind", "at": 5, "until": 8, "turbulence": "light"}]})
    sim, physics, _ = hovering(sc)
    names = set(sim.parameters)
    assert {"quad.wind.mean", "quad.wind.turbulence_scale", "quad.wind.gust_amplitude"} <= names
    sim.set_parameters(calm_turbulence(physics.world))
    physics.update(-math.inf, sim.set_parameters, lambda: sim.parameters)
    assert sim.parameters["quad.wind.mean"].tolist() == [3.0, -4.0, 0.0]
    assert float(sim.parameters["quad.wind.turbulence_scale"]) == 0.0
    sim.step()
    felt = np.asarray(sim.outputs["quad.wind.velocity"])
    assert felt.tolist() == pytest.approx([3.0, -4.0, 0.0], abs=1e-9)   # no turbulence yet
    physics.update(5.0, sim.set_parameters, lambda: sim.parameters)
    assert float(sim.parameters["quad.wind.turbulence_scale"]) == 1.0
    physics.update(8.0, sim.set_parameters, lambda: sim.parameters)
    assert float(sim.parameters["quad.wind.turbulence_scale"]) == 0.0


def test_a_gust_starts_at_its_events_sim_time():
    sc = scenario_from_dict({"model": "m.py", "events": [
        {"kind": "wind", "at": 2, "gust": [0.0, 6.0, 0.0], "gust_length": 1.0}]})
    sim, physics, _ = hovering(sc)
    physics.update(2.0, sim.set_parameters, lambda: sim.parameters, now=sim.t)
    assert float(sim.parameters["quad.wind.gust_start"]) == pytest.approx(sim.t)
    for _ in range(125):                                 # half the gust: its peak
        sim.step()
    assert np.asarray(sim.outputs["quad.wind.velocity"])[1] == pytest.approx(6.0, rel=0.02)
