"""Field and BoundField: the base of every world field and its view inside one trace."""
from __future__ import annotations

from typing import Any

from ..ir.frames import WorldFrame
from ..ir.values import Vec3


class Field:
    """Base of world fields. `sources` are the craft-borne contributions set by finalize()."""

    #: True for a field World.finalize() made for a craft-borne source (a FieldSource on a
    #: world without that field): rebuilt by every finalize, replaced by a field the user adds.
    implicit: bool = False

    def __init__(self) -> None:
        self.sources: list[Any] = []

    @classmethod
    def empty(cls) -> "Field":
        raise NotImplementedError

    def bind(self, trace: Any) -> "BoundField":
        return BoundField(self, trace)

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Any:
        raise NotImplementedError


class BoundField:
    """A field seen from one part inside one trace (knows which craft asks)."""

    def __init__(self, field: Field, trace: Any, craft: str | None = None) -> None:
        self.field, self.trace, self.craft = field, trace, craft

    def at(self, p: Vec3) -> Any:
        return self.field.sample(Vec3[WorldFrame].coerce(p), self.trace, self.craft)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.field, name)
