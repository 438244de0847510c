"""Attitude controller shell (PX4 mc_att_control): attitude setpoint -> body-rate setpoint.

Triggered by ``vehicle_attitude``. The control law is a strategy chosen by ``MC_ATT_CTRL``
(0 = the paper's Euler-angle P, 1 = tilt-prioritised quaternion P). Heading is held only when the
setpoint gives a yaw *and* the estimate says yaw is valid; otherwise yaw rate is controlled, as in
the paper (no magnetometer, yaw not observable).
"""

from __future__ import annotations

import math

from mavfc.lib.attitude_control import ATTITUDE_CONTROLLERS
from mavfc.lib.strategy import own_params, selector_param, strategy_params
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import VehicleRatesSetpoint, new_record
from mavfc.params import Param

_NAN = math.nan
_ZERO3 = (0.0, 0.0, 0.0)


class AttControlModule(Module):
    NAME = "att_control"
    TRIGGER = "vehicle_attitude"
    SUBSCRIBES = ("vehicle_attitude_setpoint", "vehicle_control_mode")
    PUBLISHES = ("vehicle_rates_setpoint",)
    # The selector and the limits both laws share; each law's gains are declared by the law.
    PARAMS = (
        selector_param("MC_ATT_CTRL", ATTITUDE_CONTROLLERS, 1, "Attitude control law"),
        Param("MC_RP_RATE_MAX", 220.0, 1.0, 1800.0, unit="deg/s", description="Max roll/pitch rate setpoint"),
        Param("MC_YAWRATE_MAX", 200.0, 1.0, 1800.0, unit="deg/s", description="Max yaw rate setpoint"),
        Param("MC_YAW_ACC_MAX", 45.0, 0.0, 3600.0, unit="deg/s^2", description="Yaw deceleration the heading "
              "loop plans with: the yaw rate is cut to sqrt(2 a |error|) so a large step stops on the heading "
              "(0 = off; mavfc's, PX4 has none)"),
    ) + strategy_params(ATTITUDE_CONTROLLERS)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._att_sub = self.sub("vehicle_attitude")
        self._sp_sub = self.sub("vehicle_attitude_setpoint")
        self._mode_sub = self.sub("vehicle_control_mode")
        self._sp_t, self._mode_t = self._sp_sub.live, self._mode_sub.live  # gyro-rate path: attribute reads
        self._att_t, self._att_seen = self._att_sub.live, 0  # the trigger, and the generation last handled
        self._rates_pub = self.pub("vehicle_rates_setpoint")
        self._strategy = -1
        self._ctrl = None
        self._law = None

    def on_params(self) -> None:
        s = int(self.p("MC_ATT_CTRL"))
        if s != self._strategy:
            self._ctrl = ATTITUDE_CONTROLLERS[s]()
            self._strategy = s
        c = self._ctrl
        c.configure(own_params(self.p, type(c)))
        c.set_rate_limits(math.radians(self.p("MC_RP_RATE_MAX")), math.radians(self.p("MC_YAWRATE_MAX")))
        c.set_yaw_brake(math.radians(self.p("MC_YAW_ACC_MAX")))
        self._law = c.update  # bound once: the gyro-rate path makes one call into the law

    def run(self) -> None:
        top = self._att_t  # Subscription.update() inlined: new since the last run?
        g = top.generation
        if g == self._att_seen:
            return
        self._att_seen = g
        att = top.last
        mode = self._mode_t.last
        if mode is None or not mode.attitude_enabled:
            return
        sp = self._sp_t.last
        if sp is None:
            rates = _ZERO3
            thrust = _NAN
        else:
            yaw_rate = sp.yaw_rate_rad_s
            rates = self._law(att.q_wxyz, sp.roll_rad, sp.pitch_rad, sp.yaw_rad if att.yaw_valid else _NAN,
                              yaw_rate if yaw_rate == yaw_rate else 0.0)
            thrust = sp.thrust_norm
        self._rates_pub.publish(new_record(VehicleRatesSetpoint,
                                           (att.timestamp_us, att.timestamp_sample_us, rates, thrust)))
