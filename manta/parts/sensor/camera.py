"""Pinhole cameras measuring the OpticalField's ellipsoids: ProjectiveCamera (the base),
BBoxCamera (bounding boxes) and CentroidCamera (projected centres).

Camera convention (every function of this module keeps it):

- The camera frame is the camera part's own frame: the craft body frame (FLU) at the mount point
  for a camera on the root, turning with the joint for one on a gimbal.
- The optical axis is the part frame's +x (forward). Image u grows to the right (part -y), v
  grows down (part -z); the principal point is (cx, cy), in pixels, and (0, 0) is the top-left
  corner of the image.
- A point p = (x, y, z) of the camera frame with x > 0 projects to
  `u = cx - fx * y / x`, `v = cy - fy * z / x`; so (d, 0, 0) projects to (cx, cy). In
  homogeneous pixels `(u w, v w, w) = K p` with `K = [[cx, -fx, 0], [cy, 0, -fy], [1, 0, 0]]`
  (`intrinsic_matrix`), the camera being the origin: the projection matrix is `P = [K | 0]`.

Ellipsoids: a target is `{X : (X - m)' A^-1 (X - m) <= 1}` with centre m and
`A = R diag(a^2, b^2, c^2) R'` (R: the carrying craft's attitude, in camera coordinates). Its
dual quadric is `Q* = [[A - m m', -m], [-m', -1]]`, and the image conic's dual is
`C* = P Q* P' = K (A - m m') K'`; this module keeps the opposite sign,
`C* = K (m m' - A) K'` (`dual_conic`), so that `C*_33 = m_x^2 - A_xx > 0` exactly when the
whole ellipsoid lies on one side of the camera plane x = 0 (its extent along x is
`m_x +- sqrt(A_xx)`). A line l is tangent to the image ellipse
when `l' C* l = 0`; the vertical tangents `u = k`, l = (1, 0, -k), solve
`C*_33 k^2 - 2 C*_13 k + C*_11 = 0`, which gives the exact bounding box (`conic_bounds`).

`vis` is 1 when the centre is in front (m_x > 0) and the ellipsoid lies wholly in front of the
camera plane (`C*_33 > 0`: then the image conic is a real, bounded ellipse), else 0. Where vis
is 0 every other component reads 0. The components are smooth functions of both crafts' states
wherever vis = 1 (the box is clamped to the image, which is only piecewise smooth at the image
border), so they serve as EKF measurements away from the visibility edge.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from ...ir.frames import CraftFrame
from ...ir.values import Scalar
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate, WhiteNoise
from .._util import positive
from ..base import Part
from ._rate import check_rate


# -- the projection maths (casadi SX or DM in, same out) ------------------------------------
def intrinsic_matrix(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """K of the convention: `(u w, v w, w) = K p` for p in the camera (part) frame."""
    return np.array([[cx, -fx, 0.0], [cy, 0.0, -fy], [1.0, 0.0, 0.0]], dtype=float)


def camera_frame_ellipsoid(cam_position: Any, cam_rotation: Any, centre: Any, body_rotation: Any,
                           semi_axes: Any) -> tuple[Any, Any]:
    """(m, A) of an ellipsoid in camera coordinates: its centre m and the shape matrix
    `A = M diag(a^2, b^2, c^2) M'`, `M = Rc' Rb`. Positions are world (m); `cam_rotation` (Rc)
    and `body_rotation` (Rb) are 3x3 matrices camera -> world and target body -> world."""
    Rc_T = cam_rotation.T
    m = ca.mtimes(Rc_T, centre - cam_position)
    M = ca.mtimes(Rc_T, body_rotation)
    D = ca.diag(ca.DM([float(a) ** 2 for a in semi_axes]))
    return m, ca.mtimes([M, D, M.T])


def dual_conic(K: Any, m: Any, A: Any) -> Any:
    """The image conic's dual `C* = K (m m' - A) K'` (3x3) of the ellipsoid (m, A), camera
    coordinates. This is `-P Q* P'` with `P = [K | 0]` and the ellipsoid's dual quadric Q*."""
    Kc = ca.DM(K) if isinstance(K, np.ndarray) else K
    return ca.mtimes([Kc, ca.mtimes(m, m.T) - A, Kc.T])


