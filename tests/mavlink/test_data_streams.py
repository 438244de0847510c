"""REQUEST_DATA_STREAM (MAVProxy, DroneKit, older ground stations): stream groups per link, on a
pymavlink peer. Rates are counted over lockstep wall time, so they are exact, not timed."""

from __future__ import annotations

from typing import Any

import pytest
from flight_state import publish_flight_state
from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import UdpLinkSpec
from mavfc.modules.mavlink.data_streams import GROUPS, MAX_RATE_HZ
from mavfc.modules.mavlink.scheduler import PROFILES

ALL, EXTRA1, EXTRA2, POSITION = (M.MAV_DATA_STREAM_ALL, M.MAV_DATA_STREAM_EXTRA1, M.MAV_DATA_STREAM_EXTRA2,
                                 M.MAV_DATA_STREAM_POSITION)
COUNTED = ("ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "SYS_STATUS", "VFR_HUD", "HIGHRES_IMU",
           "SERVO_OUTPUT_RAW", "BATTERY_STATUS", "HEARTBEAT", "HOME_POSITION")


def request(gcs: Gcs, stream: int, hz: int, start: int = 1, target: tuple[int, int] = (1, 1)) -> None:
    gcs.send(M.MAVLink_request_data_stream_message(target[0], target[1], stream, hz, start))


def counts(gcs: Gcs, vehicle: Vehicle, secs: float = 2.0) -> dict[str, int]:
    """Messages of each counted type over ``secs`` of wall time (after a 20 ms settle)."""
    gcs.collect(vehicle, 2)
    msgs = gcs.collect(vehicle, int(secs * 100))
    return {t: len(of_type(msgs, t)) for t in COUNTED}


def intervals(vehicle: Vehicle, link: int = 0) -> dict[int, int]:
    s = vehicle.mod.schedulers[link]
    return {mid: s.interval_us(mid) for mid in sorted(s.streamable)}


@pytest.fixture
def flying(vehicle: Vehicle, gcs: Gcs) -> Vehicle:
    publish_flight_state(vehicle)
    vehicle.step()
    return vehicle


def test_a_group_at_10_hz_then_stopped_then_restarted(flying: Vehicle, gcs: Gcs) -> None:
    before = counts(gcs, flying)
    assert (before["ATTITUDE"], before["GLOBAL_POSITION_INT"], before["HEARTBEAT"]) == (30, 10, 2)  # profile
    request(gcs, EXTRA1, 10)
    n = counts(gcs, flying)
    assert n["ATTITUDE"] == 20 and n["ATTITUDE_QUATERNION"] == 20  # EXTRA1 at 10 Hz (was 15 and 10)
    assert n["GLOBAL_POSITION_INT"] == 10 and n["HEARTBEAT"] == 2  # other groups untouched
    request(gcs, EXTRA1, 10, start=0)
    n = counts(gcs, flying)
    assert n["ATTITUDE"] == 0 and n["ATTITUDE_QUATERNION"] == 0
    assert n["GLOBAL_POSITION_INT"] == 10 and n["HEARTBEAT"] == 2 and n["VFR_HUD"] == 8
    request(gcs, EXTRA1, 4)
    assert counts(gcs, flying)["ATTITUDE"] == 8
    assert flying.mod.incoming.data_streams.applied == 3 and flying.mod.incoming.unhandled == {}


def test_mavproxy_all_at_its_default_4_hz(flying: Vehicle, gcs: Gcs) -> None:
    """What MAVProxy sends at connect and every 15 s (``streamrate`` 4), to the target it knows
    (0/0 before it has seen us, then ours). Every grouped message goes to 4 Hz, up (SYS_STATUS,
    HIGHRES_IMU) or down (ATTITUDE); HEARTBEAT and the ungrouped HOME_POSITION keep their rates, and
    repeating the request does not disturb the streams' phase."""
    request(gcs, ALL, 4, target=(0, 0))
    n = counts(gcs, flying, 1.0)
    for t in ("ATTITUDE", "ATTITUDE_QUATERNION", "GLOBAL_POSITION_INT", "SYS_STATUS", "VFR_HUD", "HIGHRES_IMU",
              "SERVO_OUTPUT_RAW", "BATTERY_STATUS"):
        assert n[t] == 4, (t, n)
    assert n["HEARTBEAT"] == 1
    got = []
    for _ in range(5):  # re-sent every 0.3 s here: still exactly 4 Hz (1.5 s: 6 messages)
        request(gcs, ALL, 4, target=(1, 1))
        got += of_type(gcs.collect(flying, 30), "ATTITUDE")
    assert len(got) == 6
    assert {mid: iv for mid, iv in intervals(flying).items() if mid in GROUPS[ALL]} == {
        mid: 250_000 for mid in GROUPS[ALL]}
    assert flying.mod.schedulers[0].interval_us(M.MAVLINK_MSG_ID_HEARTBEAT) == 1_000_000
    assert flying.mod.schedulers[0].interval_us(M.MAVLINK_MSG_ID_HOME_POSITION) == 2_000_000
    request(gcs, ALL, 4, start=0)
    n = counts(gcs, flying)
    assert n["HEARTBEAT"] == 2 and n["HOME_POSITION"] >= 1  # never stopped
    assert not any(n[t] for t in ("ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS", "VFR_HUD", "BATTERY_STATUS"))


