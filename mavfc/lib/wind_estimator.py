"""Horizontal wind from the drag of the rotors: a two-state Kalman filter (PX4 EKF2's drag fusion).

Why it works on a multicopter: the rotors' thrust is along body z only, so the accelerometer's body
x and y read nothing but aerodynamic drag. Rotor (momentum) drag and a light hull are, to first
order, linear in the air-relative velocity (rotors_simulator's model, and PX4's ``EKF2_MCOEF``):

    f_xy = -c * (R^T (v - w))_xy                        (body frame, m/s^2)

with ``c`` the momentum drag coefficient (1/s), ``R`` body -> NED, ``v`` the ground velocity and
``w`` the wind, both NED. With ``w = (w_n, w_e, 0)`` (no vertical wind, as EKF2) this is linear in
the two unknowns:

    z = f_xy + c * (R^T v)_xy = c * C * (w_n, w_e),     C = the top-left 2x2 block of R^T

so a linear Kalman filter is exact: a random walk for the wind (``EKF2_WIND_NSD``), one measurement
per averaging window (the module passes the window's means of ``f``, ``R^T v`` and ``C``), and an
innovation gate per axis that refuses a measurement outright (a knock, the ground) rather than let it
pull the estimate. Plain floats: two states, 2x2 matrices written out.

Left out, knowingly: PX4's bluff-body (quadratic) term ``EKF2_BCOEF_X/Y``; the dependence of rotor
drag on rotor speed (``c`` is the hover value, as PX4's); vertical wind.
"""

from __future__ import annotations

import math

from mavfc.frames import Quat, Vec3, q_rotate_inv

Mat2 = tuple[float, float, float, float]  # row-major 2x2


