"""Flight-mode manager: turns what the pilot asks for into the setpoint of the right loop.

It serves the pilot-driven modes (MANUAL/STABILIZED, ACRO, ALTCTL, POSCTL) and OFFBOARD; the
navigator serves the AUTO modes. Inputs, in priority order:

1. ``pilot_setpoint`` - the paper's command sender (exact rates / angles / altitude / point), used
   while it is fresh (``FMM_PILOT_TOUT``);
2. ``manual_control_setpoint`` - sticks (QGroundControl's virtual joystick, a gamepad), scaled
   by the ``MPC_MAN_*`` / ``MC_ACRO_*`` limits;
3. nothing: level, zero rates, hold altitude / position.

Outputs per mode: ACRO -> ``vehicle_rates_setpoint``; STABILIZED/ALTCTL -> ``vehicle_attitude_setpoint``;
altitude and position holds -> ``trajectory_setpoint`` (for the position controller). Offboard
setpoints are forwarded to the level they address. Hold targets are latched on mode entry so
switching modes is bumpless.
"""

from __future__ import annotations

import math

from mavfc.frames import euler_from_q
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import (
    VEC3_NAN,
    NavState,
    OffboardLevel,
    TrajectorySetpoint,
    VehicleAttitudeSetpoint,
    VehicleRatesSetpoint,
)
from mavfc.params import Param

_PILOT_MODES = {NavState.MANUAL, NavState.ACRO, NavState.STABILIZED, NavState.ALTCTL, NavState.POSCTL}
_STICK_DEADZONE = 0.05


def _fin(x: float, default: float) -> float:
    return x if math.isfinite(x) else default


def _dz(x: float) -> float:
    """Dead zone; an unused axis (NaN, MANUAL_CONTROL's INT16_MAX) counts as centred."""
    return 0.0 if not abs(x) >= _STICK_DEADZONE else x


