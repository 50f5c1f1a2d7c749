"""Structure: mass, buoyancy, contact."""
from .collider import Collider
from .mass import Mass
from .point_buoy import PointBuoy

__all__ = ["Mass", "PointBuoy", "Collider"]
