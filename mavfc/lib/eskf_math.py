"""The error-state Kalman filter's matrix and attitude helpers (plain floats): the packed symmetric
covariance, its sparse propagation ``F P F^T + Q``, and the small quaternion/Euler functions the
filter needs. Split from :mod:`mavfc.lib.eskf` to keep each file readable; the equations are
documented there.

**Packed covariance.** P is symmetric, so only its upper triangle is stored: one flat list of 136
floats, row by row (``(0,0) (0,1) .. (0,15) (1,1) .. (15,15)``). Why: the scalar measurement update
``P -= u u^T`` is then one C-level pass, ``map(sub, P, starmap(mul, combinations_with_replacement(u,
2)))`` (the pairs come out in exactly that order), over 136 entries instead of 16 Python list
comprehensions over 256, about 2.7 times cheaper; and P is exactly symmetric by construction. A
full row (what ``P H^T`` needs) is one ``itemgetter`` call (:data:`ROW`)."""

from __future__ import annotations

import math
from itertools import zip_longest
from operator import itemgetter

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

N_STATES = 16  # dp(3) dv(3) dtheta(3) dbg(3) dba(3) dc(1)
_N = N_STATES


def _packed_index(i: int, j: int) -> int:
    """Index of entry (i, j) of the symmetric matrix in the packed upper triangle."""
    if i > j:
        i, j = j, i
    return i * _N - i * (i - 1) // 2 + (j - i)


N_PACKED = _N * (_N + 1) // 2
#: ``DIAG[i]``: packed index of (i, i).
DIAG = tuple(_packed_index(i, i) for i in range(_N))
#: ``ROW[i](Pk)``: row i of the full matrix (a 16-tuple) from the packed list.
ROW = tuple(itemgetter(*[_packed_index(i, j) for j in range(_N)]) for i in range(_N))
#: ``ROW_INDEX[i]``: the packed indices of row (= column) i.
ROW_INDEX = tuple(tuple(_packed_index(i, j) for j in range(_N)) for i in range(_N))
get_diag = itemgetter(*DIAG)
_TAIL9 = DIAG[9]  # the packed rows 9-15 start here (the 9-15 block, untouched by F)


def pack(P: list[list[float]]) -> list[float]:
    """Packed upper triangle of a full (symmetric) matrix."""
    return [P[i][j] for i in range(_N) for j in range(i, _N)]


def unpack(Pk: list[float]) -> list[list[float]]:
    """The full matrix (new lists) from the packed upper triangle."""
    return [list(ROW[i](Pk)) for i in range(_N)]


def _diag_packed(d: list[float]) -> list[float]:
    Pk = [0.0] * N_PACKED
    for i, v in enumerate(d):
        Pk[DIAG[i]] = v
    return Pk


def _rot(q: Quat) -> tuple[float, ...]:
    w, x, y, z = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


def _rows09(lead: list, M: list, T: float, s: Vec3, R: tuple[float, ...]) -> list[list[float]]:
    """Rows 0-8 of ``F M`` for the F of the :mod:`mavfc.lib.eskf` docstring (rows 9-15 of F are
    the identity, so those rows of ``F M`` are ``M``'s). ``lead[i]`` is row i of M itself, or a
    leading part of it: output row i is then that long (``zip`` stops at the shortest), which
    computes a triangle only."""
    m3, m4, m5, m6, m7, m8 = M[3], M[4], M[5], M[6], M[7], M[8]
    g0, g1, g2, a0, a1, a2 = M[9], M[10], M[11], M[12], M[13], M[14]
    s0, s1, s2 = T * s[0], T * s[1], T * s[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (T * r for r in R)
    return [
        [x + T * y for x, y in zip(lead[0], m3)],
        [x + T * y for x, y in zip(lead[1], m4)],
        [x + T * y for x, y in zip(lead[2], m5)],
        [v + s2 * t1 - s1 * t2 - r00 * b0 - r01 * b1 - r02 * b2
         for v, t1, t2, b0, b1, b2 in zip(lead[3], m7, m8, a0, a1, a2)],
        [v - s2 * t0 + s0 * t2 - r10 * b0 - r11 * b1 - r12 * b2
         for v, t0, t2, b0, b1, b2 in zip(lead[4], m6, m8, a0, a1, a2)],
        [v + s1 * t0 - s0 * t1 - r20 * b0 - r21 * b1 - r22 * b2
         for v, t0, t1, b0, b1, b2 in zip(lead[5], m6, m7, a0, a1, a2)],
        [t - r00 * c0 - r01 * c1 - r02 * c2 for t, c0, c1, c2 in zip(lead[6], g0, g1, g2)],
        [t - r10 * c0 - r11 * c1 - r12 * c2 for t, c0, c1, c2 in zip(lead[7], g0, g1, g2)],
        [t - r20 * c0 - r21 * c1 - r22 * c2 for t, c0, c1, c2 in zip(lead[8], g0, g1, g2)],
    ]


def propagate_covariance(Pk: list[float], T: float, s: Vec3, R: tuple[float, ...],
                         qdiag: list[float]) -> list[float]:
    """``F P F^T + diag(qdiag)`` on the packed P (a new packed list, exactly symmetric).

    Only what differs from P is computed. ``M = F P`` needs rows 0-8 only (F is the identity
    below). Then ``F P F^T = F M^T`` (P symmetric): its 9-15 block is P's, its 0-8 x 9-15 block
    is M's, and its 0-8 x 0-8 block is the row operation once more, on the 9-long columns of M,
    of which only one triangle is computed. So 144 + 45 entries are computed where the full form
    computes 2 x 144 and transposes 16 x 16 twice."""
    rows = [ROW[i](Pk) for i in range(15)]
    M = _rows09(rows, rows, T, s, R)
    C = list(zip(*M))  # C[k] = column k of M (rows 0-8)
    # lower triangle of the 0-8 block: row i of it is columns 0..i
    L = _rows09([C[i][:i + 1] for i in range(9)], C, T, s, R)
    U = list(zip_longest(*L))  # U[i][i:] = L[i][i], L[i+1][i], ..: the upper row i, columns i..8
    out: list[float] = []
    for i in range(9):
        out += U[i][i:]
        out += M[i][9:]
    out += Pk[_TAIL9:]
    for k, q in zip(DIAG, qdiag):
        out[k] += q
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