class FlightModeManagerModule(Module):
    NAME = "flight_mode_manager"
    TRIGGER = "vehicle_local_position"
    SUBSCRIBES = ("vehicle_status", "pilot_setpoint", "manual_control_setpoint", "offboard_setpoint",
                  "vehicle_attitude", "hover_thrust_estimate")
    PUBLISHES = ("trajectory_setpoint", "vehicle_attitude_setpoint", "vehicle_rates_setpoint")
    PARAMS = (
        Param("FMM_PILOT_TOUT", 1.0, 0.05, 60.0, unit="s", description="Pilot/stick input is stale after this"),
        Param("MPC_MAN_TILT_MAX", 35.0, 1.0, 60.0, unit="deg", description="Tilt at full stick (STABILIZED/ALTCTL)"),
        Param("MPC_MAN_Y_MAX", 150.0, 1.0, 400.0, unit="deg/s", description="Yaw rate at full stick"),
        Param("MC_ACRO_R_MAX", 180.0, 1.0, 1800.0, unit="deg/s", description="ACRO roll rate at full stick"),
        Param("MC_ACRO_P_MAX", 180.0, 1.0, 1800.0, unit="deg/s", description="ACRO pitch rate at full stick"),
        Param("MC_ACRO_Y_MAX", 150.0, 1.0, 1800.0, unit="deg/s", description="ACRO yaw rate at full stick"),
        Param("MPC_VEL_MANUAL", 5.0, 0.5, 20.0, unit="m/s", description="POSCTL speed at full stick"),
        Param("MPC_Z_VEL_MAN", 1.5, 0.1, 10.0, unit="m/s", description="ALTCTL/POSCTL climb rate at full stick"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._lpos_sub = self.sub("vehicle_local_position")
        self._status_sub = self.sub("vehicle_status")
        self._pilot_sub = self.sub("pilot_setpoint")
        self._manual_sub = self.sub("manual_control_setpoint")
        self._ob_sub = self.sub("offboard_setpoint")
        self._att_sub = self.sub("vehicle_attitude")
        self._hover_sub = self.sub("hover_thrust_estimate")
        self._traj_pub = self.pub("trajectory_setpoint")
        self._att_sp_pub = self.pub("vehicle_attitude_setpoint")
        self._rates_pub = self.pub("vehicle_rates_setpoint")
        self._nav: NavState | None = None
        self._armed = False
        self._hold_pos = (0.0, 0.0, 0.0)
        self._hold_yaw = math.nan
        self._xy_reset = self._z_reset = -1  # the estimator's reset counters last seen (-1: none yet)
        self._last_us = -1

    def on_params(self) -> None:
        self.cfg = self.copy_params()

    def _stick_thrust(self, throttle: float) -> float:
        """Throttle stick -> collective thrust; no throttle axis (NaN) -> hover thrust (from its owner,
        the position controller), not a fall. With no estimate at all: NaN, i.e. "not set"."""
        if throttle == throttle:
            return throttle
        est = self._hover_sub.latest()
        return est.hover_thrust_norm if est is not None and est.valid else math.nan

    def _fresh(self, msg, now: int) -> bool:  # type: ignore[no-untyped-def]
        return msg is not None and now - msg.timestamp_us <= self.cfg["FMM_PILOT_TOUT"] * 1e6

    def run(self) -> None:
        lpos = self._lpos_sub.update()
        status = self._status_sub.latest()
        if lpos is None or status is None:
            return
        nav = status.nav_state
        now = self.clock.now_us()
        t = lpos.timestamp_sample_us
        dt = min(max((t - self._last_us) * 1e-6, 0.0), 0.1) if self._last_us >= 0 else 0.0
        self._last_us = t
        self._follow_resets(lpos)
        if nav != self._nav or status.armed != self._armed:  # latch hold targets on entry / arming
            self._hold_pos = lpos.position_ned_m
            att = self._att_sub.latest()
            self._hold_yaw = euler_from_q(att.q_wxyz)[2] if att is not None and att.yaw_valid else math.nan
            self._nav, self._armed = nav, status.armed
        if nav == NavState.OFFBOARD:
            self._offboard(now, t)
            return
        if nav == NavState.AUTO_DESCEND:  # no position: level, the navigator asks for the descent rate
            self._angle(None, None, now, t, thrust_from_pilot=False)
            return
        if nav not in _PILOT_MODES:
            return
        pilot = self._pilot_sub.latest()
        pilot = pilot if self._fresh(pilot, now) else None
        sticks = self._manual_sub.latest()
        sticks = sticks if self._fresh(sticks, now) else None
        if nav == NavState.ACRO:
            self._acro(pilot, sticks, now, t)
            if status.alt_hold:
                self._altitude(pilot, sticks, now, t, dt)
        elif nav in (NavState.MANUAL, NavState.STABILIZED, NavState.ALTCTL):
            self._angle(pilot, sticks, now, t, thrust_from_pilot=(nav != NavState.ALTCTL))
            if nav == NavState.ALTCTL:
                self._altitude(pilot, sticks, now, t, dt)
        else:
            self._position(pilot, sticks, now, t, dt)

    def _follow_resets(self, lpos) -> None:  # type: ignore[no-untyped-def]
        """PX4's FlightTask reset handling: when the estimator jumps its position (a GPS reset, a new
        vision frame: ``xy/z_reset_counter`` changed), the held position moves by the same delta, so
        the vehicle stays where it physically is instead of flying the jump back. Pilot and offboard
        positions are absolute in the local frame and are not moved."""
        xy, z = lpos.xy_reset_counter, lpos.z_reset_counter
        if xy != self._xy_reset or z != self._z_reset:
            if self._xy_reset >= 0:
                x, y, zz = self._hold_pos
                dx, dy = lpos.delta_xy_m if xy != self._xy_reset else (0.0, 0.0)
                dz = lpos.delta_z_m if z != self._z_reset else 0.0
                self._hold_pos = (x + dx, y + dy, zz + dz)
            self._xy_reset, self._z_reset = xy, z

    # ------------------------------------------------------------------ per mode
    def _acro(self, pilot, sticks, now: int, t: int) -> None:  # type: ignore[no-untyped-def]
        if pilot is not None:
            r = pilot.rates_frd_rad_s
            rates = (_fin(r[0], 0.0), _fin(r[1], 0.0), _fin(r[2], 0.0))
            thrust = pilot.thrust_norm
        elif sticks is not None:
            # stick forward (pitch > 0) = nose down = negative pitch rate in FRD
            rates = (math.radians(self.cfg["MC_ACRO_R_MAX"]) * _dz(sticks.roll),
                     -math.radians(self.cfg["MC_ACRO_P_MAX"]) * _dz(sticks.pitch),
                     math.radians(self.cfg["MC_ACRO_Y_MAX"]) * _dz(sticks.yaw))
            thrust = self._stick_thrust(sticks.throttle)
        else:
            rates, thrust = (0.0, 0.0, 0.0), math.nan
        self._rates_pub.publish(VehicleRatesSetpoint(now, t, rates, thrust))

    def _angle(self, pilot, sticks, now: int, t: int, thrust_from_pilot: bool) -> None:  # type: ignore[no-untyped-def]
        if pilot is not None:
            roll, pitch = _fin(pilot.roll_rad, 0.0), _fin(pilot.pitch_rad, 0.0)
            yaw_rate, thrust = _fin(pilot.yaw_rate_rad_s, 0.0), pilot.thrust_norm
        elif sticks is not None:
            tilt = math.radians(self.cfg["MPC_MAN_TILT_MAX"])
            roll, pitch = tilt * _dz(sticks.roll), -tilt * _dz(sticks.pitch)  # stick forward = nose down
            yaw_rate = math.radians(self.cfg["MPC_MAN_Y_MAX"]) * _dz(sticks.yaw)
            thrust = self._stick_thrust(sticks.throttle)
        else:
            roll = pitch = yaw_rate = 0.0
            thrust = math.nan
        self._att_sp_pub.publish(VehicleAttitudeSetpoint(now, t, roll, pitch, math.nan, yaw_rate,
                                                         thrust if thrust_from_pilot else math.nan))

    def _altitude(self, pilot, sticks, now: int, t: int, dt: float) -> None:  # type: ignore[no-untyped-def]
        x, y, z = self._hold_pos
        vz = math.nan
        if pilot is not None and math.isfinite(pilot.altitude_m):
            z = -pilot.altitude_m
        elif sticks is not None and _dz(sticks.throttle - 0.5):
            vz = -(sticks.throttle - 0.5) * 2.0 * self.cfg["MPC_Z_VEL_MAN"]
            z += vz * dt
        self._hold_pos = (x, y, z)
        self._traj_pub.publish(TrajectorySetpoint(now, t, (math.nan, math.nan, z), (math.nan, math.nan, vz)))

    def _position(self, pilot, sticks, now: int, t: int, dt: float) -> None:  # type: ignore[no-untyped-def]
        x, y, z = self._hold_pos
        vel = (math.nan, math.nan, math.nan)
        yaw = self._hold_yaw
        if pilot is not None and any(map(math.isfinite, pilot.position_ned_m)):
            p = pilot.position_ned_m
            x, y, z = _fin(p[0], x), _fin(p[1], y), _fin(p[2], z)
            if math.isfinite(pilot.altitude_m):
                z = -pilot.altitude_m
            yaw = _fin(pilot.yaw_rad, yaw)
        elif sticks is not None:
            v = self.cfg["MPC_VEL_MANUAL"]
            fwd, right = _dz(sticks.pitch) * v, _dz(sticks.roll) * v
            c, s = (math.cos(yaw), math.sin(yaw)) if math.isfinite(yaw) else (1.0, 0.0)
            vn, ve = fwd * c - right * s, fwd * s + right * c
            vd = -_dz(sticks.throttle - 0.5) * 2.0 * self.cfg["MPC_Z_VEL_MAN"]
            x, y, z = x + vn * dt, y + ve * dt, z + vd * dt
            vel = (vn, ve, vd)
            if _dz(sticks.yaw) and math.isfinite(yaw):
                yaw = yaw + math.radians(self.cfg["MPC_MAN_Y_MAX"]) * sticks.yaw * dt
        self._hold_pos, self._hold_yaw = (x, y, z), yaw
        self._traj_pub.publish(TrajectorySetpoint(now, t, (x, y, z), vel, yaw, math.nan))

    def _offboard(self, now: int, t: int) -> None:
        ob = self._ob_sub.latest()
        if ob is None:
            return
        if ob.level in (OffboardLevel.POSITION, OffboardLevel.VELOCITY):
            pos = ob.position_ned_m if ob.level == OffboardLevel.POSITION else VEC3_NAN
            self._traj_pub.publish(TrajectorySetpoint(now, t, pos, ob.velocity_ned_m_s, ob.yaw_rad,
                                                      ob.yaw_rate_rad_s))
        elif ob.level == OffboardLevel.ATTITUDE:
            q = ob.q_wxyz
            if all(map(math.isfinite, q)):
                roll, pitch, yaw = euler_from_q(q)  # type: ignore[arg-type]
            else:
                roll = pitch = 0.0
                yaw = math.nan
            self._att_sp_pub.publish(VehicleAttitudeSetpoint(now, t, roll, pitch, yaw,
                                                             _fin(ob.yaw_rate_rad_s, 0.0), ob.thrust_norm))
        elif ob.level == OffboardLevel.RATES:
            r = ob.rates_frd_rad_s
            self._rates_pub.publish(VehicleRatesSetpoint(
                now, t, (_fin(r[0], 0.0), _fin(r[1], 0.0), _fin(r[2], 0.0)), _fin(ob.thrust_norm, 0.0)))
