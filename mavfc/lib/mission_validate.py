"""Mission item validation: the MAVLink mission rules an uploaded item, and the whole list, must
pass before it is stored, and the result codes the protocol answers with.

Kept apart from :mod:`mavfc.lib.mission_items` (the stored form :class:`~mavfc.lib.mission_items.RawItem`,
its encodings and the conversion to local NED) because the rules are the part that grows with every
supported command. Pure functions as well (no bus, no clock, no I/O): the protocol server in
:mod:`mavfc.modules.mavlink.mission_proto` and the mission store call them, and every rule can be
tested without sockets.

**Result codes** are MAV_MISSION_RESULT values (:class:`Result`); the protocol ACKs with them
unchanged. Checks run in the order the client can act on: unknown command (UNSUPPORTED) before
frame (UNSUPPORTED_FRAME) before parameters (INVALID_PARAMn, n = the MAVLink parameter index:
param5 = x/latitude, param6 = y/longitude, param7 = z/altitude).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from enum import IntEnum
from typing import Any

from mavfc.lib.mission_items import (
    DO_CHANGE_SPEED,
    DO_JUMP,
    DO_SET_ROI,
    DO_SET_ROI_LOCATION,
    DO_SET_ROI_NONE,
    FENCE,
    FRAME_LOCAL_NED,
    FRAME_MISSION,
    GLOBAL_FRAMES,
    MISSION,
    MISSION_TYPES,
    NAV_DELAY,
    NAV_FENCE_CIRCLE_EXCLUSION,
    NAV_FENCE_CIRCLE_INCLUSION,
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    NAV_FENCE_RETURN_POINT,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RALLY_POINT,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    RALLY,
    ROI_LOCATION,
    ROI_NONE,
    ExpansionTooLong,
    RawItem,
    expand,
    xy_unset,
)

_POLYGON = frozenset({NAV_FENCE_POLYGON_VERTEX_INCLUSION, NAV_FENCE_POLYGON_VERTEX_EXCLUSION})


class Result(IntEnum):
    """MAV_MISSION_RESULT (mirrored like the numbers in mission_items; a test checks it against the dialect)."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


# --------------------------------------------------------------------------- limits

MAX_ITEMS: Mapping[int, int] = {MISSION: 500, FENCE: 256, RALLY: 64}  # per upload (NO_SPACE above)
ALT_MIN_M, ALT_MAX_M = -1000.0, 20000.0  # plausible altitudes, AMSL or relative
LOCAL_LIMIT_M = 100_000.0  # |x|, |y|, |z| in LOCAL_NED
MAX_TIME_S = 86400.0  # hold / loiter / delay
MAX_RADIUS_M = 100_000.0  # acceptance radius, fence circle radius
MAX_SPEED_M_S = 50.0  # the commander's DO_CHANGE_SPEED limit


# --------------------------------------------------------------------------- validation

_R = Result
_ALL_NAV_FRAMES = frozenset({FRAME_LOCAL_NED}) | GLOBAL_FRAMES
_NAV_OR_MISSION = _ALL_NAV_FRAMES | {FRAME_MISSION}
# DO commands have no position; clients use MISSION (MAVSDK, QGC) but also global frames (dronekit).
_DO_FRAMES = _NAV_OR_MISSION


def _opt_range(v: float, lo: float, hi: float, code: Result) -> Result:
    """NaN allowed (= default); otherwise finite within [lo, hi]."""
    if math.isnan(v) or lo <= v <= hi:
        return _R.ACCEPTED
    return code


def _req_range(v: float, lo: float, hi: float, code: Result) -> Result:
    return _R.ACCEPTED if math.isfinite(v) and lo <= v <= hi else code


def _is_int(v: float) -> bool:
    return math.isfinite(v) and v == int(v)


def _check_xy(item: RawItem) -> Result:
    if item.frame == FRAME_LOCAL_NED:
        return _first_error(_req_range(item.x, -LOCAL_LIMIT_M, LOCAL_LIMIT_M, _R.INVALID_PARAM5_X),
                            _req_range(item.y, -LOCAL_LIMIT_M, LOCAL_LIMIT_M, _R.INVALID_PARAM6_Y))
    return _first_error(_req_range(item.x, -90.0, 90.0, _R.INVALID_PARAM5_X),
                        _req_range(item.y, -180.0, 180.0, _R.INVALID_PARAM6_Y))