def visibility(m: Any, C: Any) -> Any:
    """1 where the centre is in front (m_x > 0) and the ellipsoid is wholly in front of the
    camera plane (C*_33 = m_x^2 - A_xx > 0, a real ellipse in the image), else 0."""
    return ca.logic_and(m[0] > 0, C[2, 2] > 0)


def conic_bounds(C: Any, vis: Any) -> tuple[Any, Any, Any, Any]:
    """(umin, vmin, umax, vmax): the tangents of the image ellipse of dual conic C, unclamped.
    Exact where `vis` is 1; finite placeholders where it is 0 (no division by zero, no
    square root of a negative number, so the generated code and its derivatives stay finite)."""
    c33 = ca.if_else(vis, C[2, 2], 1.0)

    def pair(i: int) -> tuple[Any, Any]:
        disc = ca.fmax(C[i, 2] ** 2 - C[i, i] * C[2, 2], 0.0)
        mid, half = C[i, 2] / c33, ca.sqrt(ca.if_else(vis, disc, 1.0)) / c33
        return mid - half, mid + half

    (umin, umax), (vmin, vmax) = pair(0), pair(1)
    return umin, vmin, umax, vmax


def project_point(K: Any, p: Any, vis: Any = 1) -> tuple[Any, Any]:
    """(u, v) of a camera-frame point p (its w = p_x guarded where vis is 0)."""
    h = ca.mtimes(ca.DM(K) if isinstance(K, np.ndarray) else K, p)
    w = ca.if_else(vis, h[2], 1.0)
    return h[0] / w, h[1] / w