def test_set_message_interval_wins_over_a_group(flying: Vehicle, gcs: Gcs) -> None:
    """The most specific request wins, whatever the order: MAVProxy's repeated ALL request never
    undoes a per-message interval, and "default" (0) then means the group's rate."""
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 50_000)  # 20 Hz
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, -1)  # off
    request(gcs, ALL, 4)
    n = counts(gcs, flying)
    assert (n["ATTITUDE"], n["VFR_HUD"], n["GLOBAL_POSITION_INT"]) == (40, 0, 8)
    request(gcs, ALL, 2)
    n = counts(gcs, flying)
    assert (n["ATTITUDE"], n["VFR_HUD"], n["GLOBAL_POSITION_INT"]) == (40, 0, 4)
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)
    n = counts(gcs, flying)
    assert n["ATTITUDE"] == 4  # the group's 2 Hz, not the profile's 15 Hz
    gcs.command_long(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
    mi = gcs.wait(flying, "MESSAGE_INTERVAL")
    assert (mi.message_id, mi.interval_us) == (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 500_000)


def test_only_the_link_it_came_from() -> None:
    v = Vehicle(links=[UdpLinkSpec(0, None, "127.0.0.1"), UdpLinkSpec(0, None, "127.0.0.1", profile="onboard")])
    g0, g1 = Gcs(v.mod.links[0].local_port), Gcs(v.mod.links[1].local_port)
    try:
        g0.heartbeat()
        g1.heartbeat()
        publish_flight_state(v)
        v.step()
        onboard = intervals(v, 1)
        request(g0, ALL, 2)
        v.step(5)
        assert intervals(v, 1) == onboard
        assert v.mod.schedulers[0].interval_us(M.MAVLINK_MSG_ID_ATTITUDE) == 500_000
        g1.poll()
        g1_att = of_type(g1.collect(v, 100), "ATTITUDE")
        assert len(g1_att) == 100  # the API link still has its 100 Hz
    finally:
        g0.close()
        g1.close()
        v.close()


def test_never_asking_leaves_the_px4_profiles(flying: Vehicle, gcs: Gcs) -> None:
    """QGroundControl and MAVSDK never send it: their links keep the profile exactly."""
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)  # "default" is the profile
    flying.step(3)
    profile = PROFILES["normal"]
    got = intervals(flying)
    for mid, hz in profile.items():
        assert got[mid] == int(1e6 / hz), mid
    assert all(iv == -1 for mid, iv in got.items() if mid not in profile)