class DragWindEstimator:
    """Wind north/east (m/s, the air's velocity) and its covariance. ``fuse`` returns whether the
    measurement was used; nothing changes when it is refused."""

    def __init__(self, mcoef_1_s: float, wind_nsd: float, drag_noise_m2_s4: float, gate_sigma: float = 5.0,
                 init_sigma_m_s: float = 5.0) -> None:
        self.configure(mcoef_1_s, wind_nsd, drag_noise_m2_s4, gate_sigma)
        self._init_var = init_sigma_m_s * init_sigma_m_s
        self.reset()

    def configure(self, mcoef_1_s: float, wind_nsd: float, drag_noise_m2_s4: float, gate_sigma: float = 5.0) -> None:
        for name, v in (("mcoef", mcoef_1_s), ("wind_nsd", wind_nsd), ("drag_noise", drag_noise_m2_s4),
                        ("gate", gate_sigma)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        self.c = mcoef_1_s
        self.q = wind_nsd * wind_nsd  # (m/s)^2 per second of random walk
        self.r = drag_noise_m2_s4
        self.gate2 = gate_sigma * gate_sigma

    def reset(self) -> None:
        self.wind_ne: tuple[float, float] = (0.0, 0.0)
        self._p: list[float] = [self._init_var, 0.0, 0.0, self._init_var]  # P, row-major
        self.fused = 0
        self.rejected = 0

    @property
    def variance_ne(self) -> tuple[float, float]:
        return self._p[0], self._p[3]

    def snapshot(self) -> tuple[tuple[float, float], tuple[float, float, float, float]]:
        """The estimate and its covariance, to go back to (:meth:`restore`)."""
        p = self._p
        return self.wind_ne, (p[0], p[1], p[2], p[3])

    def restore(self, snap: tuple[tuple[float, float], tuple[float, float, float, float]]) -> None:
        """Back to a :meth:`snapshot` (the counts since boot are kept)."""
        self.wind_ne, p = snap
        self._p = list(p)

    def predict(self, dt_s: float) -> None:
        """The wind random walk over ``dt_s`` (also while nothing is fused: the estimate ages)."""
        if dt_s > 0.0 and math.isfinite(dt_s):
            g = self.q * dt_s
            p = self._p
            p[0] += g
            p[3] += g

    def predicted_drag(self, vel_body_xy: tuple[float, float], c_ne: Mat2) -> tuple[float, float]:
        """The body x/y specific force this wind and velocity would give (m/s^2)."""
        wn, we = self.wind_ne
        c00, c01, c10, c11 = c_ne
        c = self.c
        return (-c * (vel_body_xy[0] - (c00 * wn + c01 * we)), -c * (vel_body_xy[1] - (c10 * wn + c11 * we)))

    def fuse(self, drag_xy: tuple[float, float], vel_body_xy: tuple[float, float], c_ne: Mat2) -> bool:
        """One drag measurement: ``drag_xy`` the body x/y specific force (m/s^2), ``vel_body_xy``
        the body x/y of ``R^T v`` (m/s), ``c_ne`` the top-left 2x2 of ``R^T`` (all means over the
        window). Refused (False, state unchanged) when not finite or outside the gate."""
        vals = (*drag_xy, *vel_body_xy, *c_ne)
        if not all(math.isfinite(v) for v in vals):
            self.rejected += 1
            return False
        px, py = self.predicted_drag(vel_body_xy, c_ne)
        y0, y1 = drag_xy[0] - px, drag_xy[1] - py
        c = self.c
        h00, h01, h10, h11 = (c * v for v in c_ne)  # H = c C
        p00, p01, p10, p11 = self._p
        # HP and S = H P H^T + R
        a00, a01 = h00 * p00 + h01 * p10, h00 * p01 + h01 * p11
        a10, a11 = h10 * p00 + h11 * p10, h10 * p01 + h11 * p11
        s00 = a00 * h00 + a01 * h01 + self.r
        s01 = a00 * h10 + a01 * h11
        s10 = a10 * h00 + a11 * h01
        s11 = a10 * h10 + a11 * h11 + self.r
        if y0 * y0 > self.gate2 * s00 or y1 * y1 > self.gate2 * s11:
            self.rejected += 1
            return False
        det = s00 * s11 - s01 * s10
        if not det > 0.0:
            self.rejected += 1
            return False
        i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
        # K = P H^T S^-1 = (HP)^T S^-1 (P symmetric)
        k00 = a00 * i00 + a10 * i10
        k01 = a00 * i01 + a10 * i11
        k10 = a01 * i00 + a11 * i10
        k11 = a01 * i01 + a11 * i11
        wn, we = self.wind_ne
        self.wind_ne = (wn + k00 * y0 + k01 * y1, we + k10 * y0 + k11 * y1)
        # Joseph form P = (I - KH) P (I - KH)^T + K R K^T: stays symmetric and positive
        m00, m01 = 1.0 - (k00 * h00 + k01 * h10), -(k00 * h01 + k01 * h11)
        m10, m11 = -(k10 * h00 + k11 * h10), 1.0 - (k10 * h01 + k11 * h11)
        b00, b01 = m00 * p00 + m01 * p10, m00 * p01 + m01 * p11
        b10, b11 = m10 * p00 + m11 * p10, m10 * p01 + m11 * p11
        r = self.r
        n00 = b00 * m00 + b01 * m01 + r * (k00 * k00 + k01 * k01)
        n01 = b00 * m10 + b01 * m11 + r * (k00 * k10 + k01 * k11)
        n11 = b10 * m10 + b11 * m11 + r * (k10 * k10 + k11 * k11)
        self._p = [n00, n01, n01, n11]
        self.fused += 1
        return True


def body_terms(q_wxyz: Quat, accel_ned: Vec3, vel_ned: Vec3, g: float) -> tuple[float, float, float, float, Mat2]:
    """From the estimator's attitude, kinematic acceleration and velocity: the body x/y specific force
    (``R^T (a - g)``), the body x/y velocity (``R^T v``) and ``C``, the top-left 2x2 of ``R^T`` (the
    body x/y of a unit north and a unit east vector)."""
    fx, fy, _ = q_rotate_inv(q_wxyz, (accel_ned[0], accel_ned[1], accel_ned[2] - g))
    vx, vy, _ = q_rotate_inv(q_wxyz, vel_ned)
    nx, ny, _ = q_rotate_inv(q_wxyz, (1.0, 0.0, 0.0))
    ex, ey, _ = q_rotate_inv(q_wxyz, (0.0, 1.0, 0.0))
    return fx, fy, vx, vy, (nx, ex, ny, ey)
