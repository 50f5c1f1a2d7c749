"""What ardupilot_gazebo's models need beyond the shared mapping (ArduPilotPlugin.cc,
libLiftDragPlugin's blade formulas):

- `airplane_axes`: the plugin's `<modelXYZToAirplaneXForwardZDown>` is the pose of ArduPilot's
  body frame (forward-right-down) on the IMU link; manta's body frame is forward-left-up, so the
  craft's body axes are that pose turned half a turn about its x (the Zephyr's model frame is
  x left, y back, z up: its body frame is the model's turned -90 deg about z);
- `mesh_boxes`: a link whose collision is a mesh (the Zephyr's wing) rests on the box of its
  own inertia (the uniform box with the link's mass and principal moments);
- `BladeThruster`: a propeller whose thrust is LiftDrag on its blades, with the blades' angle
  of attack changed by the inflow along the rotor's axis, as the plugin computes it.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from ..fields import FlowField
from ..ir.frames import CraftFrame
from ..ir.values import Scalar, Vec3
from ..ir.wrench import Wrench
from ..parts import Parameter, Thruster
from .poses import Pose, parse_pose
from .tree import Collision, Link, ModelTree

#: half a turn about x: forward-right-down <-> forward-left-up
FRD_FLU = np.diag([1.0, -1.0, -1.0])


def airplane_axes(node: Any) -> np.ndarray:
    """The rotation of manta's body axes (FLU) in the frame the plugin's
    `<modelXYZToAirplaneXForwardZDown>` is given in (identity without the element: the
    plugin's default, half a turn about x, is FRD on an FLU model)."""
    if node is None or not node.text.strip():
        return np.eye(3)
    R = parse_pose(node).R @ FRD_FLU
    R[np.abs(R) < 1e-12] = 0.0
    return R


def mesh_boxes(tree: ModelTree, links: list[Link]) -> list[tuple[Link, Any, Collision]]:
    """(link, the mesh collision's node, a box Collision) for each link of `links` whose
    collisions include a mesh: the box of the link's inertia, at its centre of mass along its
    principal axes (sides sqrt(6 (Ij + Ik - Ii) / m)), that the mesh's link rests on."""
    out = []
    for link in links:
        meshes = [c for c in link.node.findall("collision")
                  if (g := c.find("geometry")) is not None and g.find("mesh") is not None]
        if not meshes or link.inertial is None:
            continue
        I, m = link.inertial.inertia, link.inertial.mass
        moments, axes = np.linalg.eigh(I)
        if np.linalg.det(axes) < 0:
            axes[:, 2] = -axes[:, 2]
        total = float(np.sum(moments))
        sides = tuple(math.sqrt(max(6.0 * (total - 2.0 * float(moments[i])) / m, 0.0))
                      for i in range(3))
        if max(sides) <= 0.0:
            continue                    # a point mass: nothing to rest on
        box = Collision(meshes[0].attrib.get("name", "") or link.name + "_mesh", "box",
                        sides, Pose(axes, np.asarray(link.inertial.com, float)), meshes[0])
        out.append((link, meshes[0], box))
    return out


def _cl_cd(alpha: Any, a: dict[str, float]) -> tuple[Any, Any]:
    """liftdrag_plugin.cpp's cl and cd at alpha (symbolic): linear below the stall, the stall
    slopes beyond it with cl kept on its side of 0, cd made positive."""
    s, cla, cda = a["alpha_stall"], a["cla"], a["cda"]
    cl_hi = ca.fmax(cla * s + a["cla_stall"] * (alpha - s), 0.0)
    cl_lo = ca.fmin(-cla * s + a["cla_stall"] * (alpha + s), 0.0)
    cd_hi = cda * s + a["cda_stall"] * (alpha - s)
    cd_lo = -cda * s + a["cda_stall"] * (alpha + s)
    cl = ca.if_else(alpha > s, cl_hi, ca.if_else(alpha < -s, cl_lo, cla * alpha))
    cd = ca.if_else(alpha > s, cd_hi, ca.if_else(alpha < -s, cd_lo, cda * alpha))
    return cl, ca.fabs(cd)


class BladeThruster(Thruster):
    """A propeller of identical LiftDrag blades, their centres of pressure at a radius r from
    the axis, spun at throttle * `tip_speed` / r (ArduPilotPlugin's
    VELOCITY control, whose loop Gazebo holds at the target): per blade, the cp moves at
    U = throttle * tip_speed along its forward and at V (the air's speed past the rotor
    along the thrust, + forward) along its upward, so (liftdrag_plugin.cpp) alpha =
    a0 - atan2(V, U), q = rho (U^2 + V^2) / 2 area, lift q cl(alpha) across the blade's
    path and drag q cd(alpha) along it:

        thrust = blades q (cl U - cd V) / |(U, V)|    along the thrust direction
        torque = blades q (cl V + cd U) / |(U, V)| r    against the spin

    `force_quadratic` and `torque_quadratic` are the still-air values at full throttle
    (V = 0, U = tip_speed: alpha = a0), so the part scales them by
    |(U, V)| (cl U - cd V) / (tip_speed^2 cl(a0)) and |(U, V)| (cl V + cd U) /
    (tip_speed^2 cd(a0)); `coefficients` are the blades' a0, cla, cda, alpha_stall,
    cla_stall, cda_stall (cl(a0) and cd(a0) > 0).
    `thrust_fraction`, the noises and `throttle` are the Thruster's; there is no motor
    lag (Gazebo's velocity loop settles within a tick) and no thrust lapse (the inflow is
    the lapse). The blades' edgewise flow in forward flight is not modelled."""

    tip_speed = Parameter(1.0, unit="m/s", description="the blades' cp speed at full "
                          "throttle")

    def __init__(self, name: str, *, coefficients: dict[str, float], **overrides: Any
                 ) -> None:
        super().__init__(name, **overrides)
        self.coefficients = {k: float(coefficients[k]) for k in (
            "a0", "cla", "cda", "alpha_stall", "cla_stall", "cda_stall")}
        cl0, cd0 = blade_coefficients(self.coefficients["a0"], self.coefficients)
        if not (cl0 > 0 and cd0 > 0):
            raise ValueError(f"{self.who}: the blades' cl and cd at a0 must be > 0, got "
                             f"{cl0:g} and {cd0:g}")
        if self.lagged or self.zero_thrust_speed > 0:
            raise ValueError(f"{self.who}: a BladeThruster has no motor lag and no thrust "
                             f"lapse (its inflow is the lapse)")

    def update(self, ctx: Any) -> Any:
        V3 = Vec3[CraftFrame]  # type: ignore[type-arg]  # the metaclass's frame-tagged class
        u = Scalar(ca.fmin(ca.fmax(Scalar.coerce(self.throttle).sx, 0.0), 1.0))
        fq = V3.coerce(self.force_quadratic)
        w = ctx.to_craft(ctx.part_velocity - ctx.field(FlowField).at(ctx.part_position))
        V = fq.dot(w).sx / fq.safe_norm().sx        # along the thrust: the air from ahead
        tip = Scalar.coerce(self.tip_speed).sx
        U = u.sx * tip
        speed = ca.sqrt(U * U + V * V + 1e-12)
        cl, cd = _cl_cd(self.coefficients["a0"] - ca.atan2(V, U), self.coefficients)
        # as fractions of the still-air full-throttle force and torque (alpha = a0, U = tip)
        cl0, cd0 = _cl_cd(self.coefficients["a0"], self.coefficients)
        q = speed / (tip * tip) * Scalar.coerce(self.thrust_fraction).sx
        thrust = q * (cl * U - cd * V) / cl0
        drag = q * (cl * V + cd * U) / cd0
        f = fq * Scalar(thrust) + self.force_noise
        t = V3.coerce(self.torque_quadratic) * Scalar(drag) + self.torque_noise
        return Wrench(f, t)


def blade_coefficients(alpha: float, c: dict[str, float]) -> tuple[float, float]:
    """liftdrag_plugin.cpp's (cl, cd) at alpha, in floats (`_cl_cd`'s)."""
    s = c["alpha_stall"]
    if alpha > s:
        cl = max(c["cla"] * s + c["cla_stall"] * (alpha - s), 0.0)
        cd = c["cda"] * s + c["cda_stall"] * (alpha - s)
    elif alpha < -s:
        cl = min(-c["cla"] * s + c["cla_stall"] * (alpha + s), 0.0)
        cd = -c["cda"] * s + c["cda_stall"] * (alpha + s)
    else:
        cl, cd = c["cla"] * alpha, c["cda"] * alpha
    return cl, abs(cd)


def blade_fractions(c: dict[str, float], tip_speed: float, u: float, V: float
                    ) -> tuple[float, float]:
    """`BladeThruster`'s thrust and torque as fractions of the still-air full-throttle ones,
    at throttle u and axial air speed V, in floats (the report's figures; tests check the
    part against it)."""
    U = u * tip_speed
    cl, cd = blade_coefficients(c["a0"] - math.atan2(V, U), c)
    cl0, cd0 = blade_coefficients(c["a0"], c)
    q = math.hypot(U, V) / tip_speed ** 2
    return q * (cl * U - cd * V) / cl0, q * (cl * V + cd * U) / cd0