def _check_z(item: RawItem, required: bool) -> Result:
    lo, hi = (-LOCAL_LIMIT_M, LOCAL_LIMIT_M) if item.frame == FRAME_LOCAL_NED else (ALT_MIN_M, ALT_MAX_M)
    return (_req_range if required else _opt_range)(item.z, lo, hi, _R.INVALID_PARAM7)


def _check_position(item: RawItem, xy_optional: bool = False, z: str = "required") -> Result:
    """``z``: "required", "optional" (NaN allowed) or "ignored"."""
    if not (xy_optional and xy_unset(item)):
        r = _check_xy(item)
        if r:
            return r
    if z == "ignored":
        return _R.ACCEPTED
    return _check_z(item, z == "required")


def _first_error(*results: Result) -> Result:
    for r in results:
        if r:
            return r
    return _R.ACCEPTED


def _waypoint(it: RawItem) -> Result:
    return _first_error(_opt_range(it.param1, 0.0, MAX_TIME_S, _R.INVALID_PARAM1),  # hold time s
                        _opt_range(it.param2, 0.0, MAX_RADIUS_M, _R.INVALID_PARAM2),  # acceptance radius m
                        _opt_range(it.param3, -MAX_RADIUS_M, MAX_RADIUS_M, _R.INVALID_PARAM3),  # pass radius
                        _opt_range(it.param4, -1e6, 1e6, _R.INVALID_PARAM4),  # yaw deg (NaN = keep)
                        _check_position(it))


def _loiter_time(it: RawItem) -> Result:
    return _first_error(_req_range(it.param1, 0.0, MAX_TIME_S, _R.INVALID_PARAM1), _check_position(it))


def _loiter_unlim(it: RawItem) -> Result:
    """param3 (radius) and param2 are for fixed-wing and ignored; param4 the yaw (NaN = keep)."""
    return _first_error(_opt_range(it.param4, -1e6, 1e6, _R.INVALID_PARAM4), _check_position(it))


def _rtl(it: RawItem) -> Result:
    return _R.ACCEPTED


def _land(it: RawItem) -> Result:
    if it.frame == FRAME_MISSION:  # no coordinates: land where you are
        return _opt_range(it.param4, -1e6, 1e6, _R.INVALID_PARAM4)
    return _first_error(_opt_range(it.param4, -1e6, 1e6, _R.INVALID_PARAM4),
                        _check_position(it, xy_optional=True, z="ignored"))


def _takeoff(it: RawItem) -> Result:
    return _first_error(_opt_range(it.param4, -1e6, 1e6, _R.INVALID_PARAM4),
                        _check_position(it, xy_optional=True, z="optional"))


def _delay(it: RawItem) -> Result:
    # Only "delay for param1 seconds": hour/minute/second of day (params 2-4 >= 0) is not supported.
    def unset(v: float, code: Result) -> Result:
        return _R.ACCEPTED if math.isnan(v) or v == -1.0 else code

    return _first_error(_req_range(it.param1, 0.0, MAX_TIME_S, _R.INVALID_PARAM1), unset(it.param2, _R.INVALID_PARAM2),
                        unset(it.param3, _R.INVALID_PARAM3), unset(it.param4, _R.INVALID_PARAM4))


def _do_jump(it: RawItem) -> Result:
    # The target's range is checked with the whole list (validate_list).
    if not (_is_int(it.param1) and it.param1 >= 0):
        return _R.INVALID_PARAM1
    if not (_is_int(it.param2) and 0 <= it.param2 <= 65535):
        return _R.INVALID_PARAM2  # includes -1 = forever, which cannot be unrolled
    return _R.ACCEPTED


def _change_speed(it: RawItem) -> Result:
    if not (math.isnan(it.param1) or it.param1 in (0.0, 1.0, 2.0, 3.0)):  # air, ground, climb, descent
        return _R.INVALID_PARAM1
    v = it.param2
    if not (math.isfinite(v) and (v in (-1.0, -2.0) or 0.0 < v <= MAX_SPEED_M_S)):
        return _R.INVALID_PARAM2
    return _R.ACCEPTED


