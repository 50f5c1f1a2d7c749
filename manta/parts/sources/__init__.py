"""Field sources: parts that ride a craft and add to a world field."""
from .base import FieldSource
from .gravity_source import GravitySource
from .magnetic_source import MagneticSource
from .optical_source import OpticalSource

__all__ = ["FieldSource", "GravitySource", "MagneticSource", "OpticalSource"]
