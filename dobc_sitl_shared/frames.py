"""Every frame conversion of the project, in one place.

The control core works in the paper's frames: world ENU (x East, y North, z Up), body FLU
(x forward, y left, z up), Euler angles ZYX (roll phi, pitch theta, yaw psi; eq. 4). MAVLink
speaks world NED (x North, y East, z Down) and body FRD (x forward, y right, z down). This leaf
module (it imports nothing of the project) converts between the two, and between geodetic
coordinates and a local NED frame about a home point.

Conventions
-----------
* Quaternions are ``(w, x, y, z)``, Hamilton, and rotate body vectors into the world frame
  (``v_world = q * v_body * q^-1``), as in MAVLink's ``ATTITUDE_QUATERNION``.
* Euler angles are ZYX (yaw about z, then pitch about the new y, then roll about the new x):
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``, in radians. The same formulas serve both conventions; only
  the frames the angles refer to differ.
* Paper -> MAVLink attitude: ``R_ned_frd = T R_enu_flu B`` with ``T`` = ENU->NED (swap x and y,
  negate z) and ``B`` = FRD->FLU (negate y and z). Both ``T`` and ``B`` are half-turns, so the
  map is its own inverse. In Euler angles this is ``roll_ned = roll_enu``,
  ``pitch_ned = -pitch_enu``, ``yaw_ned = pi/2 - yaw_enu``: a physical nose-up attitude is a
  negative pitch about FLU's left-pointing y axis and a positive pitch about FRD's right-pointing
  y axis; yaw 0 in ENU faces East, which is yaw +pi/2 in NED.
* Geodetic <-> local NED uses the exact local tangent plane of the WGS-84 ellipsoid through
  ECEF (no flat-earth scale factors), so it is exact at any distance; the inverse is the closed
  form of Heikkinen (1982), exact to well below a micrometre for points near the surface. North
  and East are along the tangent plane at home and Down is normal to it, so a point at constant
  height 1 km away lies 7.8 cm below the plane: that is the geometry, not an error. Altitudes are
  treated as heights above the ellipsoid; feeding AMSL altitudes for both the point and home is
  consistent to the geoid's slope (centimetres over kilometres), as no geoid model is applied.

All functions take and return plain floats (or tuples of them): they run in the 1 kHz loop, where
numpy's per-call overhead would dominate.
"""
from __future__ import annotations

import math
from functools import lru_cache
from math import atan2, cbrt, cos, degrees, hypot, radians, sin, sqrt

__all__ = [
    "wrap_pi",
    "enu_to_ned",
    "ned_to_enu",
    "flu_to_frd",
    "frd_to_flu",
    "euler_to_quat",
    "quat_to_euler",
    "euler_enu_flu_to_ned_frd",
    "euler_ned_frd_to_enu_flu",
    "quat_enu_flu_to_ned_frd",
    "quat_ned_frd_to_enu_flu",
    "world_to_body",
    "geodetic_to_ned",
    "ned_to_geodetic",
    "geodetic_to_ned_terms",
    "ned_to_geodetic_terms",
    "WGS84_A_M",
    "WGS84_F",
]

WGS84_A_M = 6378137.0
"""WGS-84 semi-major axis, m."""
WGS84_F = 1.0 / 298.257223563
"""WGS-84 flattening."""