BAD: list[tuple[str, dict[str, Any]]] = [
    ("unknown stream 5", {"stream": 5, "hz": 10}),
    ("unknown stream 99", {"stream": 99, "hz": 10}),
    ("start_stop 2", {"stream": ALL, "hz": 10, "start": 2}),
    ("another system", {"stream": ALL, "hz": 10, "target": (7, 1)}),
    ("another component", {"stream": ALL, "hz": 10, "target": (1, 55)}),
    ("other system, stop", {"stream": ALL, "hz": 0, "start": 0, "target": (2, 0)}),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_requests_change_nothing(flying: Vehicle, gcs: Gcs, case: tuple[str, dict[str, Any]]) -> None:
    before = intervals(flying)
    request(gcs, **case[1])
    msgs = gcs.collect(flying, 20)
    assert intervals(flying) == before
    assert flying.mod.handler_errors == 0
    warned = [m.text for m in of_type(msgs, "STATUSTEXT") if "REQUEST_DATA_STREAM" in m.text]
    if "target" in case[1]:
        assert not warned  # not ours: ignored silently, as routing requires
    else:
        assert warned and flying.mod.incoming.data_streams.refused == 1
    n = counts(gcs, flying)
    assert (n["ATTITUDE"], n["HEARTBEAT"], n["SYS_STATUS"]) == (30, 2, 2)


def test_absurd_rate_is_capped_and_rate_0_stops(flying: Vehicle, gcs: Gcs) -> None:
    request(gcs, EXTRA2, 65535)  # uint16 max
    msgs = gcs.collect(flying, 3)
    assert any("capped at 50 Hz" in m.text for m in of_type(msgs, "STATUSTEXT"))
    assert flying.mod.schedulers[0].interval_us(M.MAVLINK_MSG_ID_VFR_HUD) == 1_000_000 // MAX_RATE_HZ
    assert counts(gcs, flying)["VFR_HUD"] == 100
    request(gcs, POSITION, 0)  # start at 0 Hz: ArduPilot (and so MAVProxy's "streamrate 0") means stop
    n = counts(gcs, flying)
    assert n["GLOBAL_POSITION_INT"] == 0 and n["HEARTBEAT"] == 2 and n["ATTITUDE"] == 30


def test_heartbeat_is_in_no_group() -> None:
    assert all(M.MAVLINK_MSG_ID_HEARTBEAT not in ids for ids in GROUPS.values())
    assert set(GROUPS[ALL]) == {mid for k, ids in GROUPS.items() if k != ALL for mid in ids}


def test_mavutil_client_as_mavproxy_sends_it(flying: Vehicle) -> None:
    """The same through pymavlink's mavutil and its own dialect, the call MAVProxy's
    ``set_stream_rates`` makes (``request_data_stream_send(target, ALL, streamrate, 1)``)."""
    from pymavlink import mavutil

    master = mavutil.mavlink_connection(f"udpout:127.0.0.1:{flying.port}", source_system=255, source_component=190)

    def attitudes(steps: int) -> int:
        n = 0
        for _ in range(steps):
            flying.step()
            while (m := master.recv_match(blocking=False)) is not None:
                n += m.get_type() == "ATTITUDE"
        return n

    try:
        master.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        attitudes(5)
        master.mav.request_data_stream_send(1, 0, mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1)
        attitudes(2)
        assert attitudes(200) == 20  # 10 Hz over 2 s
        master.mav.request_data_stream_send(1, 0, mavutil.mavlink.MAV_DATA_STREAM_EXTRA1, 10, 0)
        attitudes(2)
        assert attitudes(200) == 0
    finally:
        master.close()


def test_on_a_radio_budget_the_request_cannot_overrun_the_link() -> None:
    """MAVProxy's ALL on a 57600-baud radio's budget (4608 B/s): at 4 Hz every group message gets
    its rate; at 10 Hz the link stays within its budget, HEARTBEAT keeps its 1 Hz, and what does
    not fit is the low-priority end."""
    budget = 0.8 * 57600 / 10
    v = Vehicle(links=[UdpLinkSpec(0, None, "127.0.0.1", profile="serial", budget_bytes_s=budget)])
    g = Gcs(v.port)
    try:
        g.heartbeat()
        publish_flight_state(v)
        v.step()
        request(g, ALL, 4)
        g.collect(v, 100)
        g.rx_bytes, v.mod.links[0].stats.tx_skipped = 0, 0
        msgs = []
        for _ in range(10):  # 10 s, the GCS heartbeat each second keeps us talking to it
            g.heartbeat()
            msgs += g.collect(v, 100)
        assert 1500 <= g.rx_bytes / 10 <= budget  # 4 Hz of every group fits (the profile: ~500 B/s)
        n = {t: len(of_type(msgs, t)) for t in COUNTED}
        assert all(n[t] == 40 for t in COUNTED if t not in ("HEARTBEAT", "HOME_POSITION")), n
        assert v.mod.links[0].stats.tx_skipped < 20  # spread over the period, not one burst per period
        request(g, ALL, 10)
        g.collect(v, 100)
        g.rx_bytes = 0
        msgs = []
        for _ in range(10):
            g.heartbeat()
            msgs += g.collect(v, 100)
        assert g.rx_bytes <= budget * 10 + v.mod.links[0].burst_bytes + 280  # 10 Hz does not fit ...
        n = {t: len(of_type(msgs, t)) for t in COUNTED}
        assert n["HEARTBEAT"] == 10 and n["SYS_STATUS"] == 100 and n["ATTITUDE"] == 100  # ... high priority first
        assert n["HIGHRES_IMU"] == 0 and v.mod.links[0].stats.tx_skipped > 0  # the lowest not at all
    finally:
        g.close()
        v.close()
