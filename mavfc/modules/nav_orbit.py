"""PX4's Orbit mode (MAV_CMD_DO_ORBIT): fly a circle about a centre, facing it by default.

What PX4's ``FlightTaskOrbit`` does and this mode does the same way (geometry in
:mod:`mavfc.lib.orbit`):

* **Arguments** (already validated by the commander): param1 radius (sign = direction, positive
  clockwise seen from above; NaN = keep the current radius), param2 tangential speed (NaN = keep),
  param3 ORBIT_YAW_BEHAVIOUR (NaN or 5 = keep), param5/6 centre latitude/longitude (NaN = the
  current centre when orbiting, else where the vehicle is, as MAVLink says), param7 AMSL altitude
  (NaN = keep / the current altitude). param4 (number of turns) is ignored, as PX4 does.
* **Entered by mode switch alone** (DO_SET_MODE to POSCTL/ORBIT): PX4's defaults, a 1 m radius
  at 1 m/s clockwise, the centre 1 m south of the vehicle so that it starts on the circle.
* **Approach**: a straight line at ``MPC_XY_CRUISE`` to the nearest point of the circle, facing
  it; then the circle as a velocity field with the centripetal acceleration as feed-forward.
* **Speed**: cut to ``sqrt(MPC_ACC_HOR * r)`` (a small radius matters more than a high speed).
* **Yaw**: per ORBIT_YAW_BEHAVIOUR (RC-controlled is refused by the commander: no sticks here),
  slewed at ``MPC_YAWRAUTO_MAX`` by the navigator.
* **Telemetry**: ``orbit_status`` every step (the MAVLink module sends ORBIT_EXECUTION_STATUS).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from mavfc.frames import local_ned_to_global
from mavfc.lib.heading import bearing
from mavfc.lib.orbit import (
    YAW_FRONT_TO_CENTER,
    YAW_UNCHANGED,
    YAW_UNCONTROLLED,
    circle_setpoint,
    closest_circle_point,
    limit_orbit_speed,
    orbit_yaw,
)
from mavfc.lib.trajectory import LineTrajectory
from mavfc.modules.nav_mode import Mode, leg_follower
from mavfc.msgs import OrbitStatus, Vec3, VehicleCommandAccepted

if TYPE_CHECKING:
    from mavfc.modules.navigator import NavigatorModule

DEFAULT_RADIUS_M = 1.0  # PX4 FlightTaskOrbit: _radius_min, the radius on activation
DEFAULT_SPEED_M_S = 1.0  # PX4 FlightTaskOrbit: the speed on activation
SPEED_MAX_M_S = 20.0  # the cruise speed declaration's maximum (the commander refuses faster)


class Orbit(Mode):
    """The orbit: a pending command is applied at activation (the commander switches the mode as
    it accepts the command), or at once when already orbiting."""

    def __init__(self, nav: NavigatorModule) -> None:
        super().__init__(nav)
        self.pending: VehicleCommandAccepted | None = None
        self.active = False
        self.center = (0.0, 0.0)
        self.radius = DEFAULT_RADIUS_M
        self.speed = DEFAULT_SPEED_M_S  # signed: + clockwise
        self.yaw_behaviour = YAW_FRONT_TO_CENTER
        self.alt_z = math.nan
        self.initial_yaw = math.nan
        self.approach: LineTrajectory | None = None
        self.target: Vec3 = (math.nan, math.nan, math.nan)

    # ------------------------------------------------------------------ commands
    def command(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        if self.active:
            self._apply(cmd, pos)
        else:
            self.pending = cmd

    def _apply(self, cmd: VehicleCommandAccepted, pos: Vec3) -> None:
        clockwise = self.speed >= 0.0
        if math.isfinite(cmd.param1):
            clockwise = cmd.param1 > 0.0
            self.radius = abs(cmd.param1)
        speed = abs(self.speed)
        if math.isfinite(cmd.param2):
            speed = abs(cmd.param2)
        self.speed = speed if clockwise else -speed
        if math.isfinite(cmd.param3) and int(cmd.param3) != YAW_UNCHANGED:
            self.yaw_behaviour = int(cmd.param3)
        if math.isfinite(cmd.param5) and math.isfinite(cmd.param6):
            c = self.nav.global_to_local(cmd.param5, cmd.param6, math.nan, pos)
            if c is not None:
                self.center = (c[0], c[1])
        elif not self.active:
            self.center = (pos[0], pos[1])
        if math.isfinite(cmd.param7):
            c = self.nav.global_to_local(math.nan, math.nan, cmd.param7, pos)
            if c is not None:
                self.alt_z = c[2]
        elif not self.active or not math.isfinite(self.alt_z):
            self.alt_z = pos[2]
        self.initial_yaw = self.nav.current_yaw
        self._start_approach(pos)

    def _start_approach(self, pos: Vec3) -> None:
        cfg = self.nav.cfg
        cn, ce = closest_circle_point(self.center, self.radius, (pos[0], pos[1]))
        goal = (cn, ce, self.alt_z)
        self.approach_yaw = bearing((pos[0], pos[1]), (cn, ce))
        if math.dist(goal, pos) <= cfg["NAV_ACC_RAD"]:
            self.approach = None
            return
        self.approach = leg_follower(cfg, self.nav.cfg["MPC_XY_CRUISE"])
        self.approach.set_waypoints([(goal, cfg["NAV_ACC_RAD"], 0.0)])

    # ------------------------------------------------------------------ mode
    def on_activation(self, pos: Vec3) -> None:
        self.active = True
        cmd, self.pending = self.pending, None
        if cmd is None:  # entered by a mode switch: PX4's defaults, starting on the circle
            self.radius, self.speed = DEFAULT_RADIUS_M, DEFAULT_SPEED_M_S
            self.yaw_behaviour = YAW_FRONT_TO_CENTER
            self.center = (pos[0] - self.radius, pos[1])
            self.alt_z = pos[2]
            self.initial_yaw = self.nav.current_yaw
            self._start_approach(pos)
        else:
            self.active = False  # a fresh orbit: NaN arguments take the vehicle's values
            self._apply(cmd, pos)
            self.active = True

    def on_deactivation(self) -> None:
        self.active = False
        self.approach = None

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        nav = self.nav
        speed = limit_orbit_speed(self.speed, self.radius, nav.cfg["MPC_ACC_HOR"], SPEED_MAX_M_S)
        self._publish(speed)
        if self.approach is not None:
            carrot = self.approach.update(pos, t_s)
            if not self.approach.finished:
                nav.yaw_target = self.approach_yaw if self.yaw_behaviour != YAW_UNCONTROLLED else math.nan
                nav.yaw_free = self.yaw_behaviour == YAW_UNCONTROLLED
                nav.acc_ff = self.approach.target_acceleration
                self.target = carrot
                return carrot, self.approach.target_velocity
            self.approach = None
        xy = (pos[0], pos[1])
        (vn, ve), (an, ae) = circle_setpoint(self.center, self.radius, speed, xy)
        yaw, rate = orbit_yaw(self.yaw_behaviour, self.center, self.radius, speed, xy, self.initial_yaw)
        nav.yaw_free = not math.isfinite(yaw)
        nav.yaw_target = yaw
        nav.yaw_rate_ff = rate
        nav.acc_ff = (an, ae, math.nan)
        self.target = (math.nan, math.nan, self.alt_z)
        return self.target, (vn, ve, math.nan)

    def _publish(self, speed: float) -> None:
        nav = self.nav
        lp = nav.local_position
        lat = lon = alt = math.nan
        if lp is not None and math.isfinite(lp.ref_lat_deg):
            lat, lon, alt = local_ned_to_global((self.center[0], self.center[1], self.alt_z), lp.ref_lat_deg,
                                                lp.ref_lon_deg, lp.ref_alt_amsl_m)
        now = nav.clock.now_us()
        nav.publish_orbit_status(OrbitStatus(
            now, now, self.radius if speed >= 0.0 else -self.radius, lat, lon, alt, self.yaw_behaviour, abs(speed),
            (self.center[0], self.center[1], self.alt_z)))