def _fence_return(it: RawItem) -> Result:
    return _check_position(it, z="optional")


def _polygon_vertex(it: RawItem) -> Result:
    if not (_is_int(it.param1) and 3 <= it.param1 <= MAX_ITEMS[FENCE]):
        return _R.INVALID_PARAM1  # vertex count
    return _check_position(it, z="ignored")


def _circle(it: RawItem) -> Result:
    return _first_error(_req_range(it.param1, 1e-3, MAX_RADIUS_M, _R.INVALID_PARAM1), _check_position(it, z="ignored"))


def _rally(it: RawItem) -> Result:
    return _check_position(it)


#: Camera and gimbal commands in a mission (QGroundControl's Survey and camera items, MAVSDK's
#: camera_action and gimbal angles): accepted, as PX4 accepts them on a vehicle with no camera, so
#: the plan flies; they do nothing here (there is no camera or gimbal), and the upload says so.
#: The Region of Interest (DO_SET_ROI_*) is not among them: PX4 turns the vehicle to face it, and
#: so does the navigator (:func:`_roi`).
PAYLOAD_COMMANDS: Mapping[int, str] = {
    203: "DO_DIGICAM_CONTROL", 205: "DO_MOUNT_CONTROL", 206: "DO_SET_CAM_TRIGG_DIST",
    214: "DO_SET_CAM_TRIGG_INTERVAL", 530: "SET_CAMERA_MODE", 531: "SET_CAMERA_ZOOM", 532: "SET_CAMERA_FOCUS",
    1000: "DO_GIMBAL_MANAGER_PITCHYAW", 1001: "DO_GIMBAL_MANAGER_CONFIGURE", 2000: "IMAGE_START_CAPTURE",
    2001: "IMAGE_STOP_CAPTURE", 2003: "DO_TRIGGER_CONTROL", 2500: "VIDEO_START_CAPTURE", 2501: "VIDEO_STOP_CAPTURE",
}


def _payload(it: RawItem) -> Result:
    """Any values (they are not acted on), but no infinity: a client that sends one has a bug."""
    for i, v in enumerate(it.params):
        if v != v:
            continue
        if not math.isfinite(v):
            return Result(_R.INVALID_PARAM1 + i)
    return _R.ACCEPTED


def _roi(it: RawItem) -> Result:
    """DO_SET_ROI_LOCATION: a horizontal position is needed (the altitude is not used: the vehicle
    only turns to it). The deprecated DO_SET_ROI: param1 MAV_ROI_NONE or MAV_ROI_LOCATION only
    (the waypoint and target modes point at things this vehicle does not track)."""
    if it.command == DO_SET_ROI:
        if it.param1 not in (ROI_NONE, ROI_LOCATION):
            return _R.INVALID_PARAM1
        if it.param1 == ROI_NONE:
            return _R.ACCEPTED
    if it.frame == FRAME_MISSION:
        return _R.UNSUPPORTED_FRAME  # a location needs a frame that places it
    return _check_position(it, z="optional")


def _roi_none(it: RawItem) -> Result:
    return _R.ACCEPTED


def payload_items(items: Sequence[RawItem]) -> int:
    """How many items of a mission are camera or gimbal commands (which do nothing here)."""
    return sum(1 for it in items if it.command in PAYLOAD_COMMANDS)


