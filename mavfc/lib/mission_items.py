"""Mission items: the stored form of an uploaded item, its wire and JSON encodings, and the
conversion of a mission to local NED.

Pure functions and immutable records only (no bus, no clock, no I/O), so the protocol server in
:mod:`mavfc.modules.mavlink.mission_proto` stays a thin state machine and every rule here can be
tested without sockets. The checks an item must pass before it is stored, and their result codes,
are in :mod:`mavfc.lib.mission_validate`; this module is the data they check and what an accepted
mission becomes.

**Storage form.** An uploaded item is kept as a :class:`RawItem`: the command, the frame *as the
client sent it*, the seven parameters in natural units (degrees for global frames, metres for
``LOCAL_NED``, raw numbers for ``MISSION``; NaN kept as NaN) and ``autocontinue``. MISSION_ITEM_INT
and MISSION_ITEM decode into the same form (:func:`decode_xy`), so a mission uploaded with one
message can be downloaded with the other, and the params come back exactly as stored (the
contract asks for that, NaN included). Only the frame number is normalised on the way out, as
PX4 does: an _INT message says 5/6, a float message 0/3 (:func:`wire_frame`), because
``mavsdk_server`` 4.0.5 refuses waypoints in frame 3 on download while MAVSDK 4.1 takes both.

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
* DO_SET_ROI_LOCATION (and the older DO_SET_ROI with MAV_ROI_LOCATION) sets the Region of Interest
  for every following navigation item, until DO_SET_ROI_NONE (or DO_SET_ROI with MAV_ROI_NONE):
  each carries it as ``roi_ned_m`` (NaN = none), and the navigator faces it, as PX4 does.
* NAV_LOITER_UNLIM holds at its position for ever (``hold_time_s`` infinite), facing its param4
  yaw if given: the mission goes on only when a client sets another current item or mode, as
  in PX4 (which never reports the item reached).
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
from typing import Any, NamedTuple

from mavfc.frames import global_to_local_ned, wrap_pi
from mavfc.msgs import VEC3_NAN, MissionItem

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
NAV_LOITER_UNLIM = 17
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
NAV_DELAY = 93
DO_JUMP = 177
DO_CHANGE_SPEED = 178
DO_SET_ROI_LOCATION = 195
DO_SET_ROI_NONE = 197
DO_SET_ROI = 201  # deprecated: param1 MAV_ROI (0 none, 3 location)
ROI_NONE, ROI_LOCATION = 0, 3
NAV_FENCE_RETURN_POINT = 5000
NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
NAV_FENCE_CIRCLE_INCLUSION = 5003
NAV_FENCE_CIRCLE_EXCLUSION = 5004
NAV_RALLY_POINT = 5100


# --------------------------------------------------------------------------- limits

MAX_LOCAL_ITEMS = 2000  # navigation items after DO_JUMP unrolling
MAX_EXPANSION_STEPS = 20000  # items visited while unrolling (DO items count too)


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


def xy_unset(item: RawItem) -> bool:
    """No horizontal position given: NaN/NaN, or 0/0 in a global frame (PX4's "current position")."""
    if math.isnan(item.x) and math.isnan(item.y):
        return True
    return item.frame in GLOBAL_FRAMES and item.x == 0.0 and item.y == 0.0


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
    roi: RawItem | None = None  # the Region of Interest in force while it is flown (None: none)


_NAV_KINDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND,
                        NAV_TAKEOFF})
_HOLDABLE = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME, NAV_TAKEOFF})


def expand(items: Sequence[RawItem], default_speed_m_s: float = NAN) -> list[Expanded]:
    """Run the mission as a program (see the module docstring); the result has only navigation items."""
    out: list[Expanded] = []
    counters: dict[int, int] = {}
    pending_speed = NAN
    roi: RawItem | None = None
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
        if c == DO_SET_ROI_LOCATION or (c == DO_SET_ROI and it.param1 == ROI_LOCATION):
            roi = it  # from the next navigation item on, until DO_SET_ROI_NONE (PX4)
            continue
        if c == DO_SET_ROI_NONE or (c == DO_SET_ROI and it.param1 == ROI_NONE):
            roi = None
            continue
        if c == NAV_DELAY:
            if out and out[-1].item.command in _HOLDABLE:
                out[-1] = out[-1]._replace(extra_hold_s=out[-1].extra_hold_s + it.param1)
            continue
        if c not in _NAV_KINDS:
            continue
        out.append(Expanded(pc - 1, it, pending_speed, 0.0, roi))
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
    no_xy = it.frame == FRAME_MISSION or xy_unset(it)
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
        elif c == NAV_LOITER_UNLIM:
            hold = math.inf  # held until the mission is told otherwise (another item, another mode)
            yaw = _yaw(it.param4)
        elif c in (NAV_TAKEOFF, NAV_LAND):
            yaw = _yaw(it.param4)
        if c in _HOLDABLE:
            hold += ex.extra_hold_s
        pos = _position(it, ref, home_down, takeoff_alt_m)
        roi = _position(ex.roi, ref, home_down, takeoff_alt_m) if ex.roi is not None else VEC3_NAN
        local.append(MissionItem(pos, acc, hold, yaw, c, ex.speed_m_s, roi))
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
