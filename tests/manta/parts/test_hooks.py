"""Declared part and coupling hooks (manta.parts.hooks): the framework calls each one on every
part, and a misspelt hook is an error when the class is defined, not a different physics."""
from __future__ import annotations

import importlib

import numpy as np
import pytest

from manta import Coupling, Craft, Sim, Tether, World
from manta.ir import CraftFrame, Scalar, Vec3, WorldFrame, Wrench
from manta.parts import (FieldSource, Input, Mass, Parameter, Part, PartUpdate, ProcessNoise,
                         RandomWalkNoise, RevoluteJoint, State, Thruster, WhiteNoise)
from manta.parts.hooks import HookError, HookHost

HOOKS = {"update", "noise_frame", "state_roles", "state_velocities", "inertial",
         "register_source", "finalize_in_world"}


def test_the_part_hooks_are_declared_on_part_with_their_defaults():
    assert set(Part.declared_hooks()) == HOOKS
    assert set(Coupling.declared_hooks()) == {"attach", "forces"}

    class Bare(Part):
        def update(self, ctx):
            return Wrench.zero(CraftFrame)

    p = Bare("p")
    assert (p.noise_frame, p.state_roles, p.state_velocities, p.inertial()) == (
        CraftFrame, {}, {}, None)
    assert p.register_source(World(), Craft("c")) is None
    assert p.finalize_in_world(World(), Craft("c")) is None
    assert ProcessNoise("n").noise_frame is WorldFrame
    assert RevoluteJoint("j").state_roles == {"angle": "joint.angle", "rate": "joint.rate"}
    for name in HOOKS:
        assert getattr(Part, name).__doc__, name


@pytest.mark.parametrize("body, looks_like", [
    ("def inertail(self):\n    return None", "inertial"),                        # swap
    ("def inertal(self):\n    return None", "inertial"),                         # delete
    ("def finalise_in_world(self, world, craft):\n    pass", "finalize_in_world"),  # replace
    ("def finalizeInWorld(self, world, craft):\n    pass", "finalize_in_world"),   # case
    ("def registersource(self, world, craft):\n    pass", "register_source"),    # underscores
    ("stat_roles = {'x': 'joint.x'}", "state_roles"),                         # a value, 1 edit
    ("noiseFrame = WorldFrame", "noise_frame"),
    ("@property\ndef state_rolles(self):\n    return {}", "state_roles"),  # insert
    ("def updte(self, ctx):\n    pass", "update"),
])
def test_a_misspelt_hook_is_refused_when_the_class_is_defined(body, looks_like):
    src = "class Typo(Part):\n" + "\n".join("    " + line for line in body.splitlines())
    with pytest.raises(HookError, match=rf"looks like the (method|value) hook {looks_like}"):
        exec(src, {"Part": Part, "WorldFrame": WorldFrame})


def test_a_hook_overridden_with_the_wrong_kind_is_refused():
    with pytest.raises(HookError, match=r"'state_roles' overrides the value hook .* plain "
                                        r"method; put @property above it"):
        class Forgot(Part):
            def state_roles(self):
                return {}
    with pytest.raises(HookError, match=r"'inertial' overrides the method hook inertial\(self\) "
                                        r"with \(1.0, \(0, 0, 0\)\), which is not a method"):
        class NotCallable(Part):
            inertial = (1.0, (0, 0, 0))
    # a value hook may be a property or a plain class attribute
    class Plain(Part):
        noise_frame = WorldFrame
        state_roles = {"level": "part_state"}

    class AsProperty(Part):
        @property
        def noise_frame(self):
            return WorldFrame
    assert Plain("a").noise_frame is AsProperty("b").noise_frame is WorldFrame

    class PerInstance(Part):                  # an instance may set a value hook too
        def __init__(self, name, frame):
            super().__init__(name)
            self.noise_frame = frame
    assert PerInstance("c", WorldFrame).noise_frame is WorldFrame
    assert PerInstance("d", CraftFrame).noise_frame is CraftFrame


