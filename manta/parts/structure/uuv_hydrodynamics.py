"""UUVHydrodynamics: PX4's gazebo-classic UUV plugin (gazebo_uuv_plugin.cpp, the hippocampus'
added mass, damping and buoyancy) as a part."""
from __future__ import annotations

from typing import Any

import casadi as ca

from ...ir.frames import CraftFrame, WorldFrame
from ...ir.values import Vec3
from ...ir.wrench import Wrench
from .._declarations import Parameter
from ..base import Part


def _vec3(v: Any, who: str, what: str) -> tuple[float, float, float]:
    t = tuple(float(x) for x in v)
    if len(t) != 3:
        raise ValueError(f"{who}: {what} must be 3 numbers, got {v!r}.")
    return t


class UUVHydrodynamics(Part):
    """The hydrodynamics of PX4's gazebo_uuv_plugin (after Fossen 2011), at the mount point
    (the base link's centre of mass), in the body axes. With (u, v, w) the mount point's
    velocity and (p, q, r) the body rates, both in body coordinates:

        damping   F = -diag(damping_linear) (u, v, w),  M = -diag(damping_angular) (p, q, r)
        Coriolis  C = [[0, Zw w, -Yv v], [-Zw w, 0, Xu u], [Yv v, -Xu u, 0]],
                  Ct = the same of (Kp, Mq, Nr) and (p, q, r):
                  F += C (p, q, r),  M += C (u, v, w) + Ct (p, q, r)

    (Xu, Yv, Zw) = `added_mass_linear`, (Kp, Mq, Nr) = `added_mass_angular`: as in the plugin,
    the added mass enters only through its Coriolis and centripetal terms (the plugin adds no
    -M_A dv/dt force), and the water does not move.

    Buoyancy: `buoyancy` newtons straight up (world), at `cob` (body frame, from the mount
    point), scaled as the plugin does by the centre of buoyancy's height z (world) over the
    surface at z = 0: s = clamp(|z - h| / (2 h), 0, 1), and 0 above z = h, h =
    `height_scale_limit` (full below -h, fading to 0 at +h).
    """

    added_mass_linear = Parameter((0.0, 0.0, 0.0), unit="kg", description="Xu, Yv, Zw")
    added_mass_angular = Parameter((0.0, 0.0, 0.0), unit="kg m^2", description="Kp, Mq, Nr")
    damping_linear = Parameter((0.0, 0.0, 0.0), unit="N s/m", description="linear damping")
    damping_angular = Parameter((0.0, 0.0, 0.0), unit="N m s/rad",
                                description="angular damping")
    buoyancy = Parameter(0.0, unit="N", description="buoyant force, up, below the surface")
    cob = Parameter((0.0, 0.0, 0.0), unit="m", description="centre of buoyancy, body frame")
    height_scale_limit = Parameter(0.1, unit="m", description="half the surface's fade band")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        for what in ("added_mass_linear", "added_mass_angular", "damping_linear",
                     "damping_angular", "cob"):
            setattr(self, what, _vec3(getattr(self, what), self.who, what))
        self.buoyancy = float(self.buoyancy)
        h = abs(float(self.height_scale_limit))
        if not h > 0:
            raise ValueError(f"{self.who}: height_scale_limit must be non-zero, got "
                             f"{self.height_scale_limit!r}.")
        self.height_scale_limit = h

    def update(self, ctx: Any) -> Wrench:
        vel = ctx.to_craft(ctx.part_velocity).sx
        om = ctx.angular_velocity.sx
        u, v, w = vel[0], vel[1], vel[2]
        p, q, r = om[0], om[1], om[2]
        xu, yv, zw = self.added_mass_linear
        kp, mq, nr = self.added_mass_angular
        c_f = ca.vertcat(ca.horzcat(0, zw * w, -yv * v), ca.horzcat(-zw * w, 0, xu * u),
                         ca.horzcat(yv * v, -xu * u, 0))
        c_t = ca.vertcat(ca.horzcat(0, nr * r, -mq * q), ca.horzcat(-nr * r, 0, kp * p),
                         ca.horzcat(mq * q, -kp * p, 0))
        force = -ca.vertcat(*(d * x for d, x in zip(self.damping_linear, (u, v, w)))) + \
            ca.mtimes(c_f, om)
        torque = -ca.vertcat(*(d * x for d, x in zip(self.damping_angular, (p, q, r)))) + \
            ca.mtimes(c_f, vel) + ca.mtimes(c_t, om)
        wrench = Wrench(Vec3[CraftFrame](force), Vec3[CraftFrame](torque))
        if self.buoyancy:
            cob = Vec3[CraftFrame].constant(self.cob)
            z = (ctx.part_position + ctx.to_world(cob)).sx[2]
            h = self.height_scale_limit
            scale = ca.if_else(z > h, 0.0, ca.fmin(ca.fmax(ca.fabs((z - h) / (2 * h)), 0.0),
                                                   1.0))
            up = ctx.to_craft(Vec3[WorldFrame].constant((0.0, 0.0, 1.0)))
            f_b = up * (self.buoyancy * scale)
            wrench = wrench + Wrench(f_b, cob.cross(f_b))
        return wrench
