"""The optional `rate` of a sensor: None (every tick) or a positive number of Hz."""
from __future__ import annotations

import math
from typing import Any


def check_rate(part: Any) -> None:
    r = part.rate
    if r is None:
        return
    try:
        ok = math.isfinite(float(r)) and float(r) > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{part.who}: rate must be a positive number of Hz or None (every "
                         f"tick), got {r!r}.")
    part.rate = float(r)
