"""Names of graph inputs and outputs."""
from __future__ import annotations

import math
import re
from typing import Any

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def check_name(name: object, *, who: str = "name") -> str:
    """Return `name` if it is a valid part/craft/slot name, else raise ValueError.

    Names become `<craft>.<part>.<slot>` keys and FMU variable names, so they are identifiers:
    a letter or underscore, then letters, digits and underscores (no dots or spaces).
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(
            f"{who}: name must be an identifier (letters, digits, '_'; not starting with a "
            f"digit; no dots or spaces), got {name!r}. Pass e.g. {who}('m1').")
    return name


def finite_vec3(v: Any, *, who: str, what: str, frame: str = "") -> tuple[float, float, float]:
    """`v` as a tuple of three finite floats, or a ValueError naming who, what and the value."""
    try:
        t = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        t = ()
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        where = f" in {frame}" if frame else ""
        raise ValueError(f"{who}: {what} must be a finite (x, y, z){where}, got {v!r}")
    return t
