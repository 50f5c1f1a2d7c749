"""Aerodynamics and hydrodynamics: polynomial drag surfaces and symmetric airfoils."""
from .drag_surface import DragSurface
from .naca_airfoil import Naca00xx

__all__ = ["DragSurface", "Naca00xx"]