def test_helpers_near_a_hook_name_are_fine():
    """The real words next to a hook's name differ at the end, and other shapes never match."""
    class Helpers(Part):
        level = State(0.0)
        state_role = "sensor"                  # the end differs: singular of state_roles
        noise_frames = (CraftFrame, WorldFrame)

        def inertia(self):                     # inertial() minus its last letter
            return np.eye(3)

        def updates(self, ctx):                # update() plus a letter at the end
            return ctx

        def inertia_about(self, point):
            return point

        def update_rate(self):
            return 1.0

        def stat_roles(self, name):            # one inner edit, but a method of other params
            return name

        def _inertial(self):                   # private helpers are never checked
            return None

        def register(self, world):
            return world

        def update(self, ctx):
            return Wrench.zero(CraftFrame)

    assert Helpers("h").inertia_about(3) == 3

    class Helpful(Coupling):
        def force(self, point):                # forces() minus its last letter
            return point

        def attack(self, world):               # attach() with its last letter changed
            return world
    assert Helpful().force(1) == 1


def _part_classes(root: type) -> set[type]:
    out = set()
    for sub in root.__subclasses__():
        out |= {sub} | _part_classes(sub)
    return out


def test_every_part_and_coupling_of_the_tree_passes_the_rule():
    """The stock parts, the examples' and the tests' parts all import (the rule would have
    raised at their definition); this also checks the rule is not vacuous for them."""
    for name in ("quadrotor", "px4_plane", "chase_bbox", "gimbal_multirotor", "satellite_slew",
                 "tethered_rov", "glider", "underwater_vehicle"):   # examples/ is on sys.path
        importlib.import_module(name)
    # module-level classes only: a class a test expects to be refused still lingers in
    # __subclasses__ (the refusal comes after the class object is made) until collected
    classes = {c for c in _part_classes(Part) | _part_classes(Coupling)
               if "<locals>" not in c.__qualname__ and c.__module__ != "builtins"}
    assert len(classes) > 20 and Tether in classes and Mass in classes
    from manta.parts.hooks import _problems
    assert {c.__name__: _problems(c) for c in classes if _problems(c)} == {}


def test_a_misspelt_coupling_hook_is_refused():
    with pytest.raises(HookError, match="looks like the method hook forces"):
        class Spring(Coupling):
            def froces(self, point):
                return []
    with pytest.raises(HookError, match="looks like the method hook attach"):
        class Rope(Coupling):
            def atach(self, world):
                pass
    assert issubclass(Tether, HookHost)


def test_a_declaration_may_not_hide_what_a_base_class_defines():
    with pytest.raises(HookError, match=r"the RandomWalkNoise 'walk' hides Part.walk; rename"):
        class Shadow(Part):
            walk = RandomWalkNoise("R1", sigma=1.0)
    with pytest.raises(HookError, match=r"the Parameter 'name' hides the part's name"):
        class Named(Part):
            name = Parameter("x")
    with pytest.raises(HookError, match=r"the Input 'noise_frame' hides Part.noise_frame"):
        class Framed(Part):
            noise_frame = Input(0.0)

    class Redeclared(Part):                     # a base's declaration may be redeclared
        transform = Parameter((0.0, 0.0, 1.0), unit="m")

        def update(self, ctx):
            return Wrench.zero(CraftFrame)
    assert Redeclared("r").transform == (0.0, 0.0, 1.0)


def test_a_field_source_declares_its_emitter_hook():
    assert "emitter" in FieldSource.declared_hooks() and "emitter" not in Part.declared_hooks()
    with pytest.raises(HookError, match="looks like the method hook emitter"):
        class Lamp(FieldSource):
            def emmitter(self, craft, offset):
                return None


def test_world_add_takes_a_coupling_not_any_object_with_attach():
    class DuckCoupling:
        def attach(self, world):
            pass
    with pytest.raises(TypeError, match="subclasses manta.Coupling"):
        World().add(DuckCoupling())


# -- the hooks are called: physics through each one, against closed forms -------------------
def _world(*parts, mass=2.0):
    w = World()
    c = w.add(Craft("c"))
    if mass:
        c.add(Mass("body", mass=mass, moi=(1.0, 1.0, 1.0)))
    for p in parts:
        c.add(p)
    return w


