"""World: crafts, fields and couplings; finalize() resolves what spans crafts; compile() traces."""
from __future__ import annotations

from typing import Any

import numpy as np

from .craft import Craft
from .dynamics.coupling import Coupling
from .fields import Field
from .parts.environment import equip_crafts


class World:
    """The container of everything simulated together.

    `world.add(x)` takes a Craft, a Field (one per field type) or a Coupling (such as a
    Tether) and returns x. `world.compile(dt)` returns a Tick.
    """

    def __init__(self) -> None:
        self.crafts: list[Craft] = []
        self.fields: dict[type, Field] = {}
        self.couplings: list[Coupling] = []
        self._finalized = False

    def add(self, x: Any) -> Any:
        if isinstance(x, Craft):
            if any(c.name == x.name for c in self.crafts):
                raise ValueError(f"World: a craft named {x.name!r} is already added; craft names "
                                 f"must be unique.")
            self.crafts.append(x)
        elif isinstance(x, Field):
            if type(x) in self.fields and not self.fields[type(x)].implicit:
                raise ValueError(f"World: a {type(x).__name__} is already added; a world has one "
                                 f"field of each type.")
            self.fields[type(x)] = x
        elif isinstance(x, Coupling):
            self.couplings.append(x)
        else:
            raise TypeError(f"World.add takes a Craft, a Field or a Coupling, got {x!r}. A "
                            f"coupling of your own subclasses manta.Coupling (hooks "
                            f"attach(world) and forces(point)).")
        self._finalized = False
        return x

    def craft(self, name: str) -> Craft:
        for c in self.crafts:
            if c.name == name:
                return c
        raise KeyError(f"World: no craft named {name!r}. Crafts: {[c.name for c in self.crafts]}")

    def finalize(self) -> "World":
        """Check names and gather craft-borne field sources and couplings. Idempotent."""
        problems = []
        if not self.crafts:
            problems.append("the world has no craft; add one with world.add(Craft('quad'))")
        for c in self.crafts:
            seen: dict[str, Any] = {}
            for p in c.parts():
                if p.name in seen:
                    problems.append(f"craft {c.name!r} has two parts named {p.name!r} "
                                    f"({seen[p.name].who} and {p.who}); part names are unique "
                                    f"within a craft")
                seen[p.name] = p
        if problems:
            raise ValueError("World.finalize:\n  " + "\n  ".join(problems))
        # Fields made implicitly for craft-borne sources are rebuilt from scratch each time.
        self.fields = {t: f for t, f in self.fields.items() if not f.implicit}
        for f in self.fields.values():
            f.sources = []
        equip_crafts(self)      # a live or turbulent FlowField's `wind` part on each craft
        for c in self.crafts:
            for p in c.parts():
                p.register_source(self, c)
        for c in self.crafts:
            for p in c.parts():
                p.finalize_in_world(self, c)
        for coupling in self.couplings:
            coupling.attach(self)
        self._finalized = True
        return self

    def initial_state(self) -> dict[str, np.ndarray]:
        """The seed dict: every craft's `Craft.initial_state()` (each state slot's initial
        value and each input's seeded value), after finalize() (which fixes what the cameras
        declare). `tick.state.defaults()` / `tick.inputs.defaults()` are the same values."""
        self.finalize()
        out: dict[str, np.ndarray] = {}
        for craft in self.crafts:
            out.update(craft.initial_state())
        return out

    def compile(self, dt: float, *, integrator: str = "rk4", parameters: Any = ()) -> Any:
        """Trace the world into a Tick at step `dt` (s). `parameters` names promotable
        Parameters (`"<craft>.<part>.<param>"`) to make live graph inputs, or "all"."""
        from .trace.closed_loop import close
        from .trace.tick import build
        self.finalize()
        # the world's controllers (manta.parts.control.ControlPart), if any, run in the tick
        return close(self, build(self, dt, integrator=integrator, parameters=parameters))
