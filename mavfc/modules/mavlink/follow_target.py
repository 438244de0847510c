"""Follow Me target in: FOLLOW_TARGET (144) becomes a ``follow_target`` record for the navigator's
Follow Me mode (:mod:`mavfc.modules.nav_follow`), as PX4's receiver takes it.

What MAVSDK's ``follow_me`` plugin sends (once a second while the vehicle is in AUTO.FOLLOW_TARGET):
``lat``/``lon`` in degE7, ``alt`` AMSL in metres, ``vel`` NED m/s, ``est_capabilities`` with only
bit 0 (position) set, attitude and the rest unknown. So the position is taken when bit 0 is set,
the velocity only when bit 1 is set (MAVSDK's zeros are "not measured", and the mode then learns
the velocity from the positions); the altitude when finite.

**Validation** (bad input never reaches the navigator and the vehicle keeps flying): no position
bit, a latitude or longitude out of range, a non-finite or absurd altitude (beyond 100 km), a
velocity that is not finite or beyond 100 m/s: the report is dropped, counted by reason in
:attr:`FollowTargetInput.dropped`, and a rate-limited STATUSTEXT says why. Our own messages echoed
back by a router are ignored. The sample time is the arrival time on our clock.
"""

from __future__ import annotations

import math
from typing import Any

from mavfc.modules.mavlink.vision import DecodedInput
from mavfc.msgs import VEC3_NAN, FollowTarget

CAP_POSITION, CAP_VELOCITY = 1, 2  # FOLLOW_TARGET.est_capabilities bits 0 (POS) and 1 (VEL)
MAX_ALT_M = 100_000.0
MAX_SPEED_M_S = 100.0


def decode_follow_target(msg: Any, now_us: int) -> FollowTarget | str:
    """The record, or why the report is dropped."""
    caps = int(msg.est_capabilities)
    if not caps & CAP_POSITION:
        return "no position (est_capabilities bit 0 clear)"
    lat, lon = msg.lat * 1e-7, msg.lon * 1e-7
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        return f"position out of range ({lat:.7f}, {lon:.7f})"
    alt = float(msg.alt)
    if alt == alt and not abs(alt) <= MAX_ALT_M:
        return f"altitude {alt!r} out of range"
    vel = VEC3_NAN
    if caps & CAP_VELOCITY:
        v = tuple(float(x) for x in msg.vel)
        if not all(math.isfinite(x) and abs(x) <= MAX_SPEED_M_S for x in v):
            return f"velocity {v!r} not finite or beyond {MAX_SPEED_M_S:g} m/s"
        vel = (v[0], v[1], v[2])
    return FollowTarget(now_us, now_us, lat, lon, alt, vel)


class FollowTargetInput(DecodedInput):
    """The handler and its counters (``accepted``, ``dropped`` by reason)."""

    TOPIC = "follow_target"
    KEY = "follow_target"

    def on_follow_target(self, link: Any, msg: Any) -> None:
        if not self.own(msg):
            self.take("FOLLOW_TARGET", decode_follow_target(msg, self.h.now_us()))
