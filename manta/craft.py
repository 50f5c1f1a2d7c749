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

    def __repr__(self) -> str:
        return f"Craft({self.name!r}, parts={[p.name for p in self.parts()]})"
