"""World fields: gravity, magnetic, density, flow (wind or current, with 1-cosine `Gust`s and
`Dryden` turbulence), collision, optical.

A field is registered on the World (`world.add(GravityField())`). Parts sample it through
`ctx.field(GravityField).at(p_world)`. An unregistered field reads as its `empty()` default
(zero gravity, zero magnetic field, no fluid, still air), so a part never special-cases it.
Field sources riding crafts (GravitySource, MagneticSource, ...) are gathered into the fields by
`World.finalize()`; they sample the source crafts' current state through the trace.
"""
from .base import BoundField, Field
from .collision import CollisionField, Plane, Sphere
from .environment import DensityField, FlowField, GravityField, MagneticField
from .optical import OpticalField
from .sources import CraftBorne, Dipole, Ellipsoid, PointMass
from .wind import Dryden, Gust

__all__ = ["Field", "BoundField", "GravityField", "MagneticField", "DensityField", "FlowField",
           "CollisionField", "Plane", "Sphere", "OpticalField", "CraftBorne", "PointMass",
           "Dipole", "Ellipsoid", "Gust", "Dryden"]
