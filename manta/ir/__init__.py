"""manta's IR: frame-typed symbolic values over casadi.SX."""
from .errors import FrameError, ManifoldError
from .frames import CraftFrame, Frame, WorldFrame
from .manifold import (Manifold, R1Manifold, R3Manifold, SO3Manifold,
                       manifold_from_shortcut)
from .module import check_name
from .values import Rotation, Scalar, Vec3, quat_mul, quat_to_matrix, safe_norm, safe_normalize
from .wrench import Wrench

R1 = R1Manifold()
R3 = R3Manifold

__all__ = ["FrameError", "ManifoldError", "CraftFrame", "Frame", "WorldFrame", "Manifold",
           "R1Manifold", "R3Manifold", "SO3Manifold", "manifold_from_shortcut", "check_name",
           "Rotation", "Scalar", "Vec3", "Wrench", "quat_mul", "quat_to_matrix", "safe_norm",
           "safe_normalize", "R1", "R3"]
