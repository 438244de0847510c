"""PX4 flight-mode encoding on the wire (HEARTBEAT.custom_mode, DO_SET_MODE, SET_MODE).

MAVSDK and QGroundControl pick their PX4 behaviour from ``autopilot = MAV_AUTOPILOT_PX4`` and then
read the mode from ``custom_mode`` = main << 16 | sub << 24 (PX4 ``px4_custom_mode.h``). We map our
:class:`~mavfc.msgs.NavState` onto PX4's (main, sub) pairs here, in one table, and offer the
inverse so the commander can decode DO_SET_MODE without knowing the byte layout.
"""

from __future__ import annotations

from mavfc.msgs import NavState

# PX4 main modes
PX4_MAIN_MANUAL = 1
PX4_MAIN_ALTCTL = 2
PX4_MAIN_POSCTL = 3
PX4_MAIN_AUTO = 4
PX4_MAIN_ACRO = 5
PX4_MAIN_OFFBOARD = 6
PX4_MAIN_STABILIZED = 7

# PX4 POSCTL sub modes
PX4_POSCTL_ORBIT = 1

# PX4 AUTO sub modes
PX4_AUTO_READY = 1
PX4_AUTO_TAKEOFF = 2
PX4_AUTO_LOITER = 3
PX4_AUTO_MISSION = 4
PX4_AUTO_RTL = 5
PX4_AUTO_LAND = 6
PX4_AUTO_FOLLOW_TARGET = 8

NAV_TO_PX4: dict[NavState, tuple[int, int]] = {
    NavState.MANUAL: (PX4_MAIN_MANUAL, 0),
    NavState.ACRO: (PX4_MAIN_ACRO, 0),
    NavState.STABILIZED: (PX4_MAIN_STABILIZED, 0),
    NavState.ALTCTL: (PX4_MAIN_ALTCTL, 0),
    NavState.POSCTL: (PX4_MAIN_POSCTL, 0),
    NavState.AUTO_TAKEOFF: (PX4_MAIN_AUTO, PX4_AUTO_TAKEOFF),
    NavState.AUTO_LOITER: (PX4_MAIN_AUTO, PX4_AUTO_LOITER),
    NavState.AUTO_MISSION: (PX4_MAIN_AUTO, PX4_AUTO_MISSION),
    NavState.AUTO_RTL: (PX4_MAIN_AUTO, PX4_AUTO_RTL),
    NavState.AUTO_LAND: (PX4_MAIN_AUTO, PX4_AUTO_LAND),
    NavState.OFFBOARD: (PX4_MAIN_OFFBOARD, 0),
    # PX4 reports its DESCEND (land without position) as AUTO.LAND (get_px4_custom_mode); a client
    # asking for AUTO.LAND gets Land, which the commander refuses without a position.
    NavState.AUTO_DESCEND: (PX4_MAIN_AUTO, PX4_AUTO_LAND),
    NavState.ORBIT: (PX4_MAIN_POSCTL, PX4_POSCTL_ORBIT),
    NavState.AUTO_FOLLOW_TARGET: (PX4_MAIN_AUTO, PX4_AUTO_FOLLOW_TARGET),
}
_PX4_TO_NAV = {v: k for k, v in NAV_TO_PX4.items() if k != NavState.AUTO_DESCEND}

# MAV_MODE_FLAG bits PX4 sets per mode (mavlink_messages.cpp get_mavlink_navigation_mode); clients
# do not rely on them, but matching PX4 keeps QGC's and MAVSDK's "generic" paths happy too.
_MANUAL_INPUT, _STABILIZE, _GUIDED, _AUTO = 64, 16, 8, 4
_AUTO_FLAGS = _AUTO | _STABILIZE | _GUIDED
NAV_BASE_FLAGS: dict[NavState, int] = {
    NavState.MANUAL: _MANUAL_INPUT | _STABILIZE,
    NavState.ACRO: _MANUAL_INPUT,
    NavState.STABILIZED: _MANUAL_INPUT | _STABILIZE,
    NavState.ALTCTL: _MANUAL_INPUT | _STABILIZE,
    NavState.POSCTL: _MANUAL_INPUT | _STABILIZE | _GUIDED,
    NavState.AUTO_TAKEOFF: _AUTO_FLAGS,
    NavState.AUTO_LOITER: _AUTO_FLAGS,
    NavState.AUTO_MISSION: _AUTO_FLAGS,
    NavState.AUTO_RTL: _AUTO_FLAGS,
    NavState.AUTO_LAND: _AUTO_FLAGS,
    NavState.OFFBOARD: _AUTO_FLAGS,
    NavState.AUTO_DESCEND: _AUTO_FLAGS,
    NavState.ORBIT: _MANUAL_INPUT | _STABILIZE | _GUIDED,
    NavState.AUTO_FOLLOW_TARGET: _AUTO_FLAGS,
}


def px4_custom_mode(nav: NavState) -> int:
    """HEARTBEAT.custom_mode for a NavState (main in byte 2, sub in byte 3)."""
    main, sub = NAV_TO_PX4.get(nav, (PX4_MAIN_MANUAL, 0))
    return (main << 16) | (sub << 24)


def split_custom_mode(custom_mode: int) -> tuple[int, int]:
    """(main, sub) from a 32-bit PX4 custom_mode."""
    return (int(custom_mode) >> 16) & 0xFF, (int(custom_mode) >> 24) & 0xFF


def nav_state_from_px4(main: int, sub: int = 0) -> NavState | None:
    """The NavState a DO_SET_MODE (main, sub) asks for, or None for modes we do not have.

    AUTO with no sub mode or READY (PX4 uses it on the ground) is Hold (AUTO_LOITER). POSCTL with
    the ORBIT sub mode is the orbit (with PX4's defaults when no DO_ORBIT was given)."""
    if main == PX4_MAIN_AUTO and sub in (0, PX4_AUTO_READY):
        return NavState.AUTO_LOITER
    if main == PX4_MAIN_POSCTL and sub == PX4_POSCTL_ORBIT:
        return NavState.ORBIT
    if main != PX4_MAIN_AUTO:
        sub = 0
    return _PX4_TO_NAV.get((int(main), int(sub)))


def decode_do_set_mode(param1: float, param2: float, param3: float) -> NavState | None:
    """NavState from DO_SET_MODE params (NaN-safe). Also accepts param2 > 255 as the full 32-bit
    custom_mode, which is what QGC sends to ArduPilot-style vehicles."""
    if param2 != param2:  # NaN
        return None
    p2 = int(param2)
    if p2 > 255:
        return nav_state_from_px4(*split_custom_mode(p2))
    sub = 0 if param3 != param3 else int(param3)
    return nav_state_from_px4(p2, sub)
