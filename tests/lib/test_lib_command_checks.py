"""The commander's argument gate, alone: NaN where optional is fine, infinity never, ranges and
consistency per command."""

import math

from mavfc.lib.command_checks import CHECKS, Limits, check_arguments
from mavfc.msgs import CommandId, CommandResult, NavState, VehicleCommand

NAN = math.nan
LIM = Limits(0.1, 20.0, 0.5, 100.0, 488.0, (47.4, 8.5, 488.0), 4)


def _v(command: CommandId, *p: float, nav: NavState | None = None):  # type: ignore[no-untyped-def]
    return check_arguments(VehicleCommand(0, 0, command, *p, nav_state=nav), LIM)


def test_every_command_id_but_waypoint_has_a_check():
    assert set(CHECKS) == set(CommandId) - {CommandId.WAYPOINT}
    assert _v(CommandId.WAYPOINT).result == CommandResult.UNSUPPORTED


def test_orbit_arguments():
    assert _v(CommandId.ORBIT) is None  # all NaN: the vehicle's defaults
    assert _v(CommandId.ORBIT, -20.0, 3.0, 0.0, 0.0, 47.401, 8.5, 495.0) is None
    for bad in ((0.5,), (-0.9,), (0.0,), (1001.0,), (5.0, 0.0), (5.0, -1.0), (5.0, 21.0), (5.0, NAN, 6.0),
                (5.0, NAN, 1.5), (5.0, NAN, NAN, -1.0), (5.0, NAN, NAN, NAN, 47.4, NAN),
                (5.0, NAN, NAN, NAN, 91.0, 8.5), (5.0, NAN, NAN, NAN, 48.5, 8.5),
                (5.0, NAN, NAN, NAN, NAN, NAN, 2000.0)):
        assert _v(CommandId.ORBIT, *bad).result == CommandResult.DENIED, bad
    assert _v(CommandId.ORBIT, 5.0, NAN, 4.0).result == CommandResult.UNSUPPORTED  # RC-controlled yaw


def test_infinity_is_refused_everywhere_nan_only_where_optional():
    for cid in CHECKS:
        for i in range(7):
            p = [NAN] * 7
            p[i] = math.inf
            assert _v(cid, *p).result == CommandResult.DENIED, (cid, i)
    assert _v(CommandId.TAKEOFF) is None and _v(CommandId.LAND) is None and _v(CommandId.RETURN) is None
    assert _v(CommandId.ARM_DISARM, NAN).result == CommandResult.DENIED
    assert _v(CommandId.CHANGE_SPEED, 1.0, NAN).result == CommandResult.DENIED


def test_takeoff_altitude_is_checked_against_home_and_the_declared_range():
    assert _v(CommandId.TAKEOFF, *[NAN] * 6, 488.0 + 3.0) is None
    assert _v(CommandId.TAKEOFF, *[NAN] * 6, 488.0 + 0.2).result == CommandResult.DENIED
    assert _v(CommandId.TAKEOFF, *[NAN] * 6, 488.0 + 101).result == CommandResult.DENIED
    no_home = LIM._replace(home_alt_amsl_m=NAN)
    v = check_arguments(VehicleCommand(0, 0, CommandId.TAKEOFF, *[NAN] * 6, 490.0), no_home)
    assert v.result == CommandResult.TEMPORARILY_REJECTED


def test_locations_need_both_coordinates_in_range_and_within_reach():
    assert _v(CommandId.REPOSITION, NAN, 1, NAN, NAN, 47.401, 8.5, 495.0) is None
    assert _v(CommandId.REPOSITION, NAN, 1, NAN, NAN, NAN, NAN, NAN) is None  # QGC pause
    for lat, lon in ((47.4, NAN), (NAN, 8.5), (91.0, 8.5), (47.4, 181.0), (48.5, 8.5)):
        assert _v(CommandId.REPOSITION, NAN, 1, NAN, NAN, lat, lon, 495.0).result == CommandResult.DENIED
    assert _v(CommandId.SET_HOME, 0.0).result == CommandResult.DENIED  # location required
    assert _v(CommandId.SET_HOME, 1.0) is None  # here


def test_region_of_interest_needs_a_location_in_reach():
    assert _v(CommandId.ROI_LOCATION, 0.0, NAN, NAN, NAN, 47.401, 8.5, NAN) is None  # altitude optional
    assert _v(CommandId.ROI_LOCATION, 0.0, NAN, NAN, NAN, 47.401, 8.5, 495.0) is None
    for lat, lon in ((NAN, NAN), (47.4, NAN), (91.0, 8.5), (48.5, 8.5)):
        assert _v(CommandId.ROI_LOCATION, 0.0, NAN, NAN, NAN, lat, lon, 495.0).result == CommandResult.DENIED
    no_origin = LIM._replace(origin=None)
    v = check_arguments(VehicleCommand(0, 0, CommandId.ROI_LOCATION, 0.0, NAN, NAN, NAN, 47.4, 8.5), no_origin)
    assert v.result == CommandResult.TEMPORARILY_REJECTED
    assert _v(CommandId.ROI_NONE) is None


def test_mission_items_speed_and_tests():
    assert _v(CommandId.SET_MISSION_CURRENT, 3.0) is None
    assert _v(CommandId.SET_MISSION_CURRENT, 4.0).result == CommandResult.DENIED
    assert _v(CommandId.MISSION_START, 2.0, 1.0).result == CommandResult.DENIED
    assert _v(CommandId.CHANGE_SPEED, 1.0, 3.0, -1.0, 0.0) is None
    assert _v(CommandId.CHANGE_SPEED, 1.0, -1.0) is None  # default
    assert _v(CommandId.CHANGE_SPEED, 2.0, 3.0).result == CommandResult.UNSUPPORTED
    assert _v(CommandId.MOTOR_TEST, 1.0, 0.0, 10.0, 1.0) is None
    assert _v(CommandId.MOTOR_TEST, 1.0, 1.0, 1100.0, 1.0).result == CommandResult.UNSUPPORTED  # PWM
    assert _v(CommandId.MOTOR_TEST, 1.0, 0.0, 10.0, 4.0).result == CommandResult.DENIED  # > 3 s
    assert _v(CommandId.PREFLIGHT_CALIBRATION, 1.0, 1.0).result == CommandResult.DENIED  # one at a time
    assert _v(CommandId.INJECT_FAILURE, 4.0, 1.0, 0.0) is None  # GPS off
    assert _v(CommandId.INJECT_FAILURE, 101.0, 2.0, 0.0).result == CommandResult.UNSUPPORTED  # motor stuck
    assert _v(CommandId.SET_MODE).result == CommandResult.DENIED
    assert _v(CommandId.SET_MODE, nav=NavState.ACRO) is None
    assert _v(CommandId.REBOOT_SHUTDOWN, 1.0) is None and _v(CommandId.REBOOT_SHUTDOWN, 0.0) is not None
