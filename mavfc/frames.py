"""The one place where frames are converted. Plain floats: numpy is 5-10x slower on 4-vectors.

Conventions: world NED, body FRD, Hamilton quaternions ``(w, x, y, z)`` rotating body -> world.
Euler angles are ZYX (yaw, then pitch, then roll), as MAVLink's ATTITUDE message reports them.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

Q_IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)
EARTH_RADIUS_M = 6371000.0  # mean radius, as PX4's map projection uses
GRAVITY_M_S2 = 9.80665


def q_mul(a: Quat, b: Quat) -> Quat:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def q_conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def q_normalize(q: Quat) -> Quat:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0 or not math.isfinite(n):
        return Q_IDENTITY
    inv = 1.0 / n
    return (w * inv, x * inv, y * inv, z * inv)


def q_rotate(q: Quat, v: Vec3) -> Vec3:
    """Rotate ``v`` by ``q`` (body -> world when q is an attitude)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 * cross(q.xyz, v); v' = v + w t + cross(q.xyz, t)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def q_rotate_inv(q: Quat, v: Vec3) -> Vec3:
    """Rotate ``v`` by the inverse of ``q`` (world -> body when q is an attitude)."""
    return q_rotate((q[0], -q[1], -q[2], -q[3]), v)


def euler_from_q(q: Quat) -> Vec3:
    """(roll, pitch, yaw) in radians, ZYX order."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def q_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def q_from_axis_angle(axis: Vec3, angle: float) -> Quat:
    ax, ay, az = axis
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n == 0.0:
        return Q_IDENTITY
    s = math.sin(angle * 0.5) / n
    return (math.cos(angle * 0.5), ax * s, ay * s, az * s)


def wrap_pi(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# ----------------------------------------------------------------- world frames


def ned_to_enu(v: Vec3) -> Vec3:
    return (v[1], v[0], -v[2])


def enu_to_ned(v: Vec3) -> Vec3:
    return (v[1], v[0], -v[2])


def frd_to_flu(v: Vec3) -> Vec3:
    return (v[0], -v[1], -v[2])


def flu_to_frd(v: Vec3) -> Vec3:
    return (v[0], -v[1], -v[2])


def global_to_local_ned(lat_deg: float, lon_deg: float, alt_m: float,
                        ref_lat_deg: float, ref_lon_deg: float, ref_alt_m: float) -> Vec3:
    """Azimuthal-equidistant projection about a reference point (PX4's map_projection)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    rlat, rlon = math.radians(ref_lat_deg), math.radians(ref_lon_deg)
    sin_lat, cos_lat = math.sin(lat), math.cos(lat)
    sin_r, cos_r = math.sin(rlat), math.cos(rlat)
    cos_d_lon = math.cos(lon - rlon)
    arg = sin_r * sin_lat + cos_r * cos_lat * cos_d_lon
    arg = 1.0 if arg > 1.0 else (-1.0 if arg < -1.0 else arg)
    c = math.acos(arg)
    k = c / math.sin(c) if abs(c) > 1e-12 else 1.0
    north = k * (cos_r * sin_lat - sin_r * cos_lat * cos_d_lon) * EARTH_RADIUS_M
    east = k * cos_lat * math.sin(lon - rlon) * EARTH_RADIUS_M
    return (north, east, -(alt_m - ref_alt_m))


def local_ned_to_global(position_ned_m: Vec3, ref_lat_deg: float, ref_lon_deg: float,
                        ref_alt_m: float) -> tuple[float, float, float]:
    """Inverse of :func:`global_to_local_ned`: returns (lat_deg, lon_deg, alt_m)."""
    x = position_ned_m[0] / EARTH_RADIUS_M
    y = position_ned_m[1] / EARTH_RADIUS_M
    rlat, rlon = math.radians(ref_lat_deg), math.radians(ref_lon_deg)
    sin_r, cos_r = math.sin(rlat), math.cos(rlat)
    c = math.sqrt(x * x + y * y)
    if c > 1e-15:
        sin_c, cos_c = math.sin(c), math.cos(c)
        lat = math.asin(cos_c * sin_r + (x * sin_c * cos_r) / c)
        lon = rlon + math.atan2(y * sin_c, c * cos_r * cos_c - x * sin_r * sin_c)
    else:
        lat, lon = rlat, rlon
    return (math.degrees(lat), math.degrees(lon), ref_alt_m - position_ned_m[2])
