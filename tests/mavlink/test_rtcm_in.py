"""GPS_RTCM_DATA in (QGroundControl's RTK base station, MAVSDK's rtk.send_rtcm_data): each
fragment's bytes reach ``gps_inject_data`` in order, and the sensors module writes them to the
HAL's GPS; a message with an impossible length is dropped and said, and the next one still goes."""

from __future__ import annotations

import random

from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.sensors import SensorsModule
from mavfc.msgs import GpsInjectData


def _fragments(stream: bytes, seq: int) -> list:  # type: ignore[type-arg]
    """As QGroundControl and MAVSDK send it: one message if it fits, else up to 4 fragments."""
    if len(stream) <= 180:
        return [M.MAVLink_gps_rtcm_data_message(seq << 3, len(stream), list(stream.ljust(180, b"\0")))]
    out = []
    for i in range(0, len(stream), 180):
        part = stream[i:i + 180]
        flags = 1 | ((i // 180) << 1) | (seq << 3)
        out.append(M.MAVLink_gps_rtcm_data_message(flags, len(part), list(part.ljust(180, b"\0"))))
    return out


def test_fragments_reach_gps_inject_data_in_order(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("gps_inject_data")
    stream = bytes(random.Random(4).randrange(256) for _ in range(400))  # three fragments
    for m in _fragments(stream, 5) + _fragments(b"\xd3\x00\x13tail", 6):
        gcs.send(m)
    gcs.collect(vehicle, 5)
    got = sub.drain()
    assert [len(r.data) for r in got] == [180, 180, 40, 7]
    assert b"".join(r.data for r in got) == stream + b"\xd3\x00\x13tail"
    assert [r.flags for r in got] == [1 | 5 << 3, 3 | 5 << 3, 5 | 5 << 3, 6 << 3]


def test_an_impossible_length_is_dropped_and_said_and_the_next_still_goes(vehicle: Vehicle, gcs: Gcs) -> None:
    sub = vehicle.bus.subscription("gps_inject_data")
    for n in (0, 200):
        gcs.send(M.MAVLink_gps_rtcm_data_message(0, n, [7] * 180))
    msgs = gcs.collect(vehicle, 5)
    assert sub.drain() == []
    assert vehicle.mod.incoming.rtcm.dropped == {"len 0 outside 1..180": 1, "len 200 outside 1..180": 1}
    assert any("GPS_RTCM_DATA dropped" in m.text for m in of_type(msgs, "STATUSTEXT"))
    gcs.send(_fragments(b"\xd3ok", 0)[0])
    gcs.collect(vehicle, 3)
    assert [r.data for r in sub.drain()] == [b"\xd3ok"]


def test_the_sensors_module_writes_the_corrections_to_the_gps_in_order() -> None:
    written: list[bytes] = []
    hal = Hal(gps_inject=lambda b: written.append(b) or len(b))
    ap = Autopilot(hal, LockstepClock(), [SensorsModule])
    pub = ap.bus.publication("gps_inject_data")
    for i, chunk in enumerate((b"one", b"two", b"three")):
        pub.publish(GpsInjectData(i, i, chunk))
    ap.clock.set_us(20_000)
    ap.tick()
    assert written == [b"one", b"two", b"three"]
    assert ap.module("sensors").injected_bytes == 11
    ap.tick()
    assert len(written) == 3  # each once
    # no GPS that takes corrections (HIL): dropped, nothing breaks
    bare = Autopilot(Hal(), LockstepClock(), [SensorsModule])
    bare.bus.publication("gps_inject_data").publish(GpsInjectData(0, 0, b"x"))
    bare.clock.set_us(20_000)
    bare.tick()
    assert bare.module("sensors").injected_bytes == 0 and bare.module("sensors").errors == 0
