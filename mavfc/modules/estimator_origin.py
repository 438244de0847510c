"""What the two position estimators (the ESKF shell :mod:`.ekf` and the position filter
:mod:`.position_estimator`) share about the local frame's geodetic origin: which GPS fix may set
and aid it, and an origin given from outside (SET_GPS_GLOBAL_ORIGIN, which the commander
accepted). One copy, so the two strategies cannot drift apart on when a fix is good enough."""

from __future__ import annotations

import math
from typing import Any, Protocol

from mavfc.msgs import CommandId, SensorGps

_isfinite = math.isfinite


class _TakesOriginAlt(Protocol):
    def set_origin_alt(self, alt_amsl_m: float) -> None: ...


def gps_good(g: SensorGps, min_sats: int, max_eph_m: float) -> bool:
    """A fix to fuse (and to anchor the origin with): 3-D, enough satellites, ``eph`` small enough
    (PX4's ``EKF2_REQ_NSATS`` / ``EKF2_REQ_EPH``), every number finite."""
    if g.fix_type < 3 or g.satellites < min_sats or not (g.eph_m <= max_eph_m):
        return False
    v = g.vel_ned_m_s
    return _isfinite(g.lat_deg + g.lon_deg + g.alt_amsl_m + v[0] + v[1] + v[2]) and abs(g.lat_deg) <= 90.0


def accepted_origin(accepted: Any, est: _TakesOriginAlt) -> tuple[float, float] | None:
    """The last SET_GPS_GLOBAL_ORIGIN on ``accepted`` (a vehicle_command_accepted subscription) as
    (lat, lon), its altitude handed to ``est``; None if there was none. The commander accepted it
    only while GPS is not in use (PX4's EKF2 ``setEkfGlobalOrigin``): the local position does not
    move, and a GPS fixed later is referred to this origin."""
    got = None
    for c in accepted.drain():
        if c.command == CommandId.SET_GLOBAL_ORIGIN:
            got = (c.param5, c.param6)
            est.set_origin_alt(c.param7)
    return got
