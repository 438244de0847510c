"""Argument checks for every vehicle command: the commander's first gate, as pure functions.

A command is refused here when its arguments alone make it wrong: an infinite value, a value out
of its range, or arguments that contradict each other (a latitude without a longitude, a first
item after the last). NaN is MAVLink's "not set" and is accepted wherever the argument is
optional. What depends on the vehicle's state (armed, in the air, position valid) is the
commander's second gate; what remains after both is safe to act on, which is why other modules
may act on accepted commands without checking again.

Positions are degrees and AMSL metres (the MAVLink module has already decoded the wire frames).
The refusal reasons follow PX4's wording where PX4 has one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from mavfc.frames import global_to_local_ned
from mavfc.msgs import CommandId, CommandResult, FailureType, FailureUnit, VehicleCommand

# The local NED frame is an azimuthal-equidistant projection about the origin; beyond ~10 km its
# distortion reaches metres, so a target further away cannot be flown accurately.
LOCAL_FRAME_MAX_HOR_M = 10_000.0
LOCAL_FRAME_MAX_VER_M = 1_000.0
MOTOR_TEST_MAX_TIMEOUT_S = 3.0  # PX4 constrains motor and actuator tests to 3 s
ORBIT_RADIUS_MIN_M = 1.0  # PX4 FlightTaskOrbit's _radius_min
ORBIT_RADIUS_MAX_M = 1000.0  # PX4 MC_ORBIT_RAD_MAX's default
ORBIT_YAW_RC_CONTROLLED = 4  # ORBIT_YAW_BEHAVIOUR_RC_CONTROLLED: no sticks in this mode
ORBIT_YAW_BEHAVIOURS = 5  # 0..5 (5 = unchanged)
QUAD_MOTORS = 4
ORIGIN_ALT_MIN_M, ORIGIN_ALT_MAX_M = -500.0, 10_000.0  # AMSL: the Dead Sea shore to well above any airfield

# What the failure injectors implement (the rest is UNSUPPORTED, as PX4 SITL answers it).
INJECTABLE: dict[FailureUnit, frozenset[FailureType]] = {
    **{u: frozenset({FailureType.OK, FailureType.OFF, FailureType.STUCK, FailureType.GARBAGE})
       for u in (FailureUnit.SENSOR_GYRO, FailureUnit.SENSOR_ACCEL, FailureUnit.SENSOR_MAG,
                 FailureUnit.SENSOR_BARO, FailureUnit.SENSOR_GPS)},
    FailureUnit.SYSTEM_MOTOR: frozenset({FailureType.OK, FailureType.OFF}),
}


class Limits(NamedTuple):
    """What the checks need to know about the vehicle (values, not parameters' names)."""

    speed_min_m_s: float  # the cruise-speed declaration's range
    speed_max_m_s: float
    takeoff_min_m: float  # the takeoff-altitude declaration's range (above home)
    takeoff_max_m: float
    home_alt_amsl_m: float  # NaN = no home yet
    origin: tuple[float, float, float] | None  # local frame origin (lat, lon, alt AMSL), None = unknown
    mission_items: int  # navigator items of the mission on the bus (0 = none)


class Verdict(NamedTuple):
    result: CommandResult
    reason: str


def _deny(reason: str) -> Verdict:
    return Verdict(CommandResult.DENIED, reason)


def _unsupported(reason: str) -> Verdict:
    return Verdict(CommandResult.UNSUPPORTED, reason)


def _is_int(v: float, lo: float, hi: float) -> bool:
    return math.isfinite(v) and v == int(v) and lo <= v <= hi


def _unset(v: float) -> bool:
    return v != v  # NaN


def _location(what: str, lat: float, lon: float, alt: float, lim: Limits, required: bool) -> Verdict | None:
    """Both or neither of lat/lon, in range, and within the local frame's reach of its origin."""
    if _unset(lat) != _unset(lon):
        return _deny(f"{what}: latitude and longitude must be given together")
    if _unset(lat):
        if required:
            return _deny(f"{what}: location missing")
        if not _unset(alt) and lim.origin is not None and abs(alt - lim.origin[2]) > LOCAL_FRAME_MAX_VER_M:
            return _deny(f"{what}: altitude {alt:.0f} m out of range")  # an altitude-only change
        return None
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        return _deny(f"{what}: invalid location")
    if lim.origin is None:
        return Verdict(CommandResult.TEMPORARILY_REJECTED, f"{what}: no position estimate")
    olat, olon, oalt = lim.origin
    n, e, _ = global_to_local_ned(lat, lon, oalt, olat, olon, oalt)
    if math.hypot(n, e) > LOCAL_FRAME_MAX_HOR_M:
        return _deny(f"{what}: location {math.hypot(n, e) / 1000:.1f} km away, too far")
    if not _unset(alt) and abs(alt - oalt) > LOCAL_FRAME_MAX_VER_M:
        return _deny(f"{what}: altitude {alt:.0f} m out of range")
    return None


def _arm(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if c.param1 not in (0.0, 1.0):
        return _deny("Arm: param1 must be 0 or 1")
    return None


def _set_mode(c: VehicleCommand, lim: Limits) -> Verdict | None:
    return _deny("Set mode: missing mode") if c.nav_state is None else None


def _takeoff(c: VehicleCommand, lim: Limits) -> Verdict | None:
    v = _location("Takeoff", c.param5, c.param6, NAN, lim, required=False)  # validated; lifts off in place
    if v is not None:
        return v
    if _unset(c.param7):
        return None  # MIS_TAKEOFF_ALT
    if not math.isfinite(lim.home_alt_amsl_m):
        return Verdict(CommandResult.TEMPORARILY_REJECTED, "Takeoff: no home position")
    h = c.param7 - lim.home_alt_amsl_m
    if not lim.takeoff_min_m <= h <= lim.takeoff_max_m:
        return _deny(f"Takeoff: altitude {h:.1f} m above home out of range "
                     f"[{lim.takeoff_min_m:g}, {lim.takeoff_max_m:g}]")
    return None


def _land(c: VehicleCommand, lim: Limits) -> Verdict | None:
    return _location("Land", c.param5, c.param6, c.param7, lim, required=False)  # lands where it is


def _no_args(c: VehicleCommand, lim: Limits) -> Verdict | None:
    return None


def _speed_ok(v: float, lim: Limits) -> bool:
    return v in (-1.0, -2.0) or lim.speed_min_m_s <= v <= lim.speed_max_m_s  # -1/-2: default


def _reposition(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not _unset(c.param1) and not _speed_ok(c.param1, lim):
        return _deny(f"Reposition: speed {c.param1:g} m/s out of range")
    if not _unset(c.param2) and not _is_int(c.param2, 0, 1):
        return _deny("Reposition: unknown flags")
    return _location("Reposition", c.param5, c.param6, c.param7, lim, required=False)


def _orbit(c: VehicleCommand, lim: Limits) -> Verdict | None:
    """MAV_CMD_DO_ORBIT: radius (signed, NaN = keep), speed, yaw behaviour, turns, centre, altitude."""
    if not _unset(c.param1) and not ORBIT_RADIUS_MIN_M <= abs(c.param1) <= ORBIT_RADIUS_MAX_M:
        return _deny(f"Orbit: radius {c.param1:g} m out of range [{ORBIT_RADIUS_MIN_M:g}, {ORBIT_RADIUS_MAX_M:g}]")
    if not _unset(c.param2) and not 0.0 < c.param2 <= lim.speed_max_m_s:
        return _deny(f"Orbit: speed {c.param2:g} m/s out of range")
    if not _unset(c.param3):
        if not _is_int(c.param3, 0, ORBIT_YAW_BEHAVIOURS):
            return _deny("Orbit: unknown yaw behaviour")
        if c.param3 == ORBIT_YAW_RC_CONTROLLED:
            return _unsupported("Orbit: RC-controlled yaw not supported")
    if not _unset(c.param4) and c.param4 < 0.0:
        return _deny("Orbit: negative number of turns")
    return _location("Orbit", c.param5, c.param6, c.param7, lim, required=False)


def _change_speed(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not _unset(c.param1) and not _is_int(c.param1, 0, 3):
        return _deny("Change speed: unknown speed type")
    if c.param1 in (2.0, 3.0):
        return _unsupported("Change speed: climb/descent speed not supported")
    if _unset(c.param2) or not _speed_ok(c.param2, lim):
        return _deny("Change speed: invalid speed")
    if not _unset(c.param3) and not (c.param3 in (-1.0, -2.0) or 0.0 <= c.param3 <= 100.0):
        return _deny("Change speed: invalid throttle")
    if c.param4 == 1.0:
        return _unsupported("Change speed: relative speed not supported")
    if not _unset(c.param4) and c.param4 != 0.0:
        return _deny("Change speed: param4 must be 0 or 1")
    return None


def _roi_location(c: VehicleCommand, lim: Limits) -> Verdict | None:
    """A location is required (the altitude is optional: a multicopter only turns towards it)."""
    return _location("ROI", c.param5, c.param6, c.param7, lim, required=True)


def _global_origin(c: VehicleCommand, lim: Limits) -> Verdict | None:
    """A complete location: the origin is not checked against the current one (it replaces it)."""
    if _unset(c.param5) or _unset(c.param6) or abs(c.param5) > 90.0 or abs(c.param6) > 180.0:
        return _deny("Global origin: invalid location")
    if _unset(c.param7) or not ORIGIN_ALT_MIN_M <= c.param7 <= ORIGIN_ALT_MAX_M:
        return _deny("Global origin: invalid altitude")
    return None


def _set_home(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not _unset(c.param1) and c.param1 not in (0.0, 1.0):
        return _deny("Set home: param1 must be 0 or 1")
    if c.param1 == 1.0:
        return None if lim.origin is not None else Verdict(CommandResult.TEMPORARILY_REJECTED,
                                                           "Set home: no position estimate")
    return _location("Set home", c.param5, c.param6, c.param7, lim, required=True)


def _item_index(what: str, v: float, lim: Limits) -> Verdict | None:
    if not _is_int(v, 0, lim.mission_items - 1):
        return _deny(f"{what}: no mission item {v:g}" if lim.mission_items else f"{what}: no mission")
    return None


def _mission_start(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not _unset(c.param1):
        v = _item_index("Mission start", c.param1, lim)
        if v is not None:
            return v
    if not _unset(c.param2) and c.param2 != 0.0:  # last item: validated; PX4 flies to the end
        v = _item_index("Mission start", c.param2, lim)
        if v is not None:
            return v
        if not _unset(c.param1) and c.param2 < c.param1:
            return _deny("Mission start: last item before first item")
    return None


def _set_mission_current(c: VehicleCommand, lim: Limits) -> Verdict | None:
    return _item_index("Set mission current", c.param1, lim)


def _reboot(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if c.param1 not in (1.0, 2.0):  # 0 = nothing for the autopilot, 3 = bootloader: not ours to do
        return _unsupported("Reboot: only reboot (1) or shutdown (2)")
    return None


def _motor_test(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not _is_int(c.param1, 1, QUAD_MOTORS):
        return _deny(f"Motor test: no motor {c.param1:g}")
    if c.param2 != 0.0:  # MOTOR_TEST_THROTTLE_PERCENT only, as PX4
        return _unsupported("Motor test: only percent throttle supported")
    if not 0.0 <= c.param3 <= 100.0:
        return _deny("Motor test: throttle out of range")
    if not 0.0 < c.param4 <= MOTOR_TEST_MAX_TIMEOUT_S:
        return _deny("Motor test: timeout out of range")
    if not (_unset(c.param5) or _is_int(c.param5, 0, 1)):
        return _unsupported("Motor test: one motor at a time")
    return None


def _actuator_test(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not (_unset(c.param1) or -1.0 <= c.param1 <= 1.0):  # NaN = stop the test
        return _deny("Actuator test: value out of range")
    if not 0.0 < c.param2 <= MOTOR_TEST_MAX_TIMEOUT_S:
        return _deny("Actuator test: timeout out of range")
    if not _is_int(c.param5, 1, QUAD_MOTORS):  # ACTUATOR_OUTPUT_FUNCTION_MOTOR1..4
        return _unsupported("Actuator test: only motors 1-4")
    return None


_CALIBRATIONS = ("gyro", "mag", "baro", None, "accel")  # param1..5; RC, airspeed, ESC: unsupported


def _calibration(c: VehicleCommand, lim: Limits) -> Verdict | None:
    values = (c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7)
    asked = [i for i, v in enumerate(values) if not _unset(v) and v != 0.0]
    if not asked:
        return _deny("Calibration: nothing to calibrate")
    if len(asked) > 1:
        return _deny("Calibration: one at a time")
    i = asked[0]
    if i >= len(_CALIBRATIONS) or _CALIBRATIONS[i] is None:
        return _unsupported("Calibration: not supported")
    if not _is_int(values[i], 1, 2 if i == 4 else 1):  # accel: 1 full, 2 level
        return _deny(f"Calibration: invalid {_CALIBRATIONS[i]} value")
    return None


def _inject_failure(c: VehicleCommand, lim: Limits) -> Verdict | None:
    if not _is_int(c.param1, 0, 255) or not _is_int(c.param2, 0, 255):
        return _deny("Failure injection: unit and type required")
    try:
        unit, kind = FailureUnit(int(c.param1)), FailureType(int(c.param2))
    except ValueError:
        return _unsupported("Failure injection: unknown unit or type")
    if kind not in INJECTABLE.get(unit, frozenset()):
        return _unsupported(f"Failure injection: {unit.name} {kind.name} not supported")
    if not (_unset(c.param3) or _is_int(c.param3, 0, QUAD_MOTORS)):
        return _deny("Failure injection: invalid instance")
    return None


NAN = math.nan
Check = Callable[[VehicleCommand, Limits], "Verdict | None"]
CHECKS: dict[CommandId, Check] = {
    CommandId.ARM_DISARM: _arm,
    CommandId.SET_MODE: _set_mode,
    CommandId.TAKEOFF: _takeoff,
    CommandId.LAND: _land,
    CommandId.RETURN: _no_args,
    CommandId.REPOSITION: _reposition,
    CommandId.ORBIT: _orbit,
    CommandId.CHANGE_SPEED: _change_speed,
    CommandId.SET_HOME: _set_home,
    CommandId.MISSION_START: _mission_start,
    CommandId.SET_MISSION_CURRENT: _set_mission_current,
    CommandId.REBOOT_SHUTDOWN: _reboot,
    CommandId.MOTOR_TEST: _motor_test,
    CommandId.ACTUATOR_TEST: _actuator_test,
    CommandId.PREFLIGHT_CALIBRATION: _calibration,
    CommandId.INJECT_FAILURE: _inject_failure,
    CommandId.ROI_LOCATION: _roi_location,
    CommandId.ROI_NONE: _no_args,
    CommandId.SET_GLOBAL_ORIGIN: _global_origin,
}


def check_arguments(c: VehicleCommand, lim: Limits) -> Verdict | None:
    """None when the arguments are acceptable, else the refusal. Infinity is never an argument."""
    for i, v in enumerate((c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7), 1):
        if math.isinf(v):
            return _deny(f"{c.command.name.replace('_', ' ').capitalize()}: param{i} is infinite")
    check = CHECKS.get(c.command)
    if check is None:
        return _unsupported("")
    return check(c, lim)
