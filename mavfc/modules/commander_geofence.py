"""The commander's geofence (PX4 ``navigator/geofence.cpp`` + the commander's geofence failsafe).

Two kinds of limit, both acted on with ``GF_ACTION`` (0 none, 1 warning, 2 Hold, 3 Return,
4 terminate -> Land here, 5 Land):

* the distances from home ``GF_MAX_HOR_DIST`` and ``GF_MAX_VER_DIST`` (0 = no limit);
* the stored fence areas (inclusion / exclusion polygons and circles uploaded with
  MISSION_TYPE_FENCE), from the mission store on ``geofence``, placed in the local frame around
  the estimator's origin (again whenever the fence or the origin changes) and tested with
  :mod:`mavfc.lib.geofence`.

A breach is acted on once (one STATUSTEXT and the action), and re-armed when the vehicle is back
inside ("Geofence: back inside"). Without a valid position nothing can be said, so nothing is
breached. Before arming, a vehicle outside the fence or beyond a limit is refused unless
``GF_ACTION`` is 0, as PX4's geofence arming check does (``GeofenceChecks``: any limit or custom
fence triggered with an action set).

``enabled`` (SYS_STATUS geofence "enabled") is true when ``GF_ACTION`` acts on something: a limit
or a stored area; ``breached`` clears SYS_STATUS "healthy".
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from mavfc.lib.geofence import LocalFence, place
from mavfc.msgs import NavState

if TYPE_CHECKING:
    from mavfc.modules.commander import CommanderModule
    from mavfc.modules.commander_failsafes import Failsafes

GF_ACTIONS = {2: NavState.AUTO_LOITER, 3: NavState.AUTO_RTL, 4: NavState.AUTO_LAND, 5: NavState.AUTO_LAND}


class GeofenceCheck:
    def __init__(self, commander: CommanderModule, failsafes: Failsafes) -> None:
        self.c = commander
        self.fs = failsafes
        self.breached = False
        self._fence = LocalFence()
        self._placed: tuple[int, float, float] | None = None

    def local_fence(self) -> LocalFence:
        """The stored areas in the local frame (empty without a fence or a local origin)."""
        msg = self.c._fence_t.last
        lpos = self.c._lpos_t.last
        if msg is None or not msg.shapes or lpos is None or not math.isfinite(lpos.ref_lat_deg):
            self._placed, self._fence = None, LocalFence()
            return self._fence
        key = (msg.fence_id, lpos.ref_lat_deg, lpos.ref_lon_deg)
        if key != self._placed:
            self._placed, self._fence = key, place(msg.shapes, lpos.ref_lat_deg, lpos.ref_lon_deg)
        return self._fence

    @property
    def enabled(self) -> bool:
        cfg = self.c.cfg
        if not cfg["GF_ACTION"]:
            return False
        if cfg["GF_MAX_HOR_DIST"] > 0 or cfg["GF_MAX_VER_DIST"] > 0:
            return True
        msg = self.c._fence_t.last
        return msg is not None and bool(msg.shapes)

    def violation(self) -> str:
        """Why the vehicle is outside now ("" inside, or when no position says where it is)."""
        c, cfg = self.c, self.c.cfg
        lpos, home = c._lpos_t.last, c._home
        if lpos is None or not c._position_valid():
            return ""
        n, e, d = lpos.position_ned_m
        if home is not None:
            hn, he, hd = home.position_ned_m
            hor, up = math.hypot(n - hn, e - he), hd - d
            if 0 < cfg["GF_MAX_HOR_DIST"] < hor:
                return f"geofence: {hor:.1f} m from home (GF_MAX_HOR_DIST {cfg['GF_MAX_HOR_DIST']:g})"
            if 0 < cfg["GF_MAX_VER_DIST"] < up:
                return f"geofence: {up:.1f} m above home (GF_MAX_VER_DIST {cfg['GF_MAX_VER_DIST']:g})"
        why = self.local_fence().violation(n, e)
        return f"geofence: {why}" if why else ""

    def prearm_failure(self) -> str:
        if not self.enabled:
            return ""
        why = self.violation()
        return f"Preflight Fail: vehicle outside geofence ({why.removeprefix('geofence: ')})" if why else ""

    def step(self, act: bool) -> None:
        """Act once per breach, re-armed back inside; ``act`` False (disarmed): only track."""
        c = self.c
        if not self.enabled or not c._position_valid():
            self.breached = False  # nothing to enforce, or no position to say where the vehicle is
            return
        why = self.violation()
        if why and not self.breached:
            self.breached = True
            action = int(c.cfg["GF_ACTION"])
            if act and action in GF_ACTIONS:
                self.fs.act(GF_ACTIONS[action], why)
            elif act:
                c.say(4, f"Warning: {why}")
        elif not why and self.breached:
            self.breached = False
            if act:
                c.say(6, "Geofence: back inside")
