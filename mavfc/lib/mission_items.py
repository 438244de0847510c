"""Mission items: validation against the MAVLink mission rules, and conversion to local NED.

Pure functions and immutable records only (no bus, no clock, no I/O), so the protocol server in
:mod:`mavfc.modules.mavlink.mission_proto` stays a thin state machine and every rule here can be
tested without sockets.

**Storage form.** An uploaded item is kept as a :class:`RawItem`: the command, the frame *as the
client sent it*, the seven parameters in natural units (degrees for global frames, metres for
``LOCAL_NED``, raw numbers for ``MISSION``; NaN kept as NaN) and ``autocontinue``. MISSION_ITEM_INT
and MISSION_ITEM decode into the same form (:func:`decode_xy`), so a mission uploaded with one
message can be downloaded with the other, and the params come back exactly as stored (the
contract asks for that, NaN included). Only the frame number is normalised on the way out, as
PX4 does: an _INT message says 5/6, a float message 0/3 (:func:`wire_frame`), because
``mavsdk_server`` 4.0.5 refuses waypoints in frame 3 on download while MAVSDK 4.1 takes both.

**Result codes** are MAV_MISSION_RESULT values (:class:`Result`); the protocol ACKs with them
unchanged. Checks run in the order the client can act on: unknown command (UNSUPPORTED) before
frame (UNSUPPORTED_FRAME) before parameters (INVALID_PARAMn, n = the MAVLink parameter index:
param5 = x/latitude, param6 = y/longitude, param7 = z/altitude).

**Conversion** (:func:`to_local`, :func:`convert`) turns a mission (type 0) into the navigator's
:class:`~mavfc.msgs.MissionItem` list:

* DO_JUMP is **unrolled** by running the item list as a program: each jump keeps its own counter
  (PX4 and ArduPilot semantics: a jump with repeat count r jumps back r times, so the loop body
  runs r + 1 times; counters are never reset, so an inner loop inside an outer loop runs its
  repeats only on the first outer pass). The unrolled list is bounded by ``MAX_LOCAL_ITEMS`` (and
  the interpretation by ``MAX_EXPANSION_STEPS``); a longer program is refused at upload with
  NO_SPACE. Repeat count -1 ("forever") cannot be unrolled and is refused (INVALID_PARAM2).
* DO_CHANGE_SPEED folds into the **next** navigation item's ``speed_m_s`` (MAVSDK puts the speed
  item *after* the waypoint it belongs to, meaning "from here on"), -1 = unchanged, -2 = the
  default cruise speed if one is given.
* NAV_DELAY adds its delay to the hold time of the previous position item (a delay before any
  position item, or after a land/RTL, has nothing to hold at and is ignored).
* Relative-altitude frames are measured from the home altitude (the ``home_position`` AMSL
  altitude, or the local origin's if there is no home yet); absolute frames from the local origin.
  Takeoff with NaN altitude climbs to ``takeoff_alt_m`` above home; land, RTL and takeoff without
  a horizontal position (NaN, or lat = lon = 0 as PX4/QGC send it) get NaN x/y = "where you are".

Each local item remembers the MAVLink seq it came from (:attr:`Conversion.seqs`), which is what
MISSION_CURRENT / MISSION_ITEM_REACHED report and MISSION_SET_CURRENT maps back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, NamedTuple

from mavfc.frames import global_to_local_ned, wrap_pi
from mavfc.msgs import MissionItem

NAN = math.nan
INT32_MAX = 2**31 - 1  # "unset" in integer fields (MISSION_ITEM_INT x/y), the int twin of NaN

# --------------------------------------------------------------------------- MAVLink numbers
# (Mirrored rather than imported so this module stays pure; a test checks them against the dialect.)

MISSION, FENCE, RALLY, ALL = 0, 1, 2, 255
MISSION_TYPES = (MISSION, FENCE, RALLY)

FRAME_GLOBAL = 0
FRAME_LOCAL_NED = 1
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
GLOBAL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT_INT})
ABSOLUTE_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})
_TO_INT_FRAME = {FRAME_GLOBAL: FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT: FRAME_GLOBAL_RELATIVE_ALT_INT}
_TO_FLOAT_FRAME = {FRAME_GLOBAL_INT: FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT_INT: FRAME_GLOBAL_RELATIVE_ALT}

NAV_WAYPOINT = 16
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
NAV_DELAY = 93
DO_JUMP = 177
DO_CHANGE_SPEED = 178
NAV_FENCE_RETURN_POINT = 5000
NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
NAV_FENCE_CIRCLE_INCLUSION = 5003
NAV_FENCE_CIRCLE_EXCLUSION = 5004
NAV_RALLY_POINT = 5100
_POLYGON = frozenset({NAV_FENCE_POLYGON_VERTEX_INCLUSION, NAV_FENCE_POLYGON_VERTEX_EXCLUSION})


class Result(IntEnum):
    """MAV_MISSION_RESULT."""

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
MAX_LOCAL_ITEMS = 2000  # navigation items after DO_JUMP unrolling
MAX_EXPANSION_STEPS = 20000  # items visited while unrolling (DO items count too)
ALT_MIN_M, ALT_MAX_M = -1000.0, 20000.0  # plausible altitudes, AMSL or relative
LOCAL_LIMIT_M = 100_000.0  # |x|, |y|, |z| in LOCAL_NED
MAX_TIME_S = 86400.0  # hold / loiter / delay
MAX_RADIUS_M = 100_000.0  # acceptance radius, fence circle radius
MAX_SPEED_M_S = 50.0  # the commander's DO_CHANGE_SPEED limit


# --------------------------------------------------------------------------- the stored item


@dataclass(frozen=True, slots=True)
class RawItem:
    """One mission item as uploaded, in natural units (see the module docstring)."""

    command: int
    frame: int
    param1: float = NAN
    param2: float = NAN
    param3: float = NAN
    param4: float = NAN
    x: float = NAN  # latitude deg (global frames), north m (LOCAL_NED), raw (MISSION)
    y: float = NAN  # longitude deg, east m, raw
    z: float = NAN  # altitude m (AMSL or relative, by frame), down m (LOCAL_NED), raw
    autocontinue: int = 1

    @property
    def params(self) -> tuple[float, float, float, float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z)


def _xy_scale(frame: int) -> float:
    """Scale of MISSION_ITEM_INT x/y: degE7 for global frames, metres * 1e4 for local ones, 1 for MISSION."""
    if frame == FRAME_MISSION:
        return 1.0
    if frame in (FRAME_LOCAL_NED, 4, 7, 8, 9, 12, 20, 21):  # LOCAL_NED, LOCAL_ENU, offsets, body frames
        return 1e4
    return 1e7  # global frames, including the ones we refuse (terrain): only decoded, never stored


def decode_xy(frame: int, x: float, y: float, is_int: bool) -> tuple[float, float]:
    """x/y of a received item in natural units. MISSION_ITEM_INT carries degE7 (global) or m * 1e4
    (local) whatever the frame number says (MAVSDK 4.1 sends frame 3 in ITEM_INT); INT32_MAX means
    unset and becomes NaN. MISSION_ITEM carries the natural units already."""
    if not is_int:
        return float(x), float(y)
    s = _xy_scale(frame)

    def one(v: float) -> float:
        return NAN if int(v) == INT32_MAX else (float(v) if s == 1.0 else int(v) / s)

    return one(x), one(y)


def encode_xy_int(item: RawItem) -> tuple[int, int]:
    """x/y for MISSION_ITEM_INT (inverse of :func:`decode_xy`; NaN -> INT32_MAX)."""
    s = _xy_scale(item.frame)

    def one(v: float) -> int:
        if not math.isfinite(v):
            return INT32_MAX
        i = int(round(v * s))
        return max(-INT32_MAX, min(INT32_MAX, i))

    return one(item.x), one(item.y)


def wire_frame(frame: int, is_int: bool) -> int:
    """Frame number to send back: 5/6 in MISSION_ITEM_INT, 0/3 in MISSION_ITEM (as PX4 does)."""
    return (_TO_INT_FRAME if is_int else _TO_FLOAT_FRAME).get(frame, frame)


def item_from_fields(command: int, frame: int, params: Sequence[float], autocontinue: int = 1,
                     is_int: bool = False) -> RawItem:
    """A RawItem from the seven MAVLink parameters (x/y as on the wire, see :func:`decode_xy`)."""
    p = [float(v) for v in params]
    if len(p) != 7:
        raise ValueError("a mission item has 7 parameters")
    x, y = decode_xy(frame, p[4], p[5], is_int)
    return RawItem(int(command), int(frame), p[0], p[1], p[2], p[3], x, y, p[6], int(autocontinue))


# --------------------------------------------------------------------------- JSON (for the store)


def _num_out(v: float) -> float | str | None:
    if math.isnan(v):
        return None  # as in QGC .plan files: null = NaN
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def _num_in(v: Any) -> float:
    if v is None:
        return NAN
    if isinstance(v, str):
        if v not in ("inf", "-inf"):
            raise ValueError(f"bad number {v!r}")
        return float(v)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"bad number {v!r}")
    return float(v)


def item_to_json(item: RawItem) -> dict[str, Any]:
    """Strict-JSON form (no NaN tokens): ``{"command", "frame", "params": [7 numbers or null], "autocontinue"}``."""
    return {"command": item.command, "frame": item.frame, "params": [_num_out(v) for v in item.params],
            "autocontinue": item.autocontinue}


def item_from_json(d: Mapping[str, Any]) -> RawItem:
    """Inverse of :func:`item_to_json`; ValueError on anything malformed."""
    try:
        params = [_num_in(v) for v in d["params"]]
        command, frame, ac = d["command"], d["frame"], d.get("autocontinue", 1)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"bad mission item {d!r}") from exc
    if len(params) != 7 or not all(isinstance(v, int) and not isinstance(v, bool) for v in (command, frame, ac)):
        raise ValueError(f"bad mission item {d!r}")
    return RawItem(command, frame, *params, autocontinue=ac)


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


def _no_xy(item: RawItem) -> bool:
    """No horizontal position given: NaN/NaN, or 0/0 in a global frame (PX4's "current position")."""
    if math.isnan(item.x) and math.isnan(item.y):
        return True
    return item.frame in GLOBAL_FRAMES and item.x == 0.0 and item.y == 0.0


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
    if not (xy_optional and _no_xy(item)):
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


_Check = Any  # Callable[[RawItem], Result]
_SPECS: dict[int, dict[int, tuple[frozenset[int], _Check]]] = {
    MISSION: {
        NAV_WAYPOINT: (_ALL_NAV_FRAMES, _waypoint),
        NAV_LOITER_TIME: (_ALL_NAV_FRAMES, _loiter_time),
        NAV_RETURN_TO_LAUNCH: (_NAV_OR_MISSION, _rtl),
        NAV_LAND: (_NAV_OR_MISSION, _land),
        NAV_TAKEOFF: (_ALL_NAV_FRAMES, _takeoff),
        NAV_DELAY: (_DO_FRAMES, _delay),
        DO_JUMP: (_DO_FRAMES, _do_jump),
        DO_CHANGE_SPEED: (_DO_FRAMES, _change_speed),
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


# --------------------------------------------------------------------------- DO_JUMP unrolling


class ExpansionTooLong(ValueError):
    """The unrolled mission exceeds MAX_LOCAL_ITEMS / MAX_EXPANSION_STEPS."""


class ReferenceUnknown(ValueError):
    """A global-frame item cannot be placed without the local origin (vehicle_local_position ref)."""


class Expanded(NamedTuple):
    """One navigation item of the unrolled mission."""

    seq: int  # MAVLink seq of the item it came from
    item: RawItem
    speed_m_s: float  # folded DO_CHANGE_SPEED (NaN = unchanged)
    extra_hold_s: float  # folded NAV_DELAYs


_NAV_KINDS = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF})
_HOLDABLE = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME, NAV_TAKEOFF})


