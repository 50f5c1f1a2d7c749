"""Frame tags. A frame is a class; values are typed by it (`Vec3[CraftFrame]`)."""
from __future__ import annotations


class Frame:
    """Base of every frame tag. Subclass it for a part's own output frame (joints do)."""

    description = "a reference frame"

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)


class WorldFrame(Frame):
    """The local tangent frame: x east, y north, z up (ENU), metres."""

    description = "world ENU (x east, y north, z up)"


class CraftFrame(Frame):
    """The craft's body frame: x forward, y left, z up (FLU), at the craft origin."""

    description = "craft body FLU (x forward, y left, z up)"


def frame_name(frame: type[Frame] | None) -> str:
    return "None" if frame is None else frame.__name__
