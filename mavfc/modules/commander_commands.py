"""The commander's command gate: what each vehicle command asks of the vehicle's state, beside
the commander (:mod:`.commander`) that owns that state.

A command reaches here after its arguments passed :mod:`mavfc.lib.command_checks` (the first
gate). Each handler returns None (accepted: the change is made, through the commander's own
``set_armed`` / ``set_nav`` / home) or the refusal, having changed nothing; ``decide`` sends exactly
one answer and, only for an accepted command, the ``vehicle_command_accepted`` record the other
modules act on. Why a file of its own: the table grows with every supported command, the
commander's state machine and failsafes do not.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from mavfc.lib.command_checks import Limits, Verdict, check_arguments
from mavfc.modules.navigator import CRUISE_SPEED_PARAM, TAKEOFF_ALT_PARAM
from mavfc.msgs import CommandId, CommandResult, NavState, VehicleCommand

if TYPE_CHECKING:
    from mavfc.modules.commander import CommanderModule

FORCE_MAGIC = 21196.0  # param2 of ARM_DISARM: force (MAVSDK kill / arm_force)
FORCE_ARM_QGC = 2989.0  # QGC's force-arm param2
GPS_IN_USE_US = 1_000_000  # a 3-D fix this recent: the estimator fuses GPS, whose origin stays


class CommandGate:
    """The commander's second gate (state), one handler per :class:`CommandId`."""

    def __init__(self, commander: CommanderModule) -> None:
        self.c = commander
        self._table = self._handlers()

    def _limits(self) -> Limits:
        c = self.c
        lpos = c._lpos_t.last
        origin = None
        if lpos is not None and lpos.xy_valid and math.isfinite(lpos.ref_lat_deg):
            origin = (lpos.ref_lat_deg, lpos.ref_lon_deg, lpos.ref_alt_amsl_m)
        home_alt = c._home.alt_amsl_m if c._home is not None else math.nan
        m = c._mission_t.last
        return Limits(CRUISE_SPEED_PARAM.min, CRUISE_SPEED_PARAM.max, TAKEOFF_ALT_PARAM.min,
                      TAKEOFF_ALT_PARAM.max, home_alt, origin, len(m.items) if m is not None else 0)

    @staticmethod
    def _refuse(why: str) -> Verdict | None:
        return Verdict(CommandResult.DENIED, why) if why else None

    def _cmd_arm(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        force = cmd.param2 == FORCE_MAGIC or (cmd.param1 == 1.0 and cmd.param2 == FORCE_ARM_QGC)
        if cmd.param1 == 1.0:
            if not c.armed and not force and c.cfg["COM_ARM_CHK"]:
                why = c.prearm_failure()
                if why:
                    return Verdict(CommandResult.DENIED, why)
            c.set_armed(True, "command")
        else:
            if c.armed and not force and c._in_air():
                return Verdict(CommandResult.DENIED, "Disarm refused: vehicle in air")
            c.set_armed(False, "command")
        return None

    def _cmd_set_mode(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        assert cmd.nav_state is not None  # the argument check refuses a missing mode
        if cmd.from_nav_state is not None and cmd.from_nav_state != c.nav:
            # a mode's own request that a newer mode change overtook (a client switched to Follow Me
            # while takeoff was finishing): stale, refused without a word (nobody waits for it)
            return Verdict(CommandResult.DENIED, "")
        return self._refuse(c.set_nav(cmd.nav_state))

    def _cmd_nav(self, nav: NavState, need_armed: bool):  # type: ignore[no-untyped-def]
        c = self.c

        def handler(cmd: VehicleCommand) -> Verdict | None:
            if need_armed and not c.armed:
                return Verdict(CommandResult.DENIED, f"{nav.name}: arm first")
            return self._refuse(c.set_nav(nav))
        return handler

    def _cmd_accept(self, cmd: VehicleCommand) -> Verdict | None:
        return None

    def _cmd_set_home(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        if cmd.param1 == 1.0:
            c._set_home(yaw_deg=cmd.param4)
        else:
            c._set_home(cmd.param5, cmd.param6, cmd.param7, cmd.param4)
        return None

    def _cmd_reposition(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        if not c.armed:
            return Verdict(CommandResult.DENIED, "Reposition: arm first")
        return self._refuse(c.set_nav(NavState.AUTO_LOITER))

    def _cmd_orbit(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        if not c.armed:
            return Verdict(CommandResult.DENIED, "Orbit: arm first")
        return self._refuse(c.set_nav(NavState.ORBIT))

    def _cmd_global_origin(self, cmd: VehicleCommand) -> Verdict | None:
        """SET_GPS_GLOBAL_ORIGIN, for flight without GPS: as PX4's EKF2, only while GPS is not in use
        (no 3-D fix in the last second). In flight an origin may be given, not moved: home, the
        fence and the mission were placed with the one in force (a home set before any origin gets
        its geodetic position when one appears, :mod:`mavfc.lib.home`)."""
        c = self.c
        gps = c._gps_sub.latest()
        if gps is not None and gps.fix_type >= 3 and c.clock.now_us() - gps.timestamp_us < GPS_IN_USE_US:
            return Verdict(CommandResult.DENIED, "Global origin: GPS in use")
        lpos = c._lpos_t.last
        if c.armed and lpos is not None and math.isfinite(lpos.ref_lat_deg):
            return Verdict(CommandResult.DENIED, "Global origin: cannot move it in flight")
        return None

    def _cmd_reboot(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        return Verdict(CommandResult.DENIED, "Reboot refused: armed") if c.armed else None

    def _cmd_actuator_test(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        what = "Motor test" if cmd.command == CommandId.MOTOR_TEST else "Actuator test"
        if c.armed or c._in_air():
            return Verdict(CommandResult.DENIED, f"{what} refused: {'armed' if c.armed else 'in flight'}")
        if not c.cfg["COM_MOT_TEST_EN"]:
            return Verdict(CommandResult.DENIED, f"{what} disabled (COM_MOT_TEST_EN)")
        return None

    def _cmd_calibration(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        if c.armed or c._in_air():  # PX4: TEMPORARILY_REJECTED while armed
            return Verdict(CommandResult.TEMPORARILY_REJECTED, "Calibration refused: armed")
        return None

    def _cmd_inject_failure(self, cmd: VehicleCommand) -> Verdict | None:
        c = self.c
        if not c.cfg["SYS_FAILURE_EN"]:
            return Verdict(CommandResult.DENIED, "Failure injection disabled (SYS_FAILURE_EN = 0)")
        return None

    def _handlers(self):  # type: ignore[no-untyped-def]
        return {
            CommandId.ARM_DISARM: self._cmd_arm,
            CommandId.SET_MODE: self._cmd_set_mode,
            CommandId.TAKEOFF: self._cmd_nav(NavState.AUTO_TAKEOFF, True),
            CommandId.LAND: self._cmd_nav(NavState.AUTO_LAND, True),
            CommandId.RETURN: self._cmd_nav(NavState.AUTO_RTL, True),
            CommandId.MISSION_START: self._cmd_nav(NavState.AUTO_MISSION, False),
            CommandId.REPOSITION: self._cmd_reposition,
            CommandId.ORBIT: self._cmd_orbit,
            CommandId.CHANGE_SPEED: self._cmd_accept,
            CommandId.SET_HOME: self._cmd_set_home,
            CommandId.SET_MISSION_CURRENT: self._cmd_accept,
            CommandId.REBOOT_SHUTDOWN: self._cmd_reboot,
            CommandId.MOTOR_TEST: self._cmd_actuator_test,
            CommandId.ACTUATOR_TEST: self._cmd_actuator_test,
            CommandId.PREFLIGHT_CALIBRATION: self._cmd_calibration,
            CommandId.INJECT_FAILURE: self._cmd_inject_failure,
            # a Region of Interest is accepted in any state, as PX4's navigator does: a mission faces it
            CommandId.ROI_LOCATION: self._cmd_accept,
            CommandId.ROI_NONE: self._cmd_accept,
            CommandId.SET_GLOBAL_ORIGIN: self._cmd_global_origin,
        }

    def decide(self, cmd: VehicleCommand) -> CommandResult:
        """Answer one command (exactly one ack); publish it as accepted only if it was."""
        c = self.c
        handler = self._table.get(cmd.command)
        verdict = check_arguments(cmd, self._limits()) if handler is not None else \
            Verdict(CommandResult.UNSUPPORTED, "")
        if verdict is None:
            verdict = handler(cmd)
        if verdict is None:
            c._ack(cmd, CommandResult.ACCEPTED)
            return CommandResult.ACCEPTED
        c._ack(cmd, verdict.result, verdict.reason)
        return verdict.result
