"""TrajectoryEndpoint: a spring-damper that slews its craft along a reference pose path."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca

from ...fields import GravityField
from ...ir.frames import CraftFrame, WorldFrame
from ...ir.manifold import SO3Manifold
from ...ir.values import Rotation, Vec3
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate
from ..base import Part

if TYPE_CHECKING:  # pragma: no cover
    from ...craft import Craft
    from ...world import World

_SO3 = SO3Manifold(from_frame=CraftFrame, to_frame=WorldFrame)


@dataclass(frozen=True)
class TrajectorySample:
    """One instant of a reference trajectory, built from the symbolic clock.

    `position` (required), `velocity`, `acceleration`: world ENU (Vec3[WorldFrame] or an
    (x, y, z) tuple; IR expressions of t make a moving reference). `attitude`: the reference
    craft -> world rotation, a Rotation[CraftFrame, WorldFrame] or a (w, x, y, z) quaternion;
    None holds the identity. `angular_velocity`: the reference angular velocity in world
    coordinates. Unset velocities and the acceleration are zero.
    """

    position: Any
    velocity: Any = None
    acceleration: Any = None
    attitude: Any = None
    angular_velocity: Any = None


def _world(v: Any) -> Vec3:
    return Vec3[WorldFrame].zero() if v is None else Vec3[WorldFrame].coerce(v)


def _quaternion(q: Any) -> Any:
    if q is None:
        return ca.DM([1.0, 0.0, 0.0, 0.0])
    if isinstance(q, Rotation):
        if q.from_frame is not CraftFrame or q.to_frame is not WorldFrame:
            raise TypeError(f"TrajectorySample.attitude must be a Rotation[CraftFrame, "
                            f"WorldFrame], got {type(q).__name__}")
        q = q.q
    if not isinstance(q, (ca.SX, ca.MX, ca.DM)):
        q = ca.DM([float(x) for x in q])
    return q / ca.sqrt(ca.dot(q, q))


class TrajectoryEndpoint(Part):
    """Spring-damper that slews its craft along a reference pose path.

    Parameters: `trajectory`, a callable `f(t) -> TrajectorySample` of the symbolic clock (a
    Scalar), required; `kp_pos`, `kd_pos` (N/m, N s/m), the position spring and damper (with
    `mass` set, critical damping is `kd_pos = 2 sqrt(kp_pos mass)`); `kp_att`, `kd_att`
    (N m/rad, N m s/rad), the attitude spring and damper; `mass` (kg), the craft mass: > 0
    adds gravity and acceleration feed-forward, `m (a_ref - g(p))`, for tight tracking; 0 (the
    default) is a pure spring, fine for a light craft in zero gravity, drooping `m g / kp_pos`
    under gravity.

        F   = kp_pos (p_ref - p) + kd_pos (v_ref - v) [+ mass (a_ref - g)]      (world)
        tau = kp_att log(q^-1 q_ref) + kd_att (R^T w_ref - w)                    (body)

    With the feed-forward and the true mass, the position error obeys
    `mass e'' + kd_pos e' + kp_pos e = 0`. Output `pos_error` (m, world): `p_ref - p`.

    Mount it on the craft root at the origin (the default transform); anything else is refused
    at `World.finalize()` (an off-origin mount would add a force x lever-arm torque).
    """

    trajectory = Parameter(None, description="f(t) -> TrajectorySample")
    kp_pos = Parameter(40.0, unit="N/m", description="position spring")
    kd_pos = Parameter(12.0, unit="N s/m", description="position damper")
    kp_att = Parameter(8.0, unit="N m/rad", description="attitude spring")
    kd_att = Parameter(4.0, unit="N m s/rad", description="attitude damper")
    mass = Parameter(0.0, unit="kg", description="craft mass for feed-forward (0: none)")
    pos_error = Output(unit="m", description="p_ref - p, world ENU")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        problems = []
        if self.trajectory is None or not callable(self.trajectory):
            problems.append(f"`trajectory` must be a callable f(t) -> TrajectorySample, got "
                            f"{self.trajectory!r}")
        for k in ("kp_pos", "kd_pos", "kp_att", "kd_att", "mass"):
            try:
                x = float(getattr(self, k))
            except (TypeError, ValueError):
                x = float("nan")
            if not (math.isfinite(x) and x >= 0.0):
                problems.append(f"{k} must be >= 0, got {getattr(self, k)!r}")
            else:
                setattr(self, k, x)
        if problems:
            raise ValueError(f"{type(self).__name__}({name!r}): " + "; ".join(problems) + ".")

    def finalize_in_world(self, world: World, craft: Craft) -> None:
        if self.parent is not craft.root or any(x != 0.0 for x in self.transform):
            raise ValueError(
                f"{self.who}: mount it on the craft root at the origin (the spring law acts on "
                f"the craft origin and attitude); got parent "
                f"{self.parent.name if self.parent else None!r}, transform {self.transform}. "
                f"Use craft.add(TrajectoryEndpoint(...)) without a transform.")

    def sample(self, t: Any) -> TrajectorySample:
        s = self.trajectory(t)
        if not isinstance(s, TrajectorySample):
            raise TypeError(f"{self.who}: trajectory(t) must return a TrajectorySample, got "
                            f"{type(s).__name__}. Return TrajectorySample(position=...).")
        return s

    def update(self, ctx: Any) -> PartUpdate:
        s = self.sample(ctx.t)
        p_ref, v_ref = _world(s.position), _world(s.velocity)
        err = p_ref - ctx.position
        F = err * self.kp_pos + (v_ref - ctx.velocity) * self.kd_pos
        if self.mass > 0.0:
            g = ctx.field(GravityField).at(ctx.position)
            F = F + (_world(s.acceleration) - g) * self.mass
        e_att = Vec3[CraftFrame](_SO3.boxminus(_quaternion(s.attitude), ctx.attitude.q))
        w_err = ctx.to_craft(_world(s.angular_velocity)) - ctx.angular_velocity
        tau = e_att * self.kp_att + w_err * self.kd_att
        return PartUpdate(Wrench(ctx.to_craft(F), tau), outputs={"pos_error": err})
