"""One mission upload in progress, with a window of outstanding item requests.

Why a window: the MAVLink module runs at 100 Hz and reads its links once per run, so an upload
that asks for one item at a time gets one item per run (100 items take a full second). PX4 does
ask one at a time, but its receiver thread wakes on every datagram; we cannot, so we ask for up to
``window`` items at once (MISSION_REQUEST_INT seq n, n+1, ..., in order) and take every item that
has arrived by the next run. Every client we know answers each request with the item it names
(MAVSDK sends the requested seq when it is the next it expects, so in-order requests on an
in-order link are all answered; QGroundControl and pymavlink answer any seq), so nothing changes
on the wire but how many requests are outstanding; ``window = 1`` is PX4's behaviour exactly.

Items are consumed strictly in order: one arriving ahead of the next expected seq but inside the
requested window is parked until the gap is filled (a lost datagram is re-requested by the retry
timer); an item beyond what we asked for is an INVALID_SEQUENCE, as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mavfc.frames import global_to_local_ned
from mavfc.lib import mission_items as mi
from mavfc.lib.mission_items import RawItem

Reply = Callable[[Any], None]
Partner = tuple[int, int]  # (sysid, compid) of the client

_GLOBAL_FRAMES = {0, 3, 5, 6}  # items whose x/y are latitude/longitude
DEFAULT_WINDOW = 16  # outstanding MISSION_REQUEST_INTs (~20 bytes each: 320 B, fine even on a 57600 radio)


@dataclass(slots=True)
class Upload:
    """An upload in progress (only one at a time: PX4 and every client assume so)."""

    partner: Partner
    reply: Reply  # the link the client is on: requests and the final ACK go back there
    mission_type: int
    count: int
    window: int = 1
    items: list[RawItem] = field(default_factory=list)
    ahead: dict[int, Any] = field(default_factory=dict)  # seq -> the raw message, parked until its turn
    requested: int = 0  # every seq below this has been asked for at least once
    last_sent_us: int = 0
    retries: int = 0
    use_int: bool = True  # MISSION_REQUEST_INT, or the legacy MISSION_REQUEST after an UNSUPPORTED ack

    @property
    def next_seq(self) -> int:
        return len(self.items)

    def to_request(self, retry: bool) -> range:
        """The seqs to ask for now: the window's new ones, or (``retry``) every one still missing."""
        end = min(self.count, self.next_seq + max(1, self.window))
        if retry:
            seqs = range(self.next_seq, max(self.requested, self.next_seq + 1))
        else:
            seqs = range(self.requested, end)
        self.requested = max(self.requested, end)
        return seqs

    def expected(self, seq: int) -> str:
        """'' when ``seq`` is one we asked for and do not have yet, 'dup' for one we have, 'ahead' for
        one beyond what we asked for (INVALID_SEQUENCE)."""
        if seq < self.next_seq or seq in self.ahead:
            return "dup"
        if seq >= max(self.requested, self.next_seq + 1):
            return "ahead"
        return ""


_FIRST_WP_KINDS = frozenset({mi.NAV_WAYPOINT, mi.NAV_LOITER_TIME, mi.NAV_LOITER_UNLIM, mi.NAV_TAKEOFF})


def first_waypoint_too_far(items: list[RawItem], home: Any, limit_m: float) -> str:
    """PX4's feasibility check MIS_DIST_1WP, at upload: the first item with a position must lie
    within ``limit_m`` of home (no home yet: not checked, the vehicle has no reference). '' = fine."""
    if limit_m <= 0 or home is None or not home.valid or not math.isfinite(home.lat_deg):
        return ""
    for it in items:
        if it.command in _FIRST_WP_KINDS and it.frame in _GLOBAL_FRAMES \
                and math.isfinite(it.x) and math.isfinite(it.y) and not mi.xy_unset(it):  # 0/0: "where it is"
            n, e, _ = global_to_local_ned(it.x, it.y, home.alt_amsl_m, home.lat_deg, home.lon_deg, home.alt_amsl_m)
            dist = math.hypot(n, e)
            if dist > limit_m:
                return f"first waypoint too far away: {dist:.0f} m (MIS_DIST_1WP {limit_m:g})"
            return ""
    return ""
