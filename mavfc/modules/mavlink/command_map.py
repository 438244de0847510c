"""MAV_CMD wire ids and arguments -> the typed :class:`~mavfc.msgs.VehicleCommand` the commander decides.

This is the one place where PX4's wire numbers for vehicle commands are known (with
:mod:`.modes` for the custom-mode bytes). Everything behind it speaks :class:`CommandId` and
:class:`NavState`, so no module can misread a wire number or check it its own way.

The edge only *translates*: it never judges whether a command is wise. What it cannot translate
(an id we do not implement, a mode we do not have, a COMMAND_INT frame we cannot place) is answered
here, because there is nothing typed to hand on; such an answer never changes anything. Everything
else, NaN and out-of-range arguments included, goes to the commander unchanged, which answers it.

Translation rules:

* COMMAND_INT x/y arrive as degE7 (global frames); an altitude in a relative frame (3, 6) becomes
  AMSL by adding home's altitude, so the bus always carries degrees and AMSL metres. Except
  DO_ORBIT: its altitude is AMSL whatever the frame says, as PX4's orbit task reads it (MAVSDK
  4.1's ``action.do_orbit`` sends its *absolute* altitude with frame 3).
* DO_SET_ROI and NAV_ROI (deprecated) become DO_SET_ROI_LOCATION or DO_SET_ROI_NONE by their
  param1 (MAV_ROI); the other MAV_ROI kinds are UNSUPPORTED.
* DO_SET_MISSION_CURRENT and MISSION_START carry MAVLink seqs; the mission store maps them to the
  navigator's local index (speed items fold, jumps unroll). A seq outside the stored mission
  becomes -1, which the commander refuses.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.modes import decode_do_set_mode
from mavfc.msgs import NAN, CommandId, NavState

WIRE_TO_COMMAND: dict[int, CommandId] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: CommandId.ARM_DISARM,
    M.MAV_CMD_DO_SET_MODE: CommandId.SET_MODE,
    M.MAV_CMD_NAV_TAKEOFF: CommandId.TAKEOFF,
    M.MAV_CMD_NAV_LAND: CommandId.LAND,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH: CommandId.RETURN,
    M.MAV_CMD_DO_REPOSITION: CommandId.REPOSITION,
    M.MAV_CMD_DO_ORBIT: CommandId.ORBIT,
    M.MAV_CMD_DO_CHANGE_SPEED: CommandId.CHANGE_SPEED,
    M.MAV_CMD_DO_SET_HOME: CommandId.SET_HOME,
    M.MAV_CMD_MISSION_START: CommandId.MISSION_START,
    M.MAV_CMD_DO_SET_MISSION_CURRENT: CommandId.SET_MISSION_CURRENT,
    M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: CommandId.REBOOT_SHUTDOWN,
    M.MAV_CMD_DO_MOTOR_TEST: CommandId.MOTOR_TEST,
    M.MAV_CMD_ACTUATOR_TEST: CommandId.ACTUATOR_TEST,
    M.MAV_CMD_PREFLIGHT_CALIBRATION: CommandId.PREFLIGHT_CALIBRATION,
    M.MAV_CMD_INJECT_FAILURE: CommandId.INJECT_FAILURE,
    M.MAV_CMD_DO_SET_ROI_LOCATION: CommandId.ROI_LOCATION,
    M.MAV_CMD_DO_SET_ROI_NONE: CommandId.ROI_NONE,
}
# The deprecated forms say with param1 (MAV_ROI) which ROI they set; PX4 still takes both.
_ROI_BY_MODE = {M.MAV_CMD_DO_SET_ROI, M.MAV_CMD_NAV_ROI}

# Commands whose param5..7 are a location (COMMAND_INT frames matter for these only).
_LOCATED = {CommandId.TAKEOFF, CommandId.LAND, CommandId.REPOSITION, CommandId.SET_HOME, CommandId.ORBIT,
            CommandId.ROI_LOCATION}
_AMSL_FRAMES = {M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT}
_RELATIVE_FRAMES = {M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
_SEQ_COMMANDS = {CommandId.SET_MISSION_CURRENT, CommandId.MISSION_START}


class Translated(NamedTuple):
    """Typed arguments for the bus, or ``result`` (a MAV_RESULT) when there is nothing to hand on."""

    command: CommandId | None
    params: tuple[float, float, float, float, float, float, float]
    nav_state: NavState | None = None
    result: int = M.MAV_RESULT_ACCEPTED
    reason: str = ""


def _refused(result: int, reason: str) -> Translated:
    return Translated(None, (NAN,) * 7, None, result, reason)  # type: ignore[arg-type]


def _set_mode(p1: float, p2: float, p3: float) -> Translated | NavState | None:
    """The NavState DO_SET_MODE asks for; None when the mode is missing (the commander refuses it)."""
    if not (math.isfinite(p1) and math.isfinite(p2)) or (p3 == p3 and not math.isfinite(p3)):
        return None
    if p2 < 0 or p2 >= 2**32 or p1 < 0 or p1 > 255:
        return _refused(M.MAV_RESULT_UNSUPPORTED, "Set mode: unknown mode")
    if p2 <= 255 and not (int(p1) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
        return _refused(M.MAV_RESULT_UNSUPPORTED, "Set mode: only custom (PX4) modes")
    if p3 == p3 and not 0 <= p3 <= 255:
        return _refused(M.MAV_RESULT_UNSUPPORTED, "Set mode: unknown mode")
    nav = decode_do_set_mode(p1, p2, p3)
    if nav is None:
        return _refused(M.MAV_RESULT_UNSUPPORTED, f"Set mode: unknown mode {int(p2)}/{p3:.0f}")
    return nav


def _roi_by_mode(p1: float) -> CommandId | Translated:
    """DO_SET_ROI / NAV_ROI: MAV_ROI_LOCATION and MAV_ROI_NONE are the two we fly (the location
    in param5..7 as DO_SET_ROI_LOCATION has it); the next waypoint, a mission index or a target
    system are not implemented."""
    if p1 == M.MAV_ROI_LOCATION:
        return CommandId.ROI_LOCATION
    if p1 == M.MAV_ROI_NONE:
        return CommandId.ROI_NONE
    return _refused(M.MAV_RESULT_UNSUPPORTED, "ROI: only a location or none")


def translate(wire_command: int, params: tuple[float, ...], frame: int | None,
              home_alt_amsl_m: float, index_for_seq: Callable[[int], int] | None) -> Translated:
    """One COMMAND_LONG (``frame`` None) or COMMAND_INT (x/y already in degrees) -> typed."""
    command = WIRE_TO_COMMAND.get(wire_command)
    if wire_command in _ROI_BY_MODE:
        command = _roi_by_mode(params[0])
        if isinstance(command, Translated):
            return command
    if command is None:
        return _refused(M.MAV_RESULT_UNSUPPORTED, "")
    p = list(params)
    nav: NavState | None = None
    if command == CommandId.SET_MODE:
        got = _set_mode(p[0], p[1], p[2])
        if isinstance(got, Translated):
            return got
        nav = got
    if frame is not None and command in _LOCATED:
        if frame in _RELATIVE_FRAMES and command != CommandId.ORBIT:
            if math.isfinite(p[6]):
                if not math.isfinite(home_alt_amsl_m):
                    return _refused(M.MAV_RESULT_TEMPORARILY_REJECTED, "Relative altitude: no home yet")
                p[6] += home_alt_amsl_m
        elif frame not in _AMSL_FRAMES and frame not in _RELATIVE_FRAMES:
            return _refused(M.MAV_RESULT_UNSUPPORTED, f"Command {wire_command}: frame {frame} not supported")
    if command in _SEQ_COMMANDS and index_for_seq is not None:
        for i in (0, 1) if command == CommandId.MISSION_START else (0,):  # first (and last) item
            seq = p[i]
            if math.isfinite(seq) and not (i == 1 and seq == 0):  # MISSION_START last = 0: not given
                p[i] = float(index_for_seq(int(seq))) if seq == int(seq) and seq >= 0 else -1.0
    return Translated(command, tuple(p), nav)  # type: ignore[arg-type]
