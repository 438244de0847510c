"""The navigator's Return and Descend modes (PX4 ``navigator/rtl*.cpp`` and the DESCEND state).

**Return** (``AUTO_RTL``) decides once, on activation, where to go and how high
(:mod:`mavfc.lib.rtl`: ``RTL_TYPE``, rally points, mission landing, the altitude cone), says so on
STATUSTEXT, then flies the phases PX4 flies:

1. *climb* straight up to the return altitude (kept if already higher);
2. *return* to the destination at that altitude (RTL_TYPE 2: along the mission path instead, at the
   items' own altitudes and the cruise speed), heading as ``MPC_YAW_MODE`` says;
3. *descend* to ``RTL_DESCEND_ALT`` above the destination (the return altitude if lower);
4. *loiter* there for ``RTL_LAND_DELAY`` seconds (-1: for ever, until the pilot takes over);
5. *land* at ``MPC_LAND_SPEED``; the commander disarms after touchdown.

The heading: the climb keeps the one Return started with. Over home or a rally point (descend,
loiter, land) the vehicle turns to the heading recorded with home (``home_position.yaw``: the
heading at arming, or DO_SET_HOME's), as PX4's ``rtl_direct`` does when weather-vaning is off,
so it lands facing the way it took off; activated within ``RTL_MIN_DIST`` of the destination it
faces that heading on the short return leg already. A mission landing keeps its own items'
headings, and a home without a recorded heading (NaN) leaves the return leg's.

Rally points come from the mission store on ``rally_points`` (global; placed here with the local
origin). Their altitude is the ground there: the return and descend heights are above it.

**Descend** (``AUTO_DESCEND``) is the landing without a horizontal position the commander falls back
to when the estimate is lost in an AUTO mode: the flight-mode manager holds the attitude level, and
this mode asks the altitude loop for a constant ``MPC_LAND_SPEED`` descent on the vertical estimate
(baro), which survives a GPS loss. The vehicle drifts with the wind, as PX4's does.

The parameters are the navigator's (``RTL_PARAMS``, declared in its ``PARAMS``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from mavfc.lib import rtl
from mavfc.lib.trajectory import LineTrajectory
from mavfc.modules.nav_mode import NAN3, Mode, leg_follower
from mavfc.msgs import NavState, Vec3
from mavfc.params import Param

if TYPE_CHECKING:
    from mavfc.modules.navigator import NavigatorModule

_Z_TOL_M = 0.3  # "at the altitude" for the climb and descend phases

RTL_PARAMS: tuple[Param, ...] = (
    Param("RTL_TYPE", 0, 0, 3, "int", "", "Return destination: 0 = closest of home and rally points, 1 = closest "
          "rally point or mission landing (else home), 2 = mission landing along the mission path (else home "
          "along it reversed), 3 = closest of home, rally points and mission landing"),
    Param("RTL_RETURN_ALT", 10.0, 0.0, 150.0, unit="m", description="Return altitude above the destination "
          "(kept if higher; lowered near it by RTL_CONE_ANG)"),
    Param("RTL_DESCEND_ALT", 5.0, 0.0, 100.0, unit="m", description="Return: loiter altitude above the "
          "destination before landing"),
    Param("RTL_LAND_DELAY", 0.0, -1.0, 300.0, unit="s", description="Return: loiter this long at "
          "RTL_DESCEND_ALT before landing (-1 = loiter, do not land)"),
    Param("RTL_MIN_DIST", 10.0, 0.5, 1000.0, unit="m", description="Return: within this distance of the "
          "destination the return altitude comes from the cone RTL_CONE_ANG"),
    Param("RTL_CONE_ANG", 45, 0, 90, "int", "deg", "Return: half-angle of the altitude cone over the "
          "destination (0 = always RTL_RETURN_ALT, 90 = only twice the acceptance radius)"),
)
RTL_SUBSCRIBES = ("rally_points",)
RTL_PUBLISHES = ("statustext",)


class Rtl(Mode):
    """Return mode (see the module docstring); one instance, re-planned on every activation."""

    def __init__(self, nav: NavigatorModule) -> None:
        super().__init__(nav)
        self._rally_sub = nav.sub("rally_points")
        self.phase = "climb"
        self.destination = rtl.Destination(rtl.HOME, (0.0, 0.0, 0.0))
        self.target: Vec3 = (0.0, 0.0, 0.0)
        self.arrival_yaw = math.nan  # the heading to land with (NaN: keep the return leg's)
        self._face_early = False  # activated within RTL_MIN_DIST: face arrival_yaw on the way too

    # ------------------------------------------------------------------ planning
    def _rally_ned(self) -> list[Vec3]:
        msg = self._rally_sub.latest()
        lp = self.nav._lpos
        if msg is None or lp is None or not math.isfinite(lp.ref_lat_deg):
            return []
        return rtl.place_rally(msg.points, lp.ref_lat_deg, lp.ref_lon_deg, lp.ref_alt_amsl_m, self.nav.home_z)

    def on_activation(self, pos: Vec3) -> None:
        cfg = self.nav.cfg
        home = self.nav.home_ned
        rtl_type = int(cfg["RTL_TYPE"])
        items = self.nav.mission.items if self.nav.mission is not None else ()
        self.path: LineTrajectory | None = None
        if rtl_type == 2 and items:
            mm = self.nav._modes.get(NavState.AUTO_MISSION)
            current = int(getattr(mm, "index", self.nav.start_index))
            points, self.destination = rtl.mission_path(items, current, home)
            self._start_path(pos, points)
        else:
            self.destination = rtl.choose_destination(rtl_type, pos, home, self._rally_ned(),
                                                      rtl.mission_landing(items))
        dest = self.destination.position_ned_m
        dist = math.hypot(pos[0] - dest[0], pos[1] - dest[1])
        h = rtl.return_height(dist, dest[2] - pos[2], cfg["RTL_RETURN_ALT"], cfg["RTL_MIN_DIST"],
                              cfg["RTL_CONE_ANG"], cfg["NAV_ACC_RAD"])
        self.return_z = dest[2] - h
        self.loiter_z = dest[2] - rtl.loiter_height(h, cfg["RTL_DESCEND_ALT"])
        home = self.nav.home
        self.arrival_yaw = math.nan
        if self.destination.kind in (rtl.HOME, rtl.RALLY) and home is not None and home.valid:
            self.arrival_yaw = home.yaw_rad  # PX4: a rally point's destination takes home's yaw too
        self._face_early = self.path is None and dist < cfg["RTL_MIN_DIST"]
        self.xy = (pos[0], pos[1])
        self.phase = "path" if self.path is not None else "climb"
        self.loiter_since_s = math.nan
        what = self.destination.kind + (f" {self.destination.index}" if self.destination.kind == rtl.RALLY else "")
        how = "along the mission" if self.path is not None else f"{dist:.0f} m, at {h:.1f} m"
        self.nav.say(6, f"RTL: to {what}, {how}")  # one STATUSTEXT (50 characters) says it all

    def _start_path(self, pos: Vec3, points: list[Vec3]) -> None:
        cfg = self.nav.cfg
        if not points:
            return
        traj = leg_follower(cfg, self.nav.cruise_speed)
        traj.set_waypoints([(p, cfg["NAV_ACC_RAD"], 0.0) for p in points])
        self.path = traj

    # ------------------------------------------------------------------ flying
    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        cfg = self.nav.cfg
        dn, de, _ = self.destination.position_ned_m
        if self.phase == "path":
            assert self.path is not None
            self.nav.wait_for_yaw(self.path, t_s)
            target = self.path.update(pos, t_s)
            k = self.path.current_index
            if k >= 0:  # the return leg faces as a mission leg does (MPC_YAW_MODE); the climb keeps it
                wp, radius, _ = self.path.waypoints[k]
                self.nav.face(pos, wp, self.path.target_velocity, radius,
                              self.arrival_yaw if self._face_early else math.nan)
            if not self.path.finished:
                self.nav.acc_ff = self.path.target_acceleration
                return target, self.path.target_velocity
            self.return_z = min(self.return_z, pos[2])  # fly the last leg at the height reached
            self.phase = "return"
        if self.phase == "climb":
            if abs(pos[2] - self.return_z) < _Z_TOL_M:
                # PX4 returns at the cruise speed: a line to the destination, not a position step
                # (which the position controller would fly at MPC_XY_VEL_MAX)
                self._start_path(pos, [(dn, de, self.return_z)])
                self.phase = "path" if self.path is not None else "return"
            return (self.xy[0], self.xy[1], self.return_z), NAN3
        if self.phase == "return":
            if math.hypot(pos[0] - dn, pos[1] - de) < cfg["NAV_ACC_RAD"]:
                self.phase = "descend"
            if self._face_early:
                self.nav.yaw_target = self.arrival_yaw
            return (dn, de, self.return_z), NAN3
        self.nav.yaw_target = self.arrival_yaw  # over the destination: its heading (NaN: keep)
        if self.phase == "descend":
            z = max(self.return_z, self.loiter_z)
            if abs(pos[2] - z) < _Z_TOL_M:
                self.phase = "loiter"
                self.loiter_since_s = t_s
            return (dn, de, z), NAN3
        if self.phase == "loiter":
            delay = cfg["RTL_LAND_DELAY"]
            if delay >= 0 and t_s - self.loiter_since_s >= delay:
                self.phase = "land"
                self.nav.say(6, "RTL: landing")
            return (dn, de, max(self.return_z, self.loiter_z)), NAN3
        return (dn, de, math.nan), (math.nan, math.nan, self.nav.land_speed(pos))


class Descend(Mode):
    """Land without a horizontal position: vertical speed only (the attitude is held level by the
    flight-mode manager, since the commander enables no position control in this mode)."""

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        return NAN3, (math.nan, math.nan, self.nav.cfg["MPC_LAND_SPEED"])

    def on_position_reset(self, delta: Vec3) -> bool:
        return True  # no position to move
