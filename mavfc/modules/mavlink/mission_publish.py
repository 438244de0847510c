"""The mission protocol's plan side: what :class:`~.mission_proto.MissionProtocol` publishes from
the stored lists (the mission converted to local NED, the fence, the rally points), re-converting
when home or the origin moves, and the MISSION_CURRENT fields it reports. Split from
:mod:`.mission_proto` (whose docstring describes the whole protocol) to keep each file readable; a
mixin, because both halves share one object's state (set up in ``MissionProtocol.__init__``)."""

from __future__ import annotations

import math
from typing import Any

from mavfc.lib import geofence, rtl
from mavfc.lib import mission_items as mi
from mavfc.lib.mission_items import RawItem
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.streams import mission_state
from mavfc.modules.navigator import TAKEOFF_ALT_PARAM
from mavfc.msgs import Geofence, Mission, MissionItem, NavState, RallyPoints

NAN = math.nan
REPUBLISH_TOLERANCE_M = 0.05  # re-convert after a home/origin change moves an item by more than this


def _nan_free(key: tuple[float, ...]) -> tuple[float | None, ...]:
    """A comparable key: NaN != NaN would make every poll look like a change."""
    return tuple(None if math.isnan(v) else v for v in key)


def _moved(a: tuple[MissionItem, ...], b: tuple[MissionItem, ...], tol: float) -> bool:
    if len(a) != len(b):
        return True
    for x, y in zip(a, b):
        for u, v in zip(x.position_ned_m, y.position_ned_m):
            if math.isnan(u) != math.isnan(v) or (not math.isnan(u) and abs(u - v) > tol):
                return True
    return False


class MissionPlans:
    """Publishing and progress for :class:`~.mission_proto.MissionProtocol` (its state, its methods)."""

    _lists: dict[int, tuple[RawItem, ...]]
    _now: Any
    _save: Any

    # ------------------------------------------------------------------ store and publish
    def _commit(self, mtype: int, items: tuple[RawItem, ...], save: bool = True) -> None:
        self._lists[mtype] = items
        if mtype == mi.MISSION:
            self._seqs = tuple(e.seq for e in mi.expand(items))  # validated: cannot raise
            self._override = None
            self._publish_mission(0)
        elif mtype == mi.FENCE:
            self._publish_fence()
        elif mtype == mi.RALLY:
            self._publish_rally()
        if save:
            self._save()

    def _publish_fence(self) -> None:
        """The stored fence areas for the commander's geofence (global: it places them itself)."""
        self._fence_id += 1
        now = self._now()
        self._fence_pub.publish(Geofence(now, now, geofence.shapes_from_items(self._lists[mi.FENCE]), self._fence_id))

    def _publish_rally(self) -> None:
        """The stored rally points for Return (the navigator places them with home)."""
        now = self._now()
        self._rally_pub.publish(RallyPoints(now, now, rtl.rally_from_items(self._lists[mi.RALLY])))

    def _reference(self) -> tuple[tuple[float, float, float], float]:
        lp = self._lpos.latest()
        ref = (lp.ref_lat_deg, lp.ref_lon_deg, lp.ref_alt_amsl_m) if lp is not None else (NAN, NAN, NAN)
        home = self._home.latest()
        home_alt = home.alt_amsl_m if home is not None and home.valid else NAN
        return ref, home_alt

    def _defaults(self) -> tuple[float, float]:
        """(takeoff altitude, cruise speed) from their owner, the navigator (``navigator_defaults``).
        Without a navigator nothing flies the mission; its declared takeoff default still places a
        TAKEOFF item, and no cruise speed is assumed."""
        d = self._nav_defaults.latest()
        return (d.takeoff_alt_m, d.cruise_speed_m_s) if d is not None else (TAKEOFF_ALT_PARAM.default, NAN)

    def _convert(self) -> mi.Conversion:
        (lat, lon, alt), home_alt = self._reference()
        takeoff, cruise = self._defaults()
        return mi.convert(self._lists[mi.MISSION], lat, lon, alt, home_alt, takeoff_alt_m=takeoff,
                          default_speed_m_s=cruise)

    def _key(self) -> tuple[Any, ...]:
        (lat, lon, alt), home_alt = self._reference()
        return _nan_free((lat, lon, alt, home_alt, *self._defaults()))

    def _publish_mission(self, start_index: int) -> bool:
        """Convert and publish the stored mission (True), or keep it pending until the origin is known."""
        self._conv_key = self._key()
        try:
            conv = self._convert()
        except mi.ReferenceUnknown:
            self._pending, self._pending_start = True, start_index
            return False
        self._pending = False
        self._mission_id += 1
        self._published_id = self._mission_id
        self._local, self._seqs = conv.items, conv.seqs
        now = self._now()
        self._mission_pub.publish(Mission(now, now, conv.items, self._mission_id, start_index))
        return True

    def _track_reference(self) -> None:
        """Publish a pending mission once the origin is known; re-convert when home or the origin moves."""
        key = self._key()
        if key == self._conv_key:
            return
        if self._pending:
            self._publish_mission(self._pending_start)
            return
        self._conv_key = key
        m = self._mission_topic.latest()
        if m is None or m.mission_id != self._published_id or not self._local:
            return
        try:
            conv = self._convert()
        except mi.ReferenceUnknown:
            return
        if not _moved(conv.items, self._local, REPUBLISH_TOLERANCE_M):
            return
        prog = self._progress.latest()
        if prog is not None and prog.mission_id == m.mission_id:
            if prog.finished:
                return  # flown already: republishing would fly it again
            start = prog.current_index
        else:
            start = m.start_index
        self._publish_mission(start)

    # ------------------------------------------------------------------ progress
    def _mapping(self, m: Any) -> tuple[tuple[int, ...] | None, int]:
        """(seq of each local item, or None for index = seq; MAVLink item count) of the mission the
        navigator has: ours (stored, published or pending), or one published by someone else."""
        if self._pending or m is None or m.mission_id == self._published_id:
            return self._seqs, len(self._lists[mi.MISSION])
        return None, len(m.items)

    @staticmethod
    def _seq_of(seqs: tuple[int, ...] | None, index: int) -> int:
        if seqs is None:
            return max(0, min(int(index), 0xFFFF))
        if not seqs:
            return 0
        return seqs[min(max(int(index), 0), len(seqs) - 1)]

    def _progress_key(self) -> Any:
        p = self._progress.latest()
        return None if p is None else (p.mission_id, p.current_index, p.reached_index, p.finished)

    def _current_fields(self) -> tuple[int, int, int, int]:
        """MISSION_CURRENT (seq, total, mission_state, mission_mode)."""
        st = self._status.latest()
        in_mission = st is not None and st.nav_state == NavState.AUTO_MISSION
        mode = 1 if in_mission else 0
        m = self._mission_topic.latest()
        seqs, total = self._mapping(m)
        if total == 0:
            return 0, 0, M.MISSION_STATE_NO_MISSION, mode
        prog = self._progress.latest()
        if self._pending or m is None:  # stored, waiting for the local origin
            seq, state = self._seq_of(seqs, self._pending_start), M.MISSION_STATE_NOT_STARTED
        elif prog is None or prog.mission_id != m.mission_id:
            seq, state = self._seq_of(seqs, m.start_index), M.MISSION_STATE_NOT_STARTED
        else:
            seq = self._seq_of(seqs, prog.current_index)
            state = mission_state(prog, in_mission)
        if self._override is not None:
            if self._override[1] == self._progress_key():
                seq = self._override[0]  # until the navigator reports the jump
            else:
                self._override = None
        return seq, total, state, mode