_Check = Any  # Callable[[RawItem], Result]
_SPECS: dict[int, dict[int, tuple[frozenset[int], _Check]]] = {
    MISSION: {
        NAV_WAYPOINT: (_ALL_NAV_FRAMES, _waypoint),
        NAV_LOITER_TIME: (_ALL_NAV_FRAMES, _loiter_time),
        NAV_LOITER_UNLIM: (_ALL_NAV_FRAMES, _loiter_unlim),
        NAV_RETURN_TO_LAUNCH: (_NAV_OR_MISSION, _rtl),
        NAV_LAND: (_NAV_OR_MISSION, _land),
        NAV_TAKEOFF: (_ALL_NAV_FRAMES, _takeoff),
        NAV_DELAY: (_DO_FRAMES, _delay),
        DO_JUMP: (_DO_FRAMES, _do_jump),
        DO_CHANGE_SPEED: (_DO_FRAMES, _change_speed),
        DO_SET_ROI_LOCATION: (_DO_FRAMES, _roi),
        DO_SET_ROI_NONE: (_DO_FRAMES, _roi_none),
        DO_SET_ROI: (_DO_FRAMES, _roi),
        **{c: (_DO_FRAMES, _payload) for c in PAYLOAD_COMMANDS},
    },
    FENCE: {
        NAV_FENCE_RETURN_POINT: (GLOBAL_FRAMES, _fence_return),
        NAV_FENCE_POLYGON_VERTEX_INCLUSION: (GLOBAL_FRAMES, _polygon_vertex),
        NAV_FENCE_POLYGON_VERTEX_EXCLUSION: (GLOBAL_FRAMES, _polygon_vertex),
        NAV_FENCE_CIRCLE_INCLUSION: (GLOBAL_FRAMES, _circle),
        NAV_FENCE_CIRCLE_EXCLUSION: (GLOBAL_FRAMES, _circle),
    },
    RALLY: {NAV_RALLY_POINT: (GLOBAL_FRAMES, _rally)},
}

SUPPORTED_COMMANDS: Mapping[int, frozenset[int]] = {t: frozenset(s) for t, s in _SPECS.items()}


def validate_item(item: RawItem, mission_type: int = MISSION) -> Result:
    """The MAV_MISSION_RESULT for one item on its own (ACCEPTED = 0, so the result is falsy when fine)."""
    spec = _SPECS.get(mission_type, {}).get(item.command)
    if spec is None:
        return _R.UNSUPPORTED
    frames, check = spec
    if item.frame not in frames:
        return _R.UNSUPPORTED_FRAME
    return Result(check(item))


validate = validate_item


def validate_list(items: Sequence[RawItem], mission_type: int = MISSION) -> tuple[Result, int]:
    """(result, seq of the first offending item or -1): every item, then the rules that need the
    whole list: DO_JUMP targets inside the list and not the jump itself, an unrolled mission within
    ``MAX_LOCAL_ITEMS``, fence polygons made of ``vertex count`` consecutive vertices."""
    if mission_type not in MISSION_TYPES:
        return _R.UNSUPPORTED, -1
    n = len(items)
    if n > MAX_ITEMS[mission_type]:
        return _R.NO_SPACE, -1
    for seq, it in enumerate(items):
        r = validate_item(it, mission_type)
        if r:
            return r, seq
    if mission_type == MISSION:
        for seq, it in enumerate(items):
            if it.command == DO_JUMP and not (int(it.param1) < n and int(it.param1) != seq):
                return _R.INVALID_PARAM1, seq
        try:
            expand(items)
        except ExpansionTooLong:
            return _R.NO_SPACE, max(n - 1, 0)
    elif mission_type == FENCE:
        seq = 0
        while seq < n:
            it = items[seq]
            if it.command in _POLYGON:
                count = int(it.param1)
                for k in range(seq, seq + count):
                    if k >= n or items[k].command != it.command or int(items[k].param1) != count:
                        return _R.INVALID_PARAM1, min(k, n - 1)
                seq += count
            else:
                seq += 1
    return _R.ACCEPTED, -1


_PARAM_NAMES = ("param1", "param2", "param3", "param4", "x (latitude)", "y (longitude)", "z (altitude)")


def describe(result: Result | int, item: RawItem | None = None) -> str:
    """A short human reason for a refusal (for the STATUSTEXT beside the ACK)."""
    r = Result(result)
    if r == _R.UNSUPPORTED:
        return f"command {item.command} not supported" if item else "not supported"
    if r == _R.UNSUPPORTED_FRAME:
        return f"frame {item.frame} not supported for command {item.command}" if item else "frame not supported"
    if _R.INVALID_PARAM1 <= r <= _R.INVALID_PARAM7:
        name = _PARAM_NAMES[r - _R.INVALID_PARAM1]
        if item is not None:
            return f"{name} = {item.params[r - _R.INVALID_PARAM1]!r} invalid for command {item.command}"
        return f"{name} invalid"
    return {_R.NO_SPACE: "too many items", _R.INVALID_SEQUENCE: "item out of sequence",
            _R.DENIED: "another transfer is in progress", _R.OPERATION_CANCELLED: "cancelled"}.get(r, r.name.lower())
