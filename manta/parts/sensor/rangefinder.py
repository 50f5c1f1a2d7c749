"""Rangefinder: a single-beam lidar / sonar measuring the distance to the world's planes."""
from __future__ import annotations

from typing import Any

import casadi as ca

from ...fields import CollisionField
from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate, WhiteNoise
from .._util import positive, unit_axis
from ..base import Part
from ._rate import check_rate

_GRAZING = 1e-6     # |cos| below which a beam runs parallel to a plane (never hits it)


class Rangefinder(Part):
    """Single-beam range sensor (a downward lidar for landing, a sonar altimeter).

    Output `distance` (m): how far the beam, from the mount point along `axis` (part frame,
    default -z: straight down from a level craft), travels to the nearest plane of the world's
    CollisionField it points at, plus `distance_noise`, clamped to [`min_distance`,
    `max_distance`] as a real sensor (and PX4's Gazebo lidar) reports it: beyond its reach, or
    with no plane ahead, it reads `max_distance`. For a plane with signed distance d > 0 from the
    mount point and outward normal n, and the beam's world direction b:

        range = d / (-n . b)        where -n . b > 0 (the beam points at the plane), else none

    so a level sensor at height h over flat ground reads h, and tilted by theta reads
    h / cos(theta); a sensor inside a plane's solid (d <= 0) is blocked and reads
    `min_distance`. The CollisionField's spheres are not seen (only its planes). Defaults are
    the Gazebo lidar model's (0.06 .. 35 m). `rate` (Hz) is optional. An autopilot bridge sends
    it as a distance sensor (PX4: DISTANCE_SENSOR, facing down).
    """

    axis = Parameter((0.0, 0.0, -1.0), unit="1", description="beam direction, part frame")
    min_distance = Parameter(0.06, unit="m", description="closest reading")
    max_distance = Parameter(35.0, unit="m", description="farthest reading (its reach)")
    distance = Output(unit="m", description="range along the beam, clamped to the sensor's span")
    distance_noise = WhiteNoise("R1", unit="m", description="white range noise (per tick)")
    rate = Parameter(None, unit="Hz", description="sample rate (None: every tick)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        self.axis = unit_axis(self.axis, who=self.who, what="axis")
        lo = positive(self.min_distance, who=self.who, what="min_distance")
        hi = positive(self.max_distance, who=self.who, what="max_distance", allow_zero=False)
        if lo >= hi:
            raise ValueError(f"{self.who}: min_distance {lo} m must be below max_distance "
                             f"{hi} m.")
        self.min_distance, self.max_distance = lo, hi
        check_rate(self)

    def update(self, ctx: Any) -> PartUpdate:
        beam = ctx.to_world(Vec3[CraftFrame].constant(self.axis))
        reading = ca.SX(self.max_distance)
        for plane in ctx.field(CollisionField).planes:
            d, n = plane.contact(ctx.part_position)
            closing = -n.dot(beam).sx
            span = ca.if_else(closing > _GRAZING, d.sx / ca.fmax(closing, _GRAZING),
                              self.max_distance)
            span = ca.if_else(d.sx > 0, span, 0.0)      # buried in the solid: blocked
            reading = ca.fmin(reading, span)
        reading = reading + Scalar.coerce(self.distance_noise).sx
        reading = ca.fmin(ca.fmax(reading, self.min_distance), self.max_distance)
        return PartUpdate(Wrench.zero(CraftFrame), outputs={"distance": Scalar(reading)},
                          rates={"distance": self.rate})
