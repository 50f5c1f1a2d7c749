"""Servo: the reference against the closed-form rate-limited first-order response, and the
joint's position loop against the closed-form tracking of a step and of a ramp."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.parts import Mass, Servo

DT = 0.002
J_SURFACE = 2e-4            # kg m^2 about the hinge (a 4 g point 0 m off plus its own moi)
STIFF, DAMP = 5.0, 0.045    # sqrt(k / J) = 158 rad/s, damping ratio 0.71


def servo_world(**kw) -> Sim:
    """A very heavy body (it barely moves) carrying one servo with a surface mass on it."""
    world = World()
    craft = world.add(Craft("c"))
    craft.add(Mass("body", mass=1e4, moi=(1e4, 1e4, 1e4)))
    servo = craft.add(Servo("elev", axis=(0.0, 1.0, 0.0), stiffness=STIFF, damping=DAMP,
                            stall_torque=10.0, **kw))
    servo.add(Mass("surface", mass=1e-3, moi=(J_SURFACE, J_SURFACE, J_SURFACE)))
    return Sim(world, dt=DT)


def closed_form_reference(c: float, k: int, *, tau: float, slew: float) -> np.ndarray:
    """r_1..r_k from rest: a ramp of `slew` per tick while the exponential step would exceed
    it, then the exponential approach from where the ramp ended."""
    a = math.exp(-DT / tau)
    out, r = [], 0.0
    ramp_end = None
    for i in range(1, k + 1):
        if ramp_end is None and (c - r) * (1 - a) > slew:
            r = i * slew
        else:
            if ramp_end is None:
                ramp_end = (i - 1, r)
            j0, r0 = ramp_end
            r = c - (c - r0) * a ** (i - j0)
        out.append(r)
    return np.array(out)


def run(sim: Sim, command: float, ticks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sim.set_inputs({"c.elev.deflection_cmd": command})
    ref, ang, rate = [], [], []
    for _ in range(ticks):
        sim.step()
        ref.append(float(sim.state["c.elev.reference"]))
        ang.append(float(sim.state["c.elev.angle"]))
        rate.append(float(sim.state["c.elev.rate"]))
    return np.array(ref), np.array(ang), np.array(rate)


def test_a_small_step_is_the_first_order_response_of_its_bandwidth():
    sim = servo_world(bandwidth=5.0)
    servo = sim.world.craft("c").part("elev")
    ref, ang, _ = run(sim, 0.02, 200)
    k = np.arange(1, 201)
    tau = 1 / (2 * math.pi * 5.0)
    np.testing.assert_allclose(ref, 0.02 * (1 - np.exp(-k * DT / tau)), atol=1e-13)
    assert servo.time_constant == pytest.approx(tau)
    # the joint follows: settled to the command, no overshoot beyond a few percent
    assert ang[-1] == pytest.approx(0.02, rel=2e-3)
    assert ang.max() < 0.02 * 1.05


def test_a_large_step_ramps_at_the_rate_limit_then_settles():
    rate_limit = 8.0
    sim = servo_world(bandwidth=10.0, rate_limit=rate_limit)
    ref, ang, rate = run(sim, 0.4, 300)
    expect = closed_form_reference(0.4, 300, tau=1 / (2 * math.pi * 10.0),
                                   slew=rate_limit * DT)
    np.testing.assert_allclose(ref, expect, atol=1e-12)
    ramp = np.flatnonzero(np.isclose(np.diff(ref, prepend=0.0), rate_limit * DT))
    assert len(ramp) > 10, "the command is large enough to hit the slew limit"
    # PD tracking of a ramp: the joint lags by damping * rate / stiffness once it is moving,
    # plus half a tick (the reference is held over each tick, a staircase dt/2 behind)
    mid = ramp[len(ramp) // 2 + 5:ramp[-1]]
    lag = ref[mid] - ang[mid]
    assert lag.mean() == pytest.approx(DAMP * rate_limit / STIFF + rate_limit * DT / 2,
                                       rel=0.05)
    assert np.abs(rate).max() < 1.1 * rate_limit
    assert ang[-1] == pytest.approx(0.4, rel=2e-3)


def test_the_travel_limits_the_deflection():
    sim = servo_world(max_deflection=0.3)
    ref, ang, _ = run(sim, 1.0, 400)
    assert ref[-1] == pytest.approx(0.3, abs=1e-9) and ang[-1] == pytest.approx(0.3, rel=2e-3)


def test_the_stall_torque_clamps_the_loop():
    world = World()
    craft = world.add(Craft("c"))
    craft.add(Mass("body", mass=1e4, moi=(1e4, 1e4, 1e4)))
    servo = craft.add(Servo("elev", axis=(0.0, 1.0, 0.0), stiffness=STIFF, stall_torque=1e-3,
                            rate_limit=100.0, bandwidth=100.0))
    servo.add(Mass("surface", mass=1e-3, moi=(J_SURFACE, J_SURFACE, J_SURFACE)))
    sim = Sim(world, dt=DT)
    out = sim.step({"c.elev.deflection_cmd": 0.5})
    assert float(sim.state["c.elev.rate"]) == 0.0, "over the first tick the reference was 0"
    assert float(out["c.elev.torque"]) == pytest.approx(1e-3)     # k (r - angle) >> stall
    # the angular acceleration is then stall / J: one more tick gives rate = stall / J * dt
    sim.step()
    assert float(sim.state["c.elev.rate"]) == pytest.approx(1e-3 / J_SURFACE * DT, rel=0.02)


def test_a_passive_servo_applies_no_torque():
    sim = servo_world(mode="passive")
    ref, ang, _ = run(sim, 0.3, 50)
    assert ref[-1] > 0.1 and np.abs(ang).max() < 1e-12


@pytest.mark.parametrize("what", ["bandwidth", "rate_limit", "max_deflection", "stiffness"])
def test_a_bad_servo_parameter_is_refused_naming_it(what):
    with pytest.raises(ValueError, match=f"Servo 'e'.*{what}"):
        Servo("e", **{what: 0.0})
