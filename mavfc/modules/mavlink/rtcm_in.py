"""GPS_RTCM_DATA (233) in: RTK / DGPS corrections (QGroundControl's RTK base station, MAVSDK's
``rtk.send_rtcm_data``) become ``gps_inject_data`` records, which the sensors module writes to the
GPS receiver, as PX4's MAVLink receiver turns them into its ``gps_inject_data`` topic for the GPS
driver.

Why no reassembly: a corrections stream larger than one message (180 bytes) arrives as up to four
fragments (``flags`` bit 0 fragmented, bits 1-2 the fragment, bits 3-7 the sequence), and the
receiver's serial input is one byte stream, so each fragment's bytes are passed on in the order
they came (PX4 does the same). RTCM 3 frames carry their own CRC-24: a receiver drops a frame that
lost a fragment. A message whose ``len`` is beyond 180 or beyond what it carries is dropped
(counted, rate-limited STATUSTEXT); our own messages echoed back by a router are ignored.
"""

from __future__ import annotations

from typing import Any

from mavfc.modules.mavlink.vision import DecodedInput
from mavfc.msgs import GpsInjectData

MAX_LEN = 180  # GPS_RTCM_DATA's data field


def decode_rtcm(msg: Any, now_us: int) -> GpsInjectData | str:
    n = int(msg.len)
    data = bytes(msg.data)
    if not 0 < n <= MAX_LEN:
        return f"len {n} outside 1..{MAX_LEN}"
    if n > len(data):
        return f"len {n} beyond the {len(data)} bytes carried"
    return GpsInjectData(now_us, now_us, data[:n], int(msg.flags))


class RtcmInput(DecodedInput):
    """The handler and its counters (``accepted``, ``dropped`` by reason)."""

    TOPIC = "gps_inject_data"
    KEY = "rtcm"

    def on_gps_rtcm_data(self, link: Any, msg: Any) -> None:
        if not self.own(msg):
            self.take("GPS_RTCM_DATA", decode_rtcm(msg, self.h.now_us()))
