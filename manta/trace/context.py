"""The TickContext every part's update(ctx) receives, and the craft kinematics it reads."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca

from ..fields.base import BoundField
from ..fields.environment import GravityField
from ..ir.frames import CraftFrame, WorldFrame
from ..ir.values import Rotation, Scalar, Vec3, quat_mul
from ..parts.base import Part

if TYPE_CHECKING:  # pragma: no cover
    from .tracing import Trace


class CraftKinematics:
    """The symbolic rigid-body state of one craft inside a trace, plus its accelerations.

    The accelerations are placeholders while parts are traced (sensors read them); the tick
    builder substitutes the solved dynamics for them afterwards. A wrench may not depend on
    them (that would be an algebraic loop).
    """

    def __init__(self, name: str, position: Any, velocity: Any, attitude: Any,
                 angular_velocity: Any) -> None:
        self.name = name
        self.position = Vec3[WorldFrame](position)
        self.velocity = Vec3[WorldFrame](velocity)
        self.q = attitude
        self.attitude = Rotation[CraftFrame, WorldFrame](attitude)
        self.angular_velocity = Vec3[CraftFrame](angular_velocity)
        self.acc_placeholder = ca.SX.sym(f"{name}__acc", 3)
        self.alpha_placeholder = ca.SX.sym(f"{name}__alpha", 3)


class TickContext:
    """What a part sees while its update(ctx) is traced.

    Attributes: `t` (Scalar, s), `dt` (s), `craft` (name), `part`, `frame` (the part's frame,
    CraftFrame on the root), `position`/`velocity` (craft origin, world), `attitude`
    (Rotation[CraftFrame, WorldFrame]), `angular_velocity` (body), `offset` (the part's mount
    point from the craft origin, craft frame), `part_position`/`part_velocity` (the mount
    point, world).
    """

    def __init__(self, trace: "Trace", kin: CraftKinematics, part: Part, offset: Vec3) -> None:
        self._trace = trace
        self._kin = kin
        self.t: Scalar = trace.t
        self.dt: float = trace.dt
        self.craft: str = kin.name
        self.part = part
        self.frame = CraftFrame
        self.position = kin.position
        self.velocity = kin.velocity
        self.attitude = kin.attitude
        self.angular_velocity = kin.angular_velocity
        self.offset = offset

    # frames ---------------------------------------------------------------------
    def to_world(self, v: Vec3) -> Vec3:
        return self.attitude.apply(v)

    def to_craft(self, v: Vec3) -> Vec3:
        return self.attitude.inverse().apply(v)

    @property
    def part_position(self) -> Vec3:
        return self.position + self.to_world(self.offset)

    @property
    def part_velocity(self) -> Vec3:
        return self.velocity + self.to_world(self.angular_velocity.cross(self.offset))

    # fields ---------------------------------------------------------------------
    def field(self, field_type: type) -> Any:
        """The registered field of this type (or its empty default), bound to this trace."""
        f = self._trace.fields.get(field_type) or self._trace.empty_field(field_type)
        return BoundField(f, self._trace, self.craft)

    # accelerations (outputs only) -----------------------------------------------
    @property
    def acceleration(self) -> Vec3:
        """Inertial acceleration of the craft origin, in craft coordinates (for sensors)."""
        return Vec3[CraftFrame](self._kin.acc_placeholder)

    @property
    def angular_acceleration(self) -> Vec3:
        return Vec3[CraftFrame](self._kin.alpha_placeholder)

    def specific_force(self, at: Vec3 | None = None) -> Vec3:
        """What an accelerometer at `at` (default: this part's mount point) reads, craft frame:
        the point's inertial acceleration minus gravity, f = a - g."""
        r = self.offset if at is None else Vec3[CraftFrame].coerce(at)
        w = self.angular_velocity
        a_point = self.acceleration + self.angular_acceleration.cross(r) + w.cross(w.cross(r))
        p_world = self.position + self.to_world(r)
        g = self.field(GravityField).at(p_world)
        return a_point - self.to_craft(g)


class PosedTickContext(TickContext):
    """The TickContext of a part that a joint moves: everything reads in the part's own frame.

    `pose` (manta.dynamics.articulated.Pose) places the part frame on the body: `pose.R` /
    `pose.q` rotate part -> craft body, `pose.r` is the mount point (craft coordinates). The
    part frame keeps the CraftFrame tag (a part on the root has the body frame as its own), so
    stock parts run unchanged: `attitude` is the part frame's attitude (part -> world),
    `to_world`/`to_craft` rotate between world and the part frame, `angular_velocity` is the
    part frame's absolute rate in part coordinates, and a returned wrench (part frame, about
    the mount point) is turned into the body by the framework. `offset` stays the mount point
    in craft-body coordinates.
    """

    def __init__(self, trace: "Trace", kin: CraftKinematics, part: Part, pose: Any,
                 qdd_placeholder: Any) -> None:
        super().__init__(trace, kin, part, Vec3[CraftFrame](pose.r))
        self.pose = pose
        self._qdd = qdd_placeholder
        self._R = pose.R
        self.body_attitude = kin.attitude
        self.attitude = Rotation[CraftFrame, WorldFrame](quat_mul(kin.q, pose.q))
        self._w_body = pose.angular_velocity(kin.angular_velocity.sx)
        self.angular_velocity = Vec3[CraftFrame](ca.mtimes(pose.R.T, self._w_body))

    def to_body(self, v: Vec3) -> Vec3:
        """A part-frame vector in craft-body coordinates."""
        return Vec3[CraftFrame](ca.mtimes(self._R, Vec3[CraftFrame].coerce(v).sx))

    @property
    def part_position(self) -> Vec3:
        return self.position + self.body_attitude.apply(self.offset)

    @property
    def part_velocity(self) -> Vec3:
        v = ca.cross(self._kin.angular_velocity.sx, self.pose.r) + self.pose.v_rel
        return self.velocity + self.body_attitude.apply(Vec3[CraftFrame](v))

    @property
    def joint_acceleration(self) -> Any:
        """The craft's joint accelerations qdd (placeholder: outputs only, like acceleration)."""
        return self._qdd

    def specific_force(self, at: Vec3 | None = None) -> Vec3:
        """What an accelerometer reads, part frame: f = a - g at the mount point, or at `at`
        (a point fixed in the part frame, part coordinates relative to the mount point)."""
        kin = self._kin
        acc, ang = self.pose.acceleration(kin.acc_placeholder, kin.alpha_placeholder, self._qdd,
                                          kin.angular_velocity.sx)
        rho = ca.SX.zeros(3, 1) if at is None else ca.mtimes(self._R,
                                                              Vec3[CraftFrame].coerce(at).sx)
        W = self._w_body
        acc = acc + ca.cross(ang, rho) + ca.cross(W, ca.cross(W, rho))
        p_world = self.part_position + self.body_attitude.apply(Vec3[CraftFrame](rho))
        g = self.field(GravityField).at(p_world)
        return Vec3[CraftFrame](ca.mtimes(self._R.T, acc)) - self.to_craft(g)
