"""Joint validation errors, as documented in the reference, and construction overrides."""
from __future__ import annotations

import pytest

from manta import Craft, Sim, World
from manta.parts import Mass, PrismaticJoint, RevoluteJoint, Thruster


@pytest.mark.parametrize("cls", [RevoluteJoint, PrismaticJoint])
def test_mode_must_be_one_of_the_modes(cls):
    with pytest.raises(ValueError) as e:
        cls("hinge", mode="active")
    assert str(e.value) == (f"{cls.__name__} 'hinge': mode must be one of "
                            f"('passive', 'saturating'), got 'active'")


@pytest.mark.parametrize("cls", [RevoluteJoint, PrismaticJoint])
def test_axis_must_be_a_nonzero_3_vector(cls):
    with pytest.raises(ValueError, match=rf"{cls.__name__} 'j': axis must be non-zero"):
        cls("j", axis=(0, 0, 0))
    with pytest.raises(ValueError, match=r"axis must be a 3-vector, got \(1, 2\)"):
        cls("j", axis=(1, 2))


def test_axis_is_normalized():
    assert RevoluteJoint("j", axis=(0, 0, 2)).axis == (0.0, 0.0, 1.0)
    assert PrismaticJoint("p", axis=(3, 4, 0)).axis == pytest.approx((0.6, 0.8, 0.0))


def test_negative_stall_and_damping_are_reported_together():
    with pytest.raises(ValueError) as e:
        RevoluteJoint("j", stall_torque=-1.0, damping=-0.5)
    msg = str(e.value)
    assert "RevoluteJoint 'j': stall_torque must be a finite number >= 0, got -1.0" in msg
    assert "damping must be a finite number >= 0, got -0.5" in msg
    with pytest.raises(ValueError, match="stall_force"):
        PrismaticJoint("p", stall_force=float("nan"))


def test_unknown_override_names_the_declared_ones():
    with pytest.raises(TypeError, match=r"unknown override\(s\) \['torque_cmd'\]"):
        PrismaticJoint("p", torque_cmd=1.0)


def test_initial_state_overrides_read_back():
    w = World()
    c = w.add(Craft("arm"))
    c.add(Mass("base", mass=1.0, moi=(0.1, 0.1, 0.1)))
    hinge = c.add(RevoluteJoint("hinge", axis=(0, 1, 0), angle=0.1, rate=-0.2))
    hinge.add(Mass("link", mass=0.2, transform=(0.3, 0, 0)))
    slide = hinge.add(PrismaticJoint("slide", axis=(1, 0, 0), displacement=0.05))
    slide.add(Mass("tool", mass=0.1, moi=(1e-3, 1e-3, 1e-3)))
    sim = Sim(w, 1e-3)
    assert sim.state["arm.hinge.angle"] == pytest.approx(0.1)
    assert sim.state["arm.hinge.rate"] == pytest.approx(-0.2)
    assert sim.state["arm.slide.displacement"] == pytest.approx(0.05)
    assert sim.tick.state["arm.slide.displacement"].role == "joint.displacement"
    assert w.initial_state()["arm.hinge.angle"] == pytest.approx(0.1)


def test_a_joint_that_moves_no_mass_is_refused_at_compile():
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.1, 0.1)))
    j = c.add(RevoluteJoint("gimbal", axis=(0, 1, 0)))
    j.add(Thruster("t", force=(0, 0, 1)))
    with pytest.raises(ValueError, match=r"RevoluteJoint 'gimbal' moves nothing with inertia "
                                         r"about its axis .* Add a child Mass"):
        w.compile(1e-3)


def test_a_wrench_reading_joint_acceleration_is_an_algebraic_loop():
    from manta.ir.frames import CraftFrame
    from manta.ir.values import Vec3
    from manta.ir.wrench import Wrench
    from manta.parts import Part

    class Cheat(Part):
        def update(self, ctx):
            return Wrench(Vec3[CraftFrame](ctx.joint_acceleration[0] * [1, 0, 0]))

    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(0.1, 0.1, 0.1)))
    j = c.add(RevoluteJoint("j"))
    j.add(Mass("rotor", mass=0.1, moi=(0.01, 0.01, 0.01)))
    j.add(Cheat("cheat"))
    with pytest.raises(ValueError, match="algebraic loop"):
        w.compile(1e-3)
