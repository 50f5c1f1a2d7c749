"""SDFormat poses: `x y z roll pitch yaw` (fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll)), with
1.9's `degrees="true"` and `rotation_format="quat_xyzw"`, as rigid transforms."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import SdfError
from .xml import Node, floats


@dataclass(frozen=True)
class Pose:
    """A rigid transform: a point p_child in the child frame is R @ p_child + p in the parent."""

    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    p: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __matmul__(self, other: "Pose") -> "Pose":
        return Pose(self.R @ other.R, self.R @ other.p + self.p)

    def inverse(self) -> "Pose":
        return Pose(self.R.T, -self.R.T @ self.p)

    def apply(self, point: np.ndarray) -> np.ndarray:
        return self.R @ np.asarray(point, dtype=float) + self.p

    @property
    def is_identity_rotation(self) -> bool:
        return bool(np.allclose(self.R, np.eye(3), atol=1e-9))


IDENTITY = Pose()


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def matrix_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(R))
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        q = (s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * math.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = s / 4
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = ((R[k, j] - R[j, k]) / s, v[0], v[1], v[2])
    w = q[0]
    sign = -1.0 if w < 0 else 1.0
    return tuple(sign * float(c) for c in q)  # type: ignore[return-value]


def parse_pose(node: Node | None) -> Pose:
    """The `<pose>` node as a Pose (identity when absent or empty)."""
    if node is None or not node.text.strip():
        return IDENTITY
    if node.attrib.get("rotation_format", "euler_rpy") == "quat_xyzw":
        x, y, z, qx, qy, qz, qw = floats(node, 7, what="a quat_xyzw pose")
        if math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) < 1e-12:
            raise SdfError(node.problem("the quaternion is zero"), source=node.file)
        return Pose(quat_matrix(qw, qx, qy, qz), np.array([x, y, z]))
    x, y, z, r, p, yaw = floats(node, 6, what="a pose (x y z roll pitch yaw)")
    if node.attrib.get("degrees", "false").strip().lower() in ("true", "1"):
        r, p, yaw = (math.radians(a) for a in (r, p, yaw))
    return Pose(rpy_matrix(r, p, yaw), np.array([x, y, z]))
