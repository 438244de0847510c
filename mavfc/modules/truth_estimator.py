"""Estimator that reads an external truth source (the simulator's ground truth, or a motion-capture
system on hardware) through the HAL.

``EST_TRUTH_ATT = 1`` reproduces the paper's SIL setup, where the simulator supplied orientation
and position. With ``0`` it publishes only the local position and the IMU -> AHRS chain supplies the
attitude (``--feedback sensors``). ``EST_TRUTH_POS = 0`` leaves the local position to the position
estimator (``--feedback estimator``: no truth in the loop). It runs at the inner-loop rate; the
position is decimated to ``EST_POS_RATE_HZ``, the rate at which the position controller then runs.
"""

from __future__ import annotations

from mavfc.frames import euler_from_q
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.imu import IMU_RATE
from mavfc.msgs import VehicleAngularVelocity, VehicleAttitude, VehicleLocalPosition
from mavfc.params import Param

# Shared with the position estimator (both publish vehicle_local_position at this rate).
EST_POS_RATE = Param("EST_POS_RATE_HZ", 100, 10, 1000, "int", "Hz", "Local position publication rate")


class TruthEstimatorModule(Module):
    NAME = "truth_estimator"
    TRIGGER = None
    RATE_PARAM = "IMU_RATE_HZ"
    PUBLISHES = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position")
    PARAMS = (
        IMU_RATE,
        Param("EST_TRUTH_ATT", 1, 0, 1, "int", "", "Publish attitude and rates from the truth source (1) "
              "or leave them to the AHRS (0)"),
        Param("EST_TRUTH_POS", 1, 0, 1, "int", "", "Publish the local position from the truth source (1) "
              "or leave it to the position estimator (0)"),
        EST_POS_RATE,
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._att_pub = self.pub("vehicle_attitude")
        self._rates_pub = self.pub("vehicle_angular_velocity")
        self._lpos_pub = self.pub("vehicle_local_position")
        self._next_pos_us = 0
        self._att = self._pos = False

    def on_params(self) -> None:
        self._att = bool(self.p("EST_TRUTH_ATT"))
        self._pos = bool(self.p("EST_TRUTH_POS"))
        self._pos_period_us = int(1e6 / self.p("EST_POS_RATE_HZ"))

    def rate_hz(self) -> float:
        """0 (not scheduled) with no truth in the loop (``--feedback estimator``): ``run`` would
        publish nothing and read nothing, and calling it cost the scheduler a microsecond a tick.
        The scheduler asks again after every parameter change, so setting ``EST_TRUTH_*`` starts it."""
        return super().rate_hz() if self._att or self._pos else 0.0

    def run(self) -> None:
        if not (self._att or self._pos):  # no truth in the loop: nothing to publish, read nothing
            return
        src = self.hal.truth
        if src is None:
            return
        s = src.read()
        if s is None:
            return
        now = self.clock.now_us()
        t = s.timestamp_sample_us
        if self._pos and now >= self._next_pos_us:
            self._next_pos_us = max(self._next_pos_us + self._pos_period_us, now)
            yaw = euler_from_q(s.q_wxyz)[2]
            self._lpos_pub.publish(VehicleLocalPosition(
                now, t, s.position_ned_m, s.velocity_ned_m_s, s.acceleration_ned_m_s2, yaw, True, True,
                s.ref_lat_deg, s.ref_lon_deg, s.ref_alt_amsl_m))
        if self._att:
            self._att_pub.publish(VehicleAttitude(now, t, s.q_wxyz, True))
            self._rates_pub.publish(VehicleAngularVelocity(now, t, s.rates_frd_rad_s))