_B_M = WGS84_A_M * (1.0 - WGS84_F)          # semi-minor axis, m
_E2 = WGS84_F * (2.0 - WGS84_F)             # first eccentricity squared
_EP2 = _E2 / (1.0 - _E2)                    # second eccentricity squared
_HALF_SQRT2 = math.sqrt(0.5)
_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_GIMBAL_LOCK_SIN = 1.0 - 1e-12     # |sin(pitch)| above this: cos(pitch) < 1.5e-6
# Sub-expressions of the geodetic conversions, folded once (the same floats the inline
# expressions gave: each is a leading product or a constant difference, evaluated in the
# same order). The conversions run every control step on both sides of the HIL link.
_ONE_M_E2 = 1.0 - _E2
_A2 = WGS84_A_M * WGS84_A_M
_B2 = _B_M * _B_M
_E4 = _E2 * _E2
_TWO_E4 = 2.0 * _E2 * _E2
_E2_A2_M_B2 = _E2 * (_A2 - _B2)
_HALF_A2 = 0.5 * _A2


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to ``[-pi, pi)``.

    Parameters
    ----------
    angle_rad : float
        Any angle, rad.

    Returns
    -------
    float
        The same direction in ``[-pi, pi)``, rad.

    Examples
    --------
    >>> round(wrap_pi(3 * math.pi / 2), 12) == round(-math.pi / 2, 12)
    True
    """
    return (angle_rad + math.pi) % _TWO_PI - math.pi


def enu_to_ned(x: float, y: float, z: float) -> tuple[float, float, float]:
    """World vector ENU -> NED (positions, velocities, accelerations alike).

    Parameters
    ----------
    x, y, z : float
        East, North, Up components (any unit).

    Returns
    -------
    tuple of float
        ``(north, east, down)`` in the same unit.

    Examples
    --------
    >>> enu_to_ned(1.0, 2.0, 3.0)
    (2.0, 1.0, -3.0)
    """
    return (y, x, -z)


def ned_to_enu(north: float, east: float, down: float) -> tuple[float, float, float]:
    """World vector NED -> ENU, the inverse of :func:`enu_to_ned`.

    Parameters
    ----------
    north, east, down : float
        NED components (any unit).

    Returns
    -------
    tuple of float
        ``(east, north, up)`` in the same unit.
    """
    return (east, north, -down)


def flu_to_frd(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Body vector FLU -> FRD (body rates, body forces and torques alike).

    Parameters
    ----------
    x, y, z : float
        Forward, left, up components (any unit).

    Returns
    -------
    tuple of float
        ``(forward, right, down)`` in the same unit.

    Examples
    --------
    >>> flu_to_frd(1.0, 2.0, 3.0)
    (1.0, -2.0, -3.0)
    """
    return (x, -y, -z)


