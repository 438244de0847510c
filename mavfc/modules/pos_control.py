"""Position and altitude controller shell: ``trajectory_setpoint`` -> tilt (attitude setpoint) and
collective thrust (thrust setpoint).

As in the paper, the horizontal channel (x, y -> desired roll/pitch) and the vertical channel
(z -> thrust) are separate loops, each a strategy chosen by a parameter (``MPC_POS_CTRL``,
``MPC_ALT_CTRL``). There is exactly one vertical loop, the altitude strategy; it runs whenever
altitude control is enabled (ALTCTL, POSCTL, AUTO, offboard position/velocity, altitude hold in
ACRO). With position control its vertical thrust component goes into the horizontal strategy,
which builds the thrust vector: the tilt limit and the vertical priority (``MPC_THR_XY_MARG``-style
margin) are computed from that thrust, PX4 ``PositionControl``.

The collective is in every mode the vertical component that survived those limits divided by the
*measured* tilt cosine (:func:`~mavfc.lib.altitude_control.tilt_compensate`), not PX4's length of
the setpoint thrust vector: the attitude lags its setpoint, and compensating the tilt the vehicle
has keeps the height through the lag. Both were flown on seeds 0-3 (issue 9); the measured-tilt
one was the closer to the former behaviour (position hold 3.80 mm against 4.22 mm with truth).
The clamp flag of that division, the thrust shaping's flag and the mixer's all stop the altitude
integrator (anti-windup): braking a climb at ``MPC_THR_MIN`` must not wind it down.
Triggered by ``vehicle_local_position``.
"""

from __future__ import annotations

import math

from mavfc.frames import Vec3, euler_from_q
from mavfc.lib.altitude_control import ALTITUDE_CONTROLLERS, tilt_compensate
from mavfc.lib.position_control import POSITION_CONTROLLERS
from mavfc.lib.strategy import own_params, selector_param, strategy_params
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import (
    HoverThrustEstimate,
    VehicleAttitudeSetpoint,
    VehicleLandDetected,
    VehicleThrustSetpoint,
)
from mavfc.params import Param

_DT_MIN, _DT_MAX = 0.001, 0.1
_cos, _isfinite = math.cos, math.isfinite  # bound once: read at 100 Hz


