"""Mission item encoding and conversion (mavfc.lib.mission_items) and validation (mavfc.lib.mission_validate):
pure, no MAVLink I/O."""

from __future__ import annotations

import json
import math

import pytest

from mavfc import frames
from mavfc.lib import mission_items as mi
from mavfc.lib import mission_validate as mv
from mavfc.lib.mission_items import RawItem
from mavfc.lib.mission_validate import Result

NAN = math.nan
REF = (47.397742, 8.545594, 488.0)


def _latlon(north: float, east: float) -> tuple[float, float]:
    lat, lon, _ = frames.local_ned_to_global((north, east, 0.0), REF[0], REF[1], REF[2])
    return lat, lon


def wp(north: float, east: float, alt: float, frame: int = mi.FRAME_GLOBAL_RELATIVE_ALT, hold: float = 0.0,
       radius: float = NAN, yaw_deg: float = NAN, command: int = mi.NAV_WAYPOINT) -> RawItem:
    lat, lon = _latlon(north, east)
    return RawItem(command, frame, hold, radius, 0.0, yaw_deg, lat, lon, alt)


def speed(v: float) -> RawItem:
    return RawItem(mi.DO_CHANGE_SPEED, mi.FRAME_MISSION, 1.0, v, -1.0, 0.0, 0.0, 0.0, NAN)


def jump(target: int, repeat: int) -> RawItem:
    return RawItem(mi.DO_JUMP, mi.FRAME_MISSION, float(target), float(repeat), 0.0, 0.0, 0.0, 0.0, 0.0)


