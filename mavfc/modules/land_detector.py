"""Land detector (PX4 land_detector, simplified for a multicopter without a range finder).

Landed when disarmed, or when armed with low commanded thrust and no vertical or horizontal
motion for ``LNDMC_TRIG_TIME``; airborne as soon as thrust rises toward hover or the vehicle
climbs. The commander uses it for auto-disarm and to refuse disarming in the air. Hover thrust
comes from its owner on ``hover_thrust_estimate``; without one, only motion decides (no thrust
test can pass against an unknown hover thrust).
"""

from __future__ import annotations

import math

from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import VehicleLandDetected
from mavfc.params import Param


class LandDetectorModule(Module):
    NAME = "land_detector"
    TRIGGER = None
    RATE_HZ = 50.0
    SUBSCRIBES = ("vehicle_local_position", "vehicle_status", "actuator_controls", "hover_thrust_estimate")
    PUBLISHES = ("vehicle_land_detected",)
    PARAMS = (
        Param("LNDMC_TRIG_TIME", 1.0, 0.1, 10.0, unit="s", description="Time the landed conditions must hold"),
        Param("LNDMC_Z_VEL_MAX", 0.25, 0.05, 2.0, unit="m/s", description="Max vertical speed when landed"),
        Param("LNDMC_XY_VEL_MAX", 0.5, 0.05, 5.0, unit="m/s", description="Max horizontal speed when landed"),
        Param("LNDMC_THR_FRAC", 0.55, 0.1, 0.95, unit="", description="Landed below this fraction of hover thrust"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._lpos_sub = self.sub("vehicle_local_position")
        self._status_sub = self.sub("vehicle_status")
        self._ctl_sub = self.sub("actuator_controls")
        self._hover_sub = self.sub("hover_thrust_estimate")
        self._pub = self.pub("vehicle_land_detected")
        # last values read as attributes (Subscription.live, read-only): four method calls fewer a run
        self._lpos_t, self._status_t = self._lpos_sub.live, self._status_sub.live
        self._ctl_t, self._hover_t = self._ctl_sub.live, self._hover_sub.live
        self.landed = True
        self._cond_since_us = -1

    def on_params(self) -> None:
        self.cfg = self.copy_params()

    def run(self) -> None:
        now = self.clock.now_us()
        status = self._status_t.last
        lpos = self._lpos_t.last
        ctl = self._ctl_t.last
        est = self._hover_t.last
        hover = est.hover_thrust_norm if est is not None and est.valid else math.nan
        cfg = self.cfg
        if status is None or not status.armed or lpos is None or ctl is None:
            self.landed = True if (status is None or not status.armed) else self.landed
            self._cond_since_us = -1
        else:
            vx, vy, vz = lpos.velocity_ned_m_s
            thrust = ctl.thrust_norm
            if self.landed:
                if thrust > 0.85 * hover or vz < -0.3:
                    self.landed = False
                    self._cond_since_us = -1
            else:
                still = abs(vz) < cfg["LNDMC_Z_VEL_MAX"] and vx * vx + vy * vy < cfg["LNDMC_XY_VEL_MAX"] ** 2
                if still and thrust < cfg["LNDMC_THR_FRAC"] * hover:
                    if self._cond_since_us < 0:
                        self._cond_since_us = now
                    elif now - self._cond_since_us >= cfg["LNDMC_TRIG_TIME"] * 1e6:
                        self.landed = True
                else:
                    self._cond_since_us = -1
        self._pub.publish(VehicleLandDetected(now, now, self.landed, self.landed))
