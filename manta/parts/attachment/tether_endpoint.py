"""TetherEndpoint: the marker for one end of a tether."""
from __future__ import annotations

from typing import Any

from ...ir.frames import CraftFrame
from ...ir.wrench import Wrench
from ..base import Part


class TetherEndpoint(Part):
    """Marker Part for one end of a tether. No wrench contribution; the Tether coupling
    applies the actual force using this part's transform as the attachment offset."""

    def update(self, ctx: Any) -> Wrench:
        return Wrench.zero(CraftFrame)
