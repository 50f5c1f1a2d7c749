"""Arithmetic the peer processes (px4_peer.py, ap_peer.py) share: no imports beyond math, so a
peer starts as fast as before."""
from __future__ import annotations

import math


def euler(q) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in rad of a unit quaternion (w, x, y, z), ZYX."""
    w, x, y, z = q
    return (math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
