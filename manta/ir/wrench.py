"""Wrench: a force and a torque in one frame, about one point."""
from __future__ import annotations

from typing import Any

from .errors import FrameError, where
from .frames import Frame, frame_name
from .values import Vec3


class Wrench:
    """Force (N) and torque (N m) in `frame`, the torque taken about the part's mount point.

    `shift(r)` moves the reference point: a force applied at offset `r` from a point exerts
    `r x F` about it, so the shifted wrench carries torque `tau + r x F`.
    """

    __slots__ = ("force", "torque", "frame")

    def __init__(self, force: Vec3, torque: Vec3 | None = None, *, frame: type[Frame] | None = None
                 ) -> None:
        if not isinstance(force, Vec3):
            raise TypeError(f"{where()}: Wrench force must be a Vec3 in a frame, got {force!r}. "
                            f"Pass e.g. Wrench(Vec3[CraftFrame].constant(0, 0, 1)).")
        frame = frame or force.frame
        torque = torque if torque is not None else Vec3[frame].zero()
        for what, v in (("force", force), ("torque", torque)):
            if not isinstance(v, Vec3) or v.frame is not frame:
                got = frame_name(v.frame) if isinstance(v, Vec3) else type(v).__name__
                raise FrameError(f"{where()}: Wrench {what} must be a Vec3[{frame_name(frame)}], "
                                 f"got {got}.")
        self.force, self.torque, self.frame = force, torque, frame

    @classmethod
    def zero(cls, frame: type[Frame]) -> "Wrench":
        return cls(Vec3[frame].zero(), Vec3[frame].zero(), frame=frame)

    def shift(self, offset: Vec3) -> "Wrench":
        """The same wrench about a point `offset` away (offset from new point to the old one)."""
        return Wrench(self.force, self.torque + offset.cross(self.force), frame=self.frame)

    def rotated(self, rotation: Any) -> "Wrench":
        """The wrench expressed in `rotation.to_frame` (a `Rotation[self.frame, G]`)."""
        return Wrench(rotation.apply(self.force), rotation.apply(self.torque),
                      frame=rotation.to_frame)

    def __add__(self, o: "Wrench") -> "Wrench":
        if not isinstance(o, Wrench):
            return NotImplemented
        if o.frame is not self.frame:
            raise FrameError(f"{where()}: cannot add wrenches in {frame_name(self.frame)} and "
                             f"{frame_name(o.frame)}.")
        return Wrench(self.force + o.force, self.torque + o.torque, frame=self.frame)

    def __repr__(self) -> str:
        return f"Wrench[{frame_name(self.frame)}](F={self.force.sx}, tau={self.torque.sx})"
