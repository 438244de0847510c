"""Commander: the one owner of arming, the flight mode and every vehicle command (PX4 commander).

It drains ``vehicle_command`` (typed :class:`CommandId`, from the MAVLink module, the navigator,
the mission protocol, scripts), decides each one and answers it with exactly one
``vehicle_command_ack``. Only a command answered ACCEPTED is published on
``vehicle_command_accepted``; every other module acts on that topic alone, so a refused command
changes nothing anywhere. Deciding is two gates: the arguments (:mod:`mavfc.lib.command_checks`:
NaN where not optional, infinity, out of range, contradictory), then the vehicle's state (armed,
in the air, position valid, enabled by a parameter). A handler changes state only after both.

It publishes ``vehicle_status`` and the ``vehicle_control_mode`` flags that every controller obeys.
Controllers never decide the mode; the navigator asks for mode changes through ``vehicle_command``
like any other client.

Commands are idempotent (MAVSDK resends up to four times): arming an armed vehicle or selecting
the current mode is ACCEPTED again. NaN parameters mean "default" and are never compared with
magic numbers.
"""

from __future__ import annotations

import math

from mavfc.frames import global_to_local_ned, local_ned_to_global, wrap_pi
from mavfc.lib.home import update_home
from mavfc.lib.preflight import preflight_failure
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.commander_commands import CommandGate
from mavfc.modules.commander_failsafes import FAILSAFE_PARAMS, Failsafes
from mavfc.modules.commander_failure_detector import FAILURE_DETECTOR_PARAMS, FailureDetectorFailsafe
from mavfc.modules.commander_sensor_failsafes import SENSOR_FAILSAFE_PARAMS, SensorFailsafes, sensors_prearm_failure
from mavfc.msgs import (
    CommandId,
    CommandResult,
    DeviceHealth,
    HomePosition,
    NavState,
    OffboardLevel,
    VehicleCommand,
    VehicleCommandAccepted,
    VehicleCommandAck,
    VehicleControlMode,
    VehicleStatus,
)
from mavfc.params import Param

SENSOR_HEALTH_STALE_US = 2_000_000

_POSITION_MODES = {NavState.POSCTL, NavState.AUTO_TAKEOFF, NavState.AUTO_LOITER, NavState.AUTO_MISSION,
                   NavState.AUTO_RTL, NavState.AUTO_LAND, NavState.ORBIT, NavState.AUTO_FOLLOW_TARGET}
# Members read on every 50 Hz step, looked up once (an enum attribute costs about 0.1 us each time).
_AUTO_DESCEND, _AUTO_TAKEOFF, _OFFBOARD = NavState.AUTO_DESCEND, NavState.AUTO_TAKEOFF, NavState.OFFBOARD
_OB_VELOCITY = OffboardLevel.VELOCITY
_IN_FLIGHT_ONLY = {NavState.ORBIT: "Orbit", NavState.AUTO_FOLLOW_TARGET: "Follow Me"}  # no arming in them
_FLAGS: dict[tuple[NavState, bool, OffboardLevel], tuple[bool, bool, bool, bool]] = {}  # control_flags' answers


def control_flags(nav: NavState, alt_hold_in_acro: bool, offboard: OffboardLevel) -> tuple[bool, bool, bool, bool]:
    """(rates, attitude, altitude, position) enabled for a mode: the whole mode table in one place.

    Pure, and asked 50 times a second with the same arguments: the answers are kept in
    ``_FLAGS`` (an enum member's attribute lookup costs about 0.1 us, the table a microsecond)."""
    key = (nav, alt_hold_in_acro, offboard)
    flags = _FLAGS.get(key)
    if flags is None:
        flags = _FLAGS[key] = _control_flags(nav, alt_hold_in_acro, offboard)
    return flags


