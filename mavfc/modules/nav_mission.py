"""The navigator's mission mode (AUTO.MISSION): a file of its own beside the other modes
(``nav_goto``, ``nav_orbit``, ``nav_rtl``), since it is the largest of them.

The consecutive position items (waypoint, takeoff, loiter) are one run of legs for the line
follower (:mod:`mavfc.lib.trajectory`), which flies through the waypoints PX4 would
(``MPC_XY_TRAJ_P``) and stops where PX4 stops: a hold time, an item's yaw (which it waits for,
``MIS_YAW_ERR``), ``MPC_YAW_MODE`` 4, a takeoff, a loiter (an unlimited one, NAV_LOITER_UNLIM,
for ever), the run's last item. A LAND item lands where it says, an RTL item asks for Return, an
unknown kind is skipped. A DO_CHANGE_SPEED folded into an item applies from the start of the leg
to it. While a Region of Interest is in force the vehicle faces it instead of the leg (PX4's
mission heading), and flies through waypoints as it would without one; takeoff and landing keep
their heading, as in PX4.

The Region of Interest is the navigator's (``nav.roi_ne``), as PX4's ``vehicle_roi`` is: a
DO_SET_ROI_LOCATION / DO_SET_ROI_NONE *command* sets or clears it in any mode, and so does the
mission, where its ROI items are (each item carries the ROI in force as ``roi_ned_m``): when the
item being flown carries another ROI than the one before it, a ROI item lay between them and the
mission sets that ROI. Starting (or resuming) at an item with a ROI sets it, as PX4 replays the
mission's ROI items on resume; an item without one leaves a ROI a command set. A ROI that another
mission's item set is dropped when a new mission starts.
"""

from __future__ import annotations

import math

from mavfc.lib.auto_yaw import YAW_FIRST
from mavfc.lib.heading import bearing
from mavfc.modules.nav_mode import NAN3, Mode, leg_follower
from mavfc.msgs import MissionItem, NavState, Vec3

NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 17, 19, 20, 21, 22
_POSITION_KINDS = {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_TAKEOFF}
# PX4 flies through a waypoint only if the next one is at its altitude, within NAV_MC_ALT_RAD (0.8 m
# by default; mavfc's acceptance radius is one 3-D radius, so PX4's default is used here).
FLY_THROUGH_MAX_CLIMB_M = 0.8
ROI_MIN_DIST_M = 1.0  # closer to the Region of Interest than this its bearing is noise: keep the heading


def _same_roi(a: Vec3, b: Vec3) -> bool:
    """The same horizontal ROI, or none in both (NaN)."""
    return (a[0] == b[0] and a[1] == b[1]) or (a[0] != a[0] and b[0] != b[0])


