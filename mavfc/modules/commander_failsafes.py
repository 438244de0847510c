"""The commander's failsafes (PX4's failsafe checks), kept beside the commander that owns the mode.

Each failsafe watches one input, acts once when it trips (a mode change through the commander's
own ``set_nav``, never a command), says so in a STATUSTEXT, and re-arms when the input returns.
The pilot takes over by selecting a mode: the failsafe does not fight a later mode change.

Precedence when several fire at once. PX4's failsafe state machine (commander/failsafe/
framework.h) ranks the *actions*, not the causes: None < Warn < fallback to Position / Altitude /
Stabilized < Hold < Return < Land < Descend < Disarm < Terminate, and the most severe active one
wins. Here each failsafe acts on its own edge, in this order within one commander step, and
``act`` never replaces a stricter action by a milder one (Hold < Return < Land < Descend):

1. sensor failures (:mod:`mavfc.modules.commander_sensor_failsafes`): a failed gyro terminates
   (or lands, ``CBRK_FLIGHTTERM``), a failed accelerometer lands; evaluated first because nothing
   ranks above Terminate and a disarmed vehicle skips the rest;
2. estimate loss (POSCTL -> ALTCTL or Land; AUTO modes -> Land -> Descend: nothing that needs a
   position can fly without one),
3. geofence (GF_ACTION; :mod:`mavfc.modules.commander_geofence`), 4. RC loss, 5. GCS link loss,
6. battery (low warns; critical/emergency Return or Land), 7. offboard setpoint loss (Hold or Land).

User takeover, as PX4: a mode the pilot selects after a failsafe is kept (the failsafe acted once
and does not fight it), but a mode that cannot run is refused (PX4 falls back from it); a *new*
failsafe acts again (PX4 clears the takeover when an action of Hold or above is added).
Termination cannot be taken over: the vehicle is disarmed and pre-arm refuses while the gyro is
failed. Not mirrored: PX4's ``COM_FAIL_ACT_T`` Hold delay before the action (we act at once, as
PX4 with ``COM_FAIL_ACT_T`` = 0), and PX4's notice for a cause subsumed by a stricter action.

Parameters are PX4's names and meanings; the defaults follow PX4 where a joystick-only SIL allows.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mavfc.modules.commander_geofence import GeofenceCheck
from mavfc.msgs import NavState
from mavfc.params import Param

if TYPE_CHECKING:
    from mavfc.modules.commander import CommanderModule

FAILSAFE_PARAMS: tuple[Param, ...] = (
    Param("NAV_DLL_ACT", 0, 0, 3, "int", "", "GCS link loss action: 0 = none, 1 = Hold, 2 = Return, 3 = Land"),
    Param("COM_DL_LOSS_T", 10.0, 1.0, 300.0, unit="s", description="GCS heartbeat loss timeout (wall time)"),
    Param("COM_LOW_BAT_ACT", 0, 0, 3, "int", "", "Battery failsafe: 0 = warn, 1 = Return at critical, "
          "2 = Land at critical, 3 = Return at critical, Land at emergency"),
    Param("BAT_LOW_THR", 0.15, 0.05, 0.5, unit="", description="Low battery: warning below this charge"),
    Param("BAT_CRIT_THR", 0.07, 0.02, 0.5, unit="", description="Critical battery charge"),
    Param("BAT_EMERGEN_THR", 0.05, 0.01, 0.5, unit="", description="Emergency battery charge"),
    Param("NAV_RCL_ACT", 2, 0, 3, "int", "", "RC loss action: 0 = none, 1 = Hold, 2 = Return, 3 = Land"),
    Param("COM_RC_LOSS_T", 0.5, 0.1, 35.0, unit="s", description="RC (MANUAL_CONTROL / RC_CHANNELS_OVERRIDE) "
          "loss timeout (wall time)"),
    Param("COM_RCL_EXCEPT", 0, 0, 7, "int", "", "Modes without RC-loss action (bits): 1 = Mission, 2 = Hold, "
          "4 = Offboard"),
    Param("COM_POS_FS_EPH", 5.0, 0.0, 1000.0, unit="m", description="Position failsafe: the estimate counts as "
          "lost when its horizontal accuracy (eph) is worse than this (0 = only the estimator's own flag)"),
    Param("COM_POSCTL_NAVL", 0, 0, 1, "int", "", "Position loss in POSCTL: 0 = Altitude mode, 1 = Land"),
    Param("GF_ACTION", 2, 0, 5, "int", "", "Geofence breach: 0 = none, 1 = warning, 2 = Hold, 3 = Return, "
          "4 = terminate (not supported: Land), 5 = Land"),
    Param("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, unit="m", description="Geofence: max horizontal distance from "
          "home (0 = no limit)"),
    Param("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, unit="m", description="Geofence: max height above home "
          "(0 = no limit)"),
)

_ACTIONS = {1: NavState.AUTO_LOITER, 2: NavState.AUTO_RTL, 3: NavState.AUTO_LAND}
_RCL_EXCEPT_BITS = {NavState.AUTO_MISSION: 1, NavState.AUTO_LOITER: 2, NavState.OFFBOARD: 4}
# PX4's action ranking (failsafe/framework.h): a failsafe never replaces a stricter action by a milder one.
_STRICTNESS = {NavState.AUTO_LOITER: 1, NavState.AUTO_RTL: 2, NavState.AUTO_LAND: 3, NavState.AUTO_DESCEND: 4}
# The AUTO modes that fly on a position: without one they fall back to Land, else Descend (PX4).
_AUTO_POSITION_MODES = {NavState.AUTO_TAKEOFF, NavState.AUTO_LOITER, NavState.AUTO_MISSION, NavState.AUTO_RTL,
                        NavState.AUTO_LAND, NavState.AUTO_FOLLOW_TARGET, NavState.ORBIT}


class Failsafes:
    """State of each failsafe; ``step`` runs them in precedence order."""

    def __init__(self, commander: CommanderModule) -> None:
        self.c = commander
        self._dl_lost = False
        self._bat_level = 0  # 0 ok, 1 low, 2 critical, 3 emergency (only ever rises while armed)
        self._rc_seen_gen = -1
        self._rc_last_peer_us: int | None = None  # None: no RC ever (a GCS-only vehicle)
        self._rc_lost = False
        self._pos_lost = False
        self.geofence = GeofenceCheck(commander, self)

    # ------------------------------------------------------------------ the action
    def act(self, nav: NavState, why: str) -> None:
        """Switch to ``nav`` for ``why``, unless landed or already doing something as strict. A mode
        that cannot run (no position) falls back as PX4's does: to Land, and without a position to
        Descend, which always can."""
        c = self.c
        land = c._land_t.last
        if land is not None and land.landed:
            c.say(4, f"Failsafe: {why} (on the ground, no action)")
            return
        if _STRICTNESS.get(c.nav, 0) > _STRICTNESS.get(nav, 0) >= 1:
            # something stricter is running (Return over Hold, Land over Return): say so, as PX4 does
            c.say(4, f"Failsafe: {why} ({c.nav.name.replace('AUTO_', '').lower()} continues)")
            return
        before = c.nav
        for choice in dict.fromkeys((nav, NavState.AUTO_LAND, NavState.AUTO_DESCEND)):
            if not c.set_nav(choice):
                break
        if c.nav == before == nav:
            return  # already doing it
        c.failsafe = True
        c.say(2, f"Failsafe: {why}, {c.nav.name.replace('AUTO_', '').lower()}")

    def step(self) -> None:
        self.c.sensor_failsafes.step(self)  # first: a failed IMU outranks all (commander_sensor_failsafes)
        if not self.c.armed:
            self._dl_lost = self._rc_lost = self._pos_lost = False
            self._bat_level = 0
            self._note_rc()
            self.geofence.step(act=False)
            return
        self._position()
        self.geofence.step(act=True)
        self._rc()
        self._link()
        self._battery()

    # ------------------------------------------------------------------ each failsafe
    def _position(self) -> None:
        """Estimate loss: POSCTL degrades to Altitude mode or Land (COM_POSCTL_NAVL); an AUTO mode
        (Takeoff, Hold, Mission, Return, Land, Follow Me) or the orbit to Land, and since Land needs a position too, to
        Descend (PX4's fallback chain: level, constant descent rate on the altitude estimate)."""
        c = self.c
        valid = c._position_valid()
        if valid:
            if self._pos_lost:
                self._pos_lost = False
                c.say(6, "Position estimate regained")
            return
        if self._pos_lost:
            return
        if c.nav in _AUTO_POSITION_MODES:
            self._pos_lost = True
            self.act(NavState.AUTO_LAND, "position estimate lost")
            return
        if c.nav != NavState.POSCTL:
            return
        self._pos_lost = True
        if c.cfg["COM_POSCTL_NAVL"]:
            self.act(NavState.AUTO_LAND, "position estimate lost")
            return
        c.nav = NavState.ALTCTL  # always allowed: altitude hold needs no horizontal position
        c.failsafe = True
        c.say(2, "Failsafe: position estimate lost, altitude mode")

    def _note_rc(self) -> None:
        c = self.c
        gen = c._rc_t.generation  # bus.generation("manual_control_setpoint"), without the lookup
        if gen != self._rc_seen_gen and c._rc_t.last is not None:
            self._rc_seen_gen = gen
            self._rc_last_peer_us = c.peer_clock.now_us()

    def _rc(self) -> None:
        c = self.c
        self._note_rc()
        if self._rc_last_peer_us is None:
            return  # never had RC: nothing to lose
        lost = c.peer_clock.now_us() - self._rc_last_peer_us > c.cfg["COM_RC_LOSS_T"] * 1e6
        if lost and not self._rc_lost:
            self._rc_lost = True
            act = int(c.cfg["NAV_RCL_ACT"])
            if int(c.cfg["COM_RCL_EXCEPT"]) & _RCL_EXCEPT_BITS.get(c.nav, 0):
                c.say(4, f"RC lost ({c.nav.name} is excepted by COM_RCL_EXCEPT)")
            elif act in _ACTIONS:
                self.act(_ACTIONS[act], "RC lost")
            else:
                c.say(4, "RC lost (NAV_RCL_ACT = 0: no action)")
        elif not lost and self._rc_lost:
            self._rc_lost = False
            c.say(6, "RC regained")

    def _link(self) -> None:
        c = self.c
        tel = c._tel_t.last
        if tel is None or not tel.gcs_seen:
            return
        lost = tel.gcs_heartbeat_age_s > c.cfg["COM_DL_LOSS_T"]
        if lost and not self._dl_lost:
            self._dl_lost = True
            act = int(c.cfg["NAV_DLL_ACT"])
            if act in _ACTIONS:
                self.act(_ACTIONS[act], "GCS link lost")
            else:
                c.say(4, "GCS link lost (NAV_DLL_ACT = 0: no action)")
        elif not lost and self._dl_lost:
            self._dl_lost = False
            c.say(6, "GCS link regained")

    def _battery(self) -> None:
        c = self.c
        bat = c._bat_t.last
        if bat is None:
            return
        r = bat.remaining_frac
        cfg = c.cfg
        level = 3 if r < cfg["BAT_EMERGEN_THR"] else 2 if r < cfg["BAT_CRIT_THR"] else \
            1 if r < cfg["BAT_LOW_THR"] else 0
        if level <= self._bat_level:
            return
        self._bat_level = level
        act = int(cfg["COM_LOW_BAT_ACT"])
        pct = f"{100 * r:.0f}%"
        if level == 1 or act == 0:
            c.say(4 if level == 1 else 2, f"Battery {('low', 'critical', 'emergency')[level - 1]}: {pct}")
        elif level == 2:
            self.act(NavState.AUTO_LAND if act == 2 else NavState.AUTO_RTL, f"battery critical {pct}")
        elif act in (2, 3) or level == 3:
            self.act(NavState.AUTO_LAND, f"battery emergency {pct}")
