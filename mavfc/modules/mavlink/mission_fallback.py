"""A minimal mission protocol for a vehicle with no mission storage (inject it with
``MavlinkConfig(mission_factory=EmptyMissionProtocol)``; the default is ``mission_proto``).

It answers just enough for QGroundControl's connect sequence and MAVSDK to finish instead of
timing out: every download is empty (MISSION_COUNT 0 with the requested mission_type), a clear
is accepted, a non-empty upload is refused at once with NO_SPACE.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mavfc.mavlink_dialect import mavlink as M


class EmptyMissionProtocol:
    capabilities = 0  # no fence / rally storage

    def __init__(self, bus: Any, params: Any, sysid: int, compid: int) -> None:
        self.sysid = sysid
        self.compid = compid

    def handle(self, msg: Any, reply: Callable[[Any], None]) -> bool:
        t = msg.get_type()
        if getattr(msg, "target_system", 0) not in (0, self.sysid):
            return False
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", 0)
        if t == "MISSION_REQUEST_LIST":
            reply(M.MAVLink_mission_count_message(*src, 0, mtype))
        elif t == "MISSION_CLEAR_ALL":
            reply(M.MAVLink_mission_ack_message(*src, M.MAV_MISSION_ACCEPTED, mtype))
        elif t == "MISSION_COUNT":
            # An empty upload is a clear; anything else does not fit in a store of size zero.
            result = M.MAV_MISSION_ACCEPTED if msg.count == 0 else M.MAV_MISSION_NO_SPACE
            reply(M.MAVLink_mission_ack_message(*src, result, mtype))
        else:
            return False
        return True

    def poll(self, now_us: int) -> None:
        return None
