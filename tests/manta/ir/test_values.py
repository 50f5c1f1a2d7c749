"""IR values: the operators check frames and types (found in review; failed before its fix)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from manta.ir import CraftFrame, Vec3, WorldFrame, Wrench


def test_ir_operators_check_frames_and_types():
    a, b = Vec3[CraftFrame].constant(1, 2, 3), Vec3[WorldFrame].constant(1, 1, 1)
    with pytest.raises(TypeError, match="Vec3 / Vec3"):
        a / b
    from manta.ir import FrameError
    with pytest.raises(FrameError):
        np.zeros(3) + a
    from manta.ir import Scalar
    v = Vec3[CraftFrame].coerce((Scalar(ca.SX.sym("s")), 0.0, 0.0))
    assert v.frame is CraftFrame and not v.sx.is_constant()
    with pytest.raises(TypeError, match="Wrench force must be a Vec3"):
        Wrench((0.0, 0.0, 1.0))