def expand(items: Sequence[RawItem], default_speed_m_s: float = NAN) -> list[Expanded]:
    """Run the mission as a program (see the module docstring); the result has only navigation items."""
    out: list[Expanded] = []
    counters: dict[int, int] = {}
    pending_speed = NAN
    pc = steps = 0
    n = len(items)
    while pc < n:
        steps += 1
        if steps > MAX_EXPANSION_STEPS:
            raise ExpansionTooLong(f"more than {MAX_EXPANSION_STEPS} steps")
        it = items[pc]
        c = it.command
        if c == DO_JUMP:
            done = counters.get(pc, 0)
            if done < int(it.param2):
                counters[pc] = done + 1
                pc = int(it.param1)
            else:
                pc += 1
            continue
        pc += 1
        if c == DO_CHANGE_SPEED:
            if math.isnan(it.param1) or it.param1 in (0.0, 1.0):  # climb/descent speeds: not horizontal
                if it.param2 > 0:
                    pending_speed = it.param2
                elif it.param2 == -2.0 and math.isfinite(default_speed_m_s):
                    pending_speed = default_speed_m_s
            continue
        if c == NAV_DELAY:
            if out and out[-1].item.command in _HOLDABLE:
                out[-1] = out[-1]._replace(extra_hold_s=out[-1].extra_hold_s + it.param1)
            continue
        if c not in _NAV_KINDS:
            continue
        out.append(Expanded(pc - 1, it, pending_speed, 0.0))
        pending_speed = NAN
        if len(out) > MAX_LOCAL_ITEMS:
            raise ExpansionTooLong(f"more than {MAX_LOCAL_ITEMS} navigation items after unrolling DO_JUMP")
    return out


