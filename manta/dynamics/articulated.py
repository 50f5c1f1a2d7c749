"""Articulated crafts: the kinematic pass over a joint tree and the coupled equations of motion.

Generalized speeds of a craft with n joints: u = [v_B, omega, qd] (craft-origin velocity and
body rate, craft coordinates, then the joint rates); the unknowns are their derivatives
[a_B, alpha, qdd]. Every part has a `Pose`: its frame's rotation R (part -> craft body), its
mount point r (craft coordinates) and the partial velocities of that point, `Jv` (3 x n) and of
the frame, `Jw` (3 x n), with respect to the joint rates. Its absolute velocities are then

    V = v_B + omega x r + Jv qd,      W = omega + Jw qd,

i.e. V = Pv u, W = Pw u with Pv = [I, -[r]x, Jv], Pw = [0, I, Jw]. Kane's equations, summed over
the Mass parts i (mass m_i, inertia Ic_i = R_i diag(moi_i) R_i^T about the mount point), give

    M = sum_i m_i Pv_i^T Pv_i + Pw_i^T Ic_i Pw_i
    M u' = Q - sum_i [ m_i Pv_i^T b_i + Pw_i^T (Ic_i beta_i + W_i x Ic_i W_i) ]

with the velocity-product accelerations b = omega x (omega x r) + 2 omega x Jv qd + (dJv/dt) qd
and beta = omega x Jw qd + (dJw/dt) qd ((dJ/dt) qd is `casadi.jtimes` of J qd along qd). Q
collects every part's wrench (Pv^T F + Pw^T T, craft coordinates, at its mount point) and the
joints' efforts on their own rows. With no joints this is exactly `rigid_body_system`. The
system is solved in the graph (a small dense solve), so momentum exchange is exact.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..ir.values import quat_mul
from ..parts.articulation.joint import ArticulatedJoint
from ..parts.base import CompositePart, Part
from .rigid_body import GeneralizedSystem, MassProperties, skew

if TYPE_CHECKING:
    from ..craft import Craft


def has_joints(craft: Craft) -> bool:
    return any(isinstance(p, ArticulatedJoint) for p in craft.parts())


@dataclass
class Pose:
    """A part frame on its craft. `q`/`R`: part -> craft rotation (quaternion w,x,y,z / matrix);
    `r`: mount point (craft coordinates, m); `Jv`, `Jw`: partial velocities (3 x n);
    `moving`: whether any joint moves it. `art` is the owning Articulation."""

    art: "Articulation"
    q: Any
    R: Any
    r: Any
    Jv: Any
    Jw: Any
    moving: bool

    @cached_property
    def v_rel(self) -> Any:
        """Mount-point velocity relative to the body (craft coordinates)."""
        return ca.mtimes(self.Jv, self.art.qd)

    @cached_property
    def w_rel(self) -> Any:
        """Frame angular velocity relative to the body (craft coordinates)."""
        return ca.mtimes(self.Jw, self.art.qd)

    @cached_property
    def jt_v(self) -> Any:
        """(dJv/dt) qd: the relative acceleration of the mount point at qdd = 0."""
        return ca.jtimes(self.v_rel, self.art.q, self.art.qd) if self.moving else ca.SX.zeros(3)

    @cached_property
    def jt_w(self) -> Any:
        return ca.jtimes(self.w_rel, self.art.q, self.art.qd) if self.moving else ca.SX.zeros(3)

    @cached_property
    def Pv(self) -> Any:
        return ca.horzcat(ca.SX.eye(3), -skew(self.r), self.Jv)

    @cached_property
    def Pw(self) -> Any:
        return ca.horzcat(ca.SX.zeros(3, 3), ca.SX.eye(3), self.Jw)

    def angular_velocity(self, omega: Any) -> Any:
        """Absolute angular velocity of the part frame, craft coordinates."""
        return omega + self.w_rel

    def acceleration(self, a_B: Any, alpha: Any, qdd: Any, omega: Any) -> tuple[Any, Any]:
        """(inertial acceleration of the mount point, angular acceleration of the frame), both
        craft coordinates, given the generalized accelerations (or their placeholders)."""
        r = self.r
        acc = (a_B + ca.cross(alpha, r) + ca.cross(omega, ca.cross(omega, r))
               + 2 * ca.cross(omega, self.v_rel) + ca.mtimes(self.Jv, qdd) + self.jt_v)
        ang = alpha + ca.mtimes(self.Jw, qdd) + self.jt_w + ca.cross(omega, self.w_rel)
        return acc, ang


class Articulation:
    """The joint tree of one craft inside one trace: poses, and the system being assembled."""

    def __init__(self, craft: Craft, state: dict[str, Any], kin: Any) -> None:
        """`state`: the trace's state symbols by slot name; `kin`: the craft's
        CraftKinematics (body rate and the acceleration placeholders)."""
        self.craft = craft
        self.joints: list[ArticulatedJoint] = [p for p in craft.parts()
                                               if isinstance(p, ArticulatedJoint)]
        self.index = {id(j): k for k, j in enumerate(self.joints)}
        self.n = n = len(self.joints)
        q = [state[f"{craft.name}.{j.name}.{j.coordinate}"] for j in self.joints]
        qd = [state[f"{craft.name}.{j.name}.rate"] for j in self.joints]
        self.q = ca.vertcat(*q) if q else ca.SX(0, 1)
        self.qd = ca.vertcat(*qd) if qd else ca.SX(0, 1)
        self.omega = kin.angular_velocity.sx
        self.qdd_placeholder = ca.SX.sym(f"{craft.name}__qdd", n)
        self.placeholders = [kin.acc_placeholder, kin.alpha_placeholder, self.qdd_placeholder]
        self.poses: dict[int, Pose] = {}
        zero = ca.SX.zeros(3, n)
        self._walk(craft.root, ca.SX(ca.DM([1.0, 0.0, 0.0, 0.0])), ca.SX.eye(3),
                   ca.SX.zeros(3, 1), zero, zero, False)
        N = 6 + n
        self.M = ca.SX.zeros(N, N)
        self.rhs = ca.SX.zeros(N, 1)
        self.mass = MassProperties.zero()

    # -- the kinematic pass ----------------------------------------------------------------
    def _walk(self, node: CompositePart, fq: Any, fR: Any, fr: Any, fJv: Any, fJw: Any,
              moving: bool) -> None:
        """Poses of `node`'s children, given its output frame (fq, fR at origin fr, whose
        origin moves with partial velocities fJv and which turns with fJw)."""
        for child in node.children:
            rho = ca.mtimes(fR, ca.DM(child.transform))
            r = fr + rho
            Jv = fJv - ca.mtimes(skew(rho), fJw)  # a point fixed in the frame: vF + wF x rho
            self.poses[id(child)] = Pose(self, fq, fR, r, Jv, fJw, moving)
            if isinstance(child, ArticulatedJoint):
                self._walk(child, *self._output_frame(child, fq, fR, r, Jv, fJw), True)
            elif isinstance(child, CompositePart):
                self._walk(child, fq, fR, r, Jv, fJw, moving)

    def _output_frame(self, joint: ArticulatedJoint, fq: Any, fR: Any, r: Any, Jv: Any,
                      fJw: Any) -> tuple[Any, Any, Any, Any, Any]:
        k = self.index[id(joint)]
        dq, dR, dt = joint.motion(self.q[k])
        a = ca.mtimes(fR, ca.DM(joint.axis))
        e = ca.DM.zeros(1, self.n)
        e[k] = 1.0
        if joint.revolute:
            return quat_mul(fq, dq), ca.mtimes(fR, dR), r, Jv, fJw + ca.mtimes(a, e)
        shift = ca.mtimes(fR, dt)
        return (fq, fR, r + shift, Jv - ca.mtimes(skew(shift), fJw) + ca.mtimes(a, e), fJw)

    def pose(self, part: Part) -> Pose:
        return self.poses[id(part)]

    # -- assembling M u' = rhs -------------------------------------------------------------
    def add_body(self, part: Part, m: Any, moi_diag: Any) -> None:
        """A Mass part: its inertia through the joints and its velocity-product terms."""
        pose = self.pose(part)
        Ic = ca.mtimes([pose.R, ca.diag(moi_diag), pose.R.T])
        Pv, Pw = pose.Pv, pose.Pw
        self.M = self.M + m * ca.mtimes(Pv.T, Pv) + ca.mtimes([Pw.T, Ic, Pw])
        w = self.omega
        W = pose.angular_velocity(w)
        b = ca.cross(w, ca.cross(w, pose.r)) + 2 * ca.cross(w, pose.v_rel) + pose.jt_v
        beta = ca.cross(w, pose.w_rel) + pose.jt_w
        self.rhs = self.rhs - (m * ca.mtimes(Pv.T, b)
                               + ca.mtimes(Pw.T, ca.mtimes(Ic, beta) + ca.cross(W, ca.mtimes(Ic, W))))
        self.mass.add_inertia(m, pose.r, Ic)

    def _generalized(self, pose: Pose, force: Any, torque: Any) -> None:
        """A force and torque (craft coordinates) at a mount point, as generalized forces."""
        self.rhs = self.rhs + ca.mtimes(pose.Pv.T, force) + ca.mtimes(pose.Pw.T, torque)

    def add_force(self, part: Part, force: Any) -> None:
        """A force (craft coordinates) acting at the part's mount point (a coupling's)."""
        self._generalized(self.pose(part), force, ca.SX.zeros(3, 1))

    def add_wrench(self, part: Part, wrench: Any) -> None:
        """A part's wrench, in its own frame about its mount point."""
        pose = self.pose(part)
        self._generalized(pose, ca.mtimes(pose.R, wrench.force.sx),
                          ca.mtimes(pose.R, wrench.torque.sx))

    def add_effort(self, joint: Part, effort: Any) -> None:
        """A joint's effort (actuation and damping) on its own row."""
        e = ca.DM.zeros(6 + self.n, 1)
        e[6 + self.index[id(joint)]] = 1.0
        self.rhs = self.rhs + e * effort

    def system(self) -> GeneralizedSystem:
        return GeneralizedSystem(self.M, self.rhs)

    def solve(self) -> list:
        """[a_B, alpha, qdd] solved in the graph (a massless joint is refused first when M is
        constant; otherwise the tick builder checks M at the initial state)."""
        if self.M.is_constant():
            check_joint_inertia(self.craft.name, self.joints, np.array(ca.evalf(self.M)))
        u_dot = self.system().solve()
        return [u_dot[0:3], u_dot[3:6], u_dot[6:]]


def check_joint_inertia(craft: str, joints: list, M: np.ndarray) -> None:
    """Refuse a joint whose row of the mass matrix is (near) zero: nothing it moves has mass or
    inertia along its motion, so its acceleration is undefined."""
    scale = max(1.0, float(np.max(np.abs(np.diag(M)))))
    bad = [j for k, j in enumerate(joints) if not M[6 + k, 6 + k] > 1e-12 * scale]
    if bad:
        raise ValueError(
            f"Craft {craft!r}: " + "; ".join(
                f"{j.who} moves nothing with {'inertia about' if j.revolute else 'mass along'} "
                f"its axis {tuple(round(a, 6) for a in j.axis)}" for j in bad)
            + ", so its motion is undefined. Add a child Mass (with moi for a rotor), e.g. "
              "joint.add(Mass('rotor', mass=0.1, moi=(1e-4, 1e-4, 2e-4))).")
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if eig.min() <= 1e-12 * max(1.0, eig.max()):
        raise ValueError(f"Craft {craft!r}: the articulated mass matrix is singular (eigenvalues "
                         f"{np.round(eig, 12).tolist()}). Give the Mass parts a moi.")
