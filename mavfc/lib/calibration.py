"""Sensor correction and calibration maths (PX4's model), pure functions on plain floats.

The correction, as PX4's ``sensor_calibration`` applies it::

    v_body = R_level * R_board * ((v_chip - offset) * scale)

``offset`` and ``scale`` are in the chip frame (``CAL_ACC0_XOFF``, ``CAL_ACC0_XSCALE``, ...), so a
calibration stays valid when the board is re-mounted; ``R_board`` is the mounting
(``SENS_BOARD_ROT``, or ``CAL_MAG0_ROT`` for an external magnetometer) and ``R_level`` the small
level-horizon trim (``SENS_BOARD_X_OFF/Y_OFF/Z_OFF``, degrees, ZYX Euler), applied to the board
sensors only.

The calibrations recover ``offset`` and ``scale`` from samples in the chip frame (the calibration
module undoes the correction in force with :meth:`Correction.invert`, so the imu and sensors
modules need no second, raw output):

* gyro: the mean of still samples (true rate zero);
* accelerometer, six positions: per axis, the two sides that put +g and -g on it give offset and
  scale (``raw = g_true / scale + offset``), PX4's ``calculate_calibration_values`` restricted to
  the diagonal PX4 stores;
* level horizon: the tilt the accelerometer reports while the vehicle sits level, composed into
  the existing trim;
* magnetometer: an axis-aligned ellipsoid fit (hard iron = centre, soft iron = per-axis scale,
  normalised so the mean radius is kept), least squares in plain Python (a 6x6 solve: no numpy,
  which a Pi install does not carry).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from mavfc.lib.board_rotation import Matrix3, Vec3, rotation_matrix, transpose

G = 9.80665
IDENTITY: Matrix3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

# PX4's orientation names (calibration_routines detect_orientation_str), in PX4's order, with the
# specific force the body feels on each side (FRD, at rest: level reads (0, 0, -g)).
SIDES: dict[str, Vec3] = {
    "back": (G, 0.0, 0.0),  # tail down
    "front": (-G, 0.0, 0.0),  # nose down
    "left": (0.0, G, 0.0),  # left side down
    "right": (0.0, -G, 0.0),  # right side down
    "up": (0.0, 0.0, G),  # upside down
    "down": (0.0, 0.0, -G),  # level, right side up
}


class CalibrationError(ValueError):
    """The data cannot give a calibration (too few samples, motion, a degenerate fit)."""


def euler_matrix(roll: float, pitch: float, yaw: float) -> Matrix3:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (radians), body -> world as everywhere in mavfc."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), \
        math.sin(yaw)
    return ((cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy),
            (cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy),
            (-sp, sr * cp, cr * cp))


def matrix_euler(m: Matrix3) -> Vec3:
    """Inverse of :func:`euler_matrix` (roll, pitch, yaw in radians)."""
    return (math.atan2(m[2][1], m[2][2]), math.asin(max(-1.0, min(1.0, -m[2][0]))), math.atan2(m[1][0], m[0][0]))


def matmul(a: Matrix3, b: Matrix3) -> Matrix3:
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)) for i in range(3))  # type: ignore


def _mv(m: Matrix3, v: Vec3) -> Vec3:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


class Correction(NamedTuple):
    """``v_body = matrix @ ((v_chip - offset) * scale)``; ``identity`` lets the hot path skip it."""

    matrix: Matrix3 = IDENTITY
    offset: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)

    @property
    def identity(self) -> bool:
        return self.matrix == IDENTITY and self.offset == (0.0, 0.0, 0.0) and self.scale == (1.0, 1.0, 1.0)

    def apply(self, v: Vec3) -> Vec3:
        o, s = self.offset, self.scale
        return _mv(self.matrix, ((v[0] - o[0]) * s[0], (v[1] - o[1]) * s[1], (v[2] - o[2]) * s[2]))

    def invert(self, v_body: Vec3) -> Vec3:
        """The chip reading that gives ``v_body`` (the matrix is a rotation: its inverse is its
        transpose)."""
        c = _mv(transpose(self.matrix), v_body)
        o, s = self.offset, self.scale
        return (c[0] / s[0] + o[0], c[1] / s[1] + o[1], c[2] / s[2] + o[2])

    def invert_rotation(self, v_body: Vec3) -> Vec3:
        """A body-frame vector (gravity on a side) expressed on the chip axes."""
        return _mv(transpose(self.matrix), v_body)


def board_matrix(rotation: int, level_offsets_deg: Vec3 = (0.0, 0.0, 0.0)) -> Matrix3:
    """``R_level * R_board`` (PX4: ``Dcmf(Eulerf(offsets)) * get_rot_matrix(SENS_BOARD_ROT)``)."""
    board = rotation_matrix(rotation)
    if level_offsets_deg == (0.0, 0.0, 0.0):
        return board
    level = euler_matrix(*(math.radians(a) for a in level_offsets_deg))
    return matmul(level, board)


# --------------------------------------------------------------------------- statistics


def mean_std(samples: Sequence[Vec3]) -> tuple[Vec3, Vec3]:
    n = len(samples)
    if n < 2:
        raise CalibrationError("not enough samples")
    mean = tuple(sum(s[i] for s in samples) / n for i in range(3))
    std = tuple(math.sqrt(sum((s[i] - mean[i]) ** 2 for s in samples) / (n - 1)) for i in range(3))
    return mean, std  # type: ignore[return-value]


def gyro_offsets(samples_chip: Sequence[Vec3], max_std_rad_s: float = 0.05) -> Vec3:
    """Gyro offsets: the mean of still samples. Motion (a per-axis deviation above
    ``max_std_rad_s``) fails, as PX4's "motion detected" does."""
    mean, std = mean_std(samples_chip)
    if max(std) > max_std_rad_s:
        raise CalibrationError(f"motion detected (gyro std {max(std):.3f} rad/s)")
    return mean


