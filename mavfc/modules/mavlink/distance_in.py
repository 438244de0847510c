"""DISTANCE_SENSOR (132) in: a rangefinder read by a companion computer (or a smart sensor on the
MAVLink bus) becomes a ``distance_sensor`` record, which the combined estimator fuses per
``EKF2_RNG_CTRL``, as PX4's MAVLink receiver turns it into its ``distance_sensor`` topic.

Units: centimetres on the wire, metres on the bus; ``covariance`` cm^2 (255 = unknown: NaN, the
estimator then uses ``EKF2_RNG_NOISE``); ``signal_quality`` MAVLink's (0 unknown, 1 invalid,
2..100) becomes PX4's (-1 unknown, 0 invalid, 1..100). The sample time is the arrival time (the
pipeline's latency is ``EKF2_RNG_DELAY``). Only a downward sensor is used by the estimator; others
are published for whoever wants them.

A message with ``min_distance >= max_distance`` is dropped (counted, rate-limited STATUSTEXT): the
limits are what tells a reading valid. A reading outside them is published as it is, with
quality 0 ("invalid"), as the MAVLink spec says such a reading means "no valid distance". Our own
messages echoed back by a router are ignored. Feed one rangefinder: either the HAL's or this one.
"""

from __future__ import annotations

import math
from typing import Any

from mavfc.modules.mavlink.vision import DecodedInput
from mavfc.msgs import DistanceSensor


def decode_distance_sensor(msg: Any, now_us: int) -> DistanceSensor | str:
    lo, hi = msg.min_distance * 0.01, msg.max_distance * 0.01
    if not lo < hi:
        return "limits absurd (min >= max)"
    d = msg.current_distance * 0.01
    q = int(getattr(msg, "signal_quality", 0))
    quality = -1 if q == 0 else 0 if q == 1 else min(100, q)
    if not lo <= d <= hi:
        quality = 0
    var = math.nan if msg.covariance >= 255 else msg.covariance * 1e-4
    return DistanceSensor(now_us, now_us, d, lo, hi, var, quality, int(msg.orientation))


class DistanceInput(DecodedInput):
    """The handler and its counters (``accepted``, ``dropped`` by reason)."""

    TOPIC = "distance_sensor"
    KEY = "distance"

    def on_distance_sensor(self, link: Any, msg: Any) -> None:
        if not self.own(msg):
            self.take("DISTANCE_SENSOR", decode_distance_sensor(msg, self.h.now_us()))
