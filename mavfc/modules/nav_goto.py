"""Hold (AUTO.LOITER) with PX4's Goto: MAV_CMD_DO_REPOSITION flies to the point, then holds there.

PX4 behaviour (navigator ``DO_REPOSITION`` + the auto flight task), which MAVSDK's
``action.goto_location`` and QGroundControl's "Go to location" expect:

* the vehicle switches to Hold and flies a straight line from where it is to the point at the
  cruise speed (param1 ground speed when > 0, else ``MPC_XY_CRUISE``), accelerating and braking at
  ``MPC_ACC_HOR``, then holds the point;
* heading: param4 (radians; MAVSDK converts its degrees) when given, else ``MPC_YAW_MODE`` on the
  way (0 = towards the point, see :mod:`mavfc.lib.auto_yaw`), kept once within 2 m of it; the yaw
  setpoint turns at ``MPC_YAWRAUTO_MAX`` (mode 4: before the vehicle sets off). A reposition to
  where the vehicle already is with param4 set is a pure yaw turn in Hold;
* an altitude-only reposition (QGC "change altitude") keeps the held horizontal position.

Before this, the target jumped to the new point and the position controller flew there at its
maximum speed, which was harmless at 2 m/s but not at PX4's 12 m/s.
"""

from __future__ import annotations

import math

from mavfc.lib.trajectory import LineTrajectory
from mavfc.modules.nav_mode import NAN3, Mode, leg_follower
from mavfc.msgs import Vec3


class Hold(Mode):
    """Hold the last target (or where the vehicle is), or fly a Goto and then hold its point."""

    def on_activation(self, pos: Vec3) -> None:
        self.target = self.nav.last_target if self.nav.last_target is not None else pos
        self.traj: LineTrajectory | None = None
        self.yaw = math.nan  # explicit yaw of the Goto (param4), NaN = MPC_YAW_MODE

    def goto(self, pos: Vec3, target: Vec3, speed_m_s: float, yaw_rad: float) -> None:
        """Start a Goto from ``pos`` to ``target`` (NED); ``yaw_rad`` NaN = ``MPC_YAW_MODE``."""
        cfg = self.nav.cfg
        start = self.nav.last_target if self.nav.last_target is not None else pos
        self.yaw = yaw_rad
        self.target = target
        if all(abs(a - b) < 1e-6 for a, b in zip(start, target, strict=True)):
            self.traj = None  # nowhere to go (a yaw-only reposition)
            return
        self.traj = leg_follower(cfg, speed_m_s)
        self.traj.set_waypoints([(target, cfg["NAV_ACC_RAD"], 0.0)])

    def on_position_reset(self, delta: Vec3) -> bool:
        if self.traj is not None:
            return False  # a Goto's point is the commanded one: the setpoint slews onto it
        self.target = (self.target[0] + delta[0], self.target[1] + delta[1], self.target[2] + delta[2])
        return True  # hold where it physically is, as the flight-mode manager's position hold does

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        self.nav.yaw_target = self.yaw  # NaN: the navigator keeps the heading the Goto ended with
        traj = self.traj
        if traj is None:
            return self.target, NAN3
        self.nav.wait_for_yaw(traj, t_s)
        carrot = traj.update(pos, t_s)
        self.nav.face(pos, self.target, traj.target_velocity, self.nav.cfg["NAV_ACC_RAD"], self.yaw)
        if traj.finished:
            self.traj = None
            return self.target, (0.0, 0.0, 0.0)
        self.nav.acc_ff = traj.target_acceleration
        return carrot, traj.target_velocity
