"""DragSurface: polynomial drag (force) and rotational damping (torque) in the flow-relative
velocity, scaled by the local fluid density."""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ...fields import DensityField, FlowField
from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Parameter
from ..base import Part

_EPS = 1e-9


def _as_tensor_polynomial(*, force: Any, tensors: Any, name: str, kind: str) -> list:
    who = f"DragSurface {name!r}"
    if force is not None and tensors is not None:
        raise ValueError(f"{who}: pass either {kind}=(x, y, z) or {kind}_tensors=[A_1, ...], "
                         f"not both.")
    if force is not None:
        try:
            diag = [float(x) for x in force]
        except (TypeError, ValueError):
            diag = []
        if len(diag) != 3:
            raise ValueError(f"{who}: {kind} must be a 3-vector (x, y, z), got {force!r}.")
        return [np.diag(diag)]
    if tensors is None:
        return [np.zeros((3, 3))]
    out = []
    for i, a in enumerate(tensors):
        arr = np.asarray(a, dtype=float)
        if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{who}: {kind}_tensors[{i}] must be a finite 3x3 matrix, got shape "
                             f"{arr.shape}.")
        out.append(arr)
    if not out:
        raise ValueError(f"{who}: {kind}_tensors must hold at least one 3x3 matrix.")
    return out


def signed_power(v: Any, k: int) -> Any:
    """v_i |v_i|^(k-1) element-wise: odd in v, so every order opposes motion for negative
    coefficients; |v| is smoothed so derivatives stay finite at rest."""
    if k == 1:
        return v
    return v * ca.sqrt(v * v + _EPS * _EPS) ** (k - 1)


class DragSurface(Part):
    """Polynomial drag surface, tensors in the part frame (CraftFrame on the root):

        F   = rho * sum_k A_k @ v^(k),    v   = flow-relative velocity of the mount point
        tau = rho * sum_k B_k @ w^(k),    w   = body angular velocity

    with v^(k) the signed element-wise power v_i |v_i|^(k-1), rho from the DensityField
    (0 without one) and the flow from the FlowField. `force=(x, y, z)` sets A_1 = diag(x, y, z)
    and `torque=(x, y, z)` sets B_1 = diag(x, y, z); each is exclusive with its tensor form.
    """

    force_tensors = Parameter(None, description="[A_1, A_2, ...] 3x3 force tensors")
    torque_tensors = Parameter(None, description="[B_1, B_2, ...] 3x3 torque tensors")

    def __init__(self, name: str, *, force: Any = None, force_tensors: Any = None,
                 torque: Any = None, torque_tensors: Any = None, **overrides: Any) -> None:
        overrides["force_tensors"] = _as_tensor_polynomial(
            force=force, tensors=force_tensors, name=name, kind="force")
        overrides["torque_tensors"] = _as_tensor_polynomial(
            force=torque, tensors=torque_tensors, name=name, kind="torque")
        super().__init__(name, **overrides)

    @classmethod
    def isotropic_quadratic(cls, name: str, *, area: float, drag_coefficient: float,
                            **kwargs: Any) -> "DragSurface":
        """F = -1/2 rho A Cd v^(2) per body axis."""
        A_2 = -0.5 * float(area) * float(drag_coefficient) * np.eye(3)
        return cls(name, force_tensors=[np.zeros((3, 3)), A_2], **kwargs)

    @classmethod
    def directional_quadratic(cls, name: str, *, areas: Any, drag_coefficient: float,
                              **kwargs: Any) -> "DragSurface":
        """F_i = -1/2 rho areas_i Cd v_i |v_i|: a per-body-axis reference area."""
        ax, ay, az = (float(a) for a in areas)
        A_2 = -0.5 * float(drag_coefficient) * np.diag([ax, ay, az])
        return cls(name, force_tensors=[np.zeros((3, 3)), A_2], **kwargs)

    def update(self, ctx: Any) -> Wrench:
        rho = ctx.field(DensityField).at(ctx.part_position)
        flow = ctx.field(FlowField).at(ctx.part_position)
        v = ctx.to_craft(ctx.part_velocity - flow).sx
        w = ctx.angular_velocity.sx
        f = sum((ca.mtimes(ca.DM(A), signed_power(v, k + 1))
                 for k, A in enumerate(self.force_tensors) if np.any(A)), ca.SX.zeros(3, 1))
        t = sum((ca.mtimes(ca.DM(B), signed_power(w, k + 1))
                 for k, B in enumerate(self.torque_tensors) if np.any(B)), ca.SX.zeros(3, 1))
        r = Scalar.coerce(rho)
        return Wrench(Vec3[CraftFrame](f) * r, Vec3[CraftFrame](t) * r)