class _Ballast(Part):
    """A part whose body comes from an overridden inertial() hook."""

    def inertial(self):
        return Scalar.coerce(3.0), Vec3[CraftFrame].coerce((0.0, 0.0, 0.0))

    def update(self, ctx):
        return Wrench.zero(CraftFrame)


def test_the_inertial_hook_adds_the_body():
    # 2 kg Mass + 3 kg ballast pushed by 10 N: a = F / m = 2 m/s^2, x = a t^2 / 2
    w = _world(_Ballast("ballast"), Thruster("t", force=(10.0, 0.0, 0.0)))
    sim = Sim(w, 0.01, noise=False)
    sim.set_inputs({"c.t.throttle": 1.0})
    sim.run(1.0)
    assert sim.state["c.position"][0] == pytest.approx(0.5 * 2.0 * 1.0 ** 2, rel=1e-9)


class _Shaker(Part):
    """R3 white noise declared without a frame: it reads in the part's noise_frame."""

    shake = WhiteNoise("R3", sigma=1.0)

    def __init__(self, name, frame, **kw):
        super().__init__(name, **kw)
        self._frame = frame

    @property
    def noise_frame(self):
        return self._frame

    def update(self, ctx):
        f = self.shake if self.shake.frame is CraftFrame else ctx.to_craft(self.shake)
        return Wrench(f)


@pytest.mark.parametrize("frame", [CraftFrame, WorldFrame])
def test_the_noise_frame_hook_sets_the_frame_of_unresolved_noise(frame):
    tick = _world(_Shaker("s", frame)).compile(0.01)
    assert tick.noise["c.s.shake"].frame == frame.__name__


class _Recorder(Part):
    """Records the World.finalize() hooks in call order."""

    calls: list = []

    def register_source(self, world, craft):
        _Recorder.calls.append(("register_source", self.name, craft.name))

    def finalize_in_world(self, world, craft):
        _Recorder.calls.append(("finalize_in_world", self.name, craft.name))

    def update(self, ctx):
        return Wrench.zero(CraftFrame)


def test_finalize_calls_register_source_on_every_part_before_finalize_in_world():
    _Recorder.calls = []
    _world(_Recorder("a"), _Recorder("b")).finalize()
    assert _Recorder.calls == [("register_source", "a", "c"), ("register_source", "b", "c"),
                               ("finalize_in_world", "a", "c"), ("finalize_in_world", "b", "c")]


def test_only_a_joint_reports_an_effort():
    assert PartUpdate(Wrench.zero(CraftFrame)).effort is None
    with pytest.raises(AttributeError, match="efort"):
        PartUpdate(Wrench.zero(CraftFrame)).efort = Scalar(1.0)

    class Pushy(Part):
        def update(self, ctx):
            upd = PartUpdate(Wrench.zero(CraftFrame))
            upd.effort = Scalar(1.0)
            return upd
    with pytest.raises(TypeError, match=r"Pushy 'p': its update\(\) reports a joint effort "
                                        r"\(PartUpdate.effort\), but it is not a joint"):
        _world(Pushy("p")).compile(0.01)
    with pytest.raises(TypeError, match="Pushy 'p'.* but it is not a joint"):    # beside a joint
        hinge = RevoluteJoint("hinge")
        hinge.add(Mass("rotor", mass=1.0, moi=(1.0, 1.0, 1.0)))
        _world(hinge, Pushy("p")).compile(0.01)


class _Pull(Coupling):
    """A constant world-frame pull on one part (the forces() hook)."""

    def __init__(self, part, force):
        self.part, self.force = part, force
        self.attached_to = None

    def attach(self, world):
        self.attached_to = world

    def forces(self, point):
        return [(self.part, Vec3[WorldFrame].constant(self.force))]


def test_a_coupling_subclass_is_attached_and_its_forces_applied():
    anchor = Mass("anchor", mass=0.0)
    w = _world(anchor, mass=4.0)
    pull = w.add(_Pull(anchor, (0.0, 8.0, 0.0)))
    sim = Sim(w, 0.01, noise=False)
    assert pull.attached_to is w
    sim.run(1.0)
    assert sim.state["c.velocity"][1] == pytest.approx(8.0 / 4.0 * 1.0, rel=1e-9)
