"""FieldSource: a part that contributes to a world field from the craft carrying it."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ...fields.base import Field
from ...ir.frames import CraftFrame
from ...ir.wrench import Wrench
from ..base import Part
from ..hooks import hook
from ..tree import mount_offset

if TYPE_CHECKING:  # pragma: no cover
    from ...craft import Craft
    from ...world import World


class FieldSource(Part):
    """Base of the parts that ride a craft and add to a world field (gravity, magnetic,
    optical). It exerts no wrench on its own craft; `World.finalize()` calls
    `register_source(world, craft)`, which appends `emitter(craft, offset)` (a
    `manta.fields.sources.CraftBorne` at the part's mount offset) to the world's
    `field_type` field. A world that has no such field gets an empty one (zero uniform part),
    so a GravitySource works in free space without a `GravityField(g=(0, 0, 0))`.

    The source's mass is not added to its carrier: give the carrier a `Mass` for that.
    """

    #: The field this source adds to (a `manta.fields.Field` subclass).
    field_type: type[Field]       # each source class names its field

    @hook
    def emitter(self, craft: Craft, offset: tuple) -> Any:
        """The contribution register_source() appends to the field: a
        `manta.fields.sources.CraftBorne` riding `craft` at `offset` (m, craft frame)."""
        raise NotImplementedError(f"{type(self).__name__}: must implement emitter()")

    def register_source(self, world: World, craft: Craft) -> None:
        self._refuse_joint_mount()
        field = world.fields.get(self.field_type)
        if field is None:
            field = self.field_type.empty()
            field.implicit = True  # made for this source; a field the user adds replaces it
            world.fields[self.field_type] = field
        field.sources.append(self.emitter(craft, mount_offset(self)))

    def _refuse_joint_mount(self) -> None:
        """A source rides its craft's body: on a joint it would silently ignore the joint's
        motion, so that mount is refused."""
        from ..articulation.joint import ArticulatedJoint
        node = self.parent
        while node is not None:
            if isinstance(node, ArticulatedJoint):
                raise ValueError(
                    f"{self.who}: field sources ride the craft body and cannot be mounted under "
                    f"the joint {node.who} (the source would not follow the joint). Add it to "
                    f"the craft (craft.add) or to a non-joint part.")
            node = node.parent

    def _where(self, craft: Craft) -> dict:
        return {"craft_name": craft.name, "part_name": self.name}

    def update(self, ctx: Any) -> Wrench:
        return Wrench.zero(CraftFrame)
