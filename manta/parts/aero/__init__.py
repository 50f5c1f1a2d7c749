"""Aerodynamics and hydrodynamics: polynomial drag surfaces, symmetric airfoils and Gazebo's
lift/drag panels."""
from .drag_surface import DragSurface
from .lift_drag import LiftDrag
from .naca_airfoil import Naca00xx

__all__ = ["DragSurface", "LiftDrag", "Naca00xx"]
