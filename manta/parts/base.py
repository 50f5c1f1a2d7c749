"""Part and CompositePart: the nodes of a craft's part tree."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterator

import numpy as np

from ..ir.frames import CraftFrame
from ._declarations import DeclarationHost, Parameter
from .hooks import HookHost, hook, value_hook

if TYPE_CHECKING:  # pragma: no cover
    from ..craft import Craft
    from ..ir.values import Scalar, Vec3
    from ..world import World


class Part(DeclarationHost, HookHost):
    """Base class of every part.

    Subclasses declare Parameters, States, Inputs, Outputs and Noise at class scope and
    implement `update(ctx)`, returning a Wrench (force and torque about the part's mount point,
    in the part's frame) or a PartUpdate. `transform` is the static (x, y, z) offset, in metres,
    from the parent's output frame; the framework shifts the wrench to the parent's origin.

    The framework calls the hooks below on every part (`Part.declared_hooks()` lists them);
    override one to change what it returns. A name in a subclass that looks like a misspelt
    hook is refused when the class is defined (`manta.parts.hooks`).
    """

    transform = Parameter((0.0, 0.0, 0.0), unit="m",
                          description="mount offset from the parent's output frame")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _refuse_hidden_api(cls)

    def __init__(self, name: str, **overrides: Any) -> None:
        from ..ir.module import check_name
        self.name = check_name(name, who=type(self).__name__)
        self.parent: Part | None = None
        self._apply_declarations(overrides)
        self.transform = _offset(self, self.transform)

    @property
    def who(self) -> str:
        """`Type 'name'`, for error messages."""
        return f"{type(self).__name__} {self.name!r}"

    # -- hooks: declared once here, called by the trace and World.finalize() ----------------
    @hook
    def update(self, ctx: Any) -> Any:
        """This tick's contribution: a Wrench or a PartUpdate, traced once per compile.
        `ctx` is the part's TickContext. Every part must override it."""
        raise NotImplementedError(f"{type(self).__name__}: must override update(self, ctx)")

    @value_hook
    def noise_frame(self) -> type:
        """The frame a Noise channel declared without one (R3 with frame=None) reads in:
        CraftFrame, the part's own frame. A disturbance acting in the world sets
        `noise_frame = WorldFrame` (ProcessNoise)."""
        return CraftFrame

    @value_hook
    def state_roles(self) -> dict[str, str]:
        """Layout roles of this part's States by state name (`Slot.role`); a state not named
        is a discrete "part_state". Joints name their coordinates "joint.*" (continuous)."""
        return {}

    @value_hook
    def state_velocities(self) -> dict[str, str]:
        """For a continuous state, the name of this part's state that is its rate of change
        (`Slot.velocity`, read by the integrators); none by default."""
        return {}

    @hook
    def inertial(self) -> "tuple[Scalar, Vec3] | None":
        """The body this part adds to its craft, (mass, diagonal moi about its own centre, in
        its frame) as IR values (promoted parameters stay symbolic), or None (the default): a
        part without mass. Read while the part is bound to the trace."""
        return None

    @hook
    def register_source(self, world: "World", craft: "Craft") -> None:
        """World.finalize() calls it on every part first: a part that adds to a world field
        from its craft appends its contribution (FieldSource). Default: nothing."""

    @hook
    def finalize_in_world(self, world: "World", craft: "Craft") -> None:
        """World.finalize() calls it on every part after every source is registered: check the
        mount, or read what spans crafts (a camera's targets). Default: nothing."""

    def noise_R(self, name: str) -> Any:
        """Measurement-noise covariance of a declared Noise slot: sigma^2 or sigma^2 I_d."""
        decls = self.noise_declarations()
        if name not in decls:
            raise KeyError(f"{type(self).__name__}('{self.name}'): no Noise slot named "
                           f"{name!r}. Declared: {sorted(decls)}")
        sigma = float(getattr(self, f"{name}_sigma"))
        d = decls[name].signal_manifold.ambient_dim
        return sigma ** 2 if d == 1 else sigma ** 2 * np.eye(d)

    def walk(self) -> Iterator["Part"]:
        yield self

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


#: What Part.__init__ sets on every instance; a declaration of that name would be clobbered.
_INSTANCE_NAMES = ("name", "parent")


def _refuse_hidden_api(cls: type) -> None:
    """A declaration in `cls` may not hide what a base class defines that is not itself a
    declaration (`walk = RandomWalkNoise(...)` would break the part tree's walk): a HookError
    naming the declaration, at class definition."""
    from ._declarations import _Declaration
    from .hooks import HookError
    problems = []
    for name, value in vars(cls).items():
        if not isinstance(value, _Declaration):
            continue
        owner = next((b for b in cls.__mro__[1:] if name in vars(b)
                      and not isinstance(vars(b)[name], _Declaration)), None)
        if owner is not None or name in _INSTANCE_NAMES:
            where = f"{owner.__name__}.{name}" if owner is not None else f"the part's {name}"
            problems.append(f"the {type(value).__name__} {name!r} hides {where}; rename the "
                            f"declaration")
    if problems:
        raise HookError(f"{cls.__module__}.{cls.__qualname__}: " + "; ".join(problems))


def _offset(part: Part, t: Any) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in t)
    except (TypeError, ValueError):
        v = ()
    if len(v) != 3 or not all(np.isfinite(v)):
        raise ValueError(f"{part.who}: transform must be a finite (x, y, z) offset in metres, "
                         f"got {t!r}. Pass transform=(x, y, z).")
    return v


class CompositePart(Part):
    """A part that hosts other parts; children mount on its output frame."""

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        self._children: list[Part] = []

    def add(self, child: Part) -> Part:
        """Attach `child` (sets its parent) and return it."""
        if not isinstance(child, Part):
            raise TypeError(f"{self.who}: add() takes a Part, got {child!r}")
        if child.parent is not None:
            raise ValueError(f"{self.who}: {child.who} is already attached to "
                             f"{child.parent.who}; a part has one parent.")
        child.parent = self
        self._children.append(child)
        return child

    @property
    def children(self) -> tuple[Part, ...]:
        return tuple(self._children)

    def walk(self) -> Iterator[Part]:
        """DFS over this part's subtree, yielding self then each descendant."""
        yield self
        for child in self._children:
            yield from child.walk()

    def update(self, ctx: Any) -> Any:
        from ..ir.frames import CraftFrame
        from ..ir.wrench import Wrench
        return Wrench.zero(CraftFrame)
