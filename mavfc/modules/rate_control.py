"""Rate controller shell (PX4 mc_rate_control): body-rate PID -> normalised torque for the mixer.

Triggered by ``vehicle_angular_velocity``. The thrust it passes on comes from the altitude
controller when altitude hold is active, else from the rate setpoint (pilot / attitude loop).
Saturation flags from the mixer stop the integrators winding up on the saturated axis.
"""

from __future__ import annotations

import math

from mavfc.lib.rate_control import RATE_CONTROLLERS
from mavfc.lib.strategy import own_params, strategy_params
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import ActuatorControls, RateCtrlStatus, new_record

_DT_MIN, _DT_MAX = 0.000125, 0.02  # clamp as PX4 does: a late sample must not kick the D term
_NAN = math.nan
_ZERO3 = (0.0, 0.0, 0.0)
_NO_SAT = (0, 0, 0)


class RateControlModule(Module):
    NAME = "rate_control"
    TRIGGER = "vehicle_angular_velocity"
    SUBSCRIBES = ("vehicle_rates_setpoint", "vehicle_thrust_setpoint", "vehicle_control_mode",
                  "control_allocator_status", "vehicle_land_detected")
    PUBLISHES = ("actuator_controls", "rate_ctrl_status")
    PARAMS = strategy_params(RATE_CONTROLLERS)  # the law's own gains and limits

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._rates_sub = self.sub("vehicle_angular_velocity")
        self._sp_sub = self.sub("vehicle_rates_setpoint")
        self._thr_sub = self.sub("vehicle_thrust_setpoint")
        self._mode_sub = self.sub("vehicle_control_mode")
        self._sat_sub = self.sub("control_allocator_status")
        self._land_sub = self.sub("vehicle_land_detected")
        # last-value reads on the gyro-rate path: attributes, not calls (Subscription.live)
        self._sp_t, self._thr_t = self._sp_sub.live, self._thr_sub.live
        self._mode_t, self._sat_t, self._land_t = self._mode_sub.live, self._sat_sub.live, self._land_sub.live
        self._rates_t, self._rates_seen = self._rates_sub.live, 0  # the trigger, and the generation last handled
        self._ctl_pub = self.pub("actuator_controls")
        self._status_pub = self.pub("rate_ctrl_status")
        self._ctrl = RATE_CONTROLLERS[0]()  # the one law (no selector until there is a second)
        self._law = self._ctrl.update
        self._last_us = -1
        self._n = 0

    def on_params(self) -> None:
        self._ctrl.configure(own_params(self.p, type(self._ctrl)))
        self._law = self._ctrl.update  # bound once: the gyro-rate path makes one call into the law

    def run(self) -> None:
        top = self._rates_t  # Subscription.update() inlined: new since the last run?
        g = top.generation
        if g == self._rates_seen:
            return
        self._rates_seen = g
        rates_msg = top.last
        mode = self._mode_t.last
        now = rates_msg.timestamp_us  # same synchronous pass: no second clock read
        t = rates_msg.timestamp_sample_us
        if mode is None or not mode.armed or not mode.rates_enabled:
            self._ctrl.reset_integral()
            self._last_us = t
            self._ctl_pub.publish(ActuatorControls(now, t, _ZERO3, 0.0))
            return
        last = self._last_us
        dt = (t - last) * 1e-6 if last >= 0 else 0.004
        self._last_us = t
        dt = _DT_MIN if dt < _DT_MIN else (_DT_MAX if dt > _DT_MAX else dt)
        sp = self._sp_t.last
        if sp is None:
            rates_sp = _ZERO3
            thrust = _NAN
        else:
            rates_sp = sp.rates_frd_rad_s
            thrust = sp.thrust_norm
        if mode.altitude_enabled:
            thr = self._thr_t.last
            if thr is not None:
                thrust = thr.thrust_norm
        if thrust != thrust:  # NaN: nothing commands thrust -> idle
            thrust = 0.0
        sat = self._sat_t.last
        land = self._land_t.last
        torque = self._law(rates_msg.rates_frd_rad_s, rates_sp, dt,
                           sat.saturation_frd if sat is not None else _NO_SAT,
                           land.landed if land is not None else False)
        self._ctl_pub.publish(new_record(ActuatorControls, (now, t, torque, thrust)))
        n = self._n + 1
        self._n = n
        if n % 25 == 0:  # integrator status for logging, decimated: not needed every tick
            self._status_pub.publish(RateCtrlStatus(now, t, self._ctrl.integrator))
