"""The error-state Kalman filter's matrix and attitude helpers (plain floats): the packed symmetric
covariance, its sparse propagation ``F P F^T + Q``, and the small quaternion/Euler functions the
filter needs. Split from :mod:`mavfc.lib.eskf` to keep each file readable; the equations are
documented there.

**Packed covariance.** P is symmetric, so only its upper triangle is stored: one flat list of 136
floats, row by row (``(0,0) (0,1) .. (0,15) (1,1) .. (15,15)``). Why: the scalar measurement update
``P -= u u^T`` then touches 136 entries instead of 256, written out as one expression list
(:func:`mavfc.lib.eskf_prop.downdate`, about 4 times cheaper than the 16 list comprehensions over
full rows), and P is exactly symmetric by construction. A full row (what ``P H^T`` needs) is one
``itemgetter`` call (:data:`ROW`).

**Propagation.** ``propagate_covariance`` (re-exported from the generated :mod:`mavfc.lib.eskf_prop`,
see :mod:`mavfc.lib.eskf_codegen` for the maths) works on the packed form and returns a new one."""

from __future__ import annotations

import math
from operator import itemgetter

from mavfc.lib.eskf_prop import propagate_covariance  # noqa: F401  (re-exported)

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