def _close(a: tuple[float, ...], b: tuple[float, ...], tol: float) -> bool:
    return all((math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= tol for x, y in zip(a, b, strict=True))


# --------------------------------------------------------------------------- constants


def test_result_codes_and_numbers_match_the_dialect() -> None:
    from mavfc.mavlink_dialect import mavlink as M

    for r in Result:
        assert getattr(M, f"MAV_MISSION_{r.name}") == r.value
    assert (mi.MISSION, mi.FENCE, mi.RALLY, mi.ALL) == (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE,
                                                        M.MAV_MISSION_TYPE_RALLY, M.MAV_MISSION_TYPE_ALL)
    for name in ("NAV_WAYPOINT", "NAV_LOITER_TIME", "NAV_RETURN_TO_LAUNCH", "NAV_LAND", "NAV_TAKEOFF", "NAV_DELAY",
                 "DO_JUMP", "DO_CHANGE_SPEED", "NAV_FENCE_RETURN_POINT", "NAV_FENCE_POLYGON_VERTEX_INCLUSION",
                 "NAV_FENCE_POLYGON_VERTEX_EXCLUSION", "NAV_FENCE_CIRCLE_INCLUSION", "NAV_FENCE_CIRCLE_EXCLUSION",
                 "NAV_RALLY_POINT"):
        assert getattr(mi, name) == getattr(M, f"MAV_CMD_{name}"), name
    for name in ("GLOBAL", "LOCAL_NED", "MISSION", "GLOBAL_RELATIVE_ALT", "GLOBAL_INT", "GLOBAL_RELATIVE_ALT_INT"):
        assert getattr(mi, f"FRAME_{name}") == getattr(M, f"MAV_FRAME_{name}")


# --------------------------------------------------------------------------- wire encoding


def test_int_decoding_scales_by_message_not_frame_number_and_int32_max_is_nan() -> None:
    # MAVSDK 4.1 sends frame 3 inside MISSION_ITEM_INT: x/y are still degE7.
    assert mi.decode_xy(3, 473977420, 85455940, True) == (47.397742, 8.545594)
    assert mi.decode_xy(6, 473977420, 85455940, True) == (47.397742, 8.545594)
    assert mi.decode_xy(1, 123456, -20000, True) == (12.3456, -2.0)  # LOCAL_NED: m * 1e4
    assert mi.decode_xy(2, 7, 8, True) == (7.0, 8.0)  # MISSION: raw
    x, y = mi.decode_xy(5, mi.INT32_MAX, 0, True)
    assert math.isnan(x) and y == 0.0
    assert mi.decode_xy(3, 47.5, 8.5, False) == (47.5, 8.5)  # MISSION_ITEM: degrees as floats


def test_int_encoding_round_trips_exactly() -> None:
    for frame, x, y in ((6, 473977420, 85455940), (5, -899999999, 1799999999), (2, 3, 0), (1, 123456, -20000)):
        it = mi.item_from_fields(16, frame, (0, 0, 0, 0, x, y, 5.0), is_int=True)
        assert mi.encode_xy_int(it) == (x, y)
    assert mi.encode_xy_int(RawItem(21, 3)) == (mi.INT32_MAX, mi.INT32_MAX)  # NaN -> "unset"


def test_wire_frame_int_family_and_float_family() -> None:
    assert [mi.wire_frame(f, True) for f in (0, 1, 2, 3, 5, 6)] == [5, 1, 2, 6, 5, 6]
    assert [mi.wire_frame(f, False) for f in (0, 1, 2, 3, 5, 6)] == [0, 1, 2, 3, 0, 3]


def test_json_round_trip_is_strict_json_and_keeps_nan_and_inf() -> None:
    it = RawItem(16, 6, 0.5, NAN, math.inf, -math.inf, 47.1, 8.2, 10.0, 0)
    text = json.dumps(mi.item_to_json(it), allow_nan=False)  # raises on a bare NaN
    back = mi.item_from_json(json.loads(text))
    assert back.command == 16 and back.frame == 6 and back.autocontinue == 0
    assert _close(back.params, it.params, 0.0)
    for bad in ({"command": 16}, {"command": "16", "frame": 3, "params": [0] * 7},
                {"command": 16, "frame": 3, "params": [0] * 6}, {"command": 16, "frame": 3, "params": ["x"] * 7}):
        with pytest.raises(ValueError):
            mi.item_from_json(bad)


# --------------------------------------------------------------------------- validation

LAT, LON = _latlon(10.0, 0.0)
CASES = [
    # (item, mission type, expected)
    (RawItem(16, 3, 0, 1, 0, NAN, LAT, LON, 5), mi.MISSION, Result.ACCEPTED),
    (RawItem(16, 6, NAN, NAN, NAN, NAN, LAT, LON, 5), mi.MISSION, Result.ACCEPTED),  # NaN = defaults
    (RawItem(16, 1, 0, 0, 0, 90, 10, -5, -5), mi.MISSION, Result.ACCEPTED),  # LOCAL_NED
    (RawItem(16, 3, 0, 0, 0, 0, NAN, LON, 5), mi.MISSION, Result.INVALID_PARAM5_X),
    (RawItem(16, 3, 0, 0, 0, 0, 90.5, LON, 5), mi.MISSION, Result.INVALID_PARAM5_X),
    (RawItem(16, 3, 0, 0, 0, 0, LAT, 180.5, 5), mi.MISSION, Result.INVALID_PARAM6_Y),
    (RawItem(16, 3, 0, 0, 0, 0, LAT, NAN, 5), mi.MISSION, Result.INVALID_PARAM6_Y),
    (RawItem(16, 3, 0, 0, 0, 0, LAT, LON, NAN), mi.MISSION, Result.INVALID_PARAM7),
    (RawItem(16, 3, 0, 0, 0, 0, LAT, LON, 1e6), mi.MISSION, Result.INVALID_PARAM7),
    (RawItem(16, 3, -1, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.INVALID_PARAM1),  # negative hold
    (RawItem(16, 3, 0, -2, 0, 0, LAT, LON, 5), mi.MISSION, Result.INVALID_PARAM2),  # negative radius
    (RawItem(16, 3, 0, 0, 0, math.inf, LAT, LON, 5), mi.MISSION, Result.INVALID_PARAM4),
    (RawItem(16, 2, 0, 0, 0, 0, 0, 0, 5), mi.MISSION, Result.UNSUPPORTED_FRAME),  # waypoint needs a position
    (RawItem(16, 10, 0, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.UNSUPPORTED_FRAME),  # terrain: no terrain data
    (RawItem(16, 11, 0, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.UNSUPPORTED_FRAME),
    (RawItem(31000, 2), mi.MISSION, Result.UNSUPPORTED),  # unknown command before its frame
    (RawItem(195, 3, 0, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.ACCEPTED),  # Region of Interest: faced
    (RawItem(195, 3, 0, 0, 0, 0, LAT, LON, NAN), mi.MISSION, Result.ACCEPTED),  # its altitude is not used
    (RawItem(195, 2, 0, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.UNSUPPORTED_FRAME),  # a location needs a frame
    (RawItem(195, 3, 0, 0, 0, 0, NAN, LON, 5), mi.MISSION, Result.INVALID_PARAM5_X),
    (RawItem(197, 2), mi.MISSION, Result.ACCEPTED),  # ROI none
    (RawItem(201, 3, 3, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.ACCEPTED),  # the old DO_SET_ROI, location
    (RawItem(201, 2, 0), mi.MISSION, Result.ACCEPTED),  # ... and none
    (RawItem(201, 3, 1, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.INVALID_PARAM1),  # next waypoint: not tracked
    (RawItem(2000, 2, 0, 0, 1), mi.MISSION, Result.ACCEPTED),  # camera: accepted, does nothing (no camera)
    (RawItem(206, 2, 25.0, 0, 1), mi.MISSION, Result.ACCEPTED),  # QGC Survey's trigger distance
    (RawItem(1000, 2, -90.0, 0, NAN, NAN, 0, 0, 0), mi.MISSION, Result.ACCEPTED),  # MAVSDK's gimbal pitch
    (RawItem(2000, 2, 0, math.inf, 1), mi.MISSION, Result.INVALID_PARAM2),  # but no infinity
    (RawItem(2000, 2, 0, 0, 1), mi.FENCE, Result.UNSUPPORTED),  # missions only
    (RawItem(19, 3, 10, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.ACCEPTED),
    (RawItem(17, 3, 0, 0, 20, NAN, LAT, LON, 5), mi.MISSION, Result.ACCEPTED),  # loiter unlimited (radius: FW)
    (RawItem(17, 3, 0, 0, 0, math.inf, LAT, LON, 5), mi.MISSION, Result.INVALID_PARAM4),
    (RawItem(17, 3, 0, 0, 0, 0, LAT, LON, NAN), mi.MISSION, Result.INVALID_PARAM7),
    (RawItem(17, 2, 0, 0, 0, 0, 0, 0, 5), mi.MISSION, Result.UNSUPPORTED_FRAME),
    (RawItem(19, 3, NAN, 0, 0, 0, LAT, LON, 5), mi.MISSION, Result.INVALID_PARAM1),  # loiter needs a time
    (RawItem(20, 2), mi.MISSION, Result.ACCEPTED),
    (RawItem(20, 3, NAN, NAN, NAN, NAN, 0, 0, 0), mi.MISSION, Result.ACCEPTED),
    (RawItem(21, 3, 0, 0, 0, NAN, 0, 0, 0), mi.MISSION, Result.ACCEPTED),  # 0/0 = land here
    (RawItem(21, 3, 0, 0, 0, NAN, LAT, LON, NAN), mi.MISSION, Result.ACCEPTED),
    (RawItem(21, 3, 0, 0, 0, NAN, 95, LON, 0), mi.MISSION, Result.INVALID_PARAM5_X),
    (RawItem(22, 3, NAN, NAN, NAN, NAN, LAT, LON, 10), mi.MISSION, Result.ACCEPTED),
    (RawItem(22, 3, NAN, NAN, NAN, NAN, NAN, NAN, NAN), mi.MISSION, Result.ACCEPTED),  # MIS_TAKEOFF_ALT here
    (RawItem(22, 2, NAN, NAN, NAN, NAN, 0, 0, 10), mi.MISSION, Result.UNSUPPORTED_FRAME),
    (RawItem(93, 2, 5, -1, -1, -1), mi.MISSION, Result.ACCEPTED),
    (RawItem(93, 2, 5, 12, -1, -1), mi.MISSION, Result.INVALID_PARAM2),  # time of day: not supported
    (RawItem(178, 2, 1, 3, -1, 0, 0, 0, NAN), mi.MISSION, Result.ACCEPTED),
    (RawItem(178, 3, 1, 3, -1, 0, 0, 0, NAN), mi.MISSION, Result.ACCEPTED),  # dronekit sends frame 3
    (RawItem(178, 2, 1, -1), mi.MISSION, Result.ACCEPTED),
    (RawItem(178, 2, 1, -2), mi.MISSION, Result.ACCEPTED),
    (RawItem(178, 2, 1, NAN), mi.MISSION, Result.INVALID_PARAM2),
    (RawItem(178, 2, 1, 0), mi.MISSION, Result.INVALID_PARAM2),
    (RawItem(178, 2, 1, 500), mi.MISSION, Result.INVALID_PARAM2),
    (RawItem(178, 2, 7, 3), mi.MISSION, Result.INVALID_PARAM1),
    (RawItem(177, 2, 0, 1), mi.MISSION, Result.ACCEPTED),
    (RawItem(177, 2, 0.5, 1), mi.MISSION, Result.INVALID_PARAM1),
    (RawItem(177, 2, NAN, 1), mi.MISSION, Result.INVALID_PARAM1),
    (RawItem(177, 2, 0, -1), mi.MISSION, Result.INVALID_PARAM2),  # forever cannot be unrolled
    (RawItem(5100, 3, 0, 0, 0, 0, LAT, LON, 20), mi.MISSION, Result.UNSUPPORTED),  # rally item in a mission
    (RawItem(16, 3, 0, 0, 0, 0, LAT, LON, 5), mi.FENCE, Result.UNSUPPORTED),
    (RawItem(5001, 0, 3, 0, 0, 0, LAT, LON, 0), mi.FENCE, Result.ACCEPTED),
    (RawItem(5001, 5, 3, 0, 0, 0, LAT, LON, NAN), mi.FENCE, Result.ACCEPTED),
    (RawItem(5001, 0, 2, 0, 0, 0, LAT, LON, 0), mi.FENCE, Result.INVALID_PARAM1),  # < 3 vertices
    (RawItem(5002, 0, 4, 0, 0, 0, NAN, LON, 0), mi.FENCE, Result.INVALID_PARAM5_X),
    (RawItem(5001, 2, 3, 0, 0, 0, LAT, LON, 0), mi.FENCE, Result.UNSUPPORTED_FRAME),
    (RawItem(5003, 0, 50, 0, 0, 0, LAT, LON, 0), mi.FENCE, Result.ACCEPTED),
    (RawItem(5004, 0, 0, 0, 0, 0, LAT, LON, 0), mi.FENCE, Result.INVALID_PARAM1),  # zero radius
    (RawItem(5003, 0, NAN, 0, 0, 0, LAT, LON, 0), mi.FENCE, Result.INVALID_PARAM1),
    (RawItem(5000, 0, 0, 0, 0, 0, LAT, LON, 500), mi.FENCE, Result.ACCEPTED),
    (RawItem(5100, 3, 0, 0, 0, 0, LAT, LON, 20), mi.RALLY, Result.ACCEPTED),
    (RawItem(5100, 3, 0, 0, 0, 0, LAT, LON, NAN), mi.RALLY, Result.INVALID_PARAM7),
    (RawItem(5100, 3, 0, 0, 0, 0, LAT, -200, 20), mi.RALLY, Result.INVALID_PARAM6_Y),
    (RawItem(5001, 0, 3, 0, 0, 0, LAT, LON, 0), mi.RALLY, Result.UNSUPPORTED),
    (RawItem(16, 3, 0, 0, 0, 0, LAT, LON, 5), 7, Result.UNSUPPORTED),  # unknown mission type
]


@pytest.mark.parametrize(("item", "mtype", "expected"), CASES)
def test_validate_item(item: RawItem, mtype: int, expected: Result) -> None:
    assert mv.validate_item(item, mtype) == expected
    assert mv.validate(item, mtype) == expected  # the short name
    if expected:
        assert mv.describe(expected, item)


def test_validate_list_whole_mission_rules() -> None:
    assert mv.validate_list([wp(0, 0, 5), wp(10, 0, 5)]) == (Result.ACCEPTED, -1)
    assert mv.validate_list([wp(0, 0, 5), jump(5, 1)]) == (Result.INVALID_PARAM1, 1)  # target outside the list
    assert mv.validate_list([wp(0, 0, 5), jump(1, 1)]) == (Result.INVALID_PARAM1, 1)  # jump to itself
    assert mv.validate_list([wp(0, 0, 5), RawItem(16, 3, 0, 0, 0, 0, NAN, 0, 5)]) == (Result.INVALID_PARAM5_X, 1)
    assert mv.validate_list([wp(0, 0, 5)] * 501)[0] == Result.NO_SPACE
    # a jump program unrolling beyond MAX_LOCAL_ITEMS is refused as NO_SPACE
    assert mv.validate_list([wp(0, 0, 5), wp(1, 0, 5), jump(0, 2000)]) == (Result.NO_SPACE, 2)
    assert mv.validate_list([speed(2), jump(0, 60000)]) == (Result.NO_SPACE, 1)  # DO-only loop: step bound
    assert mv.validate_list([], 9)[0] == Result.UNSUPPORTED


def test_validate_list_fence_polygons_are_complete_groups() -> None:
    def v(n: int, cmd: int = mi.NAV_FENCE_POLYGON_VERTEX_INCLUSION) -> RawItem:
        return RawItem(cmd, 0, float(n), 0, 0, 0, LAT, LON, 0)

    circle = RawItem(mi.NAV_FENCE_CIRCLE_EXCLUSION, 0, 20, 0, 0, 0, LAT, LON, 0)
    assert mv.validate_list([v(3), v(3), v(3), circle, v(4, 5002), v(4, 5002), v(4, 5002), v(4, 5002)],
                            mi.FENCE) == (Result.ACCEPTED, -1)
    assert mv.validate_list([v(3), v(3)], mi.FENCE) == (Result.INVALID_PARAM1, 1)  # truncated polygon
    assert mv.validate_list([v(3), v(3), circle], mi.FENCE) == (Result.INVALID_PARAM1, 2)
    assert mv.validate_list([v(4), v(4), v(4), v(3)], mi.FENCE) == (Result.INVALID_PARAM1, 3)
    assert mv.validate_list([v(3), v(3), v(3, 5002)], mi.FENCE) == (Result.INVALID_PARAM1, 2)


# --------------------------------------------------------------------------- conversion


@pytest.mark.parametrize("frame", [mi.FRAME_GLOBAL_RELATIVE_ALT, mi.FRAME_GLOBAL_RELATIVE_ALT_INT])
def test_waypoint_10m_north_at_relative_5m(frame: int) -> None:
    (item,) = mi.to_local([wp(10.0, 0.0, 5.0, frame)], *REF)
    assert _close(item.position_ned_m, (10.0, 0.0, -5.0), 0.01)
    assert item.kind == mi.NAV_WAYPOINT


def test_waypoint_through_int_encoding_within_1cm() -> None:
    lat, lon = _latlon(10.0, 0.0)
    it = mi.item_from_fields(16, 6, (0, 0, 0, NAN, round(lat * 1e7), round(lon * 1e7), 5.0), is_int=True)
    (item,) = mi.to_local([it], *REF)
    assert _close(item.position_ned_m, (10.0, 0.0, -5.0), 0.01)


def test_relative_altitude_is_from_home_absolute_from_the_origin() -> None:
    home_alt = REF[2] + 2.0  # home 2 m above the local origin
    rel, absolute = mi.to_local([wp(0, 10, 5.0), wp(0, 10, REF[2] + 5.0, mi.FRAME_GLOBAL_INT)], *REF, home_alt)
    assert _close(rel.position_ned_m, (0.0, 10.0, -7.0), 0.01)
    assert _close(absolute.position_ned_m, (0.0, 10.0, -5.0), 0.01)
    (no_home,) = mi.to_local([wp(0, 10, 5.0)], *REF, NAN)  # no home yet: the origin's altitude
    assert _close(no_home.position_ned_m, (0.0, 10.0, -5.0), 0.01)


def test_local_ned_frame_is_taken_as_is_and_needs_no_origin() -> None:
    (item,) = mi.to_local([RawItem(16, 1, 0, 0, 0, NAN, 3.0, -4.0, -6.0)], NAN, NAN, NAN)
    assert item.position_ned_m == (3.0, -4.0, -6.0)


def test_waypoint_params_hold_radius_yaw() -> None:
    (item,) = mi.to_local([wp(5, 5, 5, hold=2.5, radius=0.8, yaw_deg=270.0)], *REF)
    assert item.hold_time_s == 2.5 and item.acceptance_radius_m == 0.8
    assert item.yaw_rad == pytest.approx(-math.pi / 2)
    (d,) = mi.to_local([wp(5, 5, 5, hold=NAN, radius=0.0)], *REF)
    assert d.hold_time_s == 0.0 and math.isnan(d.acceptance_radius_m) and math.isnan(d.yaw_rad)


def test_takeoff_land_rtl_loiter() -> None:
    items = [RawItem(22, 3, NAN, NAN, NAN, NAN, NAN, NAN, NAN), RawItem(22, 3, 0, 0, 0, 90, 0, 0, 12.0),
             RawItem(19, 3, 7.0, 0, 0, 0, *_latlon(5, 0), 8.0), RawItem(21, 3, 0, 0, 0, NAN, 0, 0, 0),
             RawItem(21, 6, 0, 0, 0, NAN, *_latlon(3, 3), 0), RawItem(20, 2)]
    t1, t2, loiter, land_here, land_there, rtl = mi.to_local(items, *REF, REF[2] + 1.0, takeoff_alt_m=4.0)
    assert _close(t1.position_ned_m, (NAN, NAN, -5.0), 1e-9)  # MIS_TAKEOFF_ALT above home (1 m up)
    assert _close(t2.position_ned_m, (NAN, NAN, -13.0), 1e-9) and t2.yaw_rad == pytest.approx(math.pi / 2)
    assert loiter.kind == 19 and loiter.hold_time_s == 7.0 and _close(loiter.position_ned_m, (5, 0, -9), 0.01)
    assert land_here.kind == 21 and _close(land_here.position_ned_m, (NAN, NAN, NAN), 0)
    assert _close(land_there.position_ned_m, (3, 3, NAN), 0.01)
    assert rtl.kind == 20 and _close(rtl.position_ned_m, (NAN, NAN, NAN), 0)


def test_global_item_without_origin_raises_reference_unknown() -> None:
    with pytest.raises(mi.ReferenceUnknown):
        mi.to_local([wp(1, 1, 5)], NAN, NAN, NAN)
    with pytest.raises(mi.ReferenceUnknown):  # absolute altitude needs the origin's altitude
        mi.to_local([wp(1, 1, 500, mi.FRAME_GLOBAL)], REF[0], REF[1], NAN)
    items = mi.to_local([RawItem(22, 3, NAN, NAN, NAN, NAN, 0, 0, 10), RawItem(20, 2)], NAN, NAN, NAN)
    assert [i.kind for i in items] == [22, 20]  # nothing global to place: fine without an origin


def test_do_change_speed_folds_into_the_next_nav_item() -> None:
    items = [wp(0, 0, 5), speed(3.0), wp(10, 0, 5), wp(20, 0, 5), speed(-1), wp(30, 0, 5),
             RawItem(178, 2, 1, -2), wp(40, 0, 5), speed(4.0)]  # the last one has nothing to apply to
    conv = mi.convert(items, *REF, default_speed_m_s=1.5)
    sp = [i.speed_m_s for i in conv.items]
    assert sp[1:] == [3.0, pytest.approx(NAN, nan_ok=True), pytest.approx(NAN, nan_ok=True), 1.5]
    assert math.isnan(sp[0])
    assert conv.seqs == (0, 2, 3, 5, 7)
    # climb/descent speed types do not change the horizontal speed
    (_, b) = mi.to_local([wp(0, 0, 5), RawItem(178, 2, 2, 3), wp(1, 0, 5)], *REF)
    assert math.isnan(b.speed_m_s)


def test_nav_delay_extends_the_previous_hold() -> None:
    items = [RawItem(93, 2, 4.0, -1, -1, -1), wp(0, 0, 5, hold=0.5), RawItem(93, 2, 5.0, -1, -1, -1), wp(9, 0, 5)]
    a, b = mi.to_local(items, *REF)
    assert a.hold_time_s == 5.5 and b.hold_time_s == 0.0  # the leading delay has nothing to hold at


def test_do_jump_unrolls_with_repeat_counts() -> None:
    items = [wp(0, 0, 5), wp(10, 0, 5), jump(0, 2), wp(20, 0, 5)]
    conv = mi.convert(items, *REF)
    assert conv.seqs == (0, 1, 0, 1, 0, 1, 3)  # the loop body runs 1 + 2 times
    assert _close(conv.items[2].position_ned_m, conv.items[0].position_ned_m, 0.0)
    assert mi.convert([wp(0, 0, 5), jump(0, 0), wp(1, 0, 5)], *REF).seqs == (0, 2)  # repeat 0: no jump


def test_do_jump_forward_and_nested_counters_are_not_reset() -> None:
    assert mi.convert([wp(0, 0, 5), jump(3, 1), wp(1, 0, 5), wp(2, 0, 5)], *REF).seqs == (0, 3)  # skips item 2
    # inner loop 1-2 (x1) inside outer loop 0-3 (x1): the inner counter is spent on the first pass
    items = [wp(0, 0, 5), wp(1, 0, 5), jump(1, 1), jump(0, 1), wp(9, 0, 5)]
    assert mi.convert(items, *REF).seqs == (0, 1, 1, 0, 1, 4)


def test_speed_folding_across_a_jump() -> None:
    items = [wp(0, 0, 5), speed(2.0), jump(0, 1), wp(9, 0, 5)]
    conv = mi.convert(items, *REF)
    assert conv.seqs == (0, 0, 3)
    assert math.isnan(conv.items[0].speed_m_s) and conv.items[1].speed_m_s == 2.0 and conv.items[2].speed_m_s == 2.0


def _roi(north: float, east: float) -> RawItem:
    lat, lon = _latlon(north, east)
    return RawItem(195, mi.FRAME_GLOBAL_RELATIVE_ALT, 0, 0, 0, 0, lat, lon, 0.0)


def test_region_of_interest_holds_from_the_next_item_until_roi_none() -> None:
    items = [wp(0, 0, 5), _roi(20, 20), wp(10, 0, 5), wp(20, 0, 5), RawItem(197, 2), wp(30, 0, 5),
             RawItem(201, 3, mi.ROI_LOCATION, 0, 0, 0, *_latlon(-5, 3), 0), wp(40, 0, 5),
             RawItem(201, 2, mi.ROI_NONE), wp(50, 0, 5)]
    conv = mi.convert(items, *REF)
    rois = [i.roi_ned_m for i in conv.items]
    assert math.isnan(rois[0][0])  # before the ROI item: none
    assert _close(rois[1][:2], (20.0, 20.0), 0.01) and rois[1] == rois[2]  # in force for both legs
    assert math.isnan(rois[3][0])  # DO_SET_ROI_NONE
    assert _close(rois[4][:2], (-5.0, 3.0), 0.01)  # the deprecated DO_SET_ROI, MAV_ROI_LOCATION
    assert math.isnan(rois[5][0])  # ... and MAV_ROI_NONE
    assert conv.seqs == (0, 2, 3, 5, 7, 9)  # ROI items are not navigation items


def test_region_of_interest_follows_the_program_through_a_jump() -> None:
    # the loop body sets the ROI after its waypoint: the first pass flies without it, the second with it
    items = [wp(0, 0, 5), _roi(5, 5), jump(0, 1), wp(9, 0, 5)]
    conv = mi.convert(items, *REF)
    assert math.isnan(conv.items[0].roi_ned_m[0])
    assert _close(conv.items[1].roi_ned_m[:2], (5.0, 5.0), 0.01) and conv.items[2].roi_ned_m == conv.items[1].roi_ned_m


def test_expansion_bounds() -> None:
    with pytest.raises(mi.ExpansionTooLong):
        mi.expand([wp(0, 0, 5), jump(0, mi.MAX_LOCAL_ITEMS)])
    assert len(mi.expand([wp(0, 0, 5), jump(0, mi.MAX_LOCAL_ITEMS - 1)])) == mi.MAX_LOCAL_ITEMS


def test_index_for_seq() -> None:
    seqs = (0, 2, 3, 0, 2, 3, 5)
    assert mi.index_for_seq(seqs, 2) == 1  # first occurrence
    assert mi.index_for_seq(seqs, 1) == 1  # a DO item: the next navigation item
    assert mi.index_for_seq(seqs, 4) == 6
    assert mi.index_for_seq(seqs, 6) == -1
    assert mi.index_for_seq((), 0) == -1


def test_loiter_unlimited_holds_for_ever_facing_its_yaw() -> None:
    conv = mi.convert([wp(10, 0, 5), wp(20, 0, 6, command=mi.NAV_LOITER_UNLIM, yaw_deg=90.0),
                       RawItem(mi.NAV_DELAY, mi.FRAME_MISSION, 5.0), wp(30, 0, 5)], *REF)
    first, loiter, after = conv.items
    assert loiter.kind == mi.NAV_LOITER_UNLIM and loiter.hold_time_s == math.inf
    assert loiter.yaw_rad == pytest.approx(math.pi / 2)
    assert _close(loiter.position_ned_m, (20.0, 0.0, -6.0), 0.01) and after.kind == mi.NAV_WAYPOINT
    assert conv.seqs == (0, 1, 3)
