"""PX4's Follow Me (AUTO.FOLLOW_TARGET): follow a target that reports its position, facing it.

The target is a ground station or a phone sending FOLLOW_TARGET (MAVSDK's ``follow_me`` plugin
does it once a second while the vehicle is in this mode); the MAVLink module validates each report
into ``follow_target``. The maths is in :mod:`mavfc.lib.follow_target`. What PX4's
``FlightTaskAutoFollowTarget`` does and this mode does the same way, with PX4's parameters (the ones
MAVSDK's ``follow_me.set_config`` writes):

* **Where**: ``FLW_TGT_DST`` from the target at ``FLW_TGT_FA`` relative to the target's course
  (180 = behind, 0 = in front, 90 = right, -90 = left), the point swinging round the target at no
  more than ``FLW_TGT_MAX_VEL`` when the course or the angle changes; ``FLW_TGT_RS`` is how much
  each report is smoothed (0 = not at all).
* **Height** (``FLW_TGT_ALT_M``): 0 ``FLW_TGT_HT`` above home; 1 that far above the ground below,
  from the distance sensor (PX4's terrain mode; with no valid range, above home as 0); 2 that far
  above the target's own altitude (3D tracking). Climbs and descents at ``MPC_Z_V_AUTO_DN``.
* **Heading**: towards the target (slewed at ``MPC_YAWRAUTO_MAX`` by the navigator), held when the
  target is within a metre.
* **Getting there**: the setpoint flies to the follow point at up to ``MPC_XY_CRUISE`` plus the
  target's speed, within ``MPC_ACC_HOR``, braking in time (:class:`~mavfc.lib.follow_target.Pursuit`).
* **No target** (none yet, or none for :data:`TARGET_TIMEOUT_S`): the vehicle stops and holds where
  it is, says so in a STATUSTEXT, and follows again on the next report.
* **Entered** in flight only (the commander refuses to arm in it); the position estimate is
  needed, and losing it lands, as in the other AUTO modes.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from mavfc.lib.follow_target import FollowGeometry, Pursuit, TargetFilter
from mavfc.lib.heading import bearing
from mavfc.modules.nav_mode import Mode
from mavfc.msgs import FollowTarget, Vec3
from mavfc.params import Param

if TYPE_CHECKING:
    from mavfc.modules.navigator import NavigatorModule

TARGET_TIMEOUT_S = 3.0  # three of MAVSDK's once-a-second reports missed
FACE_MIN_DIST_M = 1.0  # closer than this the bearing to the target is noise: keep the heading
ALT_ABOVE_HOME, ALT_TERRAIN, ALT_TRACK_TARGET = 0, 1, 2

FOLLOW_PARAMS = (
    Param("FLW_TGT_HT", 8.0, 8.0, 1000.0, unit="m", description="Follow Me: height (above home, the ground or "
          "the target, per FLW_TGT_ALT_M); PX4 and MAVSDK ask for at least 8 m"),
    Param("FLW_TGT_DST", 8.0, 1.0, 1000.0, unit="m", description="Follow Me: horizontal distance to the target"),
    Param("FLW_TGT_FA", 180.0, -180.0, 180.0, unit="deg", description="Follow Me: angle about the target from "
          "its course (0 = in front, 90 = right, 180 = behind, -90 = left)"),
    Param("FLW_TGT_RS", 0.1, 0.0, 1.0, description="Follow Me: smoothing of the target's reports (0 = each "
          "report as it comes, towards 1 smoother and later)"),
    Param("FLW_TGT_ALT_M", 0, 0, 2, "int", "", "Follow Me: height reference: 0 = above home, 1 = above the "
          "ground (distance sensor), 2 = above the target's altitude"),
    Param("FLW_TGT_MAX_VEL", 5.0, 0.0, 20.0, unit="m/s", description="Follow Me: speed at which the follow "
          "point swings round the target when its course or FLW_TGT_FA changes"),
)
FOLLOW_SUBSCRIBES = ("follow_target",)


class FollowMe(Mode):
    """Follow Me; one instance, restarted on every activation."""

    def __init__(self, nav: NavigatorModule) -> None:
        super().__init__(nav)
        self._target_sub = nav.sub("follow_target")
        self.filter = TargetFilter()
        self.geometry = FollowGeometry()
        self.pursuit = Pursuit()
        self.z_sp = math.nan
        self.t_s = math.nan
        self.following = False
        self._said = ""
        self.target: Vec3 = (math.nan, math.nan, math.nan)
        self._seen: FollowTarget | None = None

    def on_activation(self, pos: Vec3) -> None:
        lp = self.nav.local_position
        vel = lp.velocity_ned_m_s if lp is not None else (0.0, 0.0, 0.0)
        self.filter.configure(self.nav.cfg["FLW_TGT_RS"])
        self.filter.reset()
        self.geometry = FollowGeometry()
        self.pursuit.reset((pos[0], pos[1]), (vel[0], vel[1]))
        self.z_sp = pos[2]
        self.t_s = math.nan
        self.following = False
        self._said = ""
        self._seen = self._target_sub.latest()  # a report from before the mode is not a target

    def on_deactivation(self) -> None:
        self.following = False

    def on_position_reset(self, delta: Vec3) -> bool:
        # the setpoint is where the vehicle is flying now: it moves with the estimate; the target's
        # reports are global and are placed in the new frame as they come
        p = self.pursuit.pos
        self.pursuit.pos = (p[0] + delta[0], p[1] + delta[1])
        self.z_sp += delta[2]
        if self.filter.initialised:
            fp = self.filter.pos
            self.filter.pos = (fp[0] + delta[0], fp[1] + delta[1], fp[2] + delta[2])
        return True

    def _take_reports(self, pos: Vec3, t_s: float) -> None:
        msg = self._target_sub.latest()
        if msg is None or msg is self._seen:
            return
        self._seen = msg
        local = self.nav.global_to_local(msg.lat_deg, msg.lon_deg, msg.alt_amsl_m, (math.nan,) * 3)
        if local is None:  # no global origin yet: the report cannot be placed
            return
        vel = msg.velocity_ned_m_s if all(map(math.isfinite, msg.velocity_ned_m_s)) else None
        first = not self.filter.initialised
        self.filter.update(msg.timestamp_sample_us * 1e-6, local, vel)
        if first:
            self.geometry.start((local[0], local[1]), (pos[0], pos[1]), math.radians(self.nav.cfg["FLW_TGT_FA"]))

    def _height_goal(self, pos: Vec3, target_z: float) -> float:
        cfg, nav = self.nav.cfg, self.nav
        height = cfg["FLW_TGT_HT"]
        mode = int(cfg["FLW_TGT_ALT_M"])
        if mode == ALT_TRACK_TARGET and target_z == target_z:
            return target_z - height
        lp = nav.local_position
        if mode == ALT_TERRAIN and lp is not None and lp.dist_bottom_valid and math.isfinite(lp.dist_bottom_m):
            return pos[2] + lp.dist_bottom_m - height
        return nav.home_z - height

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        nav, cfg = self.nav, self.nav.cfg
        dt = min(max(t_s - self.t_s, 0.0), 0.1) if self.t_s == self.t_s else 0.0
        self.t_s = t_s
        self._take_reports(pos, t_s)
        fresh = self.filter.age_s(t_s) <= TARGET_TIMEOUT_S
        self.following = fresh
        text = ("Follow Me: following the target" if fresh else
                "Follow Me: target lost, holding" if self.filter.initialised else "Follow Me: waiting for the target")
        if text != self._said:
            self._said = text
            self.nav.say(6, text)
        acc = max(cfg["MPC_ACC_HOR"], 0.5)
        if fresh:
            (tn, te, tz), (vn, ve, _) = self.filter.predict(t_s)
            goal = self.geometry.step(dt, (tn, te), (vn, ve), math.radians(cfg["FLW_TGT_FA"]), cfg["FLW_TGT_DST"],
                                      cfg["FLW_TGT_MAX_VEL"])
            speed = nav.cruise_speed + math.hypot(vn, ve)
            (pn, pe), (sn, se) = self.pursuit.step(dt, goal, (vn, ve), speed, acc)
            z_goal = self._height_goal(pos, tz)
            if math.dist((pos[0], pos[1]), (tn, te)) > FACE_MIN_DIST_M:
                nav.yaw_target = bearing((pos[0], pos[1]), (tn, te))
        else:  # stop where the setpoint is and hold there
            p = self.pursuit.pos
            (pn, pe), (sn, se) = self.pursuit.step(dt, p, (0.0, 0.0), nav.cruise_speed, acc)
            z_goal = self.z_sp
        vz = cfg["MPC_Z_V_AUTO_DN"]
        dz = z_goal - self.z_sp
        self.z_sp += min(max(dz, -vz * dt), vz * dt)
        an, ae = self.pursuit.acc
        nav.acc_ff = (an, ae, math.nan)
        self.target = (pn, pe, self.z_sp)
        return self.target, (sn, se, math.nan)
