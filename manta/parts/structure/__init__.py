"""Structure: mass, buoyancy, contact."""
from .collider import Collider
from .mass import Mass
from .point_buoy import PointBuoy
from .uuv_hydrodynamics import UUVHydrodynamics

__all__ = ["Mass", "PointBuoy", "Collider", "UUVHydrodynamics"]
