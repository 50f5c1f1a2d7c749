"""Frame-typed symbolic values over casadi.SX: Scalar, Vec3[F], Rotation[From, To].

Arithmetic between vectors of different frames raises FrameError at trace time, naming the part
being traced and both frames. Values wrap a casadi SX (or DM) column; `.sx` is the raw node.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from .errors import FrameError, where
from .frames import Frame, frame_name

_EPS = 1e-9  # smoothing length of safe_norm: sqrt(v.v + eps^2)


def _raw(x: Any) -> Any:
    """The casadi node (or number) inside an IR value."""
    if isinstance(x, (Scalar, Vec3)):
        return x.sx
    return x


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool)


class Scalar:
    """A symbolic (or constant) real number."""

    __slots__ = ("sx",)
    __array_priority__ = 1000
    sx: Any     # the casadi expression (SX, MX or DM) of one number

    def __init__(self, sx: Any) -> None:
        if isinstance(sx, Scalar):
            sx = sx.sx
        if isinstance(sx, (ca.SX, ca.DM, ca.MX)) and sx.numel() != 1:
            raise TypeError(f"{where()}: Scalar needs one number, got shape {sx.shape}")
        self.sx = sx if isinstance(sx, (ca.SX, ca.MX)) else ca.SX(float(sx))

    @classmethod
    def coerce(cls, x: Any) -> "Scalar":
        """A Scalar from a float, an int, a casadi node or a Scalar (promoted parameters)."""
        if isinstance(x, Scalar):
            return x
        if isinstance(x, Vec3):
            raise TypeError(f"{where()}: expected a scalar, got Vec3[{frame_name(x.frame)}]")
        return cls(x)

    # arithmetic -----------------------------------------------------------------
    def _other(self, o: Any) -> Any:
        if isinstance(o, Scalar):
            return o.sx
        if _is_number(o) or isinstance(o, (ca.SX, ca.DM)):
            return o
        return NotImplemented

    def __add__(self, o):
        r = self._other(o)
        return NotImplemented if r is NotImplemented else Scalar(self.sx + r)

    __radd__ = __add__

    def __sub__(self, o):
        r = self._other(o)
        return NotImplemented if r is NotImplemented else Scalar(self.sx - r)

    def __rsub__(self, o):
        r = self._other(o)
        return NotImplemented if r is NotImplemented else Scalar(r - self.sx)

    def __mul__(self, o):
        if isinstance(o, Vec3):
            return o * self
        r = self._other(o)
        return NotImplemented if r is NotImplemented else Scalar(self.sx * r)

    __rmul__ = __mul__

    def __truediv__(self, o):
        r = self._other(o)
        return NotImplemented if r is NotImplemented else Scalar(self.sx / r)

    def __rtruediv__(self, o):
        r = self._other(o)
        return NotImplemented if r is NotImplemented else Scalar(r / self.sx)

    def __pow__(self, o):
        return Scalar(self.sx ** _raw(o))

    def __neg__(self):
        return Scalar(-self.sx)

    def __repr__(self) -> str:
        return f"Scalar({self.sx})"

    # functions ------------------------------------------------------------------
    def sqrt(self) -> "Scalar":
        return Scalar(ca.sqrt(self.sx))

    def sin(self) -> "Scalar":
        return Scalar(ca.sin(self.sx))

    def cos(self) -> "Scalar":
        return Scalar(ca.cos(self.sx))

    def tanh(self) -> "Scalar":
        return Scalar(ca.tanh(self.sx))

    def exp(self) -> "Scalar":
        return Scalar(ca.exp(self.sx))


class _Vec3Meta(type):
    """Makes `Vec3[F]` a cached subclass tagged with frame F."""

    _cache: dict = {}

    def __getitem__(cls, frame: type[Frame] | None) -> type["Vec3"]:
        if not (isinstance(frame, type) and issubclass(frame, Frame)):
            raise TypeError(f"Vec3[...] takes a Frame class, got {frame!r}")
        key = frame
        if key not in _Vec3Meta._cache:
            _Vec3Meta._cache[key] = type(f"Vec3[{frame.__name__}]", (Vec3,), {"frame": frame})
        return _Vec3Meta._cache[key]


class Vec3(metaclass=_Vec3Meta):
    """A 3-vector in a frame. Construct through `Vec3[F](sx)`, `.constant` or `.coerce`."""

    __slots__ = ("sx",)
    __array_priority__ = 1000
    frame: type[Frame] | None = None

    def __init__(self, sx: Any) -> None:
        if self.frame is None:
            raise TypeError("Vec3 needs a frame: use Vec3[WorldFrame](...) or Vec3[CraftFrame]")
        if isinstance(sx, (list, tuple, np.ndarray)):
            sx = ca.SX(np.asarray(sx, dtype=float).reshape(3, 1)) if all(
                _is_number(v) for v in np.ravel(sx)) else ca.vertcat(*[_raw(v) for v in sx])
        if isinstance(sx, ca.DM):
            sx = ca.SX(sx)
        if sx.shape != (3, 1):
            sx = ca.reshape(sx, 3, 1) if sx.numel() == 3 else sx
        if sx.shape != (3, 1):
            raise TypeError(f"{where()}: Vec3 needs 3 numbers, got shape {sx.shape}")
        self.sx = sx

    # construction ---------------------------------------------------------------
    @classmethod
    def constant(cls, *xyz: Any) -> "Vec3":
        """`Vec3[F].constant(x, y, z)` or `Vec3[F].constant((x, y, z))`."""
        vals = xyz[0] if len(xyz) == 1 else xyz
        arr = np.asarray(vals, dtype=float).reshape(-1)
        if arr.size != 3:
            raise ValueError(f"{where()}: {cls.__name__}.constant needs 3 numbers, got {vals!r}")
        return cls(ca.SX(arr.reshape(3, 1)))

    @classmethod
    def zero(cls) -> "Vec3":
        return cls(ca.SX.zeros(3, 1))

    @classmethod
    def coerce(cls, x: Any) -> "Vec3":
        """A Vec3 in this frame from a tuple, an array, a casadi node or a Vec3 of this frame."""
        if isinstance(x, Vec3):
            if x.frame is not cls.frame:
                raise FrameError(
                    f"{where()}: expected a vector in {frame_name(cls.frame)}, got one in "
                    f"{frame_name(x.frame)}. Rotate it first (e.g. ctx.to_craft / ctx.to_world).")
            return x
        if isinstance(x, (ca.SX, ca.MX, ca.DM)):
            return cls(x)
        items = list(x) if isinstance(x, (tuple, list, np.ndarray)) else None
        if items is not None and len(items) == 3 and any(
                isinstance(v, (Scalar, ca.SX, ca.MX)) for v in items):
            return cls(ca.vertcat(*[_raw(v) for v in items]))   # (Scalar, 0, 0) and the like
        try:
            arr = [float(v) for v in x]
        except (TypeError, ValueError):
            raise TypeError(f"{where()}: cannot make {cls.__name__} from {x!r}; pass (x, y, z)")
        if len(arr) != 3:
            raise ValueError(f"{where()}: {cls.__name__} needs 3 numbers, got {x!r}")
        return cls.constant(arr)

    # frame checks ---------------------------------------------------------------
    def _same(self, o: Any, op: str) -> Any:
        if isinstance(o, Vec3):
            if o.frame is not self.frame:
                raise FrameError(
                    f"{where()}: cannot {op} Vec3[{frame_name(self.frame)}] and "
                    f"Vec3[{frame_name(o.frame)}]; rotate one into the other's frame first "
                    f"(ctx.to_world / ctx.to_craft or a Rotation).")
            return o.sx
        if isinstance(o, (tuple, list, np.ndarray)):
            raise FrameError(
                f"{where()}: cannot {op} Vec3[{frame_name(self.frame)}] and an untyped "
                f"{type(o).__name__}; wrap it with Vec3[{frame_name(self.frame)}].coerce(...).")
        return NotImplemented

    def _new(self, sx: Any) -> "Vec3":
        return type(self)(sx)

    def __add__(self, o):
        r = self._same(o, "add")
        return NotImplemented if r is NotImplemented else self._new(self.sx + r)

    def __radd__(self, o):
        if isinstance(o, (int, float)) and o == 0:  # sum() starts from 0
            return self
        return self.__add__(o)

    def __sub__(self, o):
        r = self._same(o, "subtract")
        return NotImplemented if r is NotImplemented else self._new(self.sx - r)

    def __mul__(self, o):
        if isinstance(o, Vec3):
            raise TypeError(f"{where()}: Vec3 * Vec3 is ambiguous; use .dot, .cross or "
                            f".hadamard")
        r = _raw(o)
        if not (_is_number(r) or isinstance(r, (ca.SX, ca.DM))):
            return NotImplemented
        return self._new(self.sx * r)

    __rmul__ = __mul__

    def __truediv__(self, o):
        if isinstance(o, Vec3):
            raise TypeError(f"{where()}: Vec3 / Vec3 is not defined; divide by a scalar")
        r = _raw(o)
        if not (_is_number(r) or isinstance(r, (ca.SX, ca.DM))):
            return NotImplemented
        return self._new(self.sx / r)

    def __neg__(self):
        return self._new(-self.sx)

    def dot(self, o: "Vec3") -> Scalar:
        return Scalar(ca.dot(self.sx, self._same(o, "dot")))

    def cross(self, o: "Vec3") -> "Vec3":
        return self._new(ca.cross(self.sx, self._same(o, "cross")))

    def hadamard(self, o: "Vec3") -> "Vec3":
        """Element-wise product of two vectors of one frame."""
        return self._new(self.sx * self._same(o, "multiply element-wise"))

    def norm(self) -> Scalar:
        return Scalar(ca.norm_2(self.sx))

    def safe_norm(self, eps: float = _EPS) -> Scalar:
        """sqrt(v.v + eps^2): smooth at v = 0, so Jacobians at hover stay finite."""
        return Scalar(ca.sqrt(ca.dot(self.sx, self.sx) + eps * eps))

    def safe_normalize(self, eps: float = _EPS) -> "Vec3":
        return self._new(self.sx / ca.sqrt(ca.dot(self.sx, self.sx) + eps * eps))

    def abs(self) -> "Vec3":
        """Element-wise |v| (smooth: sqrt(v^2 + eps^2))."""
        return self._new(ca.sqrt(self.sx * self.sx + _EPS * _EPS))

    def matmul(self, m: Any) -> "Vec3":
        """`M @ v` for a 3x3 matrix M in this frame."""
        return self._new(ca.mtimes(ca.SX(m) if isinstance(m, np.ndarray) else m, self.sx))

    @property
    def x(self) -> Scalar:
        return Scalar(self.sx[0])

    @property
    def y(self) -> Scalar:
        return Scalar(self.sx[1])

    @property
    def z(self) -> Scalar:
        return Scalar(self.sx[2])

    def __getitem__(self, i: int) -> Scalar:
        return Scalar(self.sx[i])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.sx})"


def safe_norm(v: Vec3, eps: float = _EPS) -> Scalar:
    return v.safe_norm(eps)


def safe_normalize(v: Vec3, eps: float = _EPS) -> Vec3:
    return v.safe_normalize(eps)


# -- quaternions (w, x, y, z), usable on casadi nodes and on numpy arrays ------------------
def quat_mul(a: Any, b: Any) -> Any:
    """Hamilton product of two quaternions given as 4-vectors (w, x, y, z)."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    parts = (aw * bw - ax * bx - ay * by - az * bz,
             aw * bx + ax * bw + ay * bz - az * by,
             aw * by - ax * bz + ay * bw + az * bx,
             aw * bz + ax * by - ay * bx + az * bw)
    return _stack(parts, like=a)


