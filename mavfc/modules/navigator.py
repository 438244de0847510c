"""Navigator: the AUTO modes (PX4 navigator), one small class per mode on a common base.

Each mode has ``on_activation`` (latch targets) and ``on_active`` (return the position target for
this step); the base is in :mod:`.nav_mode`, Hold with PX4's Goto in :mod:`.nav_goto`, the orbit
in :mod:`.nav_orbit`, Follow Me in :mod:`.nav_follow`. The navigator publishes
``trajectory_setpoint`` for the position controller, reports mission progress, and asks the
commander for mode changes through ``vehicle_command`` (takeoff done -> Hold, mission item RTL ->
Return) exactly as any other client would. It acts only on commands the commander accepted
(``vehicle_command_accepted``: takeoff altitude, reposition, orbit, speed, mission current item,
Region of Interest), already validated, so it checks none of their arguments again.

Heading: the navigator owns the yaw setpoint of every AUTO mode, and the Region of Interest a
mission faces (``roi_ne``: set by DO_SET_ROI_LOCATION in any mode, as PX4's navigator keeps it). A
leg (mission item, Goto, the return leg of RTL) faces where PX4 would face
(:mod:`mavfc.lib.auto_yaw`: the item's explicit yaw, else ``MPC_YAW_MODE``, 0 = towards the
waypoint); takeoff and landing keep the heading they start with, and a mode that asks for nothing
holds the heading it started with (or finishes a turn its last leg began). The setpoint moves at
``MPC_YAWRAUTO_MAX`` / ``MPC_YAWRAUTO_ACC`` (PX4 limits the yaw setpoint's rate in autonomous
modes), so a large yaw change neither saturates the mixer's small yaw authority nor overshoots by
tens of degrees; with ``MPC_YAW_MODE`` 4 a leg waits until the setpoint is within ``MIS_YAW_ERR``
of its heading (turn first, then fly), and, as in PX4, a mission waypoint with a yaw is reached
only once the vehicle's heading is within ``MIS_YAW_ERR`` of it (unless ``MIS_YAW_TMT`` > 0).

The mission mode (:mod:`.nav_mission`) flies the paper's trajectory algorithm
(:mod:`mavfc.lib.trajectory`) with its end-point bug fixed, acceptance radius per item and a hold
after the last point, and flies through the waypoints PX4 would.
"""

from __future__ import annotations

import math

from mavfc.frames import euler_from_q, global_to_local_ned
from mavfc.lib.auto_yaw import YAW_FIRST, AutoHeading, yaw_aligned
from mavfc.lib.heading import landing_descent_speed, slew_yaw
from mavfc.lib.setpoint_shift import SetpointShift
from mavfc.lib.trajectory import LineTrajectory
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.nav_follow import FOLLOW_PARAMS, FOLLOW_SUBSCRIBES, FollowMe
from mavfc.modules.nav_goto import Hold
from mavfc.modules.nav_mission import MissionMode
from mavfc.modules.nav_mode import NAN3, Mode
from mavfc.modules.nav_orbit import Orbit
from mavfc.modules.nav_rtl import RTL_PARAMS, RTL_PUBLISHES, RTL_SUBSCRIBES, Descend, Rtl
from mavfc.msgs import (
    CommandId,
    HomePosition,
    MissionProgress,
    NavigatorDefaults,
    NavState,
    OrbitStatus,
    TrajectorySetpoint,
    Vec3,
    VehicleCommand,
    VehicleCommandAccepted,
    VehicleLocalPosition,
)
from mavfc.params import Param

# Declared here (the navigator owns them); the commander checks command arguments against their range.
TAKEOFF_ALT_PARAM = Param("MIS_TAKEOFF_ALT", 2.5, 0.5, 100.0, unit="m", description="Takeoff altitude above home")
CRUISE_SPEED_PARAM = Param("MPC_XY_CRUISE", 5.0, 0.1, 20.0, unit="m/s", description="Default horizontal speed in "
                           "autonomous modes (mission, Goto, orbit approach)")
