"""OpticalSource: a labelled bounding ellipsoid riding its craft, for cameras to see."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ...fields.optical import OpticalField
from ...fields.sources import Ellipsoid
from .._declarations import Parameter
from .base import FieldSource

if TYPE_CHECKING:  # pragma: no cover
    from ...craft import Craft


class OpticalSource(FieldSource):
    """Adds a semantic ellipsoid disturbance that rides the carrying craft.

    Parameters: `semi_axes` (a, b, c), the half-extents of the bounding ellipsoid along the
    craft's body axes (m; roughly half the vehicle's length, width, height), centred at the
    part's mount point; `label`, the integer class id a camera reports with each box.
    Cameras on other crafts read it from the world's `OpticalField`.
    """

    field_type = OpticalField

    semi_axes = Parameter((1.0, 1.0, 1.0), unit="m", description="ellipsoid half-extents, body")
    label = Parameter(0, description="integer class id")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        problems = []
        try:
            axes = tuple(float(x) for x in self.semi_axes)
        except (TypeError, ValueError):
            axes = ()
        if len(axes) != 3 or not all(math.isfinite(a) and a > 0 for a in axes):
            problems.append(f"semi_axes must be three finite lengths > 0 m, got "
                            f"{self.semi_axes!r}; pass semi_axes=(a, b, c)")
        label = self.label
        if isinstance(label, bool) or not isinstance(label, int):
            if isinstance(label, float) and label.is_integer():
                label = int(label)
            else:
                problems.append(f"label must be an integer class id, got {self.label!r}")
        if problems:
            raise ValueError(f"{self.who}: " + "; ".join(problems) + ".")
        self.semi_axes, self.label = axes, int(label)

    def emitter(self, craft: Craft, offset: tuple) -> Ellipsoid:
        return Ellipsoid(semi_axes=self.semi_axes, label=self.label, offset=offset,
                         **self._where(craft))