# --------------------------------------------------------------------------- conversion


class Conversion(NamedTuple):
    items: tuple[MissionItem, ...]
    seqs: tuple[int, ...]  # seqs[i] = MAVLink seq of items[i]


def _yaw(deg: float) -> float:
    return wrap_pi(math.radians(deg)) if math.isfinite(deg) else NAN


def _position(it: RawItem, ref: tuple[float, float, float], home_down: float,
              takeoff_alt_m: float) -> tuple[float, float, float]:
    c = it.command
    if c == NAV_RETURN_TO_LAUNCH:
        return (NAN, NAN, NAN)
    no_xy = it.frame == FRAME_MISSION or _no_xy(it)
    z = it.z
    if c == NAV_LAND:
        z = NAN  # down to the ground
    elif c == NAV_TAKEOFF and not math.isfinite(z):
        z = NAN
    if it.frame == FRAME_LOCAL_NED or it.frame == FRAME_MISSION:
        n, e = (NAN, NAN) if no_xy else (it.x, it.y)
        d = z if it.frame == FRAME_LOCAL_NED else NAN
        if c == NAV_TAKEOFF and math.isnan(d):
            d = home_down - takeoff_alt_m
        return (n, e, d)
    ref_lat, ref_lon, ref_alt = ref
    if no_xy:
        n = e = NAN
    else:
        if not (math.isfinite(ref_lat) and math.isfinite(ref_lon)):
            raise ReferenceUnknown("no local origin yet")
        n, e, _ = global_to_local_ned(it.x, it.y, 0.0, ref_lat, ref_lon, 0.0)
    if c == NAV_TAKEOFF and math.isnan(z):
        d = home_down - takeoff_alt_m
    elif math.isnan(z):
        d = NAN
    elif it.frame in RELATIVE_FRAMES:
        d = home_down - z
    else:
        if not math.isfinite(ref_alt):
            raise ReferenceUnknown("no local origin altitude yet")
        d = -(z - ref_alt)
    return (n, e, d)


