"""DragSurface: polynomial force and moment in the flow-relative velocity, scaled by the local
fluid density (the legacy Surface1..4 tensor form, of any order)."""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from ...fields import DensityField, FlowField
from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Parameter
from ..base import Part

_EPS = 1e-9  # m/s: smoothing of |v_i| in the signed powers


def _diagonal(v: Any, kind: str, problems: list[str]) -> list:
    try:
        diag = [float(x) for x in v]
    except (TypeError, ValueError):
        diag = []
    if len(diag) != 3 or not all(math.isfinite(x) for x in diag):
        problems.append(f"{kind} must be a finite 3-vector (x, y, z), got {v!r}; pass "
                        f"{kind}=(x, y, z) for B_1/A_1 = diag(x, y, z)")
        return []
    return [np.diag(diag)]


def _tensors(tensors: Any, kind: str, problems: list[str]) -> list:
    if isinstance(tensors, np.ndarray) and tensors.shape == (3, 3):
        problems.append(f"{kind}_tensors must be a list of 3x3 matrices [A_1, A_2, ...], got a "
                        f"single matrix; wrap it: {kind}_tensors=[A_1]")
        return []
    try:
        items = list(tensors)
    except TypeError:
        problems.append(f"{kind}_tensors must be a list of 3x3 matrices, got {tensors!r}")
        return []
    if not items:
        problems.append(f"{kind}_tensors must hold at least one 3x3 matrix (A_1 first)")
    out = []
    for i, a in enumerate(items):
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
            problems.append(f"{kind}_tensors[{i}] (order {i + 1}) must be a finite 3x3 matrix, "
                            f"got shape {arr.shape}")
        else:
            out.append(arr)
    return out


def _polynomial(short: Any, tensors: Any, kind: str, problems: list[str]) -> list:
    """The canonical [M_1, ..., M_N] from `kind=(x, y, z)` or `kind_tensors=[...]`."""
    if short is not None and tensors is not None:
        problems.append(f"pass either {kind}=(x, y, z) or {kind}_tensors=[A_1, A_2, ...], not "
                        f"both (they are mutually exclusive)")
        return []
    if short is not None:
        return _diagonal(short, kind, problems)
    if tensors is None:
        return [np.zeros((3, 3))]
    return _tensors(tensors, kind, problems)


def signed_power(v: Any, k: int) -> Any:
    """v_i |v_i|^(k-1) element-wise: odd in v, so every order opposes motion for negative
    coefficients; |v| is smoothed so derivatives stay finite at rest."""
    if k == 1:
        return v
    return v * ca.sqrt(v * v + _EPS * _EPS) ** (k - 1)


class DragSurface(Part):
    """Polynomial drag/lift surface (legacy Surface1..4), tensors in the part frame
    (CraftFrame on the root):

        F   = rho sum_k A_k v^(k)        tau = rho sum_k B_k v^(k)   (about the mount point)

    `v` is the flow-relative velocity of the mount point (its velocity minus the FlowField's,
    rotated into the part frame), `v^(k)` the signed element-wise power `v_i |v_i|^(k-1)`,
    `rho` the DensityField's density there (0 without one: no fluid, no force). The tensors
    are per unit density; any number of orders N. The force acts at the mount point, so an
    off-centre surface also turns the craft (a tail surface weathervanes).

    Parameters: `force_tensors` [A_1, ..., A_N] and `torque_tensors` [B_1, ..., B_N] (lists of
    3x3 matrices; default a single zero matrix). Shortcuts, each mutually exclusive with its
    tensor form: `force=(x, y, z)` sets A_1 = diag(x, y, z) (per-axis linear drag),
    `torque=(x, y, z)` sets B_1 = diag(x, y, z) (per-axis linear torque).
    """

    force_tensors = Parameter(None, description="[A_1, A_2, ...] 3x3 force tensors")
    torque_tensors = Parameter(None, description="[B_1, B_2, ...] 3x3 torque tensors")

    def __init__(self, name: str, *, force: Any = None, force_tensors: Any = None,
                 torque: Any = None, torque_tensors: Any = None, **overrides: Any) -> None:
        problems: list[str] = []
        overrides["force_tensors"] = tuple(_polynomial(force, force_tensors, "force", problems))
        overrides["torque_tensors"] = tuple(_polynomial(torque, torque_tensors, "torque",
                                                        problems))
        if problems:
            raise ValueError(f"DragSurface {name!r}: " + "; ".join(problems) + ".")
        super().__init__(name, **overrides)

    @classmethod
    def isotropic_quadratic(cls, name: str, *, area: float, drag_coefficient: float,
                            **kwargs: Any) -> "DragSurface":
        """Single-Cd quadratic hull/sphere drag: F = -1/2 rho A Cd v^(2) per body axis."""
        A_2 = -0.5 * float(area) * float(drag_coefficient) * np.eye(3)
        return cls(name, force_tensors=[np.zeros((3, 3)), A_2], **kwargs)

    @classmethod
    def directional_quadratic(cls, name: str, *, areas: Any, drag_coefficient: float,
                              **kwargs: Any) -> "DragSurface":
        """Anisotropic quadratic drag, a per-body-axis reference area:
        F_i = -1/2 rho areas_i Cd v_i |v_i|. A slender body along +x is
        `areas=(frontal, side, side)` with frontal << side: low drag nose-on, high broadside;
        mounted aft of the centre of mass it turns the nose into the flow."""
        ax, ay, az = (float(a) for a in areas)
        A_2 = -0.5 * float(drag_coefficient) * np.diag([ax, ay, az])
        return cls(name, force_tensors=[np.zeros((3, 3)), A_2], **kwargs)

    @property
    def order(self) -> int:
        return max(len(self.force_tensors), len(self.torque_tensors))

    def update(self, ctx: Any) -> Wrench:
        p = ctx.part_position
        rho = Scalar.coerce(ctx.field(DensityField).at(p))
        v = ctx.to_craft(ctx.part_velocity - ctx.field(FlowField).at(p)).sx

        def poly(tensors: tuple) -> Any:
            return sum((ca.mtimes(ca.DM(M), signed_power(v, k + 1))
                        for k, M in enumerate(tensors) if np.any(M)), ca.SX.zeros(3, 1))

        return Wrench(Vec3[CraftFrame](poly(self.force_tensors)) * rho,
                      Vec3[CraftFrame](poly(self.torque_tensors)) * rho)
