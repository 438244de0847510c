"""Sensor-board rotations as PX4 numbers them (``SENS_BOARD_ROT``, ``CAL_MAG0_ROT``), which are the
MAVLink ``MAV_SENSOR_ORIENTATION`` values.

Why a table and not a free rotation: a GCS offers these fixed mountings in a drop-down, and PX4's
parameter files carry the number, so a config written for PX4 means the same here.

PX4's convention (``get_rot_matrix``): ``v_body = R(roll, pitch, yaw) @ v_sensor`` with
``R = Rz(yaw) Ry(pitch) Rx(roll)``, angles from the entry's name. Pure maths, plain floats.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Matrix3 = tuple[Vec3, Vec3, Vec3]

# value: (roll, pitch, yaw) in degrees, from MAV_SENSOR_ORIENTATION (dialects/common.xml). Entry 38
# uses PX4's precise angles (68.8, 293.3), not the rounded ones in its name.
ROTATIONS_DEG: dict[int, Vec3] = {
    0: (0, 0, 0), 1: (0, 0, 45), 2: (0, 0, 90), 3: (0, 0, 135), 4: (0, 0, 180), 5: (0, 0, 225),
    6: (0, 0, 270), 7: (0, 0, 315), 8: (180, 0, 0), 9: (180, 0, 45), 10: (180, 0, 90), 11: (180, 0, 135),
    12: (0, 180, 0), 13: (180, 0, 225), 14: (180, 0, 270), 15: (180, 0, 315), 16: (90, 0, 0), 17: (90, 0, 45),
    18: (90, 0, 90), 19: (90, 0, 135), 20: (270, 0, 0), 21: (270, 0, 45), 22: (270, 0, 90), 23: (270, 0, 135),
    24: (0, 90, 0), 25: (0, 270, 0), 26: (0, 180, 90), 27: (0, 180, 270), 28: (90, 90, 0), 29: (180, 90, 0),
    30: (270, 90, 0), 31: (90, 180, 0), 32: (270, 180, 0), 33: (90, 270, 0), 34: (180, 270, 0),
    35: (270, 270, 0), 36: (90, 180, 90), 37: (90, 0, 270), 38: (90, 68.8, 293.3), 39: (0, 315, 0),
    40: (90, 315, 0),
}


def _clean(x: float) -> float:
    """Snap round-off of right-angle rotations to exact 0 / +-1 so identity maps stay exact."""
    for exact in (0.0, 1.0, -1.0):
        if abs(x - exact) < 1e-12:
            return exact
    return x


def rotation_matrix(rotation: int) -> Matrix3:
    """Sensor -> body matrix for a PX4 rotation number; ``ValueError`` for an unknown one."""
    if rotation not in ROTATIONS_DEG:
        raise ValueError(f"unknown board rotation {rotation} (PX4 SENS_BOARD_ROT takes 0..40)")
    r, p, y = (math.radians(a) for a in ROTATIONS_DEG[rotation])
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    m = ((cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy),
         (cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy),
         (-sp, sr * cp, cr * cp))
    return tuple(tuple(_clean(v) for v in row) for row in m)  # type: ignore[return-value]


def transpose(m: Matrix3) -> Matrix3:
    return ((m[0][0], m[1][0], m[2][0]), (m[0][1], m[1][1], m[2][1]), (m[0][2], m[1][2], m[2][2]))


def apply(m: Matrix3, v: Vec3) -> Vec3:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def sensor_to_body(rotation: int, v_sensor: Vec3) -> Vec3:
    return apply(rotation_matrix(rotation), v_sensor)


def body_to_sensor(rotation: int, v_body: Vec3) -> Vec3:
    """The inverse: what a chip mounted with ``rotation`` measures of a body-frame vector (used by
    the chip emulators to mount a chip the way the config says it is mounted)."""
    return apply(transpose(rotation_matrix(rotation)), v_body)
