"""Frames of the comparison: manta writes ENU about its world origin, the autopilots NED about
their EKF origin. Everything is compared in NED; attitudes are quaternions (w, x, y, z) of the
FRD body against NED."""
from __future__ import annotations

import numpy as np


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """(n, 3) ENU -> NED: (east, north, up) -> (north, east, down)."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[:, 1], v[:, 0], -v[:, 2]], axis=1)


def ned_to_enu(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.stack([v[:, 1], v[:, 0], -v[:, 2]], axis=1)


def euler_to_quat(rpy: np.ndarray) -> np.ndarray:
    """(n, 3) roll, pitch, yaw (rad, ZYX) -> (n, 4) quaternions w, x, y, z."""
    r, p, y = (np.asarray(rpy, dtype=float)[:, k] * 0.5 for k in range(3))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=1)


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """(n, 4) w, x, y, z -> (n, 3) roll, pitch, yaw (rad, ZYX)."""
    w, x, y, z = (np.asarray(q, dtype=float)[:, k] for k in range(4))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def angle_between(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """The rotation angle (rad) from each qa to qb (unit quaternions, either sign)."""
    qa = qa / np.linalg.norm(qa, axis=1, keepdims=True)
    qb = qb / np.linalg.norm(qb, axis=1, keepdims=True)
    d = np.abs(np.sum(qa * qb, axis=1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
