"""Coupling: the base of world couplings, forces between crafts (or a craft and the world)."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from ..parts.hooks import HookHost, hook

if TYPE_CHECKING:  # pragma: no cover
    from ..world import World


class Coupling(HookHost):
    """Base of what `world.add(x)` takes besides crafts and fields (e.g. `manta.Tether`).

    `World.finalize()` calls `attach(world)`; while a tick is traced, `forces(point)` returns
    the forces the coupling applies. Both hooks are declared here with their defaults; a
    subclass overrides what it needs (a misspelt hook is refused, see `manta.parts.hooks`).
    """

    @hook
    def attach(self, world: "World") -> None:
        """Called by World.finalize(): check and resolve what the coupling joins (e.g. that
        each endpoint rides a craft of the world). Default: nothing."""

    @hook
    def forces(self, point: Callable[[Any], tuple[Any, Any]]) -> list[tuple[Any, Any]]:
        """The forces of one trace: `[(part, force Vec3[WorldFrame] in N), ...]`, each applied
        at that part's mount point. `point(part) -> (p, v)` is a part's mount point position
        and velocity (Vec3[WorldFrame]). Default: none."""
        return []
