"""Every unit and frame conversion between manta and an autopilot, in one place.

manta: world ENU (x east, y north, z up), body FLU (x forward, y left, z up), SI units,
attitude as the unit quaternion (w, x, y, z) rotating body FLU into world ENU.
PX4 and ArduPilot: local NED, body FRD, the quaternion rotating body FRD into NED.

Plain Python floats in and out (sequences of float, as the steppers give them): these run every
lockstep step, and numpy's per-call overhead on 3-vectors costs more than the arithmetic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

G0 = 9.80665                    # standard gravity, m/s^2 (the milli-g unit)
TESLA_TO_GAUSS = 1.0e4
_WGS84_A = 6378137.0
_WGS84_F = 1.0 / 298.257223563
_WGS84_E2 = _WGS84_F * (2.0 - _WGS84_F)
_S = math.sqrt(0.5)


# -- frames --------------------------------------------------------------------------------------
def enu_to_ned(v) -> Vec3:
    """A world vector from ENU to NED components."""
    return (v[1], v[0], -v[2])


def flu_to_frd(v) -> Vec3:
    """A body vector from FLU to FRD components."""
    return (v[0], -v[1], -v[2])


def quat_mul(a, b) -> Quat:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_flu_enu_to_frd_ned(q) -> Quat:
    """manta's attitude (FLU -> ENU, w x y z) as PX4's (FRD -> NED, w x y z), w kept >= 0.

    q_NED_FRD = q_NED_ENU * q_ENU_FLU * q_FLU_FRD, expanded (the test checks it against the
    product of the frame-change matrices)."""
    w, x, y, z = q
    s = _S if w + z >= 0.0 else -_S
    return (s * (w + z), s * (x + y), s * (x - y), s * (w - z))


def rotate(q, v) -> Vec3:
    """v rotated by the unit quaternion q (w, x, y, z)."""
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def scaled_ints(v, scale: float, lo: int = -32768, hi: int = 32767) -> list[int]:
    """A vector times `scale`, each rounded and clamped like `clamp_int` (cm/s, milli-g, degE7):
    one call for the lot, as it runs several times a step."""
    out = []
    for c in v:
        x = c * scale
        out.append(0 if x != x else lo if x <= lo else hi if x >= hi else round(x))
    return out


def euler_frd_ned(q) -> Vec3:
    """(roll, pitch, yaw) in rad of an FRD -> NED quaternion (for logs and plots)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


# -- units ---------------------------------------------------------------------------------------
def tesla_to_gauss(v) -> Vec3:
    return (v[0] * TESLA_TO_GAUSS, v[1] * TESLA_TO_GAUSS, v[2] * TESLA_TO_GAUSS)


def specific_force(accel, gravity) -> Vec3:
    """What an accelerometer reads: kinematic acceleration minus gravity (same frame)."""
    return (accel[0] - gravity[0], accel[1] - gravity[1], accel[2] - gravity[2])


MILLI_G = 1000.0 / G0


def to_milli_g(v) -> tuple[int, ...]:
    return tuple(scaled_ints(v, MILLI_G))


def clamp_int(x: float, lo: int, hi: int) -> int:
    """Round to the nearest integer inside [lo, hi] (NaN -> 0): for MAVLink's integer fields."""
    if x != x:
        return 0
    if x <= lo:
        return lo
    if x >= hi:
        return hi
    return round(x)


# -- geodesy -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Home:
    """The geodetic origin of the world's local tangent plane (WGS-84; alt above MSL, m).

    The default is PX4's SITL home. The local ENU frame's origin sits at `alt` and the tangent
    plane is the WGS-84 ellipsoid's there (the geoid is taken as the ellipsoid).
    """

    lat: float = 47.397742
    lon: float = 8.545594
    alt: float = 488.0

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat < 90.0 and -180.0 <= self.lon <= 180.0):
            raise ValueError(f"Home: lat {self.lat} / lon {self.lon} out of range. Pass degrees: "
                             "-90 < lat < 90, -180 <= lon <= 180.")

    def ecef(self) -> Vec3:
        return geodetic_to_ecef(self.lat, self.lon, self.alt)


def geodetic_to_ecef(lat: float, lon: float, alt: float) -> Vec3:
    la, lo = math.radians(lat), math.radians(lon)
    n = _WGS84_A / math.sqrt(1.0 - _WGS84_E2 * math.sin(la) ** 2)
    return ((n + alt) * math.cos(la) * math.cos(lo), (n + alt) * math.cos(la) * math.sin(lo),
            (n * (1.0 - _WGS84_E2) + alt) * math.sin(la))