# -- the parts ------------------------------------------------------------------------------
class ProjectiveCamera(Part):
    """Base for a pinhole camera that measures OpticalField ellipsoids.

    Construct with the image size and horizontal field of view (the focal length
    `fx = fy = (width / 2) / tan(hfov / 2)` and a centred principal point are derived), or
    override any intrinsic explicitly. Subclasses set `_COMPONENTS` (the per-target scalar
    measurement names, excluding vis) and implement `_project`.

    Parameters: `width`, `height`: image size in pixels. `fx`, `fy`, `cx`, `cy`: intrinsics
    (focal lengths and principal point, px). `rate`: optional capture rate (Hz); None: every
    tick. `noise_sigma`: per-component pixel measurement sigma (subclasses expose it under a
    friendlier name). 0: a noiseless oracle, no noise channels (the graph is byte-identical to
    a camera without any), and not EKF-usable. Above 0 every component `<S>_<c>` gets a
    white-noise channel `<S>_<c>_noise` (sigma `<S>_<c>_noise_sigma`), from which the EKF
    builds R = sigma^2.

    `set_targets()` is called once by `World.finalize()` with every ellipsoid that is not on
    the camera's own craft; the outputs are then, per target S (`<craft>_<part>` of its
    OpticalSource), the subclass's components `<S>_<c>` and `<S>_vis`. The camera convention
    and the projection are described in the module docstring.
    """

    _COMPONENTS: tuple[str, ...] = ()
    _UNITS = "px"

    width = Parameter(640.0, unit="px", description="image width")
    height = Parameter(480.0, unit="px", description="image height")
    fx = Parameter(None, unit="px", description="horizontal focal length")
    fy = Parameter(None, unit="px", description="vertical focal length")
    cx = Parameter(None, unit="px", description="principal point, u")
    cy = Parameter(None, unit="px", description="principal point, v")
    rate = Parameter(None, unit="Hz", description="capture rate (None: every tick)")
    noise_sigma = Parameter(0.0, unit="px", description="per-component white noise sigma")

    def __init__(self, name: str, *, width: float = 640.0, height: float = 480.0,
                 hfov_deg: float = 70.0, fx: float | None = None, fy: float | None = None,
                 cx: float | None = None, cy: float | None = None, rate: float | None = None,
                 noise_sigma: float = 0.0, transform: Any = (0.0, 0.0, 0.0)) -> None:
        who = f"{type(self).__name__} {name!r}"
        w, h, hfov, sigma = _check_config(who, width=width, height=height, hfov_deg=hfov_deg,
                                          fx=fx, fy=fy, cx=cx, cy=cy, noise_sigma=noise_sigma)
        f = (w / 2.0) / math.tan(math.radians(hfov) / 2.0)
        super().__init__(
            name, width=w, height=h,
            fx=float(fx) if fx is not None else f,
            fy=float(fy) if fy is not None else (float(fx) if fx is not None else f),
            cx=float(cx) if cx is not None else w / 2.0,
            cy=float(cy) if cy is not None else h / 2.0,
            rate=rate, noise_sigma=sigma, transform=transform)
        check_rate(self)
        # Set via set_targets() by World.finalize() (every ellipsoid not on this camera's
        # craft). Drives the output/noise declarations and update().
        self._targets: tuple = ()
        self._outputs: dict[str, Output] = {}
        self._noise: dict[str, WhiteNoise] = {}

    # -- intrinsics -------------------------------------------------------------------------
    @property
    def K(self) -> np.ndarray:
        """The intrinsic matrix of the convention (see `intrinsic_matrix`)."""
        return intrinsic_matrix(self.fx, self.fy, self.cx, self.cy)

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view of the image (deg), from fx and the image width."""
        return math.degrees(math.atan(self.cx / self.fx) + math.atan((self.width - self.cx)
                                                                     / self.fx))

    # -- targets ----------------------------------------------------------------------------
    @property
    def targets(self) -> tuple:
        """The ellipsoids this camera measures (`manta.fields.Ellipsoid`), set by finalize."""
        return self._targets

    def finalize_in_world(self, world: Any, craft: Any) -> None:
        """World.finalize() hook: point the camera at every ellipsoid of the world's
        OpticalField that is not carried by `craft` (the camera's own craft)."""
        from ...fields.optical import OpticalField
        field = world.fields.get(OpticalField)
        self.set_targets(field.targets(exclude=craft.name) if field is not None else ())

    def set_targets(self, targets: Any) -> None:
        """Point the camera: fix the compile-time set of ellipsoids it measures. Called once by
        `World.finalize()` before the tick is traced; the output/noise declarations follow it.

        Also materializes the per-channel `<name>_sigma` attributes the framework reads off
        the instance (`Noise.is_active`, the tick-signature walk, the noise layout): this is
        the one mutation point; `noise_declarations()` stays a pure read."""
        targets = tuple(targets)
        _check_targets(self, targets)
        self._targets = targets
        sigma = float(self.noise_sigma)
        outputs: dict[str, Output] = {}
        noise: dict[str, WhiteNoise] = {}
        for e in targets:
            for suffix in self._COMPONENTS:
                key = f"{e.name}_{suffix}"
                outputs[key] = _named(Output(unit=self._UNITS, description=(
                    f"{suffix} of {e.name} (label {e.label}), image pixels")), key)
                if sigma > 0.0:
                    noise[f"{key}_noise"] = _named(WhiteNoise(
                        "R1", sigma=sigma, unit=self._UNITS,
                        description=f"white noise on {key} (per capture, px)"), f"{key}_noise")
                    setattr(self, f"{key}_noise_sigma", sigma)
                    # The trace binds (and afterwards restores) the signal attribute.
                    setattr(self, f"{key}_noise", None)
            outputs[f"{e.name}_vis"] = _named(Output(unit="1", description=(
                f"1 when {e.name} is in front as a real ellipse, else 0")), f"{e.name}_vis")
        self._outputs, self._noise = outputs, noise

    def output_declarations(self) -> dict[str, Output]:
        return {**super().output_declarations(), **self._outputs}

    def noise_declarations(self) -> dict:
        return {**super().noise_declarations(), **self._noise}

    # -- the tick ---------------------------------------------------------------------------
    def _project(self, K: np.ndarray, m: Any, A: Any, C: Any, vis: Any) -> dict[str, Any]:
        """The per-target components {suffix: SX} in camera coordinates (see `_COMPONENTS`):
        `m`, `A` the ellipsoid, `C` its dual image conic, `vis` the visibility flag. The base
        camera measures nothing but `<S>_vis`."""
        return {}

    def update(self, ctx: Any) -> PartUpdate:
        from ...fields.optical import OpticalField
        trace = ctx.field(OpticalField).trace
        K = self.K
        cam_p, cam_R = ctx.part_position.sx, ctx.attitude.matrix()
        sigma = float(self.noise_sigma)
        outputs: dict[str, Scalar] = {}
        for e in self._targets:
            centre, body = e.pose(trace)
            m, A = camera_frame_ellipsoid(cam_p, cam_R, centre.sx, body.matrix(), e.semi_axes)
            C = dual_conic(K, m, A)
            vis = visibility(m, C)
            for suffix, value in self._project(K, m, A, C, vis).items():
                key = f"{e.name}_{suffix}"
                if sigma > 0.0:
                    value = value + getattr(self, f"{key}_noise").sx
                outputs[key] = Scalar(ca.if_else(vis, value, 0.0))
            outputs[f"{e.name}_vis"] = Scalar(vis)
        rates = {k: self.rate for k in outputs} if self.rate is not None else {}
        return PartUpdate(Wrench.zero(CraftFrame), outputs=outputs, rates=rates)


class BBoxCamera(ProjectiveCamera):
    """Pinhole camera emitting per-object image-frame bounding boxes.

    Outputs per source S: `<S>_xmin`, `<S>_ymin`, `<S>_xmax`, `<S>_ymax` (the exact box of the
    projected ellipsoid, pixels, clamped to the image [0, width] x [0, height]) and `<S>_vis`
    (1 when in front and a real ellipse, else 0; the box reads 0 then). A target in front
    but wholly outside the image keeps vis 1 with a zero-width box on the border (vis does not
    test the image bounds). The box size encodes range given the target's semi-axes. `bbox_sigma` (px) > 0 adds white noise per component
    and makes the box EKF-usable.

        BBoxCamera("cam", width=640, height=480, hfov_deg=70)
        BBoxCamera("cam", width=1280, height=720, bbox_sigma=2.0)   # EKF-usable
    """

    _COMPONENTS = ("xmin", "ymin", "xmax", "ymax")

    def __init__(self, name: str, *, bbox_sigma: float = 0.0, **kw: Any) -> None:
        _no_noise_sigma(type(self).__name__, name, "bbox_sigma", kw)
        super().__init__(name, noise_sigma=bbox_sigma, **kw)

    def _project(self, K: np.ndarray, m: Any, A: Any, C: Any, vis: Any) -> dict[str, Any]:
        umin, vmin, umax, vmax = conic_bounds(C, vis)
        w, h = float(self.width), float(self.height)
        return {"xmin": _clamp(umin, w), "ymin": _clamp(vmin, h),
                "xmax": _clamp(umax, w), "ymax": _clamp(vmax, h)}


class CentroidCamera(ProjectiveCamera):
    """Pinhole camera emitting per-object image-frame CENTROIDS (u, v).

    A centroid is the projection of the target's centre: a pure bearing, independent of the
    target's size (it is not the centre of the image ellipse, which perspective shifts).
    Outputs per source S: `<S>_u`, `<S>_v` (pixels; not clamped, so a centre outside the image
    reads outside [0, width] x [0, height]) and `<S>_vis`. One camera fixes a ray; space
    several apart and select their `_u`/`_v` as EKF measurements and the filter triangulates
    the target's 3-D position (the wider the baseline, the better the range).

        CentroidCamera("c0", width=1280, height=720, hfov_deg=40, pixel_sigma=1.0)
    """

    _COMPONENTS = ("u", "v")

    def __init__(self, name: str, *, pixel_sigma: float = 0.0, **kw: Any) -> None:
        _no_noise_sigma(type(self).__name__, name, "pixel_sigma", kw)
        super().__init__(name, noise_sigma=pixel_sigma, **kw)

    def _project(self, K: np.ndarray, m: Any, A: Any, C: Any, vis: Any) -> dict[str, Any]:
        u, v = project_point(K, m, vis)
        return {"u": u, "v": v}


# -- helpers --------------------------------------------------------------------------------
def _clamp(x: Any, hi: float) -> Any:
    return ca.fmin(ca.fmax(x, 0.0), hi)


def _named(decl: Any, name: str) -> Any:
    decl.name = name  # what __set_name__ does for class-level declarations
    return decl


def _no_noise_sigma(cls: str, name: str, friendly: str, kw: dict) -> None:
    if "noise_sigma" in kw:
        raise TypeError(f"{cls} {name!r}: pass the noise as {friendly}=..., not noise_sigma "
                        f"(got noise_sigma={kw['noise_sigma']!r}).")


def _check_config(who: str, **cfg: Any) -> tuple[float, float, float, float]:
    """Validate the camera's construction values, collecting every problem."""
    problems: list[str] = []

    def grab(fn: Any, *args: Any, **kw: Any) -> Any:
        try:
            return fn(*args, **kw)
        except ValueError as e:
            problems.append(str(e).split(": ", 1)[-1])
            return 1.0

    w = grab(positive, cfg["width"], who=who, what="width (px)", allow_zero=False)
    h = grab(positive, cfg["height"], who=who, what="height (px)", allow_zero=False)
    try:
        hfov = float(cfg["hfov_deg"])
    except (TypeError, ValueError):
        hfov = float("nan")
    if not 0.0 < hfov < 180.0:
        problems.append(f"hfov_deg must be in (0, 180) degrees, got {cfg['hfov_deg']!r}")
        hfov = 90.0
    for k in ("fx", "fy"):
        if cfg[k] is not None:
            grab(positive, cfg[k], who=who, what=f"{k} (px)", allow_zero=False)
    for k in ("cx", "cy"):
        if cfg[k] is not None:
            try:
                ok = math.isfinite(float(cfg[k]))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                problems.append(f"{k} must be a finite pixel coordinate, got {cfg[k]!r}")
    sigma = grab(positive, cfg["noise_sigma"], who=who, what="noise sigma (px)")
    if problems:
        raise ValueError(f"{who}: " + "; ".join(problems) + ". Pass width/height > 0 px, "
                         "0 < hfov_deg < 180 (or fx/fy > 0 px) and a sigma >= 0 px.")
    return float(w), float(h), float(hfov), float(sigma)


def _check_targets(cam: ProjectiveCamera, targets: tuple) -> None:
    problems, seen = [], set()
    for e in targets:
        if not all(hasattr(e, k) for k in ("name", "label", "semi_axes", "pose")):
            problems.append(f"{e!r} is not an ellipsoid (needs name, label, semi_axes, pose())")
            continue
        if e.name in seen:
            problems.append(f"two targets share the name {e.name!r}; rename one OpticalSource "
                            f"or craft so that <craft>_<part> is unique")
        seen.add(e.name)
    if problems:
        raise ValueError(f"{cam.who}: set_targets: " + "; ".join(problems) + ".")


__all__ = ["ProjectiveCamera", "BBoxCamera", "CentroidCamera", "intrinsic_matrix",
           "camera_frame_ellipsoid", "dual_conic", "visibility", "conic_bounds",
           "project_point"]