YAW_PARAMS = (
    Param("MPC_YAW_MODE", 0, 0, 4, "int", "", "Heading behavior in autonomous modes (mission, Goto, RTL return "
          "leg) when the item gives no yaw: 0 = towards waypoint, 1 = towards home, 2 = away from home, "
          "3 = along trajectory, 4 = towards waypoint (yaw first)"),
    Param("MIS_YAW_ERR", 12.0, 1.0, 90.0, unit="deg", description="Max yaw error for waypoint heading "
          "acceptance (a waypoint with a yaw is reached once the heading is this close; MPC_YAW_MODE 4: a leg "
          "starts once the yaw setpoint is this close to its heading)"),
    Param("MIS_YAW_TMT", -1.0, -1.0, 20.0, unit="s", description="Time waited for a forced heading at a waypoint; "
          "if > 0 a waypoint's (not forced) heading is not waited for (-1 = wait until reached)"),
)


class _Takeoff(Mode):
    """Climb straight up at ``MPC_TKO_SPEED`` (a carrot rising at that rate), then Hold."""

    def on_activation(self, pos: Vec3) -> None:
        alt = self.nav.takeoff_alt_m
        self.target = (pos[0], pos[1], self.nav.home_z - alt)
        self.z0 = pos[2]
        self.t0 = math.nan

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        if self.t0 != self.t0:
            self.t0 = t_s
        v = self.nav.cfg["MPC_TKO_SPEED"]
        z = max(self.target[2], self.z0 - v * (t_s - self.t0))  # NED: up is -z
        climbing = z > self.target[2]
        if not climbing and abs(pos[2] - self.target[2]) < 0.15:
            # done once the carrot is at the top (Hold latches it): Hold (AUTO.LOITER) at the takeoff point
            self.nav.request_mode(NavState.AUTO_LOITER)
        return (self.target[0], self.target[1], z), (math.nan, math.nan, -v if climbing else math.nan)

    def on_position_reset(self, delta: Vec3) -> bool:
        # the climb is over the launch point and relative to where it began: both move with the estimate
        self.target = (self.target[0] + delta[0], self.target[1] + delta[1], self.target[2] + delta[2])
        self.z0 += delta[2]
        return True


class _Land(Mode):
    def on_activation(self, pos: Vec3) -> None:
        self.xy = (pos[0], pos[1])

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        return (self.xy[0], self.xy[1], math.nan), (math.nan, math.nan, self.nav.land_speed(pos))

    def on_position_reset(self, delta: Vec3) -> bool:
        self.xy = (self.xy[0] + delta[0], self.xy[1] + delta[1])  # land where it is
        return True