class PosControlModule(Module):
    NAME = "pos_control"
    TRIGGER = "vehicle_local_position"
    SUBSCRIBES = ("trajectory_setpoint", "vehicle_control_mode", "vehicle_attitude", "control_allocator_status",
                  "vehicle_land_detected")
    PUBLISHES = ("vehicle_attitude_setpoint", "vehicle_thrust_setpoint", "hover_thrust_estimate")
    # The selectors and what every law shares; each law's gains are declared by the law itself
    # (PARAMS of the classes in the registries) and appended below.
    PARAMS = (
        selector_param("MPC_POS_CTRL", POSITION_CONTROLLERS, 1, "Horizontal position law"),
        selector_param("MPC_ALT_CTRL", ALTITUDE_CONTROLLERS, 1, "Altitude law"),
        Param("MPC_THR_HOVER", 0.6126, 0.1, 0.9, unit="norm", description="Hover thrust (feed-forward)"),
        Param("MPC_THR_MIN", 0.08, 0.0, 0.5, unit="norm", description="Minimum collective thrust in flight"),
        Param("MPC_THR_MAX", 1.0, 0.5, 1.0, unit="norm", description="Maximum collective thrust"),
        Param("MPC_TILTMAX_AIR", 45.0, 5.0, 60.0, unit="deg", description="Maximum tilt in position control"),
    ) + strategy_params(POSITION_CONTROLLERS) + strategy_params(ALTITUDE_CONTROLLERS)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._lpos_sub = self.sub("vehicle_local_position")
        self._sp_sub = self.sub("trajectory_setpoint")
        self._mode_sub = self.sub("vehicle_control_mode")
        self._att_sub = self.sub("vehicle_attitude")
        self._sat_sub = self.sub("control_allocator_status")
        self._land_sub = self.sub("vehicle_land_detected")
        # The last values read as attributes (Subscription.live: read-only), not through latest():
        # five method calls fewer per 100 Hz step.
        self._sp_t = self._sp_sub.live
        self._mode_t = self._mode_sub.live
        self._att_t = self._att_sub.live
        self._sat_t = self._sat_sub.live
        self._land_t = self._land_sub.live
        self._att_sp_pub = self.pub("vehicle_attitude_setpoint")
        self._thr_pub = self.pub("vehicle_thrust_setpoint")
        self._hover_pub = self.pub("hover_thrust_estimate")
        self._hover_published = math.nan
        self._pos_kind = self._alt_kind = -1
        self._pos = self._alt = None
        self._last_us = -1
        self._was_active = False
        self._thr_min, self._thr_max = 0.0, 1.0
        self._vsat = 0  # the collective's clamp flag of the last step (anti-windup of the vertical loop)

    def on_params(self) -> None:
        p = self.p
        pk, ak = int(p("MPC_POS_CTRL")), int(p("MPC_ALT_CTRL"))
        if pk != self._pos_kind:
            self._pos, self._pos_kind = POSITION_CONTROLLERS[pk](), pk
        if ak != self._alt_kind:
            old = self._alt
            self._alt, self._alt_kind = ALTITUDE_CONTROLLERS[ak](), ak
            if old is not None:
                self._alt.reset(old.integ)  # bumpless: the same normalised-thrust integrator
        pos, alt = self._pos, self._alt
        hover = p("MPC_THR_HOVER")
        if hover != self._hover_published:  # the one owner tells the others (land detector, sticks)
            self._hover_published = hover
            now = self.clock.now_us()
            self._hover_pub.publish(HoverThrustEstimate(now, now, hover))
        pos.set_hover_thrust(hover)
        pos.set_tilt_limit(math.radians(p("MPC_TILTMAX_AIR")))
        self._thr_min, self._thr_max = p("MPC_THR_MIN"), p("MPC_THR_MAX")
        pos.set_thrust_limits(self._thr_min, self._thr_max)
        pos.configure(own_params(p, type(pos)))
        alt.set_hover_thrust(hover)
        alt.configure(own_params(p, type(alt)))


    def run(self) -> None:
        lpos = self._lpos_sub.update()
        if lpos is None:
            return
        mode = self._mode_t.last
        t = lpos.timestamp_sample_us
        active = mode is not None and mode.armed and (mode.altitude_enabled or mode.position_enabled)
        if not active:
            self._last_us = t
            self._was_active = False
            return
        if not self._was_active:  # fresh start: clear integrators from the previous flight
            self._alt.reset()
            self._pos = POSITION_CONTROLLERS[self._pos_kind]()
            self.on_params()
            self._was_active = True
        dt = (t - self._last_us) * 1e-6 if self._last_us >= 0 else 0.01
        self._last_us = t
        dt = _DT_MIN if dt < _DT_MIN else (_DT_MAX if dt > _DT_MAX else dt)
        sp = self._sp_t.last
        pos, vel = lpos.position_ned_m, lpos.velocity_ned_m_s
        acc_sp: Vec3 | None = None
        if sp is None:  # nothing commanded yet: hold where we are
            pos_sp, vel_sp, yaw_sp, yaw_rate_sp = pos, (0.0, 0.0, 0.0), math.nan, 0.0
        else:
            pos_sp, vel_sp, yaw_sp, yaw_rate_sp = sp.position_ned_m, sp.velocity_ned_m_s, sp.yaw_rad, sp.yaw_rate_rad_s
            acc_sp = sp.acceleration_ned_m_s2  # NaN components = none; a law without feed-forward ignores it
        sat = self._sat_t.last
        thr_sat = sat.thrust_saturation if sat is not None else 0
        now = self.clock.now_us()
        att = self._att_t.last
        if att is not None:
            roll, pitch, yaw = euler_from_q(att.q_wxyz)
            cos_tilt = _cos(roll) * _cos(pitch)
            if att.yaw_valid and _isfinite(yaw_sp):
                # The attitude controller holds yaw_sp, and the setpoint's tilt is in yaw_sp's frame:
                # computing it in the current heading's frame flew a yaw turn the wrong way.
                yaw = yaw_sp
        else:
            yaw, cos_tilt = 0.0, 1.0
        if mode.position_enabled:
            ctl = self._pos
            thr_z = self._vertical(self._land_t.last, pos, vel, pos_sp, vel_sp, dt,
                                   thr_sat or ctl.vertical_saturation or self._vsat)
            roll_sp, pitch_sp, _ = ctl.update(pos, vel, pos_sp, vel_sp, yaw, dt, thr_z, None, acc_sp)
            if not (_isfinite(roll_sp) and _isfinite(pitch_sp)):
                roll_sp = pitch_sp = 0.0
            thrust, self._vsat = tilt_compensate(ctl.vertical_thrust, cos_tilt, self._thr_min, self._thr_max)
            self._att_sp_pub.publish(VehicleAttitudeSetpoint(
                now, t, roll_sp, pitch_sp, yaw_sp, yaw_rate_sp if _isfinite(yaw_rate_sp) else 0.0))
            self._thr_pub.publish(VehicleThrustSetpoint(now, t, thrust))
        elif mode.altitude_enabled:
            thr_z = self._vertical(self._land_t.last, pos, vel, pos_sp, vel_sp, dt, thr_sat or self._vsat)
            thrust, self._vsat = tilt_compensate(thr_z, cos_tilt, self._thr_min, self._thr_max)
            self._thr_pub.publish(VehicleThrustSetpoint(now, t, thrust))

    def _vertical(self, land: VehicleLandDetected | None, pos: Vec3, vel: Vec3, pos_sp: Vec3, vel_sp: Vec3,
                  dt: float, saturation: int) -> float:
        """The one vertical loop: the altitude strategy's upward thrust component."""
        if land is not None and land.landed and not (pos_sp[2] < pos[2] - 0.1):
            self._alt.reset()  # sitting on the ground with no climb asked: do not wind up
        return self._alt.update(pos[2], vel[2], pos_sp[2], vel_sp[2], dt, saturation)