def quat_to_matrix(q: Any) -> Any:
    """Rotation matrix of a unit quaternion (w, x, y, z): v_to = R v_from."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    rows = ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
    if isinstance(q, (ca.SX, ca.MX, ca.DM)):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])
    return np.array(rows, dtype=float)


def _stack(parts: Any, like: Any) -> Any:
    if isinstance(like, (ca.SX, ca.MX, ca.DM)):
        return ca.vertcat(*parts)
    return np.array(parts, dtype=float)


class _RotationMeta(type):
    _cache: dict = {}

    def __getitem__(cls, frames: tuple) -> type["Rotation"]:
        src, dst = frames
        key = (src, dst)
        if key not in _RotationMeta._cache:
            _RotationMeta._cache[key] = type(
                f"Rotation[{src.__name__}->{dst.__name__}]", (Rotation,),
                {"from_frame": src, "to_frame": dst})
        return _RotationMeta._cache[key]


class Rotation(metaclass=_RotationMeta):
    """A rotation from one frame to another, stored as a unit quaternion (w, x, y, z).

    `Rotation[CraftFrame, WorldFrame](q).apply(v_craft)` gives the vector in WorldFrame.
    """

    __slots__ = ("q", "_R", "_inverse")
    from_frame: type[Frame] | None = None
    to_frame: type[Frame] | None = None

    def __init__(self, q: Any) -> None:
        self.q = q if isinstance(q, (ca.SX, ca.MX)) else ca.SX(np.asarray(q, float).reshape(4, 1))
        self._R = None
        self._inverse: Rotation | None = None

    @classmethod
    def identity(cls) -> "Rotation":
        return cls(ca.SX(np.array([[1.0], [0.0], [0.0], [0.0]])))

    def matrix(self) -> Any:
        if self._R is None:
            self._R = quat_to_matrix(self.q)
        return self._R

    def apply(self, v: Vec3) -> Vec3:
        if not isinstance(v, Vec3) or v.frame is not self.from_frame:
            got = frame_name(v.frame) if isinstance(v, Vec3) else type(v).__name__
            raise FrameError(
                f"{where()}: {type(self).__name__} rotates vectors in "
                f"{frame_name(self.from_frame)}, got one in {got}.")
        return Vec3[self.to_frame](ca.mtimes(self.matrix(), v.sx))

    def inverse(self) -> "Rotation":
        """The inverse rotation, made once per rotation: every part of a craft reads its
        attitude's inverse (`to_craft`), and one shared matrix is a smaller trace (28
        rotation matrices of the plane's attitude were built and merged again by cse)."""
        if self._inverse is None:
            q = self.q
            self._inverse = Rotation[self.to_frame, self.from_frame](
                ca.vertcat(q[0], -q[1], -q[2], -q[3]))
            self._inverse._inverse = self
        return self._inverse

    def __matmul__(self, other: "Rotation") -> "Rotation":
        """(self @ other) applies other first: other: A->B, self: B->C gives A->C."""
        if other.to_frame is not self.from_frame:
            raise FrameError(
                f"{where()}: cannot compose {type(self).__name__} after "
                f"{type(other).__name__}: frames {frame_name(other.to_frame)} and "
                f"{frame_name(self.from_frame)} differ.")
        return Rotation[other.from_frame, self.to_frame](quat_mul(self.q, other.q))
