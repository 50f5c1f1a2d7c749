"""Reading a craft's part tree without tracing it: where a part is mounted."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .base import Part


def mount_offset(part: Part) -> tuple[float, float, float]:
    """The part's mount point from the craft origin (m, craft frame): its transform plus its
    ancestors', the root's excluded."""
    r = np.zeros(3)
    node: Part | None = part
    while node is not None and node.parent is not None:
        r += np.asarray(node.transform, dtype=float)
        node = node.parent
    return (float(r[0]), float(r[1]), float(r[2]))
