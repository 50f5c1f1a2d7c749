"""Craft and its RootPart: a rigid body carrying a tree of parts."""
from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from .ir.module import check_name, finite_vec3
from .parts.base import CompositePart, Part


class RootPart(CompositePart):
    """The root of a craft's part tree; its output frame is the craft body frame (FLU)."""


class Craft:
    """A rigid body carrying a tree of parts.

    The rigid-body state is `<name>.position` (world ENU, m), `<name>.velocity` (world, m/s, of
    the craft origin), `<name>.attitude` (unit quaternion w, x, y, z, craft FLU -> world ENU)
    and `<name>.angular_velocity` (body FLU, rad/s).
    """

    def __init__(self, name: str, *, position: Any = (0.0, 0.0, 0.0),
                 velocity: Any = (0.0, 0.0, 0.0), attitude: Any = (1.0, 0.0, 0.0, 0.0),
                 angular_velocity: Any = (0.0, 0.0, 0.0)) -> None:
        who = f"Craft({name!r})"
        self.name = check_name(name, who="Craft")
        self.position = finite_vec3(position, who=who, what="position")
        self.velocity = finite_vec3(velocity, who=who, what="velocity")
        self.angular_velocity = finite_vec3(angular_velocity, who=who, what="angular_velocity")
        q = np.asarray(attitude, dtype=float).reshape(-1)
        if q.size != 4 or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            raise ValueError(f"{who}: attitude must be a non-zero quaternion (w, x, y, z), "
                             f"got {attitude!r}")
        self.attitude = tuple(float(x) for x in q / np.linalg.norm(q))
        self.root = RootPart(self.name)

    def add(self, part: Part) -> Part:
        """Attach a part to the craft's root (same as `craft.root.add(part)`)."""
        return self.root.add(part)

    def parts(self) -> Iterator[Part]:
        """Every part of the craft, depth first, the root excluded."""
        it = self.root.walk()
        next(it)
        yield from it

    def part(self, name: str) -> Part:
        for p in self.parts():
            if p.name == name:
                return p
        raise KeyError(f"Craft {self.name!r}: no part named {name!r}. Parts: "
                       f"{[p.name for p in self.parts()]}")

    def qualified(self, part: Part) -> str:
        return f"{self.name}.{part.name}"

    def rigid_initial(self) -> dict[str, np.ndarray]:
        return {f"{self.name}.position": np.array(self.position),
                f"{self.name}.velocity": np.array(self.velocity),
                f"{self.name}.attitude": np.array(self.attitude),
                f"{self.name}.angular_velocity": np.array(self.angular_velocity)}

    def initial_state(self) -> dict[str, Any]:
        """The seed of every slot of this craft that starts from a value, by slot name.

        The rigid-body state (`<craft>.position`, ...) as constructed; each part's States at
        their `init` or construction override; its Inputs at their declared default or
        construction override (`Motor("m", torque_cmd=0.5)` seeds 0.5); and what each Noise
        channel seeds through `Noise.initial_state_entries(name, part)` (an engaged random
        walk's bias, zero). A scalar slot is a numpy float64, the others 1-D arrays, as
        `Layout.unpack` returns them. `World.initial_state()` and the tick's slot defaults
        (`tick.state.defaults()`, `tick.inputs.defaults()`) are built from it; a camera's
        channels follow its targets, so ask the world (which finalizes first) for those.
        """
        out: dict[str, Any] = {k: v for k, v in self.rigid_initial().items()}
        for part in self.parts():
            q = self.qualified(part)
            for k in part.state_declarations():
                out[f"{q}.{k}"] = _seed_value(part, "state", k, getattr(part, k))
            for k in part.input_declarations():
                out[f"{q}.{k}"] = _seed_value(part, "input", k, getattr(part, k))
            for k, decl in part.noise_declarations().items():
                for name, v in decl.initial_state_entries(k, part).items():
                    out[f"{q}.{name}"] = _seed_value(part, f"noise channel {k!r} entry", name, v)
        return out

    def __repr__(self) -> str:
        return f"Craft({self.name!r}, parts={[p.name for p in self.parts()]})"


def _seed_value(part: Part, what: str, name: str, value: Any) -> Any:
    """A seed as Layout.unpack returns it: a float64 scalar, or a 1-D float array."""
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if not np.all(np.isfinite(arr)) or arr.size == 0:
        raise ValueError(f"{part.who}: {what} {name!r} seeds {value!r}, which is not a finite "
                         f"number or vector. Pass {name}=<number> when constructing the part.")
    return arr[0] if arr.size == 1 else arr