class MissionMode(Mode):
    """AUTO.MISSION: the mission's consecutive position items as one run of legs, then its LAND or
    RTL item (PX4's mission)."""

    def on_activation(self, pos: Vec3) -> None:
        self.mission_id = -1
        self.land_xy: tuple[float, float] | None = None
        self._start(pos)

    def _start(self, pos: Vec3) -> None:
        m = self.nav.mission
        if m is None:
            return
        self.mission_id = m.mission_id
        if self.nav.roi_mission not in (-1, m.mission_id):
            self.nav.roi_ne, self.nav.roi_mission = None, -1  # another mission's ROI item set it: not ours
        self.items = list(m.items)
        self.index = min(max(self.nav.start_index, 0), max(len(self.items) - 1, 0))
        self.reached = -1
        self.finished = False
        self._item_roi: Vec3 | None = None  # the ROI the last item flown carried (None: none flown yet)
        self._load_run(pos)

    def _load_run(self, pos: Vec3) -> None:
        """Feed the consecutive position items from ``index`` to the line follower."""
        self.run_start = self.index
        wps = []
        i = self.index
        while i < len(self.items) and self.items[i].kind in _POSITION_KINDS:
            it: MissionItem = self.items[i]
            p = it.position_ned_m
            if it.kind == NAV_TAKEOFF:
                p = (pos[0], pos[1], p[2])  # climb straight up over the launch point
            acc = it.acceptance_radius_m if it.acceptance_radius_m > 0 else self.nav.cfg["NAV_ACC_RAD"]
            wps.append((p, acc, it.hold_time_s))
            i += 1
        self.run_end = i
        self._speed_leg = -1
        cfg = self.nav.cfg
        self.traj = leg_follower(cfg, self.nav.cruise_speed)
        # PX4 flies through a plain waypoint; it stops where a heading has to be reached first (an
        # item's yaw, or every leg with MPC_YAW_MODE 4), at a takeoff and at a loiter
        self.traj.set_fly_through(cfg["MPC_XY_TRAJ_P"] * cfg["MPC_ACC_HOR"], FLY_THROUGH_MAX_CLIMB_M)
        yaw_first = int(cfg["MPC_YAW_MODE"]) == YAW_FIRST
        self.traj.set_waypoints(wps, stops=[k for k, it in enumerate(self.items[self.run_start:i])
                                            if yaw_first or it.kind != NAV_WAYPOINT or math.isfinite(it.yaw_rad)])

    def _track_roi(self, it: MissionItem) -> None:
        """The mission's ROI items, as the item being flown carries them: a change from the last
        item flown sets (or clears) the navigator's ROI; the first item flown sets only a ROI it has."""
        r = it.roi_ned_m
        last = self._item_roi
        if last is not None and _same_roi(r, last):
            return
        if last is not None or math.isfinite(r[0]):
            self.nav.roi_ne = (r[0], r[1]) if math.isfinite(r[0]) else None
            self.nav.roi_mission = self.mission_id
        self._item_roi = r

    def on_position_reset(self, delta: Vec3) -> bool:
        if self.land_xy is None:
            return False  # the waypoints are the mission's: the setpoint slews onto them
        self.land_xy = (self.land_xy[0] + delta[0], self.land_xy[1] + delta[1])  # land where it is
        return True

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        nav = self.nav
        if nav.mission is not None and nav.mission.mission_id != self.mission_id:
            self._start(pos)
        if nav.mission is None or not self.items:
            return pos, NAN3
        if self.land_xy is not None:
            return (self.land_xy[0], self.land_xy[1], math.nan), (math.nan, math.nan, nav.land_speed(pos))
        leg = self.traj.current_index
        if leg != self._speed_leg and self.run_start + leg < len(self.items):
            # DO_CHANGE_SPEED folded into this item: it applies from the start of the leg to it
            self._speed_leg = leg
            v = self.items[self.run_start + leg].speed_m_s
            if math.isfinite(v) and v > 0:
                nav.cruise_speed = v
        self.traj.set_cruise_speed(nav.cruise_speed)
        nav.wait_for_yaw(self.traj, t_s)
        k = self.traj.current_index
        if 0 <= k and self.run_start + k < len(self.items):
            # PX4: a waypoint with a yaw (param4) is reached once the heading is there too
            it = self.items[self.run_start + k]
            self._track_roi(it)
            # (a Region of Interest replaces the item's yaw, so there is no heading to wait for then)
            yaw = it.yaw_rad if nav.roi_ne is None else math.nan
            self.traj.keep_holding(it.kind != NAV_TAKEOFF and not nav.heading_reached(yaw))
        target = self.traj.update(pos, t_s)
        k = self.traj.current_index
        if 0 <= k and self.run_start + k < len(self.items):
            it = self.items[self.run_start + k]
            if it.kind == NAV_TAKEOFF:
                nav.yaw_target = it.yaw_rad  # a takeoff keeps its heading unless it gives one
            elif nav.roi_ne is not None:
                # a Region of Interest is in force (DO_SET_ROI_LOCATION): face it, as PX4 does,
                # whatever MPC_YAW_MODE or the item's yaw says; right over it, keep the heading
                roi = nav.roi_ne
                if math.dist(roi, (pos[0], pos[1])) > ROI_MIN_DIST_M:
                    nav.yaw_target = bearing((pos[0], pos[1]), roi)
            else:
                wp, radius, _ = self.traj.waypoints[k]
                nav.face(pos, wp, self.traj.target_velocity, radius, it.yaw_rad)
        self.index = self.run_start + min(self.traj.current_index, self.run_end - self.run_start - 1) \
            if self.run_end > self.run_start else self.index
        last = self.traj.reached_index
        if last >= 0 and self.items[self.run_start + last].kind != NAV_LOITER_UNLIM:
            # (PX4 never reports an unlimited loiter reached: it is never done)
            self.reached = self.run_start + last
        if self.traj.finished or self.run_end == self.run_start:
            nxt = self.run_end
            if nxt >= len(self.items):
                if not self.finished:
                    self.finished = True
                    self.index = len(self.items) - 1
                return target, (0.0, 0.0, 0.0)
            kind = self.items[nxt].kind
            self.index = nxt
            if kind == NAV_LAND:
                p = self.items[nxt].position_ned_m
                self.land_xy = (p[0], p[1]) if math.isfinite(p[0]) and math.isfinite(p[1]) else (pos[0], pos[1])
                self.reached = nxt
                self.finished = True  # landing is the last item: auto-disarm follows touchdown
            elif kind == NAV_RTL:
                self.reached = nxt
                self.finished = True  # the mission's last act: the RTL mode takes over
                nav.request_mode(NavState.AUTO_RTL)
            else:  # unknown kind: skip it
                self.index = nxt + 1
                self._load_run(pos)
            return target, NAN3
        self.nav.acc_ff = self.traj.target_acceleration
        return target, self.traj.target_velocity
