"""The seed's `Sim(world, parameters=[...])`: each name `<craft>.<part>.<param>` promotes a
promotable Parameter from a baked graph constant to a live graph input of that name (the
inertia roll-up keeps a promoted mass or moi symbolic), in Sim and in BatchSim alike. Closed
forms: a = F / m and a spin-up w = tau t / Izz."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.parts import Mass, Thruster

DT = 0.01


def _world():
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=2.0, moi=(1.0, 1.0, 1.0)))
    c.add(Thruster("push", force=(6.0, 0.0, 0.0)))
    c.add(Thruster("twist", torque=(0.0, 0.0, 2.0)))
    return w


def test_a_promoted_mass_is_a_live_input_of_its_name():
    sim = Sim(_world(), dt=DT, parameters=["c.body.mass"], noise=False)
    assert sim.tick.params.names == ("c.body.mass",)
    assert sim.parameters["c.body.mass"] == 2.0            # starts at the part's value
    sim.set_parameters({"c.body.mass": 3.0})
    sim.run(1.0, inputs={"c.push.throttle": 1.0})
    # x = (F / m) t^2 / 2 with the live mass, 3 kg: 1 m after 1 s
    assert sim.state["c.position"][0] == pytest.approx(0.5 * 6.0 / 3.0, rel=1e-9)


def test_a_promoted_moi_keeps_the_inertia_roll_up_symbolic():
    sim = Sim(_world(), dt=DT, parameters=["c.body.moi"], noise=False)
    assert sim.tick.params["c.body.moi"].size == 3
    sim.set_parameters({"c.body.moi": (1.0, 1.0, 4.0)})
    sim.run(1.0, inputs={"c.twist.throttle": 1.0})
    # a torque about the principal z axis: w_z = tau t / Izz = 2 * 1 / 4
    assert sim.state["c.angular_velocity"][2] == pytest.approx(0.5, rel=1e-9)


def test_batchsim_promotes_the_same_names_with_one_value_per_copy():
    sim = Sim(_world(), dt=DT, batch=3, parameters=["c.body.mass"], noise=False, backend="vm")
    assert sim.tick.params.names == ("c.body.mass",)
    sim.set_parameters({"c.body.mass": np.array([1.0, 2.0, 4.0])})
    sim.run(1.0, inputs={"c.push.throttle": 1.0})
    assert np.allclose(sim.state["c.position"][:, 0], 0.5 * 6.0 / np.array([1.0, 2.0, 4.0]),
                       rtol=1e-9)


def test_all_and_none():
    names = Sim(_world(), dt=DT, parameters="all").tick.params.names
    assert {"c.body.mass", "c.body.moi"} <= set(names)
    assert Sim(_world(), dt=DT).tick.params.names == ()


@pytest.mark.parametrize("parameters, message", [
    ({"c.body.mass": 3.0}, "parameters names what to promote, it takes no values"),
    (5, "is not a list of names"),
    (["c.body.mass", 3], r"\[3\] are not names '<craft>.<part>.<param>'"),
])
def test_a_parameters_value_that_is_not_names_is_explained(parameters, message):
    with pytest.raises(TypeError, match=message):
        Sim(_world(), dt=DT, parameters=parameters)
    with pytest.raises(TypeError, match="sim.set_parameters"):
        Sim(_world(), dt=DT, batch=2, parameters=parameters)


def test_an_unknown_or_unpromotable_name_is_explained():
    with pytest.raises(ValueError, match=r"'c.body.mas'.*has no parameter 'mas'; promotable"):
        Sim(_world(), dt=DT, parameters=["c.body.mas"])
    with pytest.raises(ValueError, match=r"Thruster 'push'.transform is not promotable"):
        Sim(_world(), dt=DT, batch=2, parameters=["c.push.transform"])
