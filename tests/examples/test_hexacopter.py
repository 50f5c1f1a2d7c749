"""examples/hexacopter.py (PX4's Typhoon H480 layout) against closed forms: the hover throttle
carries the weight with no torque about any axis; with motor 2 out (its thrust_fraction 0) the
other five at the six-rotor hover leave -g/6 at once (and `hover_throttle(5)` is theirs)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from manta import Sim

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "hexacopter.py"


@pytest.fixture(scope="module")
def hexa():
    spec = importlib.util.spec_from_file_location("manta_example_hexacopter", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    sim = Sim(mod.build(noise=False), 0.004, noise=False, backend="vm",
              parameters=[f"hexa.m{i}.thrust_fraction" for i in range(1, 7)])
    return mod, sim


def test_the_layout_is_px4s_airframe_6011(hexa):
    mod, _ = hexa
    xy = np.array([(x, y) for _, x, y, _ in mod.ROTORS])
    assert np.hypot(xy[:, 0], xy[:, 1]) == pytest.approx([mod.ARM] * 6)
    assert [s for *_, s in mod.ROTORS] == [-1, 1, -1, 1, 1, -1]     # CA_ROTOR<i>_KM signs
    assert xy[0] == pytest.approx((0.0, -mod.ARM))                  # rotor 0: right (FRD +y)


def test_hover_carries_the_weight_without_torque(hexa):
    mod, sim = hexa
    u = mod.hover_throttle()
    # a lag's first ticks aside, steady thrust: hold long enough for the rotors to spin up
    sim.reset()
    sim.set_inputs({f"hexa.m{i}.throttle": u for i in range(1, 7)})
    for _ in range(50):
        sim.step()
    v0, w0 = sim.state["hexa.velocity"].copy(), sim.state["hexa.angular_velocity"].copy()
    sim.step()
    a = (sim.state["hexa.velocity"] - v0) / 0.004
    alpha = (sim.state["hexa.angular_velocity"] - w0) / 0.004
    assert a[2] == pytest.approx(0.0, abs=0.02) and np.abs(alpha).max() < 1e-6


def test_one_motor_out_leaves_five_sixths(hexa):
    mod, sim = hexa
    sim.reset()
    sim.set_inputs({f"hexa.m{i}.throttle": mod.hover_throttle() for i in range(1, 7)})
    for _ in range(50):                     # hovering, the rotors spun up
        sim.step()
    sim.set_parameters({"hexa.m2.thrust_fraction": 0.0})
    v0 = sim.state["hexa.velocity"].copy()
    sim.step()
    a = (sim.state["hexa.velocity"] - v0) / 0.004
    assert a[2] == pytest.approx(-mod.G / 6, rel=0.01)
    # the five left carry the weight at hover_throttle(5): 5 T u^2 = m g
    assert 5 * mod.MAX_THRUST * mod.hover_throttle(5) ** 2 == pytest.approx(mod.MASS * mod.G)