def _control_flags(nav: NavState, alt_hold_in_acro: bool, offboard: OffboardLevel) -> tuple[bool, bool, bool, bool]:
    if nav == NavState.ACRO:
        return True, False, alt_hold_in_acro, False
    if nav in (NavState.MANUAL, NavState.STABILIZED):
        return True, True, False, False
    if nav in (NavState.ALTCTL, NavState.AUTO_DESCEND):  # Descend: level, vertical speed, no position
        return True, True, True, False
    if nav == NavState.OFFBOARD:
        if offboard == OffboardLevel.RATES:
            return True, False, False, False
        if offboard == OffboardLevel.ATTITUDE:
            return True, True, False, False
        return True, True, True, True
    return True, True, True, True


class CommanderModule(Module):
    NAME = "commander"
    TRIGGER = None
    RATE_HZ = 50.0
    SUBSCRIBES = ("vehicle_command", "vehicle_attitude", "vehicle_local_position", "vehicle_land_detected",
                  "offboard_setpoint", "mission", "battery_status", "telemetry_status", "sensor_health",
                  "manual_control_setpoint", "geofence", "sensors_status", "sensor_gps")
    PUBLISHES = ("vehicle_status", "vehicle_control_mode", "vehicle_command_ack", "vehicle_command_accepted",
                 "home_position", "statustext")
    PARAMS = (
        Param("COM_ACRO_ALTH", 0, 0, 1, "int", "", "Altitude hold inside ACRO (the paper's rate mode + alt hold)"),
        Param("COM_DISARM_LAND", 2.0, -1.0, 20.0, unit="s", description="Auto-disarm after landing (-1 = off)"),
        Param("COM_DISARM_PRFLT", 10.0, -1.0, 60.0, unit="s", description="Auto-disarm if no takeoff (-1 = off)"),
        Param("COM_OF_LOSS_T", 1.0, 0.1, 60.0, unit="s", description="Offboard setpoint loss timeout (wall time)"),
        Param("COM_OBL_RC_ACT", 0, 0, 1, "int", "", "Offboard loss action: 0 = Hold (loiter), 1 = Land"),
        Param("COM_ARM_CHK", 1, 0, 1, "int", "", "Run pre-arm checks before arming"),
        Param("COM_MOT_TEST_EN", 1, 0, 1, "int", "", "Allow motor and actuator tests (only while disarmed "
              "and landed)"),
        Param("SYS_FAILURE_EN", 0, 0, 1, "int", "", "Allow MAV_CMD_INJECT_FAILURE (simulated failures, "
              "for testing failsafes)"),
        Param("COM_FLIGHT_UUID", 0, 0, 16_777_215, "int", "", "Flight number: counted up at every arming and "
              "kept across reboots (FLIGHT_INFORMATION's flight_uuid, as PX4)"),
        *FAILSAFE_PARAMS,
        *SENSOR_FAILSAFE_PARAMS,
        *FAILURE_DETECTOR_PARAMS,
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._cmd_sub = self.sub("vehicle_command")
        self._att_sub = self.sub("vehicle_attitude")
        self._lpos_sub = self.sub("vehicle_local_position")
        self._land_sub = self.sub("vehicle_land_detected")
        self._ob_sub = self.sub("offboard_setpoint")
        self._mission_sub = self.sub("mission")
        self._bat_sub = self.sub("battery_status")
        self._tel_sub = self.sub("telemetry_status")
        self._health_sub = self.sub("sensor_health")
        self._rc_sub = self.sub("manual_control_setpoint")
        self._fence_sub = self.sub("geofence")
        self._sensors_sub = self.sub("sensors_status")
        self._gps_sub = self.sub("sensor_gps")
        # Last values read as attributes (Subscription.live, read-only) on the 50 Hz path, where
        # latest() was called about 16 times a step: ``self._x_t.last`` is ``self._x_sub.latest()``.
        self._lpos_t, self._land_t, self._att_t = self._lpos_sub.live, self._land_sub.live, self._att_sub.live
        self._health_t, self._sensors_t, self._bat_t = self._health_sub.live, self._sensors_sub.live, \
            self._bat_sub.live
        self._mission_t, self._tel_t, self._fence_t = self._mission_sub.live, self._tel_sub.live, \
            self._fence_sub.live
        self._rc_t, self._ob_t = self._rc_sub.live, self._ob_sub.live  # also their generation (counts)
        self._status_pub = self.pub("vehicle_status")
        self._mode_pub = self.pub("vehicle_control_mode")
        self._ack_pub = self.pub("vehicle_command_ack")
        self._accepted_pub = self.pub("vehicle_command_accepted")
        self._home_pub = self.pub("home_position")
        self.armed = False
        self.nav = NavState.POSCTL
        self.failsafe = False
        self._arm_time_us = 0
        self._takeoff_time_us = 0
        self._landed_since_us = -1
        self._took_off = False
        self._offboard_level = OffboardLevel.NONE
        self._ob_seen_gen = -1
        self._ob_last_peer_us = -(10**12)
        self._home: HomePosition | None = None
        self._pf_devices: tuple[DeviceHealth, ...] | None = None  # what _pf_why was worked out for
        self._pf_why = ""
        self.gate = CommandGate(self)  # the command handlers (:mod:`.commander_commands`)
        self._failsafes = Failsafes(self)
        self.sensor_failsafes = SensorFailsafes(self)
        self.failure_detector = FailureDetectorFailsafe(self)

    def on_params(self) -> None:
        self.cfg = self.copy_params()
        self.failure_detector.on_params()

    # ------------------------------------------------------------------ helpers
    def _ack(self, cmd: VehicleCommand, result: CommandResult, reason: str = "") -> None:
        now = self.clock.now_us()
        self._ack_pub.publish(VehicleCommandAck(now, now, cmd.command, result, cmd.source_system,
                                                cmd.source_component, cmd.link_id, reason, cmd.request_id))
        if reason and result != CommandResult.ACCEPTED:
            self.say(2 if reason.startswith("Preflight Fail") else 4, reason)  # PX4: critical, QGC pops it up
        if result in (CommandResult.ACCEPTED, CommandResult.IN_PROGRESS):
            self._accepted_pub.publish(VehicleCommandAccepted(
                now, now, cmd.command, cmd.param1, cmd.param2, cmd.param3, cmd.param4, cmd.param5, cmd.param6,
                cmd.param7, cmd.source_system, cmd.source_component,
                self.nav if cmd.command == CommandId.SET_MODE else None))

    def _position_valid(self) -> bool:
        lpos = self._lpos_t.last
        if lpos is None or not (lpos.xy_valid and lpos.z_valid):
            return False
        lim = self.cfg["COM_POS_FS_EPH"]  # PX4: a position whose accuracy is worse than this is lost
        return not (lim > 0 and lpos.eph_m > lim)  # NaN eph (an estimator without one): not judged

    def _offboard_fresh(self) -> bool:
        return (self.peer_clock.now_us() - self._ob_last_peer_us) <= self.cfg["COM_OF_LOSS_T"] * 1e6

    def prearm_failure(self) -> str:
        """Empty when the vehicle may arm; else the reason (shown to the user as STATUSTEXT).

        Device health comes from the HAL's monitor on ``sensor_health``. A vehicle whose HAL has
        never published it (the SIL simulator's sensors cannot fail unless a failure is injected)
        counts as healthy; once published, a report older than ``SENSOR_HEALTH_STALE_US`` refuses
        arming, since a silent monitor proves nothing. The sensor monitor's verdict on the data
        (``sensors_status``: stalled, stale, implausible, inconsistent) refuses too."""
        now = self.clock.now_us()
        health = self._health_t.last
        if health is not None:
            if now - health.timestamp_us > SENSOR_HEALTH_STALE_US:
                return "Preflight Fail: sensor health not reported"
            why = self._device_failure(health.devices)
            if why:
                return why
        verdict = self._sensors_t.last  # the data itself (the sensor monitor)
        if verdict is not None and now - verdict.timestamp_us > SENSOR_HEALTH_STALE_US:
            return "Preflight Fail: sensor monitor not reporting"
        why = sensors_prearm_failure(verdict)
        if why:
            return why
        if self._att_t.last is None:
            return "Preflight Fail: attitude estimate missing"
        why = self.failure_detector.prearm_failure()  # on its side or back (FD_FAIL_R / FD_FAIL_P)
        if why:
            return why
        nav = self.nav
        name = _IN_FLIGHT_ONLY.get(nav)
        if name:  # PX4: entered in flight, never armed into
            return f"Arming denied: not in {name}"
        if nav in _POSITION_MODES and not self._position_valid():
            return "Preflight Fail: position estimate missing"
        if nav == _AUTO_DESCEND:
            return "Preflight Fail: Descend mode (select another mode to arm)"
        why = self._failsafes.geofence.prearm_failure()
        if why:
            return why
        bat = self._bat_t.last
        if bat is not None and bat.remaining_frac < 0.1:
            return "Preflight Fail: battery low"
        return ""

    def _device_failure(self, devices: tuple[DeviceHealth, ...]) -> str:
        """``preflight_failure(devices)``, worked out again only when the devices' health changed:
        the health module republishes the same verdicts at 10 Hz and the commander asks at 50 Hz
        (``vehicle_status``). The list is all strings, booleans and integers, so equal means the
        same text."""
        if devices != self._pf_devices:
            self._pf_why = preflight_failure(devices)
        self._pf_devices = devices  # the newest (equal) copy: the next comparison is by identity
        return self._pf_why

    # ------------------------------------------------------------------ state changes
    def set_armed(self, armed: bool, reason: str = "") -> None:
        if armed == self.armed:
            return
        self.armed = armed
        now = self.clock.now_us()
        self._takeoff_time_us = 0
        if armed:
            self._arm_time_us = now
            self._took_off = False
            self.failsafe = False
            self._update_home(arming=True)  # as PX4: home again where the vehicle arms
        self.say(6, ("Armed" if armed else "Disarmed") + (f" by {reason}" if reason else ""))
        if armed:
            self._count_flight()

    def _count_flight(self) -> None:
        """The flight's number, PX4's COM_FLIGHT_UUID + 1 at arming, saved: a parameter change, so
        every module's on_params runs (none resets flight state on an unrelated one). Last, and a
        failed save (a read-only card) only costs the number, never the arming."""
        r = self.params.set("COM_FLIGHT_UUID", (int(self.cfg["COM_FLIGHT_UUID"]) + 1) % 16_777_216)
        if not r.ok:
            self.say(4, f"Flight number not saved: {r.reason}"[:50])

    def _set_home(self, lat: float = math.nan, lon: float = math.nan, alt: float = math.nan,
                  yaw_deg: float = math.nan) -> None:
        """DO_SET_HOME: here, or at lat/lon/alt; the heading is param4 (degrees, MAVLink's unit)
        or, NaN, the vehicle's own (PX4 records it for Return's landing)."""
        lpos = self._lpos_t.last
        if lpos is None:
            return
        now = self.clock.now_us()
        yaw = wrap_pi(math.radians(yaw_deg)) if math.isfinite(yaw_deg) else lpos.heading_rad
        if math.isfinite(lat) and math.isfinite(lon):
            a = alt if math.isfinite(alt) else lpos.ref_alt_amsl_m
            ned = global_to_local_ned(lat, lon, a, lpos.ref_lat_deg, lpos.ref_lon_deg, lpos.ref_alt_amsl_m)
        else:
            ned = lpos.position_ned_m
            if math.isfinite(lpos.ref_lat_deg):
                lat, lon, alt = local_ned_to_global(ned, lpos.ref_lat_deg, lpos.ref_lon_deg, lpos.ref_alt_amsl_m)
        self._home = HomePosition(now, now, lat, lon, alt, ned, True, yaw)
        self._home_pub.publish(self._home)

    def _update_home(self, arming: bool) -> None:
        if not arming and self._home is not None and math.isfinite(self._home.lat_deg):
            return  # complete: update_home keeps it until the next arming (the usual 50 Hz step)
        home = update_home(self._home, self._lpos_t.last, self.clock.now_us(), arming=arming,
                           landed=not self._in_air())
        if home is not None:
            self._home = home
            self._home_pub.publish(home)

    def set_nav(self, nav: NavState) -> str:
        """Switch mode; returns "" or why the switch is refused."""
        if nav in _POSITION_MODES and not self._position_valid():
            return f"{nav.name}: no position estimate"
        if nav == NavState.OFFBOARD and not self._offboard_fresh():
            return "Offboard: no setpoints streaming"
        if nav == NavState.AUTO_MISSION:
            m = self._mission_t.last
            if m is None or not m.items:
                return "Mission: no mission uploaded"
        if nav != self.nav:
            self.nav = nav
            self.failsafe = False
        return ""

    def _in_air(self) -> bool:
        land = self._land_t.last
        return land is not None and not land.landed

    # ------------------------------------------------------------------ run
    def run(self) -> None:
        self._note_offboard()  # before commands: a setpoint sent just before "start offboard" counts
        for cmd in self._cmd_sub.drain():
            self.gate.decide(cmd)
        self._update_home(arming=False)  # first valid position; the geodetic part once the origin exists
        self._track_offboard()
        self._failsafes.step()
        # after the sensor failsafes: a failed gyro is named as the cause before the tumble it causes
        self.failure_detector.step(control_flags(self.nav, bool(self.cfg["COM_ACRO_ALTH"]), self._offboard_level)[1])
        self._auto_disarm()
        self._publish()

    def _note_offboard(self) -> None:
        ob = self._ob_t.last
        gen = self._ob_t.generation  # bus.generation("offboard_setpoint"), without the lookup
        if ob is not None and gen != self._ob_seen_gen:
            self._ob_seen_gen = gen
            self._ob_last_peer_us = self.peer_clock.now_us()
            self._offboard_level = ob.level

    def _track_offboard(self) -> None:
        self._note_offboard()
        if self.nav == _OFFBOARD and not self._offboard_fresh():
            action = NavState.AUTO_LAND if self.cfg["COM_OBL_RC_ACT"] else NavState.AUTO_LOITER
            what = "landing" if action == NavState.AUTO_LAND else "holding"
            self.say(4, f"Failsafe: offboard setpoints lost, {what}")
            if self.set_nav(action):
                self.nav = NavState.AUTO_LAND
            self.failsafe = True

    def _auto_disarm(self) -> None:
        land = self._land_t.last
        now = self.clock.now_us()
        if not self.armed or land is None:
            self._landed_since_us = -1
            return
        if not land.landed:
            if not self._took_off:
                self._takeoff_time_us = now
            self._took_off = True
            self._landed_since_us = -1
            return
        if self._landed_since_us < 0:
            self._landed_since_us = now
        limit = self.cfg["COM_DISARM_LAND"] if self._took_off else self.cfg["COM_DISARM_PRFLT"]
        if limit >= 0 and now - self._landed_since_us >= limit * 1e6 and (
                self._took_off or self.nav != _AUTO_TAKEOFF):
            self.set_armed(False, "auto-disarm (landed)")

    def _publish(self) -> None:
        now = self.clock.now_us()
        nav, armed, level = self.nav, self.armed, self._offboard_level
        rates, att, alt, pos = control_flags(nav, bool(self.cfg["COM_ACRO_ALTH"]), level)
        alt_hold = alt and not pos
        fence = self._failsafes.geofence
        self._status_pub.publish(VehicleStatus(now, now, armed, nav, alt_hold, self.failsafe,
                                               self._arm_time_us, not self.prearm_failure(),
                                               fence.enabled, fence.breached, self._takeoff_time_us,
                                               int(self.cfg["COM_FLIGHT_UUID"])))
        self._mode_pub.publish(VehicleControlMode(now, now, armed, rates, att, alt, pos,
                                                  nav == _OFFBOARD and level == _OB_VELOCITY))