def frd_to_flu(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Body vector FRD -> FLU, the inverse of :func:`flu_to_frd`.

    Parameters
    ----------
    x, y, z : float
        Forward, right, down components (any unit).

    Returns
    -------
    tuple of float
        ``(forward, left, up)`` in the same unit.
    """
    return (x, -y, -z)


def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """ZYX Euler angles -> unit quaternion ``(w, x, y, z)`` (body to world).

    Parameters
    ----------
    roll, pitch, yaw : float
        Euler angles, rad, in whichever world/body pair the quaternion is meant for.

    Returns
    -------
    tuple of float
        ``(w, x, y, z)`` with ``w >= 0`` when ``|roll|, |pitch|, |yaw| <= pi``.

    Examples
    --------
    >>> [round(c, 12) for c in euler_to_quat(0.0, 0.0, math.pi / 2)]
    [0.707106781187, 0.0, 0.0, 0.707106781187]
    """
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quat_to_euler(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` -> ZYX Euler angles.

    Parameters
    ----------
    w, x, y, z : float
        A unit quaternion (body to world). Its sign does not matter.

    Returns
    -------
    tuple of float
        ``(roll, pitch, yaw)``, rad; roll and yaw in ``[-pi, pi]``, pitch in ``[-pi/2, pi/2]``.
        At pitch = +-pi/2 (gimbal lock) only yaw -+ roll is defined: roll is then 0 and yaw
        carries the whole rotation about the vertical.
    """
    # Clamped: rounding can push a unit quaternion's term slightly past +-1 near gimbal lock.
    sin_pitch = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sin_pitch)
    if abs(sin_pitch) > _GIMBAL_LOCK_SIN:
        # Both atan2 arguments below are then rounding noise; 2 atan2(z, w) is yaw - roll at
        # pitch +pi/2 and yaw + roll at -pi/2, which is all the rotation determines.
        return (0.0, pitch, wrap_pi(2.0 * math.atan2(z, w)))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def euler_enu_flu_to_ned_frd(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """Paper attitude (ENU world, FLU body) -> MAVLink attitude (NED world, FRD body), Euler ZYX.

    Parameters
    ----------
    roll, pitch, yaw : float
        ZYX Euler angles of the FLU body in the ENU world, rad.

    Returns
    -------
    tuple of float
        ``(roll, pitch, yaw)`` of the FRD body in the NED world, rad; yaw wrapped to
        ``[-pi, pi)``.

    Examples
    --------
    Facing East, level (ENU yaw 0), is heading 90 degrees in NED:

    >>> [round(math.degrees(a), 9) for a in euler_enu_flu_to_ned_frd(0.0, 0.0, 0.0)]
    [0.0, -0.0, 90.0]
    """
    return (roll, -pitch, wrap_pi(_HALF_PI - yaw))


def euler_ned_frd_to_enu_flu(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """MAVLink attitude (NED world, FRD body) -> paper attitude (ENU world, FLU body), Euler ZYX.

    The inverse of :func:`euler_enu_flu_to_ned_frd` (the same formula: the map is an involution).

    Parameters
    ----------
    roll, pitch, yaw : float
        ZYX Euler angles of the FRD body in the NED world, rad.

    Returns
    -------
    tuple of float
        ``(roll, pitch, yaw)`` of the FLU body in the ENU world, rad; yaw in ``[-pi, pi)``.
    """
    return (roll, -pitch, wrap_pi(_HALF_PI - yaw))


def quat_enu_flu_to_ned_frd(w: float, x: float, y: float, z: float
                            ) -> tuple[float, float, float, float]:
    """Paper attitude quaternion (ENU world, FLU body) -> MAVLink one (NED world, FRD body).

    ``q_ned_frd = q_T * q_enu_flu * q_B`` with ``q_T`` the half-turn about (1, 1, 0)/sqrt(2)
    (ENU <-> NED) and ``q_B`` the half-turn about x (FLU <-> FRD), expanded by hand.

    Parameters
    ----------
    w, x, y, z : float
        Unit quaternion of the FLU body in the ENU world.

    Returns
    -------
    tuple of float
        ``(w, x, y, z)`` of the FRD body in the NED world (unit, same handedness).

    Examples
    --------
    >>> [round(c, 12) for c in quat_enu_flu_to_ned_frd(1.0, 0.0, 0.0, 0.0)]
    [0.707106781187, 0.0, 0.0, 0.707106781187]
    """
    s = _HALF_SQRT2
    return (s * (w + z), s * (x + y), s * (x - y), s * (w - z))


def quat_ned_frd_to_enu_flu(w: float, x: float, y: float, z: float
                            ) -> tuple[float, float, float, float]:
    """MAVLink attitude quaternion (NED world, FRD body) -> paper one (ENU world, FLU body).

    The inverse of :func:`quat_enu_flu_to_ned_frd`; both half-turns are their own inverses, so
    the expansion is the same.

    Parameters
    ----------
    w, x, y, z : float
        Unit quaternion of the FRD body in the NED world.

    Returns
    -------
    tuple of float
        ``(w, x, y, z)`` of the FLU body in the ENU world.
    """
    s = _HALF_SQRT2
    return (s * (w + z), s * (x + y), s * (x - y), s * (w - z))


def world_to_body(w: float, x: float, y: float, z: float, vx: float, vy: float, vz: float
                  ) -> tuple[float, float, float]:
    """A world vector expressed in the body frame of the attitude quaternion ``(w, x, y, z)``.

    ``v_body = R(q)^T v_world`` (the quaternion rotates body vectors into the world, see the
    module's conventions), for any matching pair of frames: NED with FRD, or ENU with FLU.

    Parameters
    ----------
    w, x, y, z : float
        Unit quaternion of the body in the world.
    vx, vy, vz : float
        The vector's world components (any unit).

    Returns
    -------
    tuple of float
        Its body components, same unit.

    Examples
    --------
    Gravity's direction (NED down) seen from a body pitched 90 degrees nose-up lies along -x:

    >>> [round(c, 12) + 0.0 for c in world_to_body(*euler_to_quat(0.0, math.pi / 2, 0.0),
    ...                                            0.0, 0.0, 1.0)]
    [-1.0, 0.0, 0.0]
    """
    # R^T v, with R's rows from the quaternion written out.
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return ((1.0 - 2.0 * (yy + zz)) * vx + 2.0 * (xy + wz) * vy + 2.0 * (xz - wy) * vz,
            2.0 * (xy - wz) * vx + (1.0 - 2.0 * (xx + zz)) * vy + 2.0 * (yz + wx) * vz,
            2.0 * (xz + wy) * vx + 2.0 * (yz - wx) * vy + (1.0 - 2.0 * (xx + yy)) * vz)

@lru_cache(maxsize=16)
def _tangent_origin(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, ...]:
    """ECEF position and the ECEF->NED rotation terms of a home point (cached: homes are few)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    slat, clat, slon, clon = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    n = WGS84_A_M / math.sqrt(1.0 - _E2 * slat * slat)
    x0 = (n + alt_m) * clat * clon
    y0 = (n + alt_m) * clat * slon
    z0 = (n * (1.0 - _E2) + alt_m) * slat
    return (x0, y0, z0, slat, clat, slon, clon)


def geodetic_to_ned(lat_deg: float, lon_deg: float, alt_m: float,
                    home_lat_deg: float, home_lon_deg: float, home_alt_m: float
                    ) -> tuple[float, float, float]:
    """Geodetic point -> local NED about a home, on the home's tangent plane (WGS-84, exact).

    Parameters
    ----------
    lat_deg, lon_deg : float
        Latitude and longitude of the point, degrees.
    alt_m : float
        Altitude of the point, m (same reference as ``home_alt_m``).
    home_lat_deg, home_lon_deg : float
        Latitude and longitude of the origin, degrees.
    home_alt_m : float
        Altitude of the origin, m.

    Returns
    -------
    tuple of float
        ``(north, east, down)``, m.

    Examples
    --------
    >>> n, e, d = geodetic_to_ned(47.0, 8.0, 500.0, 47.0, 8.0, 500.0)
    >>> abs(n) < 1e-9 and abs(e) < 1e-9 and abs(d) < 1e-9
    True
    """
    x0, y0, z0, slat, clat, slon, clon = _tangent_origin(home_lat_deg, home_lon_deg, home_alt_m)
    lat, lon = radians(lat_deg), radians(lon_deg)
    sl, cl = sin(lat), cos(lat)
    n = WGS84_A_M / sqrt(1.0 - _E2 * sl * sl)
    r = n + alt_m
    dx = r * cl * cos(lon) - x0
    dy = r * cl * sin(lon) - y0
    dz = (n * _ONE_M_E2 + alt_m) * sl - z0
    t = clon * dx + slon * dy
    north = -slat * t + clat * dz
    east = -slon * dx + clon * dy
    down = -clat * t - slat * dz
    return (north, east, down)


def ned_to_geodetic(north: float, east: float, down: float,
                    home_lat_deg: float, home_lon_deg: float, home_alt_m: float
                    ) -> tuple[float, float, float]:
    """Local NED about a home -> geodetic point, the inverse of :func:`geodetic_to_ned`.

    Parameters
    ----------
    north, east, down : float
        Position on the home's tangent plane, m.
    home_lat_deg, home_lon_deg : float
        Latitude and longitude of the origin, degrees.
    home_alt_m : float
        Altitude of the origin, m.

    Returns
    -------
    tuple of float
        ``(lat_deg, lon_deg, alt_m)``; altitude in the reference of ``home_alt_m``.
    """
    x0, y0, z0, slat, clat, slon, clon = _tangent_origin(home_lat_deg, home_lon_deg, home_alt_m)
    t = -slat * north - clat * down
    x = x0 + clon * t - slon * east
    y = y0 + slon * t + clon * east
    z = z0 + clat * north - slat * down
    # Heikkinen's closed-form ECEF -> geodetic (no iteration).
    p = hypot(x, y)
    f = 54.0 * _B2 * z * z
    g = p * p + _ONE_M_E2 * z * z - _E2_A2_M_B2
    c = _E4 * f * p * p / (g * g * g)
    s = cbrt(1.0 + c + sqrt(c * c + 2.0 * c))
    k = s + 1.0 + 1.0 / s
    pp = f / (3.0 * k * k * g * g)
    q = sqrt(1.0 + _TWO_E4 * pp)
    r0 = (-(pp * _E2 * p) / (1.0 + q)
          + sqrt(max(0.0, _HALF_A2 * (1.0 + 1.0 / q)
                     - pp * _ONE_M_E2 * z * z / (q * (1.0 + q)) - 0.5 * pp * p * p)))
    u = hypot(p - _E2 * r0, z)
    v = sqrt((p - _E2 * r0) ** 2 + _ONE_M_E2 * z * z)
    zv = _B2 * z / (WGS84_A_M * v)
    alt = u * (1.0 - _B2 / (WGS84_A_M * v))
    lat = atan2(z + _EP2 * zv, p)
    lon = atan2(y, x)
    return (degrees(lat), degrees(lon), alt)


def geodetic_to_ned_terms(home_lat_deg: float, home_lon_deg: float, home_alt_m: float) -> tuple:
    """Every float :func:`geodetic_to_ned`, :func:`quat_to_euler` and the attitude maps use for
    a home: the ``terms`` of the autopilot twin's ``decode_state``, which transcribes them.

    Parameters
    ----------
    home_lat_deg, home_lon_deg : float
        Latitude and longitude of the origin, degrees.
    home_alt_m : float
        Altitude of the origin, m.

    Returns
    -------
    tuple of 15 floats
        The home's ECEF origin and rotation terms (7), a, e^2, 1 - e^2, ``radians(1.0)``, pi / 2,
        2 pi, pi and the gimbal-lock sine of ``quat_to_euler``.
    """
    return (*_tangent_origin(home_lat_deg, home_lon_deg, home_alt_m), WGS84_A_M, _E2, _ONE_M_E2,
            radians(1.0), _HALF_PI, _TWO_PI, math.pi, _GIMBAL_LOCK_SIN)


def ned_to_geodetic_terms(home_lat_deg: float, home_lon_deg: float, home_alt_m: float) -> tuple:
    """Every float :func:`ned_to_geodetic` and :func:`euler_enu_flu_to_ned_frd` use for a home,
    built by the same expressions: what the C twins that transcribe them are handed (the
    simulator's ``state_fields`` and ``ned_to_geodetic``, the autopilot's ``estimate_snapshot``).

    Parameters
    ----------
    home_lat_deg, home_lon_deg : float
        Latitude and longitude of the origin, degrees.
    home_alt_m : float
        Altitude of the origin, m.

    Returns
    -------
    tuple of 20 floats
        The home's ECEF origin and rotation terms (7), the WGS-84 terms (a, e^2, e'^2, 1 - e^2,
        b^2, e^4, 2 e^4, e^2 (a^2 - b^2), a^2 / 2), then pi / 2, 2 pi, ``degrees(1.0)`` and pi.
    """
    return (*_tangent_origin(home_lat_deg, home_lon_deg, home_alt_m),
            WGS84_A_M, _E2, _EP2, _ONE_M_E2, _B2, _E4, _TWO_E4, _E2_A2_M_B2,
            _HALF_A2, _HALF_PI, _TWO_PI, math.degrees(1.0), math.pi)
