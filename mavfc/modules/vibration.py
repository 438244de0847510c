"""Vibration: PX4's IMU vibration metrics and accelerometer clipping (vehicle_imu_status).

TRIGGER: none (25 Hz). SUBSCRIBES: sensor_imu (queued). PUBLISHES: vehicle_imu_status. PARAMS: IMU_RATE_HZ (the imu
module's, declared alike: the nominal sample period tells a lost batch).

The metrics (:mod:`mavfc.lib.vibration`) need every sample, since they measure the change between
consecutive ones. Why not computed on ``sensor_imu`` in the inner loop, as PX4's vehicle_imu does:
in Python that would add about a microsecond to every tick of a loop that costs 9; a queued topic
costs the loop one append, and this module works through the batch 25 times a second. The topic's
queue holds 64 samples (50 ms at 1 kHz); if a late run finds samples lost, the differences restart
at the gap.

VIBRATION (the MAVLink module) reports these as PX4 does: x = gyro coning, y = gyro vibration,
z = accelerometer vibration, and the clipping counts of the first IMU.
"""

from __future__ import annotations

from mavfc.lib.sensor_checks import ACCEL
from mavfc.lib.vibration import VibrationMetrics
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.imu import IMU_RATE
from mavfc.msgs import VehicleImuStatus

# A sample more than this many nominal periods after the last one follows a loss: restart there.
_GAP_PERIODS = 2.5


class VibrationModule(Module):
    NAME = "vibration"
    TRIGGER = None
    RATE_HZ = 25.0
    SUBSCRIBES = ("sensor_imu",)
    PUBLISHES = ("vehicle_imu_status",)
    PARAMS = (IMU_RATE,)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._imu_sub = self.sub("sensor_imu")
        self._pub = self.pub("vehicle_imu_status")
        # the chip's full scale (16 g), where sensor_checks places it: a reading there is clipped
        self.metrics = VibrationMetrics(ACCEL.max_abs)
        self._last_us = -1
        self._gap_us = 0.0

    def on_params(self) -> None:
        self._gap_us = _GAP_PERIODS * 1e6 / float(self.p("IMU_RATE_HZ"))

    def run(self) -> None:
        batch = self._imu_sub.drain()
        if not batch:
            return
        m = self.metrics
        last = self._last_us
        gap = self._gap_us
        for s in batch:
            t = s.timestamp_sample_us
            if last >= 0 and t - last > gap:
                m.restart()
            last = t
            m.update(s.gyro_frd_rad_s, s.accel_frd_m_s2)
        self._last_us = last
        now = self.clock.now_us()
        c = m.clipping
        self._pub.publish(VehicleImuStatus(now, last, m.accel, m.gyro, m.coning, (c[0], c[1], c[2]), m.samples))
