"""The declaration model and the frame checks, with the reference's error messages."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.ir import (CraftFrame, FrameError, Manifold, R3Manifold, SO3Manifold, Vec3, WorldFrame,
                      Wrench, check_name, manifold_from_shortcut)
from manta.parts import (CompositePart, Input, Mass, Output, Parameter, Part, PartUpdate, State,
                         Thruster, WhiteNoise)


def test_state_shortcuts_and_validation():
    with pytest.raises(NotImplementedError, match="string shortcuts are only defined for 'R1' / 'R3'"):
        State((1, 0, 0, 0), manifold="SO3")
    with pytest.raises(ValueError, match=r"State\(manifold='R3'\): init must be length-3"):
        State((1.0, 2.0), manifold="R3")
    with pytest.raises(ValueError, match=r"State\(manifold='R3'\): init must be a 3-element sequence"):
        State(1.0, manifold="R3")
    with pytest.raises(ValueError, match="from_frame and to_frame must both be specified"):
        State((1, 0, 0, 0), manifold=SO3Manifold(from_frame=CraftFrame))
    with pytest.raises(ValueError, match=r"State\(SO3Manifold\): init must be length-4"):
        State((1, 0, 0), manifold=SO3Manifold(from_frame=CraftFrame, to_frame=WorldFrame))
    s = State((0.0, 0.0, 1.0), manifold="R3")
    assert isinstance(s.manifold, R3Manifold) and s.frame is CraftFrame


def test_manifold_shortcuts():
    assert manifold_from_shortcut("R1").ambient_dim == 1
    m = manifold_from_shortcut("R3", frame=WorldFrame)
    assert m.frame is WorldFrame and m.tangent_dim == 3
    so3 = SO3Manifold(from_frame=CraftFrame, to_frame=WorldFrame)
    assert (so3.ambient_dim, so3.tangent_dim, so3.kind) == (4, 3, "SO3")
    with pytest.raises(ValueError, match="unknown manifold shortcut 'R7'"):
        manifold_from_shortcut("R7")


def test_unknown_override_lists_the_declared_names():
    with pytest.raises(TypeError, match=r"Thruster\('m1'\): unknown override\(s\) \['forse'\]. "
                                         r"Declared: \['force', 'force_noise_sigma'"):
        Thruster("m1", forse=(0, 0, 1))


def test_names_are_checked():
    assert check_name("m1") == "m1"
    with pytest.raises(ValueError, match="Thruster: name must be an identifier"):
        Thruster("m 1")
    with pytest.raises(ValueError, match="name must be an identifier"):
        Craft("quad.1")


def test_mass_validation():
    with pytest.raises(ValueError, match=r"Mass 'b': mass must be >= 0"):
        Mass("b", mass=-1.0)
    with pytest.raises(ValueError, match=r"Mass 'b': moi must be three non-negative"):
        Mass("b", moi=(1.0, -1.0, 0.0))
    with pytest.raises(ValueError, match=r"Mass 'b': transform must be a finite \(x, y, z\)"):
        Mass("b", transform=(0.0, 1.0))


def test_composite_add_walk_and_parent():
    root = CompositePart("arm")
    a = root.add(Mass("a"))
    inner = root.add(CompositePart("inner", transform=(1.0, 0.0, 0.0)))
    b = inner.add(Mass("b"))
    assert a.parent is root and b.parent is inner
    assert [p.name for p in root.walk()] == ["arm", "a", "inner", "b"]
    with pytest.raises(ValueError, match="already attached"):
        inner.add(a)


class _Spring(Part):
    """A part with a State, an Input, an Output and a white-noise channel."""

    k = Parameter(2.0, manifold="R1")
    level = State(0.0)
    push = Input(0.0)
    reading = Output()
    jitter = WhiteNoise("R1")

    def update(self, ctx):
        new = self.level + ctx.dt * self.push
        return PartUpdate(Wrench.zero(CraftFrame), new_state={"level": new},
                          outputs={"reading": self.level * self.k + self.jitter})


def _spring_world(part):
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(1, 1, 1)))
    c.add(part)
    return w


def test_part_slots_states_inputs_outputs_and_overrides():
    w = _spring_world(_Spring("s", level=1.5, push=2.0))
    init = w.initial_state()
    assert init["c.s.level"] == pytest.approx(1.5) and init["c.s.push"] == pytest.approx(2.0)
    sim = Sim(w, 0.1)
    out = sim.step()
    assert sim.state["c.s.level"] == pytest.approx(1.7)
    assert out["c.s.reading"] == pytest.approx(1.7 * 2.0)   # outputs at the end of the step


def test_promoted_parameter_becomes_a_graph_input():
    sim = Sim(_spring_world(_Spring("s", level=1.0)), 0.1, parameters=["c.s.k"])
    assert "c.s.k" in sim.tick.params
    sim.set_parameters({"c.s.k": 5.0})
    assert sim.step()["c.s.reading"] == pytest.approx(5.0)
    with pytest.raises(ValueError, match=r"'c.body.nope'.*has no parameter 'nope'"):
        Sim(_spring_world(_Spring("s")), 0.1, parameters=["c.body.nope"])
    with pytest.raises(ValueError, match=r"c.s.transform.*not promotable"):
        Sim(_spring_world(_Spring("s")), 0.1, parameters=["c.s.transform"])


class _Confused(Part):
    def update(self, ctx):
        return Wrench(Vec3[CraftFrame].constant(0, 0, 1) + ctx.position)


def test_frame_mismatch_names_the_part_and_both_frames():
    with pytest.raises(FrameError, match=r"part 'c.oops': cannot add Vec3\[CraftFrame\] and "
                                         r"Vec3\[WorldFrame\]"):
        Sim(_spring_world(_Confused("oops")), 0.1)
    assert issubclass(FrameError, TypeError)


class _Undeclared(Part):
    def update(self, ctx):
        return PartUpdate(Wrench.zero(CraftFrame), outputs={"ghost": ctx.t})


def test_undeclared_output_is_refused():
    with pytest.raises(ValueError, match=r"_Undeclared 'u': update\(\) wrote Output 'ghost', "
                                         r"which is not declared"):
        Sim(_spring_world(_Undeclared("u")), 0.1)


class _Looping(Part):
    def update(self, ctx):
        return Wrench(ctx.acceleration * 0.1)


def test_wrench_reading_the_acceleration_is_an_algebraic_loop():
    with pytest.raises(ValueError, match="algebraic loop"):
        Sim(_spring_world(_Looping("l")), 0.1)


def test_duplicate_part_names_are_refused():
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("body", mass=1.0, moi=(1, 1, 1)))
    c.add(Mass("body"))
    with pytest.raises(ValueError, match="two parts named 'body'"):
        w.finalize()


def test_vec3_constant_and_coerce():
    v = Vec3[WorldFrame].constant(1, 2, 3)
    assert Vec3[WorldFrame].coerce((1, 2, 3)).sx.is_constant()
    assert Vec3[WorldFrame].coerce(v) is v
    with pytest.raises(FrameError):
        Vec3[CraftFrame].coerce(v)
    sym = ca.SX.sym("p", 3)
    assert Vec3[CraftFrame].coerce(sym).frame is CraftFrame


def test_wrench_shift_gives_force_at_offset_torque():
    w = Wrench(Vec3[CraftFrame].constant(0, 0, 2)).shift(Vec3[CraftFrame].constant(1, 0, 0))
    assert np.allclose(np.array(ca.evalf(w.torque.sx)).ravel(), [0, -2, 0])


def test_a_field_added_after_finalize_replaces_the_implicit_one():
    from manta.parts.sources import GravitySource
    w = World()
    a = w.add(Craft("a"))
    a.add(Mass("m", mass=1.0, moi=(1, 1, 1)))
    a.add(GravitySource("g", GM=1.0, eps=1e-3))
    b = w.add(Craft("b", position=(10.0, 0.0, 0.0)))
    b.add(Mass("m", mass=1.0, moi=(1, 1, 1)))
    w.finalize()                       # makes an implicit GravityField for the source
    w.add(GravityField(g=(0.0, 0.0, -1.0)))
    sim = Sim(w, 0.01)
    sim.step()
    v = sim.state["b.velocity"]
    assert v[2] == pytest.approx(-0.01, rel=1e-6)          # the uniform field is there
    assert v[0] == pytest.approx(-0.01 * 1.0 / 100.0, rel=1e-2)   # and so is the source


class _R2(Manifold):
    kind = "R2"
    ambient_dim = 2
    tangent_dim = 2


def test_state_takes_a_custom_manifold_instance():
    s = State((1.0, 2.0), manifold=_R2())
    assert s.init == (1.0, 2.0)
    with pytest.raises(ValueError, match=r"State\(manifold=.R2.\): init must be length-2"):
        State((1.0, 2.0, 3.0), manifold=_R2())
