"""PX4's IMU vibration metrics (VehicleIMU's ``accel_vibration_metric``, ``gyro_vibration_metric``,
``gyro_coning_vibration``) and accelerometer clipping counts: pure maths, fed one sample at a time.

Each metric is a first-order low-pass (0.99 old + 0.01 new, per sample) of how much consecutive
samples differ: the norm of the difference for the accelerometer and the gyro, and the norm of the
cross product of consecutive angular velocities for coning (rotation about an axis that itself
rotates, which a vibrating mount produces and an integrator mis-handles). Flight manoeuvres change
slowly from one sample to the next, so they barely register; vibration above the control bandwidth
does. The values are PX4's units (m/s^2, rad/s, rad^2/s^2), which QGroundControl's vibration
gauge shows as they come (it draws PX4's values on the same bars as ArduPilot's).

A gap in the samples (a lost batch) restarts the differences instead of treating two samples far
apart in time as consecutive.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]

ALPHA = 0.01  # PX4's per-sample weight of the new value


class VibrationMetrics:
    """Feed :meth:`update` every IMU sample, in order."""

    def __init__(self, accel_full_scale_m_s2: float) -> None:
        self.clip_limit = accel_full_scale_m_s2
        self.accel = 0.0
        self.gyro = 0.0
        self.coning = 0.0
        self.clipping = [0, 0, 0]
        self.samples = 0
        # the last sample, as plain floats (a compiled kernel keeps them unboxed); _have_prev False
        # when there is none to difference against
        self._have_prev = False
        self._gx = self._gy = self._gz = 0.0
        self._ax = self._ay = self._az = 0.0

    def restart(self) -> None:
        """The next sample does not follow the last one (samples were lost in between)."""
        self._have_prev = False

    def update(self, gyro: Vec3, accel: Vec3) -> None:
        self.samples += 1
        ax, ay, az = accel
        gx, gy, gz = gyro
        lim = self.clip_limit
        if abs(ax) >= lim or abs(ay) >= lim or abs(az) >= lim:
            self._count_clipping(ax, ay, az)
        px, py, pz = self._gx, self._gy, self._gz
        qx, qy, qz = self._ax, self._ay, self._az
        self._gx, self._gy, self._gz = gx, gy, gz
        self._ax, self._ay, self._az = ax, ay, az
        if not self._have_prev:
            self._have_prev = True
            return
        dx, dy, dz = ax - qx, ay - qy, az - qz
        ex, ey, ez = gx - px, gy - py, gz - pz
        cx = gy * pz - gz * py
        cy = gz * px - gx * pz
        cz = gx * py - gy * px
        keep = 1.0 - ALPHA
        self.accel = keep * self.accel + ALPHA * math.sqrt(dx * dx + dy * dy + dz * dz)
        self.gyro = keep * self.gyro + ALPHA * math.sqrt(ex * ex + ey * ey + ez * ez)
        self.coning = keep * self.coning + ALPHA * math.sqrt(cx * cx + cy * cy + cz * cz)

    def _count_clipping(self, ax: float, ay: float, az: float) -> None:
        lim = self.clip_limit
        c = self.clipping
        if abs(ax) >= lim:
            c[0] += 1
        if abs(ay) >= lim:
            c[1] += 1
        if abs(az) >= lim:
            c[2] += 1