def detect_side(accel_body: Vec3, tolerance_m_s2: float = 2.0) -> str | None:
    """Which of PX4's six sides the vehicle rests on, or ``None`` if no axis carries gravity."""
    for side, ref in SIDES.items():
        if all(abs(a - r) < tolerance_m_s2 for a, r in zip(accel_body, ref)):
            return side
    return None


def accel_six_position(means_chip: dict[str, Vec3], truth_chip: dict[str, Vec3]) -> tuple[Vec3, Vec3]:
    """Offsets and scales from the six sides' mean chip readings and the gravity each side puts on
    the chip axes (``truth_chip``). Per axis, PX4's two-point form on the two sides that load it
    most (``+g`` and ``-g``): ``raw = t / scale + offset`` through both. Why not a fit over all six:
    on the four other sides the axis reads ``g sin(tilt)`` of however roughly the vehicle was held,
    which would leak into the offset; on its own two sides the tilt only enters as ``cos(tilt)``."""
    if set(means_chip) != set(SIDES):
        raise CalibrationError(f"six sides needed, have {sorted(means_chip)}")
    offset, scale = [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]
    for i in range(3):
        hi = max(SIDES, key=lambda s: truth_chip[s][i])
        lo = min(SIDES, key=lambda s: truth_chip[s][i])
        t_hi, t_lo = truth_chip[hi][i], truth_chip[lo][i]
        if t_hi - t_lo < G:  # no side put gravity along this axis
            raise CalibrationError(f"axis {'xyz'[i]} was not exercised")
        r_hi, r_lo = means_chip[hi][i], means_chip[lo][i]
        gain = (r_hi - r_lo) / (t_hi - t_lo)
        if not 0.5 < gain < 2.0:
            raise CalibrationError(f"axis {'xyz'[i]} gain {gain:.3f} out of range")
        scale[i] = 1.0 / gain
        offset[i] = 0.5 * (r_hi + r_lo) - gain * 0.5 * (t_hi + t_lo)
    return (offset[0], offset[1], offset[2]), (scale[0], scale[1], scale[2])


def level_offsets(accel_body: Vec3, old_offsets_deg: Vec3) -> Vec3:
    """New ``SENS_BOARD_X/Y/Z_OFF`` (degrees) from the mean specific force while the vehicle sits
    level: the tilt it shows is the board's residual tilt, composed in front of the old trim."""
    fx, fy, fz = accel_body
    if math.sqrt(fx * fx + fy * fy + fz * fz) < 0.5 * G:
        raise CalibrationError("no gravity seen")
    roll = math.atan2(-fy, -fz)
    pitch = math.atan2(fx, math.hypot(fy, fz))
    if abs(roll) > math.radians(20.0) or abs(pitch) > math.radians(20.0):
        raise CalibrationError("vehicle not level (more than 20 degrees)")
    old = euler_matrix(*(math.radians(a) for a in old_offsets_deg))
    r, p, y = matrix_euler(matmul(euler_matrix(roll, pitch, 0.0), old))
    return (math.degrees(r), math.degrees(p), math.degrees(y))


def solve_linear(a: list[list[float]], b: list[float]) -> list[float]:
    """``a x = b`` by Gaussian elimination with partial pivoting (small dense systems: the 6x6
    normal equations of the ellipsoid fit; no numpy on the vehicle)."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(m[r][col]))
        if abs(m[piv][col]) < 1e-12:
            raise CalibrationError("singular fit (rotate through more orientations)")
        m[col], m[piv] = m[piv], m[col]
        for r in range(col + 1, n):
            f = m[r][col] / m[col][col]
            if f:
                for c in range(col, n + 1):
                    m[r][c] -= f * m[col][c]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        x[r] = (m[r][n] - sum(m[r][c] * x[c] for c in range(r + 1, n))) / m[r][r]
    return x


def ellipsoid_fit(points_chip: Sequence[Vec3]) -> tuple[Vec3, Vec3]:
    """Hard-iron offsets and soft-iron scales from an axis-aligned ellipsoid
    ``A x^2 + B y^2 + C z^2 + D x + E y + F z = 1`` fitted by least squares (normal equations)."""
    if len(points_chip) < 12:
        raise CalibrationError("not enough magnetometer samples")
    ata = [[0.0] * 6 for _ in range(6)]
    atb = [0.0] * 6
    for x, y, z in points_chip:
        row = (x * x, y * y, z * z, x, y, z)
        for i in range(6):
            ri = row[i]
            atb[i] += ri
            for j in range(i, 6):
                ata[i][j] += ri * row[j]
    for i in range(6):
        for j in range(i):
            ata[i][j] = ata[j][i]
    a, b, c, d, e, f = solve_linear(ata, atb)
    if min(a, b, c) <= 0.0:
        raise CalibrationError("magnetometer fit is not an ellipsoid (rotate through more orientations)")
    centre = (-d / (2 * a), -e / (2 * b), -f / (2 * c))
    k = 1.0 + d * d / (4 * a) + e * e / (4 * b) + f * f / (4 * c)
    radii = [math.sqrt(k / q) for q in (a, b, c)]
    mean_r = sum(radii) / 3.0
    if not all(0.2 < r / mean_r < 5.0 for r in radii):
        raise CalibrationError("magnetometer fit degenerate")
    return centre, (mean_r / radii[0], mean_r / radii[1], mean_r / radii[2])