class NavigatorModule(Module):
    NAME = "navigator"
    TRIGGER = "vehicle_local_position"
    SUBSCRIBES = ("vehicle_status", "mission", "vehicle_command_accepted", "home_position", "vehicle_attitude",
                  *RTL_SUBSCRIBES, *FOLLOW_SUBSCRIBES)
    PUBLISHES = ("trajectory_setpoint", "mission_progress", "vehicle_command", "navigator_defaults", "orbit_status",
                 *RTL_PUBLISHES)
    PARAMS = (
        TAKEOFF_ALT_PARAM,
        *RTL_PARAMS,
        *FOLLOW_PARAMS,
        Param("MPC_LAND_SPEED", 0.7, 0.2, 3.0, unit="m/s", description="Landing descent speed"),
        CRUISE_SPEED_PARAM,
        Param("NAV_ACC_RAD", 0.3, 0.05, 10.0, unit="m", description="Default waypoint acceptance radius"),
        Param("MPC_ACC_HOR", 3.0, 0.0, 15.0, unit="m/s^2", description="Autonomous modes: acceleration and "
              "braking along each leg (0 = constant speed); orbit: centripetal limit"),
        Param("MPC_JERK_AUTO", 4.0, 0.0, 80.0, unit="m/s^3", description="Autonomous modes: jerk limit along "
              "each leg, so the acceleration ramps in and out (PX4: 1-80; 0 = unlimited, a trapezoid)"),
        Param("MPC_XY_TRAJ_P", 0.5, 0.0, 1.0, description="Missions: a waypoint with no hold time is flown "
              "through, turning at up to this fraction of MPC_ACC_HOR within its acceptance radius (PX4: 0.1-1; "
              "0 = stop at every waypoint, the paper's follower)"),
        Param("MPC_YAWRAUTO_MAX", 45.0, 5.0, 360.0, unit="deg/s", description="Maximum rate of change of the "
              "yaw setpoint in autonomous modes"),
        Param("MPC_YAWRAUTO_ACC", 60.0, 5.0, 360.0, unit="deg/s^2", description="Maximum acceleration of "
              "the yaw setpoint in autonomous modes"),
        *YAW_PARAMS,
        Param("MPC_TKO_SPEED", 1.5, 0.1, 5.0, unit="m/s", description="Takeoff climb rate"),
        Param("MPC_Z_V_AUTO_DN", 1.5, 0.2, 4.0, unit="m/s", description="Descent speed in autonomous modes "
              "(landing above MPC_LAND_ALT1)"),
        Param("MPC_LAND_ALT1", 10.0, 0.0, 122.0, unit="m", description="Landing: below this height above "
              "home the descent slows from MPC_Z_V_AUTO_DN towards MPC_LAND_SPEED"),
        Param("MPC_LAND_ALT2", 5.0, 0.0, 122.0, unit="m", description="Landing: below this height above "
              "home descend at MPC_LAND_SPEED"),
        Param("NAV_LINE_STEP", 0.05, 0.01, 5.0, unit="m", description="Spacing of the line points on a leg"),
        Param("NAV_LOOKAHEAD", 0.5, 0.05, 20.0, unit="m", description="How far the carrot may lead the vehicle"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._lpos_sub = self.sub("vehicle_local_position")
        self._status_sub = self.sub("vehicle_status")
        self._mission_sub = self.sub("mission")
        self._cmd_sub = self.sub("vehicle_command_accepted")
        self._home_sub = self.sub("home_position")
        self._traj_pub = self.pub("trajectory_setpoint")
        self._progress_pub = self.pub("mission_progress")
        self._cmd_pub = self.pub("vehicle_command")
        self._defaults_pub = self.pub("navigator_defaults")
        self._att_sub = self.sub("vehicle_attitude")
        self._orbit_pub = self.pub("orbit_status")
        self._modes: dict[NavState, Mode] = {
            NavState.AUTO_TAKEOFF: _Takeoff(self), NavState.AUTO_LOITER: Hold(self),
            NavState.AUTO_LAND: _Land(self), NavState.AUTO_RTL: Rtl(self), NavState.AUTO_MISSION: MissionMode(self),
            NavState.AUTO_DESCEND: Descend(self), NavState.ORBIT: Orbit(self),
            NavState.AUTO_FOLLOW_TARGET: FollowMe(self),
        }
        self._active: NavState | None = None
        self.last_target: Vec3 | None = None
        self.mission = None
        self.start_index = 0
        self.cruise_speed = 1.0
        self.takeoff_alt_m = 2.5
        self._takeoff_override = math.nan
        self._reposition: Vec3 | None = None
        self._last_progress: tuple[int, int, int, bool] | None = None
        self._lpos: VehicleLocalPosition | None = None
        self._requested: NavState | None = None
        self.acc_ff: Vec3 = NAN3
        # the estimator's reset counters last seen, and the setpoint's offset after a reset
        self._resets = (-1, -1)
        self._shift = SetpointShift()
        self._shift_t = math.nan
        # heading: what the active mode asks for this step, and the slewed setpoint we publish
        self.yaw_target = math.nan
        self.yaw_rate_ff = math.nan
        self.yaw_free = False
        self.yaw_aligned = True  # last step's yaw setpoint within MIS_YAW_ERR of its target
        self._auto_heading = AutoHeading()
        self.current_yaw = math.nan
        self._yaw_sp = math.nan
        self._yaw_rate = 0.0
        self._last_t_s = math.nan
        self._goto: tuple[float, float] | None = None  # (speed, yaw) of the pending reposition
        # the Region of Interest (north, east; None = none), PX4's vehicle_roi: set by a
        # DO_SET_ROI_LOCATION command or a mission's ROI items, faced in missions, dropped at disarm
        self.roi_ne: tuple[float, float] | None = None
        self.roi_mission = -1  # the mission_id whose ROI item set it (-1: a command, or none)
        self._armed = False
        self._on_accepted = {
            CommandId.CHANGE_SPEED: self._on_change_speed, CommandId.TAKEOFF: self._on_takeoff,
            CommandId.REPOSITION: self._on_reposition, CommandId.SET_MISSION_CURRENT: self._on_mission_current,
            CommandId.MISSION_START: self._on_mission_current, CommandId.ORBIT: self._on_orbit,
            CommandId.ROI_LOCATION: self._on_roi, CommandId.ROI_NONE: self._on_roi,
        }

    def on_params(self) -> None:
        old, self.cfg = self.cfg, self.copy_params()
        # a speed or takeoff altitude a command set (DO_CHANGE_SPEED, a Goto's speed, TAKEOFF's
        # altitude) stays until its own parameter changes: any parameter set (QGroundControl's
        # editor, a script) calls this, and must not undo them (PX4 keeps the override too)
        if old.get("MPC_XY_CRUISE") != self.cfg["MPC_XY_CRUISE"]:
            self.cruise_speed = self.cfg["MPC_XY_CRUISE"]
        if old.get("MIS_TAKEOFF_ALT") != self.cfg["MIS_TAKEOFF_ALT"]:
            self.takeoff_alt_m = self.cfg["MIS_TAKEOFF_ALT"]
        now = self.clock.now_us()  # the mission store converts uploads with these (it owns neither)
        self._defaults_pub.publish(NavigatorDefaults(now, now, self.takeoff_alt_m, self.cruise_speed))

    @property
    def home(self) -> HomePosition | None:
        return self._home_sub.latest()

    @property
    def home_ned(self) -> Vec3:
        h = self._home_sub.latest()
        return h.position_ned_m if h is not None else (0.0, 0.0, 0.0)

    @property
    def home_z(self) -> float:
        return self.home_ned[2]

    def request_mode(self, nav: NavState) -> None:
        """Ask the commander for a mode, once per activation (it decides, as for any client)."""
        if self._requested == nav:
            return
        self._requested = nav
        now = self.clock.now_us()
        self._cmd_pub.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=nav, from_nav_state=self._active))

    @property
    def local_position(self) -> VehicleLocalPosition | None:
        """The latest estimate (the mode files read the local frame's origin from it)."""
        return self._lpos

    def land_speed(self, pos: Vec3) -> float:
        """Descent speed now (PX4's slow landing by height above home, MPC_LAND_ALT1/ALT2)."""
        c = self.cfg
        return landing_descent_speed(self.home_z - pos[2], c["MPC_LAND_ALT1"], c["MPC_LAND_ALT2"],
                                     c["MPC_Z_V_AUTO_DN"], c["MPC_LAND_SPEED"])

    def publish_orbit_status(self, status: OrbitStatus) -> None:
        self._orbit_pub.publish(status)

    def global_to_local(self, lat: float, lon: float, alt: float, pos: Vec3) -> Vec3 | None:
        """Degrees / AMSL metres -> local NED; a NaN latitude/longitude or altitude keeps ``pos``'s."""
        lp = self._lpos
        if lp is None or not math.isfinite(lp.ref_lat_deg):
            return None
        have_xy = math.isfinite(lat) and math.isfinite(lon)
        n, e, d = global_to_local_ned(lat if have_xy else lp.ref_lat_deg, lon if have_xy else lp.ref_lon_deg,
                                      alt if math.isfinite(alt) else lp.ref_alt_amsl_m,
                                      lp.ref_lat_deg, lp.ref_lon_deg, lp.ref_alt_amsl_m)
        return (n if have_xy else pos[0], e if have_xy else pos[1], d if math.isfinite(alt) else pos[2])

    _global_to_local = global_to_local

    def face(self, pos: Vec3, waypoint: Vec3, velocity_sp: Vec3, acceptance_radius_m: float,
             explicit_yaw_rad: float = math.nan) -> None:
        """This step's heading on a leg flown to ``waypoint`` (PX4 FlightTaskAuto): the explicit yaw
        when finite, else ``MPC_YAW_MODE`` (:mod:`mavfc.lib.auto_yaw`), else the last one."""
        home = self._home_sub.latest()
        home_ne = (home.position_ned_m[0], home.position_ned_m[1]) if home is not None and home.valid else None
        self.yaw_target = self._auto_heading.update(
            int(self.cfg["MPC_YAW_MODE"]), (pos[0], pos[1]), (waypoint[0], waypoint[1]), home_ne,
            (velocity_sp[0], velocity_sp[1]), acceptance_radius_m, explicit_yaw_rad)

    def heading_reached(self, yaw_rad: float) -> bool:
        """PX4's waypoint heading acceptance: the vehicle's heading within ``MIS_YAW_ERR`` of
        ``yaw_rad``; True for no yaw (NaN), an unknown heading, or ``MIS_YAW_TMT`` > 0 (PX4 then waits
        only for forced headings, which missions here do not have)."""
        if self.cfg["MIS_YAW_TMT"] > 0.0:
            return True
        return yaw_aligned(yaw_rad, self.current_yaw, math.radians(self.cfg["MIS_YAW_ERR"]))

    def wait_for_yaw(self, traj: LineTrajectory, t_s: float) -> None:
        """``MPC_YAW_MODE`` 4 (yaw first): hold the leg's schedule while the yaw setpoint is still
        turning towards the heading (PX4 forces a zero velocity setpoint until it is aligned)."""
        if int(self.cfg["MPC_YAW_MODE"]) == YAW_FIRST and not self.yaw_aligned and self._last_t_s == self._last_t_s:
            traj.hold_schedule(t_s - self._last_t_s)

    def _commands(self, pos: Vec3) -> None:
        for cmd in self._cmd_sub.drain():
            handler = self._on_accepted.get(cmd.command)
            if handler is not None:
                handler(cmd, pos)

    def _on_change_speed(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        self.cruise_speed = cmd.param2 if cmd.param2 > 0 else self.cfg["MPC_XY_CRUISE"]  # -1/-2: default

    def _on_takeoff(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        """param7 = AMSL altitude (NaN = MIS_TAKEOFF_ALT); the commander checked it against home."""
        home = self._home_sub.latest()
        if math.isfinite(cmd.param7) and home is not None:
            self.takeoff_alt_m = cmd.param7 - home.alt_amsl_m
        else:
            self.takeoff_alt_m = self.cfg["MIS_TAKEOFF_ALT"]

    def _on_reposition(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        if math.isfinite(cmd.param5):
            tgt = self._global_to_local(cmd.param5, cmd.param6, cmd.param7, pos)
            if tgt is not None:
                self._reposition = tgt
        elif math.isfinite(cmd.param7):  # altitude only (QGC "change altitude"): keep x, y
            lp = self._lpos
            if lp is not None and math.isfinite(lp.ref_alt_amsl_m):
                x, y, _ = self.last_target if self.last_target is not None else pos
                self._reposition = (x, y, -(cmd.param7 - lp.ref_alt_amsl_m))
        if cmd.param1 > 0:  # param1 = ground speed (-1 / NaN = unchanged)
            self.cruise_speed = cmd.param1
        # param4 = yaw (rad, NaN = towards the point); a yaw alone turns in place
        if self._reposition is None and math.isfinite(cmd.param4):
            self._reposition = self.last_target if self.last_target is not None else pos
        if self._reposition is not None:
            self._goto = (self.cruise_speed, cmd.param4)

    def _on_roi(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        """DO_SET_ROI_LOCATION (param5/6 degrees, checked by the commander) or DO_SET_ROI_NONE."""
        roi = self._global_to_local(cmd.param5, cmd.param6, math.nan, pos) \
            if cmd.command == CommandId.ROI_LOCATION else None
        self.roi_ne = (roi[0], roi[1]) if roi is not None else None
        self.roi_mission = -1

    def _on_orbit(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        self._modes[NavState.ORBIT].command(cmd, pos)  # type: ignore[attr-defined]

    def _on_mission_current(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        if not math.isfinite(cmd.param1):
            return  # MISSION_START without a first item: from where the mission is
        self.start_index = int(cmd.param1)
        if self._active == NavState.AUTO_MISSION:
            self._modes[NavState.AUTO_MISSION].on_activation(pos)

    def run(self) -> None:
        lpos = self._lpos_sub.update()
        status = self._status_sub.latest()
        if lpos is None or status is None:
            return
        self._lpos = lpos
        pos = lpos.position_ned_m
        delta = self._reset_delta(lpos)
        m = self._mission_sub.update()
        if m is not None:
            if self.mission is None or m.mission_id != self.mission.mission_id:
                self.start_index = m.start_index
            self.mission = m
        self._commands(pos)
        if self._armed and not status.armed:
            self.roi_ne = None  # the flight it was set for is over
        self._armed = status.armed
        nav = status.nav_state
        mode = self._modes.get(nav) if status.armed else None
        if mode is None:
            self._active = None
            self._requested = None
            self.last_target = None
            self._shift.clear()
            self._last_t_s = math.nan  # the next AUTO step starts the yaw slew afresh
            self._publish_progress()
            return
        att = self._att_sub.latest()
        self.current_yaw = euler_from_q(att.q_wxyz)[2] if att is not None and att.yaw_valid else math.nan
        if nav != self._active:
            self._requested = None
            before = self._modes.get(self._active) if self._active is not None else None
            if before is not None:
                before.on_deactivation()
            self._yaw_sp, self._yaw_rate = self.current_yaw, 0.0  # hold the heading the mode starts with
            self._auto_heading.reset()
            self.yaw_aligned = True
            mode.on_activation(pos)
            self._active = nav
        if self._reposition is not None and nav == NavState.AUTO_LOITER:
            speed, yaw = self._goto if self._goto is not None else (self.cruise_speed, math.nan)
            mode.goto(pos, self._reposition, speed, yaw)  # type: ignore[attr-defined]
            self._reposition = self._goto = None
        t_s = lpos.timestamp_sample_us * 1e-6
        if delta is not None and not mode.on_position_reset(delta):
            # the mode's targets stay where they are: slew the setpoint onto them as a leg is flown
            c = self.cfg
            self._shift.add(delta, self.cruise_speed, c["MPC_Z_V_AUTO_DN"], max(c["MPC_ACC_HOR"], 0.5),
                            c["MPC_JERK_AUTO"])
            self._shift_t = t_s
        self.acc_ff = NAN3
        self.yaw_target = self.yaw_rate_ff = math.nan
        self.yaw_free = False
        target, vel = mode.on_active(pos, t_s)
        # what Hold latches next; a partly velocity-controlled target (orbit, landing) has no point
        # to hold, so Hold takes where the vehicle is rather than a stale point from before
        self.last_target = target if all(map(math.isfinite, target)) else None
        if self._shift.active:
            target, vel = self._shifted(target, vel, t_s)
        yaw, yaw_rate = self._heading(t_s)
        now = self.clock.now_us()
        self._traj_pub.publish(TrajectorySetpoint(now, lpos.timestamp_sample_us, target, vel, yaw, yaw_rate,
                                                  acceleration_ned_m_s2=self.acc_ff))
        self._publish_progress()

    def _reset_delta(self, lpos: VehicleLocalPosition) -> Vec3 | None:
        """The estimator's position jump since the last step (PX4's ``xy/z_reset_counter`` and
        deltas), or None; a counter seen for the first time is no jump."""
        xy, z = lpos.xy_reset_counter, lpos.z_reset_counter
        last_xy, last_z = self._resets
        self._resets = (xy, z)
        if last_xy < 0 or (xy == last_xy and z == last_z):
            return None
        dxy = lpos.delta_xy_m if xy != last_xy else (0.0, 0.0)
        return dxy[0], dxy[1], (lpos.delta_z_m if z != last_z else 0.0)

    def _shifted(self, target: Vec3, vel: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        """``target`` and ``vel`` with the reset offset (:mod:`mavfc.lib.setpoint_shift`), slewed
        back at the cruise speed, ``MPC_ACC_HOR`` and ``MPC_JERK_AUTO`` (``MPC_Z_V_AUTO_DN``
        vertically). Axes the mode leaves velocity-controlled (NaN position) are not moved."""
        dt = t_s - self._shift_t if self._shift_t == self._shift_t else 0.0
        self._shift.step(min(max(dt, 0.0), 0.1))
        self._shift_t = t_s
        off, ff = self._shift.offset, self._shift.velocity
        tgt = tuple(p + o if p == p else p for p, o in zip(target, off))
        v = tuple((w if w == w else 0.0) + f if p == p else w for p, w, f in zip(target, vel, ff))
        return tgt, v  # type: ignore[return-value]

    def _heading(self, t_s: float) -> tuple[float, float]:
        """(yaw, yaw rate) to publish: the mode's target reached at ``MPC_YAWRAUTO_MAX`` from the
        current setpoint (PX4 limits the yaw setpoint's rate in autonomous modes), or NaN when
        the heading is unknown or the mode leaves yaw free."""
        dt = t_s - self._last_t_s if self._last_t_s == self._last_t_s else 0.0
        self._last_t_s = t_s
        if self.yaw_free or self.current_yaw != self.current_yaw:
            self._yaw_sp, self._yaw_rate = self.current_yaw, 0.0
            self.yaw_aligned = True
            return math.nan, math.nan
        if self._yaw_sp != self._yaw_sp:
            self._yaw_sp = self.current_yaw
        if not dt > 0.0:
            # the first step after a pause: no time to turn in (slew_yaw would jump to the target)
            self._yaw_rate = 0.0
            return self._yaw_sp, 0.0
        target = self.yaw_target
        if target != target:  # nothing asked this step: finish the turn a leg began, else hold
            latched = self._auto_heading.target
            target = latched if latched == latched else self._yaw_sp
        self._yaw_sp, self._yaw_rate = slew_yaw(
            self._yaw_sp, target, math.radians(self.cfg["MPC_YAWRAUTO_MAX"]), min(max(dt, 0.0), 0.1),
            self._yaw_rate, math.radians(self.cfg["MPC_YAWRAUTO_ACC"]))
        self.yaw_aligned = yaw_aligned(target, self._yaw_sp, math.radians(self.cfg["MIS_YAW_ERR"]))
        rate = self._yaw_rate
        if rate == 0.0 and self.yaw_rate_ff == self.yaw_rate_ff:
            rate = self.yaw_rate_ff
        return self._yaw_sp, rate

    def _publish_progress(self) -> None:
        mm = self._modes[NavState.AUTO_MISSION]
        if self.mission is None:
            return
        cur = getattr(mm, "index", self.start_index)
        key = (self.mission.mission_id, cur, getattr(mm, "reached", -1), getattr(mm, "finished", False))
        if key != self._last_progress:
            self._last_progress = key
            now = self.clock.now_us()
            self._progress_pub.publish(MissionProgress(now, now, *key))