_WGS84_B = _WGS84_A * (1.0 - _WGS84_F)
_EP2 = (_WGS84_A ** 2 - _WGS84_B ** 2) / _WGS84_B ** 2


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """(lat deg, lon deg, alt m) of an ECEF point (Bowring: well under 1 mm from -10 km to
    +100 km altitude)."""
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    theta = math.atan2(z * _WGS84_A, p * _WGS84_B)
    st, ct = math.sin(theta), math.cos(theta)
    lat = math.atan2(z + _EP2 * _WGS84_B * st ** 3, p - _WGS84_E2 * _WGS84_A * ct ** 3)
    sl = math.sin(lat)
    n = _WGS84_A / math.sqrt(1.0 - _WGS84_E2 * sl * sl)
    alt = p / math.cos(lat) - n
    return math.degrees(lat), math.degrees(lon), alt


class TangentPlane:
    """Local ENU metres at a `Home` <-> WGS-84 geodetic (lat, lon deg; alt m MSL)."""

    def __init__(self, home: Home = Home()) -> None:
        self.home = home
        la, lo = math.radians(home.lat), math.radians(home.lon)
        sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
        self._east = (-so, co, 0.0)
        self._north = (-sl * co, -sl * so, cl)
        self._up = (cl * co, cl * so, sl)
        self._origin = home.ecef()

    def to_geodetic(self, enu) -> tuple[float, float, float]:
        e, n, u = enu
        ox, oy, oz = self._origin
        ex, ey, _ = self._east
        nx, ny, nz = self._north
        ux, uy, uz = self._up
        return ecef_to_geodetic(ox + e * ex + n * nx + u * ux, oy + e * ey + n * ny + u * uy,
                                oz + n * nz + u * uz)

    def to_enu(self, lat: float, lon: float, alt: float) -> Vec3:
        x, y, z = geodetic_to_ecef(lat, lon, alt)
        d = (x - self._origin[0], y - self._origin[1], z - self._origin[2])
        dot = lambda a: a[0] * d[0] + a[1] * d[1] + a[2] * d[2]  # noqa: E731
        return dot(self._east), dot(self._north), dot(self._up)


def deg_e7(deg: float) -> int:
    return clamp_int(deg * 1e7, -2**31, 2**31 - 1)


# -- atmosphere (ISA troposphere) -----------------------------------------------------------------
ISA_P0 = 101325.0       # Pa at MSL
ISA_T0 = 288.15         # K at MSL
ISA_LAPSE = 0.0065      # K/m
_ISA_EXP = G0 * 0.0289644 / (8.31446 * ISA_LAPSE)   # about 5.2559


def isa_pressure_pa(alt_msl: float) -> float:
    """ISA static pressure at `alt_msl` m (troposphere, below 11 km)."""
    return ISA_P0 * (1.0 - ISA_LAPSE * alt_msl / ISA_T0) ** _ISA_EXP


def isa_temperature_c(alt_msl: float) -> float:
    return ISA_T0 - ISA_LAPSE * alt_msl - 273.15


def isa_altitude(pressure_pa: float) -> float:
    """Inverse of `isa_pressure_pa` (the pressure altitude)."""
    return ISA_T0 / ISA_LAPSE * (1.0 - (pressure_pa / ISA_P0) ** (1.0 / _ISA_EXP))


# -- GPS -----------------------------------------------------------------------------------------
def gps_velocity(v_ned) -> tuple[int, int, int, int, int]:
    """(vel, vn, ve, vd, cog) of a NED velocity in m/s, in HIL_GPS units.

    vel is the ground speed in cm/s; vn, ve, vd cm/s; cog the course over ground in cdeg
    [0, 36000), or 65535 (unknown) below 0.1 m/s where a course means nothing.
    """
    vn, ve, vd = v_ned
    ground = math.hypot(vn, ve)
    cog = 65535 if ground < 0.1 else clamp_int(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0,
                                               0, 35999)
    return (clamp_int(ground * 100.0, 0, 65534), clamp_int(vn * 100.0, -32768, 32767),
            clamp_int(ve * 100.0, -32768, 32767), clamp_int(vd * 100.0, -32768, 32767), cog)


def accuracy_cm(sigma_m: float) -> int:
    """eph/epv: a 1-sigma accuracy in m as HIL_GPS's cm (65535 = unknown, for NaN)."""
    return 65535 if sigma_m != sigma_m else clamp_int(sigma_m * 100.0, 0, 65534)