def convert(items: Sequence[RawItem], ref_lat: float, ref_lon: float, ref_alt_amsl: float,
            home_alt_amsl: float = NAN, *, takeoff_alt_m: float = 2.5,
            default_speed_m_s: float = NAN) -> Conversion:
    """Unroll and convert a mission (type 0) to local NED. ``home_alt_amsl`` NaN = home at the origin's
    altitude. Raises :class:`ReferenceUnknown` if a global position needs an origin that is NaN, and
    :class:`ExpansionTooLong` for a DO_JUMP program beyond the bounds."""
    if math.isfinite(home_alt_amsl) and math.isfinite(ref_alt_amsl):
        home_down = -(home_alt_amsl - ref_alt_amsl)  # home's z in the local frame
    else:
        home_down = 0.0
    ref = (ref_lat, ref_lon, ref_alt_amsl)
    local: list[MissionItem] = []
    seqs: list[int] = []
    for ex in expand(items, default_speed_m_s):
        it = ex.item
        c = it.command
        hold, acc, yaw = 0.0, NAN, NAN
        if c == NAV_WAYPOINT:
            hold = it.param1 if math.isfinite(it.param1) else 0.0
            acc = it.param2 if math.isfinite(it.param2) and it.param2 > 0 else NAN
            yaw = _yaw(it.param4)
        elif c == NAV_LOITER_TIME:
            hold = it.param1
        elif c in (NAV_TAKEOFF, NAV_LAND):
            yaw = _yaw(it.param4)
        if c in _HOLDABLE:
            hold += ex.extra_hold_s
        pos = _position(it, ref, home_down, takeoff_alt_m)
        local.append(MissionItem(pos, acc, hold, yaw, c, ex.speed_m_s))
        seqs.append(ex.seq)
    return Conversion(tuple(local), tuple(seqs))


def to_local(items: Sequence[RawItem], ref_lat: float, ref_lon: float, ref_alt_amsl: float,
             home_alt_amsl: float = NAN, *, takeoff_alt_m: float = 2.5,
             default_speed_m_s: float = NAN) -> tuple[MissionItem, ...]:
    """The navigator's items for a mission (see :func:`convert`, which also returns the seq map)."""
    return convert(items, ref_lat, ref_lon, ref_alt_amsl, home_alt_amsl, takeoff_alt_m=takeoff_alt_m,
                   default_speed_m_s=default_speed_m_s).items


def index_for_seq(seqs: Sequence[int], seq: int) -> int:
    """Local index to continue from when a client sets MAVLink item ``seq`` current: its first
    occurrence in the unrolled mission, else (a DO item) the first navigation item after it; -1 if
    there is none."""
    best = -1
    for i, s in enumerate(seqs):
        if s == seq:
            return i
        if s > seq and (best < 0 or s < seqs[best]):
            best = i
    return best
