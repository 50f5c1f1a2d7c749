"""RevoluteJoint and PrismaticJoint: 1-DOF articulations whose children ride the moving output
frame.

A joint is a CompositePart. Its own frame (the *input* frame) is its parent's output frame at
the joint's `transform`; `axis` is a unit vector in that frame. A RevoluteJoint's output frame
is the input frame rotated by `angle` about `axis`; a PrismaticJoint's is translated by
`displacement` along `axis`. The joint coordinate and its `rate` are continuous states
(layout roles "joint.<coordinate>" / "joint.rate"): the integrator advances them with the rigid
body, from the joint-space rows of the craft's articulated system (manta.dynamics.articulated).

Effort on the joint coordinate: the actuator command (`torque_cmd` / `force_cmd`, clamped to
+-stall in "saturating" mode, ignored in "passive" mode) minus viscous `damping * rate`. The
joint reports it as the Output `torque` / `force` and hands it to the dynamics through
`JointUpdate.effort`.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ...ir.frames import CraftFrame
from ...ir.values import Scalar
from ...ir.wrench import Wrench
from .._declarations import Input, Output, Parameter, PartUpdate, State
from .._util import positive, unit_axis
from ..base import CompositePart

_PASSIVE = "passive"
_SATURATING = "saturating"
_MODES = (_PASSIVE, _SATURATING)


class JointUpdate(PartUpdate):
    """A joint's PartUpdate plus `effort`: the generalized force on its coordinate (N m for a
    revolute joint, N for a prismatic one), actuation and damping together."""

    __slots__ = ()

    def __init__(self, wrench: Any = None, *, effort: Any, **kw: Any) -> None:
        super().__init__(wrench, **kw)
        self.effort = effort


class ArticulatedJoint(CompositePart):
    """Base of the 1-DOF joints. Subclasses set `coordinate` (the state name of the joint
    coordinate), `command` / `stall` (attribute names of the command Input and its clamp),
    `effort_output` (the Output reporting the applied effort) and `revolute`."""

    coordinate = ""
    command = ""
    stall = ""
    effort_output = ""
    revolute = True
    rate: Any       # the joint coordinate's rate State, declared by each subclass
    damping: Any    # its viscous damping Parameter, declared by each subclass

    axis = Parameter((0.0, 0.0, 1.0), unit="1", description="unit axis in the input frame")
    mode = Parameter(_PASSIVE, description="'passive' (command ignored) or 'saturating'")

    def __init__(self, name: str, **overrides: Any) -> None:
        mode = overrides.get("mode", _PASSIVE)
        if mode not in _MODES:
            raise ValueError(
                f"{type(self).__name__} {name!r}: mode must be one of "
                f"{_MODES}, got {mode!r}")
        super().__init__(name, **overrides)
        # The kinematic pass and the joint-space rows both assume a unit
        # axis — normalize once here (a zero axis is a config error).
        self.axis = unit_axis(self.axis,
                              who=f"{type(self).__name__} {name!r}",
                              what="axis")
        problems = []
        for what in (self.stall, "damping"):
            try:
                setattr(self, what, positive(getattr(self, what), who=self.who, what=what))
            except ValueError as e:
                problems.append(str(e))
        if problems:
            raise ValueError("; ".join(problems) + ". Pass a non-negative number.")

    # -- what the trace and the dynamics read ----------------------------------------------
    @property
    def state_roles(self) -> dict[str, str]:
        """Layout roles of the joint's states: continuous, integrated with the rigid body."""
        return {self.coordinate: f"joint.{self.coordinate}", "rate": "joint.rate"}

    @property
    def state_velocities(self) -> dict[str, str]:
        """Which of the joint's states is each state's rate of change (Slot.velocity)."""
        return {self.coordinate: "rate"}

    def applied_effort(self) -> Scalar:
        """The actuator's part of the effort (while the part is bound to the trace)."""
        if self.mode == _PASSIVE:
            return Scalar(0.0)
        cmd = Scalar.coerce(getattr(self, self.command)).sx
        lim = Scalar.coerce(getattr(self, self.stall)).sx  # promotable: a constant or an input
        return Scalar(ca.fmax(-lim, ca.fmin(lim, cmd)))

    def update(self, ctx: Any) -> JointUpdate:
        applied = self.applied_effort()
        effort = applied - Scalar.coerce(self.rate) * Scalar.coerce(self.damping)
        return JointUpdate(Wrench.zero(CraftFrame), effort=effort,
                           outputs={self.effort_output: applied})

    def motion(self, coordinate: Any) -> tuple[Any, Any, Any]:
        """The output frame relative to the input frame at joint coordinate `coordinate`
        (casadi scalar): (quaternion w,x,y,z, rotation matrix, translation), input-frame."""
        a = np.asarray(self.axis, dtype=float)
        if self.revolute:
            half = coordinate / 2
            q = ca.vertcat(ca.cos(half), ca.sin(half) * ca.DM(a))
            K = ca.DM(_skew(a))
            R = ca.DM.eye(3) + ca.sin(coordinate) * K + (1 - ca.cos(coordinate)) * ca.mtimes(K, K)
            return q, R, ca.SX.zeros(3, 1)
        return ca.SX(ca.DM([1.0, 0.0, 0.0, 0.0])), ca.SX.eye(3), coordinate * ca.DM(a)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class RevoluteJoint(ArticulatedJoint):
    """1-DOF revolute joint with an axial rotor (the subtree of its children).

    Parameters: `axis` (input-frame unit vector, default (0, 0, 1)), `mode` ("passive" or
    "saturating", default "passive"), `stall_torque` (saturating-mode clamp, N m, default 1),
    `damping` (viscous, N m s/rad, default 0); the last two are promotable (system ID). Input `torque_cmd` (N m about axis). States
    `angle` (rad) and `rate` (rad/s, rotor relative to the parent). Output `torque`: the applied
    actuator torque after the clamp (N m).
    """

    coordinate = "angle"
    command = "torque_cmd"
    stall = "stall_torque"
    effort_output = "torque"
    revolute = True

    stall_torque = Parameter(1.0, manifold="R1", unit="N m",
                             description="saturating-mode torque clamp")
    damping = Parameter(0.0, manifold="R1", unit="N m s/rad", description="viscous joint friction")
    torque_cmd = Input(0.0, unit="N m", description="commanded torque about the axis")
    angle = State(0.0, unit="rad", description="joint angle")
    rate = State(0.0, unit="rad/s", description="rotor rate relative to the parent")
    torque = Output(unit="N m", description="applied actuator torque (after the clamp)")


class PrismaticJoint(ArticulatedJoint):
    """1-DOF prismatic (sliding) joint carrying the subtree of its children.

    Parameters: `axis` (input-frame unit vector, default (0, 0, 1)), `mode` ("passive" or
    "saturating"), `stall_force` (saturating-mode clamp, N, default 1), `damping` (viscous,
    N s/m, default 0). Input `force_cmd` (N along axis). States `displacement` (m) and `rate`
    (m/s, relative to the mount). Output `force`: the applied actuator force after the clamp.
    """

    coordinate = "displacement"
    command = "force_cmd"
    stall = "stall_force"
    effort_output = "force"
    revolute = False

    stall_force = Parameter(1.0, manifold="R1", unit="N", description="saturating-mode force clamp")
    damping = Parameter(0.0, manifold="R1", unit="N s/m", description="viscous slide friction")
    force_cmd = Input(0.0, unit="N", description="commanded force along the axis")
    displacement = State(0.0, unit="m", description="slide displacement along the axis")
    rate = State(0.0, unit="m/s", description="slide rate relative to the mount")
    force = Output(unit="N", description="applied actuator force (after the clamp)")
