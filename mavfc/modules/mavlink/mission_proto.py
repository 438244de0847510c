"""The MAVLink mission protocol, server side, for missions (type 0), geofences (1) and rally points (2).

What a client sees (contract section 7; MAVSDK 4.1, ``mavsdk_server`` 4.0.5 and QGroundControl):

* **Upload**: MISSION_COUNT -> we ask for each item with MISSION_REQUEST_INT (answered with
  MISSION_ITEM_INT or the legacy MISSION_ITEM, both accepted) -> MISSION_ACK with a precise
  MAV_MISSION_RESULT: ACCEPTED, UNSUPPORTED (unknown command), UNSUPPORTED_FRAME, INVALID_PARAMn
  (NaN / out-of-range value; 5 = latitude/x, 6 = longitude/y, 7 = altitude), INVALID_SEQUENCE
  (an item beyond the ones requested), NO_SPACE (above ``MAX_ITEMS`` or an unrolled mission
  too long), DENIED (another client is uploading), OPERATION_CANCELLED (we gave up after
  ``max_retries`` unanswered requests). Items are checked as they arrive and the upload stops
  at the first bad one; the items go to a staging list and replace the stored ones only when the
  whole list is accepted, so **a failed or cancelled upload loses nothing**.
* **A window of requests** (:mod:`.mission_upload`): up to ``request_window`` items are asked for
  at once, in order, so one module run takes every item that has arrived (``request_window = 1``
  is PX4's one-at-a-time). Items are still consumed in order; one ahead of a gap is parked.
* **Retries**: an unanswered request is re-sent every ``retry_timeout_s`` (wall clock, checked in
  :meth:`poll`), up to ``max_retries`` times. A repeated MISSION_COUNT restarts the upload; a
  re-sent item already received is ignored; the last item re-sent after our final ACK (the ACK
  was lost) gets the same ACK again. A client that answers MISSION_REQUEST_INT with ACK
  UNSUPPORTED is asked again with the legacy MISSION_REQUEST (as PX4 does).
* **Download**: MISSION_REQUEST_LIST -> MISSION_COUNT (to the requester) -> MISSION_REQUEST_INT
  -> MISSION_ITEM_INT, or MISSION_REQUEST -> MISSION_ITEM (PX4 answers in the family it is asked
  in) -> the client's ACK. Each requester downloads a snapshot taken at its REQUEST_LIST, so an
  upload finishing meanwhile cannot mix two missions. Params come back as stored (NaN included);
  the frame comes back as 5/6 in ITEM_INT and 0/3 in ITEM.
* **MISSION_CLEAR_ALL** per type, 255 = all three. **MISSION_SET_CURRENT** publishes
  ``VehicleCommand(SET_MISSION_CURRENT, param1=local index)`` on ``vehicle_command`` for the
  commander to decide (the navigator indexes its
  local list, which differs from MAVLink seqs once DO items fold in or DO_JUMP unrolls; see
  :meth:`index_for_seq`) and answers MISSION_CURRENT with the requested seq, as MAVSDK waits for.
* **Progress**: this object has a ``mission_current()`` hook, so the MAVLink module streams our
  MISSION_CURRENT (1 Hz) and leaves MISSION_ITEM_REACHED to us; :meth:`poll` returns a
  MISSION_CURRENT on every change and one ITEM_REACHED per newly reached item, with MAVLink seqs
  (``total`` = the uploaded item count). A mission published on the bus by someone else (an
  experiment, a test) is reported with index = seq.

Items are checked by :mod:`mavfc.lib.mission_validate`; the accepted mission is converted to local
NED by :mod:`mavfc.lib.mission_items` (DO_JUMP unrolling, speed folding, frames) and published as
``Mission`` with a new ``mission_id`` after every accepted upload or clear of type 0, and at
start-up if one was stored. Until
``vehicle_local_position`` carries a finite origin the mission is kept raw and published as soon
as one arrives. Relative altitudes are measured from home, so when home (or the origin) moves
by more than 5 cm the mission is converted again and republished, continuing from the current
item (home is only set at arming, after most uploads). Fences and rally points are validated,
stored and published in global coordinates on ``geofence`` (the commander enforces it) and
``rally_points`` (Return's destinations) after every change and at start-up.

**Persistence**: with ``storage_path`` all three lists (and the mission id) are written there as
JSON after every change, atomically (temp file + fsync + ``os.replace``), and reloaded at
construction; a missing, unreadable or invalid file (or list) is reported on STATUSTEXT and
skipped, never fatal. Without it nothing touches the disk (tests). The runner passes it through
the MAVLink module's factory hook::

    MavlinkConfig(..., mission_factory=MissionProtocol.factory(storage_path=state_dir / "mission.json"))
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavfc.clock import Clock
from mavfc.lib import mission_items as mi
from mavfc.lib import mission_validate as mv
from mavfc.lib.mission_items import MISSION_TYPES, RawItem
from mavfc.lib.mission_validate import Result
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import mission_store
from mavfc.modules.mavlink.mission_publish import MissionPlans
from mavfc.modules.mavlink.mission_upload import DEFAULT_WINDOW, Partner, Reply, Upload, first_waypoint_too_far
from mavfc.msgs import (
    CommandId,
    MissionItem,
    StatusText,
    VehicleCommand,
)
from mavfc.params import Param

NAN = math.nan
_TYPE_NAMES = {mi.MISSION: "Mission", mi.FENCE: "Geofence", mi.RALLY: "Rally point"}
_SEV_CRITICAL, _SEV_WARNING, _SEV_INFO = 2, 4, 6


@dataclass(slots=True)
class _Download:
    items: tuple[RawItem, ...]
    last_us: int


class MissionProtocol(MissionPlans):
    """See the module docstring. ``handle`` and ``poll`` are what the MAVLink module calls."""

    SUBSCRIBES: tuple[str, ...] = ("vehicle_local_position", "home_position", "mission_progress", "navigator_defaults",
                                   "vehicle_status", "mission")
    PUBLISHES: tuple[str, ...] = ("mission", "vehicle_command", "statustext", "geofence", "rally_points")
    PARAMS: tuple[Param, ...] = (
        Param("MIS_DIST_1WP", 900.0, 0.0, 100_000.0, unit="m", description="Refuse a mission whose first "
              "waypoint is farther than this from home (0 = no check)"),
    )
    capabilities = (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)

    def __init__(self, bus: Any, params: Any, sysid: int, compid: int, *, storage_path: str | os.PathLike[str] |
                 None = None, clock: Clock | None = None, retry_timeout_s: float = 0.5, max_retries: int = 5,
                 download_timeout_s: float = 30.0, request_window: int = DEFAULT_WINDOW) -> None:
        self.bus = bus
        self.params = params
        self.sysid = sysid
        self.compid = compid
        self.storage_path = Path(storage_path) if storage_path is not None else None
        self._clock = clock
        self._retry_us = int(retry_timeout_s * 1e6)
        self._max_retries = max_retries
        self._download_timeout_us = int(download_timeout_s * 1e6)
        self._window = max(1, int(request_window))  # outstanding item requests (mission_upload.py)
        self._lpos = bus.subscription("vehicle_local_position")
        self._home = bus.subscription("home_position")
        self._nav_defaults = bus.subscription("navigator_defaults")
        self.dist_1wp_m = 0.0  # MIS_DIST_1WP, set by the MAVLink module (0: no check)
        self._progress = bus.subscription("mission_progress")
        self._status = bus.subscription("vehicle_status")
        self._mission_topic = bus.subscription("mission")
        self._mission_pub = bus.publication("mission")
        self._cmd_pub = bus.publication("vehicle_command")
        self._text_pub = bus.publication("statustext")
        self._fence_pub = bus.publication("geofence")
        self._rally_pub = bus.publication("rally_points")
        self._fence_id = 0

        self._lists: dict[int, tuple[RawItem, ...]] = {t: () for t in MISSION_TYPES}
        self._seqs: tuple[int, ...] = ()  # MAVLink seq of each local item of the stored mission
        self._local: tuple[MissionItem, ...] = ()  # what we last published
        self._mission_id = 0
        self._published_id: int | None = None
        self._pending = False  # stored mission waiting for a local origin
        self._pending_start = 0
        self._conv_key: tuple[Any, ...] | None = None
        self._upload: Upload | None = None
        self._downloads: dict[tuple[Partner, int], _Download] = {}
        self._last_result: dict[tuple[Partner, int], tuple[int, int]] = {}  # -> (last seq, result)
        self._in_flight: dict[tuple[Partner, int], range] = {}  # seqs still asked for when an upload was refused
        self._override: tuple[int, Any] | None = None  # (seq set current, progress key at that time)
        self._mc_last: tuple[int, int, int, int] | None = None
        self._reached_key: tuple[int, int] | None = None
        self._wall_us = -1  # wall time of the last poll; -1 until the first (stamps taken then)
        self.save_errors = 0
        self._handlers: dict[str, Callable[[Any, Partner, Reply], None]] = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": lambda m, p, r: self._on_item(m, p, r, True),
            "MISSION_ITEM": lambda m, p, r: self._on_item(m, p, r, False),
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": lambda m, p, r: self._on_request(m, p, r, True),
            "MISSION_REQUEST": lambda m, p, r: self._on_request(m, p, r, False),
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_REQUEST_PARTIAL_LIST": self._on_partial,
            "MISSION_WRITE_PARTIAL_LIST": self._on_partial,
        }
        self._load()
        self._publish_fence()
        self._publish_rally()

    @classmethod
    def factory(cls, **kwargs: Any) -> Callable[[Any, Any, int, int], MissionProtocol]:
        """``MavlinkConfig(mission_factory=MissionProtocol.factory(storage_path=...))``."""

        def make(bus: Any, params: Any, sysid: int, compid: int) -> MissionProtocol:
            return cls(bus, params, sysid, compid, **kwargs)

        return make

    # ------------------------------------------------------------------ public interface
    def handle(self, msg: Any, reply: Reply) -> bool:
        """Consume one incoming mission message (True), or leave it (False: not a mission message
        this server answers, or addressed to another system / component)."""
        h = self._handlers.get(msg.get_type())
        if h is None:
            return False
        if getattr(msg, "target_system", 0) not in (0, self.sysid):
            return False
        if getattr(msg, "target_component", 0) not in (0, self.compid, M.MAV_COMP_ID_MISSIONPLANNER):
            return False
        h(msg, (msg.get_srcSystem(), msg.get_srcComponent()), reply)
        return True

    def poll(self, now_us: int) -> list[Any] | None:
        """Wall-clock housekeeping, every module run: upload retries and timeout, stale download
        snapshots, the local origin / home watch, and the MISSION_CURRENT / MISSION_ITEM_REACHED
        to broadcast."""
        self._wall_us = now_us
        up = self._upload
        if up is not None and up.last_sent_us < 0:
            up.last_sent_us = now_us  # sent before the first poll: start its timer now
        if up is not None and now_us - up.last_sent_us >= self._retry_us:
            if up.retries >= self._max_retries:
                self._upload = None
                self._ack(up.reply, up.partner, Result.OPERATION_CANCELLED, up.mission_type)
                self._text(_SEV_WARNING, f"{_TYPE_NAMES[up.mission_type]} upload timed out at item {up.next_seq}")
            else:
                up.retries += 1
                self._request(up, retry=True)
        for k, d in list(self._downloads.items()):
            if d.last_us < 0:
                d.last_us = now_us
            elif now_us - d.last_us > self._download_timeout_us:
                del self._downloads[k]
        self._track_reference()

        out: list[Any] = []
        fields = self._current_fields()
        if self._mc_last is not None and fields != self._mc_last:
            out.append(M.MAVLink_mission_current_message(*fields))
        self._mc_last = fields
        prog = self._progress.latest()
        if prog is not None:
            key = (prog.mission_id, prog.reached_index)
            if key != self._reached_key:
                self._reached_key = key
                if prog.reached_index >= 0:
                    seqs = self._seqs if prog.mission_id == self._published_id else None
                    out.append(M.MAVLink_mission_item_reached_message(self._seq_of(seqs, prog.reached_index)))
        return out or None

    def mission_current(self) -> Any:
        """MISSION_CURRENT now (the MAVLink module's stream hook)."""
        return M.MAVLink_mission_current_message(*self._current_fields())

    def seq_for_index(self, index: int) -> int:
        """MAVLink seq of local item ``index`` of the mission we published."""
        return self._seq_of(self._seqs, index)

    def index_for_seq(self, seq: int) -> int:
        """Local index the navigator should continue from when MAVLink item ``seq`` is made current
        (for a DO_SET_MISSION_CURRENT command arriving as COMMAND_LONG too)."""
        i = mi.index_for_seq(self._seqs, seq)
        return i if i >= 0 else max(len(self._seqs) - 1, 0)

    def items(self, mission_type: int = mi.MISSION) -> tuple[RawItem, ...]:
        """The stored list of one type (for tests and tools)."""
        return self._lists[mission_type]

    # ------------------------------------------------------------------ upload
    def _on_count(self, msg: Any, partner: Partner, reply: Reply) -> None:
        mtype = msg.mission_type
        if mtype not in MISSION_TYPES:
            self._ack(reply, partner, Result.UNSUPPORTED, mtype)
            return
        up = self._upload
        if up is not None and up.partner != partner:
            self._ack(reply, partner, Result.DENIED, mtype)
            self._text(_SEV_WARNING, f"{_TYPE_NAMES[mtype]} upload refused: another upload is in progress")
            return
        self._upload = None  # a repeated COUNT from the same client restarts its upload
        if msg.count > mv.MAX_ITEMS[mtype]:
            self._finish(partner, reply, mtype, -1, Result.NO_SPACE,
                         f"{msg.count} items, at most {mv.MAX_ITEMS[mtype]}")
            return
        if msg.count == 0:  # an empty upload is a clear
            self._commit(mtype, ())
            self._finish(partner, reply, mtype, -1, Result.ACCEPTED)
            return
        self._upload = Upload(partner, reply, mtype, msg.count, self._window)
        self._request(self._upload)

    def _request(self, up: Upload, retry: bool = False) -> None:
        """Ask for the window's new items, or (``retry``) again for every one still missing."""
        up.last_sent_us = self._wall_us
        cls = M.MAVLink_mission_request_int_message if up.use_int else M.MAVLink_mission_request_message
        for seq in up.to_request(retry):
            if seq not in up.ahead:
                up.reply(cls(up.partner[0], up.partner[1], seq, up.mission_type))

    def _on_item(self, msg: Any, partner: Partner, reply: Reply, is_int: bool) -> None:
        mtype, seq = msg.mission_type, msg.seq
        up = self._upload
        if up is None or up.partner != partner:
            last = self._last_result.get((partner, mtype))
            if last is not None and last[0] == seq:
                self._ack(reply, partner, last[1], mtype)  # our final ACK was lost: say it again
            elif up is None and seq in self._in_flight.get((partner, mtype), ()):
                pass  # the answer to a request of the window sent before the refusal: nothing to say
            elif up is None:
                self._ack(reply, partner, Result.ERROR, mtype)  # no upload in progress (as PX4)
            else:
                self._ack(reply, partner, Result.DENIED, mtype)
            return
        if mtype != up.mission_type:
            return  # not this transfer's item (QGC drops those too); the retry timer asks again
        state = up.expected(seq)
        if state == "dup":
            return  # a duplicate of an item we already have (our request crossed the client's resend)
        if state == "ahead":
            self._upload = None
            self._finish(partner, reply, mtype, seq, Result.INVALID_SEQUENCE, f"got item {seq}, expected {up.next_seq}",
                         range(up.next_seq, up.requested))
            return
        up.ahead[seq] = (msg, is_int)
        while up.next_seq in up.ahead:  # in order: this one and any parked behind it
            m, m_int = up.ahead.pop(up.next_seq)
            item = mi.item_from_fields(m.command, m.frame, (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z),
                                       m.autocontinue, m_int)
            r = mv.validate_item(item, mtype)
            if r:
                self._upload = None
                if up.requested > m.seq + 1:
                    # Requests for later items are out and answered: ask for this one once more, so
                    # the last request a client answered before our ACK names the refused item, as
                    # with one request at a time (clients report the failing item that way).
                    cls = M.MAVLink_mission_request_int_message if up.use_int else M.MAVLink_mission_request_message
                    reply(cls(partner[0], partner[1], m.seq, mtype))
                self._finish(partner, reply, mtype, m.seq, r, mv.describe(r, item),
                             range(m.seq + 1, up.requested))
                return
            up.items.append(item)
            up.retries = 0
        if up.next_seq < up.count:
            if up.next_seq > seq:  # progress: top the window up (a parked item asks for nothing)
                self._request(up)
            return
        self._upload = None
        r, bad = mv.validate_list(up.items, mtype)
        if r:
            self._finish(partner, reply, mtype, seq, r,
                         mv.describe(r, up.items[bad] if bad >= 0 else None) + (f" (item {bad})" if bad >= 0 else ""))
            return
        why = first_waypoint_too_far(up.items, self._home.latest(), self.dist_1wp_m) if mtype == mi.MISSION else ""
        if why:
            self._finish(partner, reply, mtype, -1, Result.DENIED, why)  # the stored plan stays as it was
            return
        self._commit(mtype, tuple(up.items))
        self._finish(partner, reply, mtype, seq, Result.ACCEPTED)
        n_payload = mv.payload_items(up.items) if mtype == mi.MISSION else 0
        if n_payload:
            self._text(_SEV_WARNING, f"Mission: {n_payload} camera/gimbal item{'s' if n_payload > 1 else ''} "
                                     "ignored (no camera or gimbal)")

    def set_limits(self, dist_1wp_m: float) -> None:
        """The MAVLink module hands over the store's own parameter values (it owns MIS_DIST_1WP)."""
        self.dist_1wp_m = float(dist_1wp_m)

    def _finish(self, partner: Partner, reply: Reply, mtype: int, seq: int, result: Result, why: str = "",
                in_flight: range = range(0)) -> None:
        """End an upload: remember the answer (for a client that re-sends its last item) and the
        requested items that may still arrive (``in_flight``: ignored when they do, not answered
        with an ERROR each), ACK it and, for a refusal, say why on STATUSTEXT (QGC shows only the
        code)."""
        self._last_result[(partner, mtype)] = (seq, int(result))
        self._in_flight[(partner, mtype)] = in_flight
        self._ack(reply, partner, result, mtype)
        if result != Result.ACCEPTED:
            where = f" at item {seq}" if seq >= 0 else ""
            self._text(_SEV_WARNING, f"{_TYPE_NAMES[mtype]} upload rejected{where}: {why or result.name}")

    def _on_ack(self, msg: Any, partner: Partner, reply: Reply) -> None:
        mtype = msg.mission_type
        up = self._upload
        if up is not None and up.partner == partner and up.mission_type == mtype:
            if msg.type == Result.UNSUPPORTED and up.retries < self._max_retries:
                up.use_int = not up.use_int  # the client does not speak this request family
                up.retries += 1
                self._request(up, retry=True)
            elif msg.type != Result.ACCEPTED:  # OPERATION_CANCELLED, or the client gave up with an error
                self._upload = None
                self._text(_SEV_INFO, f"{_TYPE_NAMES[mtype]} upload cancelled by the client; old list kept")
            return
        self._downloads.pop((partner, mtype), None)  # the end of a download

    # ------------------------------------------------------------------ download
    def _on_request_list(self, msg: Any, partner: Partner, reply: Reply) -> None:
        mtype = msg.mission_type
        if mtype not in MISSION_TYPES:
            self._ack(reply, partner, Result.UNSUPPORTED, mtype)
            return
        items = self._lists[mtype]
        self._downloads[(partner, mtype)] = _Download(items, self._wall_us)
        reply(M.MAVLink_mission_count_message(partner[0], partner[1], len(items), mtype))

    def _on_request(self, msg: Any, partner: Partner, reply: Reply, is_int: bool) -> None:
        mtype, seq = msg.mission_type, msg.seq
        if mtype not in MISSION_TYPES:
            self._ack(reply, partner, Result.UNSUPPORTED, mtype)
            return
        dl = self._downloads.get((partner, mtype))
        if dl is not None:
            dl.last_us = self._wall_us
        items = dl.items if dl is not None else self._lists[mtype]
        if not 0 <= seq < len(items):
            self._ack(reply, partner, Result.INVALID_SEQUENCE, mtype)
            return
        it = items[seq]
        current = 1 if mtype == mi.MISSION and seq == self._current_fields()[0] else 0
        frame = mi.wire_frame(it.frame, is_int)
        if is_int:
            x, y = mi.encode_xy_int(it)
            reply(M.MAVLink_mission_item_int_message(partner[0], partner[1], seq, frame, it.command, current,
                                                     it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                                     x, y, it.z, mtype))
        else:
            reply(M.MAVLink_mission_item_message(partner[0], partner[1], seq, frame, it.command, current,
                                                 it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                                 it.x, it.y, it.z, mtype))

    # ------------------------------------------------------------------ clear, set current, partial
    def _on_clear_all(self, msg: Any, partner: Partner, reply: Reply) -> None:
        mtype = msg.mission_type
        if mtype == mi.ALL:
            types: tuple[int, ...] = MISSION_TYPES
        elif mtype in MISSION_TYPES:
            types = (mtype,)
        else:
            self._ack(reply, partner, Result.UNSUPPORTED, mtype)
            return
        up = self._upload
        if up is not None and up.mission_type in types:
            if up.partner != partner:
                self._ack(reply, partner, Result.DENIED, mtype)
                return
            self._upload = None  # the uploader changed its mind
        for t in types:
            self._commit(t, (), save=False)
        self._save()
        self._ack(reply, partner, Result.ACCEPTED, mtype)

    def _on_set_current(self, msg: Any, partner: Partner, reply: Reply) -> None:
        seq = msg.seq
        seqs, total = self._mapping(self._mission_topic.latest())
        if not 0 <= seq < total:
            self._text(_SEV_WARNING, f"Mission: cannot set current item {seq}: the mission has {total} items")
            reply(self.mission_current())
            return
        if seqs is None:  # a mission someone else published: index = seq
            index = seq
        else:
            index = mi.index_for_seq(seqs, seq)
            index = index if index >= 0 else max(len(seqs) - 1, 0)
        if self._pending:
            self._pending_start = index
        self._override = (seq, self._progress_key())
        now = self._now()
        self._cmd_pub.publish(VehicleCommand(now, now, CommandId.SET_MISSION_CURRENT, float(index),
                                             source_system=partner[0], source_component=partner[1]))
        reply(self.mission_current())

    def _on_partial(self, msg: Any, partner: Partner, reply: Reply) -> None:
        self._ack(reply, partner, Result.UNSUPPORTED, msg.mission_type)  # PX4 does not do partial lists either

    # ------------------------------------------------------------------ helpers
    def _ack(self, reply: Reply, partner: Partner, result: int, mtype: int) -> None:
        reply(M.MAVLink_mission_ack_message(partner[0], partner[1], int(result), mtype))

    def _now(self) -> int:
        """The control clock for message timestamps; without one injected, the freshest stamp on the
        bus (the factory signature has no clock), else 0."""
        if self._clock is not None:
            return self._clock.now_us()
        stamps = [m.timestamp_us for m in (self._lpos.latest(), self._status.latest()) if m is not None]
        return max(stamps) if stamps else 0

    def _text(self, severity: int, text: str) -> None:
        now = self._now()
        self._text_pub.publish(StatusText(now, now, severity, text))

    def _save(self) -> None:
        if self.storage_path is None:
            return
        problem = mission_store.save(self.storage_path, self._mission_id, self._lists)  # before the ACK
        if problem:
            self.save_errors += 1
            self._text(_SEV_CRITICAL, problem)

    def _load(self) -> None:
        if self.storage_path is None:
            return
        lists, self._mission_id, problems = mission_store.load(self.storage_path)
        for text in problems:
            self._text(_SEV_WARNING, text)
        self._lists.update(lists)
        if self._lists[mi.MISSION]:
            self._seqs = tuple(e.seq for e in mi.expand(self._lists[mi.MISSION]))
            self._publish_mission(0)
