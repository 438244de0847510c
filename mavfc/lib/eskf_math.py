"""The error-state Kalman filter's matrix and attitude helpers (plain floats): the sparse
covariance propagation ``F P F^T + Q`` and the small quaternion/Euler functions the filter needs.
Split from :mod:`mavfc.lib.eskf` to keep each file readable; the equations are documented there."""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

N_STATES = 16  # dp(3) dv(3) dtheta(3) dbg(3) dba(3) dc(1)
_N = N_STATES


def _eye_diag(d: list[float]) -> list[list[float]]:
    P = [[0.0] * _N for _ in range(_N)]
    for i, v in enumerate(d):
        P[i][i] = v
    return P


def _rot(q: Quat) -> tuple[float, ...]:
    w, x, y, z = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def _rowop(M: list[list[float]], T: float, s: Vec3, R: tuple[float, ...]) -> list[list[float]]:
    """``F M`` for the F of the module docstring (rows 9-15 of F are the identity)."""
    m3, m4, m5, m6, m7, m8 = M[3], M[4], M[5], M[6], M[7], M[8]
    g0, g1, g2, a0, a1, a2 = M[9], M[10], M[11], M[12], M[13], M[14]
    s0, s1, s2 = T * s[0], T * s[1], T * s[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (T * r for r in R)
    return [
        [x + T * y for x, y in zip(M[0], m3)],
        [x + T * y for x, y in zip(M[1], m4)],
        [x + T * y for x, y in zip(M[2], m5)],
        [v + s2 * t1 - s1 * t2 - r00 * b0 - r01 * b1 - r02 * b2
         for v, t1, t2, b0, b1, b2 in zip(m3, m7, m8, a0, a1, a2)],
        [v - s2 * t0 + s0 * t2 - r10 * b0 - r11 * b1 - r12 * b2
         for v, t0, t2, b0, b1, b2 in zip(m4, m6, m8, a0, a1, a2)],
        [v + s1 * t0 - s0 * t1 - r20 * b0 - r21 * b1 - r22 * b2
         for v, t0, t1, b0, b1, b2 in zip(m5, m6, m7, a0, a1, a2)],
        [t - r00 * c0 - r01 * c1 - r02 * c2 for t, c0, c1, c2 in zip(m6, g0, g1, g2)],
        [t - r10 * c0 - r11 * c1 - r12 * c2 for t, c0, c1, c2 in zip(m7, g0, g1, g2)],
        [t - r20 * c0 - r21 * c1 - r22 * c2 for t, c0, c1, c2 in zip(m8, g0, g1, g2)],
        *M[9:],
    ]


def propagate_covariance(P: list[list[float]], T: float, s: Vec3, R: tuple[float, ...],
                         qdiag: list[float]) -> list[list[float]]:
    """``F P F^T + diag(qdiag)`` (P symmetric): ``F (F P)^T`` with the sparse row operation."""
    N = _rowop(P, T, s, R)
    out = _rowop([list(r) for r in zip(*N)], T, s, R)
    for i in range(_N):
        out[i][i] += qdiag[i]
    return out


# ---------------------------------------------- attitude helpers (self-contained hot-path variants)


def _q_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def _euler(q: Quat) -> Vec3:
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _mag_heading(q_tilt: Quat, mag: Vec3) -> float | None:
    """Magnetic heading of a body whose roll/pitch are ``q_tilt``: ``atan2(-h_y, h_x)`` with the
    field levelled into the heading frame."""
    R = _rot(q_tilt)
    mx, my, mz = mag
    hx = R[0] * mx + R[1] * my + R[2] * mz
    hy = R[3] * mx + R[4] * my + R[5] * mz
    if hx == 0.0 and hy == 0.0:
        return None
    return math.atan2(-hy, hx)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
