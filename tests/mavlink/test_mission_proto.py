"""The mission protocol server (mavfc.modules.mavlink.mission_proto).

Most tests feed pymavlink messages straight to ``MissionProtocol.handle`` (packed and parsed, so
they are what a link delivers) with a reply capture, and drive the wall clock through ``poll``.
One test goes through the real MavlinkModule over UDP (the harness), and two fly the real
clients: ``mavsdk`` 4.1 (frame 3) and ``mavsdk_grpc`` 4.0.5 (frame 6), in real time.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from mavlink_harness import GCS_COMPID, GCS_SYSID, Gcs, Vehicle, of_type

from mavfc import frames
from mavfc.bus import Bus
from mavfc.lib import mission_items as mi
from mavfc.lib.mission_validate import MAX_ITEMS
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.mission_proto import MissionProtocol
from mavfc.msgs import (
    CommandId,
    HomePosition,
    Mission,
    MissionItem,
    MissionProgress,
    NavState,
    VehicleLocalPosition,
    VehicleStatus,
)
from mavfc.params import Param, ParamRegistry
from tests.native_mavsdk import NativeSession

NAN = math.nan
REF = (47.397742, 8.545594, 488.0)
R = M  # result codes: R.MAV_MISSION_*


def latlon_e7(north: float, east: float) -> tuple[int, int]:
    lat, lon, _ = frames.local_ned_to_global((north, east, 0.0), REF[0], REF[1], REF[2])
    return round(lat * 1e7), round(lon * 1e7)


def wp_int(north: float, east: float, alt: float, frame: int = 6, hold: float = 0.0, radius: float = 1.0,
           yaw: float = NAN, command: int = 16) -> tuple[Any, ...]:
    """(frame, command, p1..p4, x, y, z) in MISSION_ITEM_INT units."""
    x, y = latlon_e7(north, east)
    return (frame, command, hold, radius, 0.0, yaw, x, y, alt)


SPEED_3 = (2, 178, 1.0, 3.0, -1.0, 0.0, 0, 0, NAN)
RTL = (2, 20, NAN, NAN, NAN, NAN, 0, 0, NAN)


class Peer:
    """A client: messages are packed by its own MAVLink object and parsed back (so src ids, NaN and
    float32 behave as on a link); the server's replies are packed and parsed too."""

    def __init__(self, proto: MissionProtocol, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.proto = proto
        self.mav = M.MAVLink(None, sysid, compid)
        self.rx = M.MAVLink(None, 0, 0)
        self.vmav = M.MAVLink(None, 1, 1)
        self.replies: list[Any] = []

    def _wire(self, mav: Any, msg: Any) -> Any:
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        return self.rx.decode(bytearray(buf))

    def reply(self, msg: Any) -> None:
        self.replies.append(self._wire(self.vmav, msg))

    def send(self, msg: Any, consumed: bool = True) -> list[Any]:
        n = len(self.replies)
        assert self.proto.handle(self._wire(self.mav, msg), self.reply) is consumed
        return self.replies[n:]

    def one(self, msg: Any) -> Any:
        out = self.send(msg)
        assert len(out) == 1, out
        return out[0]

    # -------------------------------------------------------------- transfers
    def item(self, seq: int, fields: tuple[Any, ...], mtype: int = 0, legacy: bool = False) -> Any:
        frame, cmd, p1, p2, p3, p4, x, y, z = fields
        cls = M.MAVLink_mission_item_message if legacy else M.MAVLink_mission_item_int_message
        return cls(1, 1, seq, frame, cmd, 1 if seq == 0 else 0, 1, p1, p2, p3, p4, x, y, z, mtype)

    def upload(self, items: list[tuple[Any, ...]], mtype: int = 0, legacy: bool = False) -> Any:
        """The client side of an upload; returns the final MISSION_ACK."""
        out = self.one(M.MAVLink_mission_count_message(1, 1, len(items), mtype))
        while out.get_type() == "MISSION_REQUEST_INT":
            assert (out.target_system, out.target_component, out.mission_type) == (self.mav.srcSystem,
                                                                                  self.mav.srcComponent, mtype)
            out = self.one(self.item(out.seq, items[out.seq], mtype, legacy))
        assert out.get_type() == "MISSION_ACK", out
        assert out.mission_type == mtype
        return out

    def download(self, mtype: int = 0, legacy: bool = False) -> list[Any]:
        cnt = self.one(M.MAVLink_mission_request_list_message(1, 1, mtype))
        assert cnt.get_type() == "MISSION_COUNT" and cnt.mission_type == mtype
        assert (cnt.target_system, cnt.target_component) == (self.mav.srcSystem, self.mav.srcComponent)
        req = M.MAVLink_mission_request_message if legacy else M.MAVLink_mission_request_int_message
        items = [self.one(req(1, 1, s, mtype)) for s in range(cnt.count)]
        assert self.send(M.MAVLink_mission_ack_message(1, 1, 0, mtype)) == []
        return items


class Env:
    def __init__(self, storage: Path | None = None, ref: bool = True, **kw: Any) -> None:
        kw.setdefault("request_window", 1)  # PX4's one request at a time: each step below is one exchange
        self.bus = Bus()
        self.params = ParamRegistry()
        self.params.declare([Param("MIS_TAKEOFF_ALT", 2.5, 0.5, 100.0), Param("MPC_XY_CRUISE", 1.0, 0.1, 20.0)])
        self.t = 1_000_000
        self.wall = 0
        if ref:
            self.set_ref()
        self.proto = MissionProtocol(self.bus, self.params, 1, 1, storage_path=storage, **kw)
        self.missions = self.bus.subscription("mission")
        self.cmds = self.bus.subscription("vehicle_command")
        self.texts = self.bus.subscription("statustext")
        self.peer = Peer(self.proto)
        self.poll()

    def pub(self, topic: str, msg: Any) -> None:
        self.bus.publication(topic).publish(msg)

    def set_ref(self, ref: tuple[float, float, float] = REF) -> None:
        self.pub("vehicle_local_position", VehicleLocalPosition(self.t, self.t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                                                ref_lat_deg=ref[0], ref_lon_deg=ref[1],
                                                                ref_alt_amsl_m=ref[2]))

    def poll(self, dt_s: float = 0.01) -> list[Any]:
        self.wall += int(dt_s * 1e6)
        return self.proto.poll(self.wall) or []

    def mission(self) -> Mission | None:
        return self.bus.latest("mission")


@pytest.fixture
def env() -> Env:
    return Env()


MISSION_5 = [(6, 22, NAN, NAN, NAN, NAN, *latlon_e7(0, 0), 5.0), wp_int(10, 0, 5), SPEED_3, wp_int(10, 10, 5),
             wp_int(0, 10, 5, frame=5, hold=2.0, yaw=90.0), RTL]


def _fields(m: Any) -> tuple[Any, ...]:
    return (m.frame, m.command, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)


def _same(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return all((isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)) or x == y
               for x, y in zip(a, b, strict=True))


# --------------------------------------------------------------------------- identity


def test_capabilities_and_targeting(env: Env) -> None:
    caps = env.proto.capabilities
    assert caps & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT and caps & M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert caps & M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    p = env.peer
    assert p.send(M.MAVLink_mission_request_list_message(5, 1, 0), consumed=False) == []  # another system
    assert p.send(M.MAVLink_mission_request_list_message(1, 7, 0), consumed=False) == []  # another component
    assert p.one(M.MAVLink_mission_request_list_message(0, 0, 0)).count == 0  # broadcast
    assert p.one(M.MAVLink_mission_request_list_message(1, M.MAV_COMP_ID_MISSIONPLANNER, 0)).count == 0
    assert p.send(M.MAVLink_mission_item_reached_message(3), consumed=False) == []  # not ours to answer


# --------------------------------------------------------------------------- upload / download


def test_mission_round_trip_and_publication(env: Env) -> None:
    ack = env.peer.upload(MISSION_5)
    assert ack.type == R.MAV_MISSION_ACCEPTED
    assert (ack.target_system, ack.target_component) == (GCS_SYSID, GCS_COMPID)
    m = env.mission()
    assert m is not None and m.mission_id > 0 and m.start_index == 0
    assert [i.kind for i in m.items] == [22, 16, 16, 16, 20]  # DO_CHANGE_SPEED folded
    assert m.items[2].speed_m_s == 3.0 and math.isnan(m.items[1].speed_m_s)
    assert all(abs(a - b) < 0.01 for a, b in zip(m.items[1].position_ned_m, (10.0, 0.0, -5.0)))
    assert m.items[3].hold_time_s == 2.0 and m.items[3].yaw_rad == pytest.approx(math.pi / 2)
    assert env.proto.seq_for_index(2) == 3 and env.proto.index_for_seq(2) == 2

    got = env.peer.download()
    assert [g.seq for g in got] == list(range(6)) and {g.mission_type for g in got} == {0}
    for g, sent in zip(got, MISSION_5, strict=True):
        want = (mi.wire_frame(sent[0], True), *sent[1:])
        assert _same(_fields(g), want), (g, want)  # as stored, NaN included; frames as 5/6
        assert (g.target_system, g.target_component, g.autocontinue) == (GCS_SYSID, GCS_COMPID, 1)
    assert [g.current for g in got] == [1, 0, 0, 0, 0, 0]


def test_download_with_legacy_requests_gets_mission_items(env: Env) -> None:
    env.peer.upload([wp_int(10, 0, 5, frame=3), wp_int(0, 10, 500.0, frame=5), RTL])
    got = env.peer.download(legacy=True)
    assert [g.get_type() for g in got] == ["MISSION_ITEM"] * 3
    assert [g.frame for g in got] == [3, 0, 2]
    lat, lon = latlon_e7(10, 0)
    assert got[0].x == pytest.approx(lat * 1e-7, abs=1e-5) and got[0].y == pytest.approx(lon * 1e-7, abs=1e-5)
    assert got[1].z == 500.0


def test_legacy_mission_item_upload_in_degrees(env: Env) -> None:
    lat, lon = latlon_e7(10, 0)
    ack = env.peer.upload([(3, 16, 0.0, 0.0, 0.0, NAN, lat * 1e-7, lon * 1e-7, 5.0)], legacy=True)
    assert ack.type == R.MAV_MISSION_ACCEPTED
    (item,) = env.mission().items
    assert all(abs(a - b) < 0.5 for a, b in zip(item.position_ned_m, (10.0, 0.0, -5.0)))  # float32 degrees


@pytest.mark.parametrize("mtype", [1, 2])
def test_fence_and_rally_round_trip_and_independence(env: Env, mtype: int) -> None:
    env.peer.upload(MISSION_5)
    mission_id = env.mission().mission_id
    if mtype == 1:
        poly = [(0, 5001, 3.0, 0.0, 0.0, 0.0, *latlon_e7(n, e), 0.0) for n, e in ((0, 0), (50, 0), (0, 50))]
        items = [*poly, (5, 5003, 30.0, 0.0, 0.0, 0.0, *latlon_e7(-20, -20), 0.0),
                 (0, 5000, 0.0, 0.0, 0.0, 0.0, *latlon_e7(1, 1), 10.0)]
    else:
        items = [(3, 5100, 0.0, 0.0, 0.0, 0.0, *latlon_e7(n, 0), 15.0) for n in (20, 40)]
    assert env.peer.upload(items, mtype).type == R.MAV_MISSION_ACCEPTED
    got = env.peer.download(mtype)
    assert all(_same(_fields(g), (mi.wire_frame(s[0], True), *s[1:])) for g, s in zip(got, items, strict=True))
    assert {g.current for g in got} == {0} and {g.mission_type for g in got} == {mtype}
    assert len(env.peer.download(0)) == len(MISSION_5) and env.mission().mission_id == mission_id  # untouched
    assert env.peer.download(3 - mtype) == []  # the other one is still empty


def test_fence_and_rally_are_published_for_the_commander_and_navigator(env: Env) -> None:
    fence = env.bus.latest("geofence")
    assert fence is not None and fence.shapes == () and env.bus.latest("rally_points").points == ()  # at start
    poly = [(0, 5002, 3.0, 0.0, 0.0, 0.0, *latlon_e7(n, e), 0.0) for n, e in ((0, 0), (50, 0), (0, 50))]
    items = [(0, 5000, 0.0, 0.0, 0.0, 0.0, *latlon_e7(1, 1), 10.0), *poly,
             (5, 5003, 30.0, 0.0, 0.0, 0.0, *latlon_e7(-20, -20), 0.0)]
    assert env.peer.upload(items, 1).type == R.MAV_MISSION_ACCEPTED
    got = env.bus.latest("geofence")
    assert got.fence_id > fence.fence_id
    assert [(s.inclusion, len(s.vertices_deg), s.radius_m) for s in got.shapes][1:] == [(True, 1, 30.0)]
    assert not got.shapes[0].inclusion and math.isnan(got.shapes[0].radius_m)
    assert abs(got.shapes[0].vertices_deg[1][0] - latlon_e7(50, 0)[0] * 1e-7) < 1e-7
    assert env.peer.upload([(6, 5100, 0.0, 0.0, 0.0, 0.0, *latlon_e7(20, 0), 15.0)], 2).type == 0
    (pt,) = env.bus.latest("rally_points").points
    assert pt.relative_alt and pt.alt_m == 15.0
    bad = [(0, 5001, 3.0, 0.0, 0.0, 0.0, *latlon_e7(0, 0), 0.0)]  # one vertex of three: refused
    assert env.peer.upload(bad, 1).type != R.MAV_MISSION_ACCEPTED
    assert env.bus.latest("geofence") == got  # a refused upload publishes nothing
    env.peer.send(M.MAVLink_mission_clear_all_message(1, 1, 255))
    assert env.bus.latest("geofence").shapes == () and env.bus.latest("rally_points").points == ()


def test_empty_downloads_answer_count_zero_with_the_type(env: Env) -> None:
    for mtype in (0, 1, 2):
        cnt = env.peer.one(M.MAVLink_mission_request_list_message(1, 1, mtype))
        assert (cnt.count, cnt.mission_type) == (0, mtype)
    ack = env.peer.one(M.MAVLink_mission_request_list_message(1, 1, 7))
    assert (ack.get_type(), ack.type, ack.mission_type) == ("MISSION_ACK", R.MAV_MISSION_UNSUPPORTED, 7)


def test_download_is_a_snapshot(env: Env) -> None:
    env.peer.upload([wp_int(1, 0, 5), wp_int(2, 0, 5)])
    other = Peer(env.proto, 245, 190)
    assert other.one(M.MAVLink_mission_request_list_message(1, 1, 0)).count == 2
    env.peer.upload([wp_int(9, 9, 9)])  # replaced meanwhile
    first = other.one(M.MAVLink_mission_request_int_message(1, 1, 1, 0))
    assert first.x == latlon_e7(2, 0)[0]  # still the list it was counting
    ack = other.one(M.MAVLink_mission_request_int_message(1, 1, 2, 0))
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", R.MAV_MISSION_INVALID_SEQUENCE)


# --------------------------------------------------------------------------- refusals keep the old mission


def _upload_until(peer: Peer, items: list[tuple[Any, ...]], bad_seq: int, bad: Any, mtype: int = 0) -> Any:
    out = peer.one(M.MAVLink_mission_count_message(1, 1, len(items), mtype))
    while out.get_type() == "MISSION_REQUEST_INT":
        msg = bad if out.seq == bad_seq else peer.item(out.seq, items[out.seq], mtype)
        out = peer.one(msg)
    return out


def test_out_of_order_item_is_invalid_sequence_and_keeps_the_old_mission(env: Env) -> None:
    env.peer.upload(MISSION_5)
    before = env.mission()
    items = [wp_int(i, 0, 5) for i in range(4)]
    ack = _upload_until(env.peer, items, 1, env.peer.item(2, items[2]))
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", R.MAV_MISSION_INVALID_SEQUENCE)
    assert env.mission() is before and len(env.peer.download()) == len(MISSION_5)
    assert "item 2" in env.texts.drain()[-1].text


def test_duplicate_item_is_ignored(env: Env) -> None:
    items = [wp_int(i, 0, 5) for i in range(3)]
    env.peer.one(M.MAVLink_mission_count_message(1, 1, 3, 0))
    assert env.peer.one(env.peer.item(0, items[0])).seq == 1
    assert env.peer.send(env.peer.item(0, items[0])) == []  # a re-send crossing our request
    assert env.peer.one(env.peer.item(1, items[1])).seq == 2
    assert env.peer.one(env.peer.item(2, items[2])).type == R.MAV_MISSION_ACCEPTED
    assert len(env.mission().items) == 3


@pytest.mark.parametrize(("bad", "code"), [
    ((3, 16, 0.0, 1.0, 0.0, NAN, NAN, 8.5, 5.0), R.MAV_MISSION_INVALID_PARAM5_X),  # legacy item: NaN latitude
    ((3, 16, 0.0, 1.0, 0.0, NAN, 47.4, NAN, 5.0), R.MAV_MISSION_INVALID_PARAM6_Y),
    ((3, 16, 0.0, 1.0, 0.0, NAN, 47.4, 8.5, NAN), R.MAV_MISSION_INVALID_PARAM7),
    ((3, 16, 0.0, 1.0, 0.0, NAN, 91.0, 8.5, 5.0), R.MAV_MISSION_INVALID_PARAM5_X),
    ((3, 16, -1.0, 1.0, 0.0, NAN, 47.4, 8.5, 5.0), R.MAV_MISSION_INVALID_PARAM1),
    ((2, 178, 1.0, NAN, -1.0, 0.0, 0.0, 0.0, NAN), R.MAV_MISSION_INVALID_PARAM2),
    ((2, 31000, 0.0, 0.0, 1.0, NAN, 0.0, 0.0, NAN), R.MAV_MISSION_UNSUPPORTED),  # unknown command
    ((10, 16, 0.0, 1.0, 0.0, NAN, 47.4, 8.5, 5.0), R.MAV_MISSION_UNSUPPORTED_FRAME),  # terrain frame
    ((2, 16, 0.0, 1.0, 0.0, NAN, 0.0, 0.0, 5.0), R.MAV_MISSION_UNSUPPORTED_FRAME),  # waypoint without position
])
def test_invalid_item_is_refused_precisely_and_loses_nothing(env: Env, bad: tuple[Any, ...], code: int) -> None:
    env.peer.upload(MISSION_5)
    before = env.mission()
    items = [wp_int(0, 0, 5), wp_int(1, 0, 5), wp_int(2, 0, 5)]
    ack = _upload_until(env.peer, items, 1, env.peer.item(1, bad, legacy=True))
    assert (ack.get_type(), ack.type, ack.mission_type) == ("MISSION_ACK", code, 0)
    assert env.mission() is before and len(env.proto.items()) == len(MISSION_5)
    text = env.texts.drain()[-1]
    assert text.severity == 4 and "item 1" in text.text
    # the client re-sends the refused item (our ACK was lost): the same answer again
    assert env.peer.one(env.peer.item(1, bad, legacy=True)).type == code


def test_out_of_range_int_latitude(env: Env) -> None:
    ack = _upload_until(env.peer, [wp_int(0, 0, 5)], 0, env.peer.item(0, (6, 16, 0, 1, 0, NAN, 910000000, 0, 5)))
    assert ack.type == R.MAV_MISSION_INVALID_PARAM5_X and env.mission() is None


def test_invalid_jump_target_found_at_the_end(env: Env) -> None:
    ack = env.peer.upload([wp_int(0, 0, 5), (2, 177, 7.0, 1.0, 0, 0, 0, 0, NAN)])
    assert ack.type == R.MAV_MISSION_INVALID_PARAM1 and env.mission() is None


def test_too_many_items_no_space(env: Env) -> None:
    env.peer.upload(MISSION_5)
    ack = env.peer.one(M.MAVLink_mission_count_message(1, 1, MAX_ITEMS[0] + 1, 0))
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", R.MAV_MISSION_NO_SPACE)
    assert env.peer.one(M.MAVLink_mission_count_message(1, 1, MAX_ITEMS[2] + 1, 2)).type == R.MAV_MISSION_NO_SPACE
    # a jump program that unrolls beyond the bound is NO_SPACE too, at the last item
    ack = env.peer.upload([wp_int(0, 0, 5), wp_int(1, 0, 5), (2, 177, 0.0, 5000.0, 0, 0, 0, 0, NAN)])
    assert ack.type == R.MAV_MISSION_NO_SPACE
    assert len(env.proto.items()) == len(MISSION_5)


def test_cancel_by_the_client_keeps_the_old_mission(env: Env) -> None:
    env.peer.upload(MISSION_5)
    before = env.mission()
    env.peer.one(M.MAVLink_mission_count_message(1, 1, 3, 0))
    env.peer.one(env.peer.item(0, wp_int(0, 0, 5)))
    assert env.peer.send(M.MAVLink_mission_ack_message(1, 1, R.MAV_MISSION_OPERATION_CANCELLED, 0)) == []
    n = len(env.peer.replies)
    env.poll(2.0)
    assert len(env.peer.replies) == n  # no more requests, no ACK to a cancel
    assert env.mission() is before and len(env.proto.items()) == len(MISSION_5)
    assert env.peer.upload([wp_int(5, 5, 5)]).type == R.MAV_MISSION_ACCEPTED  # and the next upload works


def test_unanswered_requests_are_retried_then_cancelled(env: Env) -> None:
    env.peer.upload(MISSION_5)
    before = env.mission()
    p = env.peer
    env.proto.poll(env.wall)
    assert p.one(M.MAVLink_mission_count_message(1, 1, 2, 0)).seq == 0
    assert p.one(p.item(0, wp_int(0, 0, 5))).seq == 1
    n = len(p.replies)
    env.poll(0.3)
    assert len(p.replies) == n  # not yet
    for k in range(5):
        env.poll(0.5)
        assert len(p.replies) == n + k + 1 and p.replies[-1].get_type() == "MISSION_REQUEST_INT"
        assert p.replies[-1].seq == 1
    env.poll(0.5)
    ack = p.replies[-1]
    assert (ack.get_type(), ack.type, ack.target_system) == ("MISSION_ACK", R.MAV_MISSION_OPERATION_CANCELLED,
                                                            GCS_SYSID)
    assert env.mission() is before
    env.poll(5.0)
    assert p.replies[-1] is ack  # done: silence


def test_answered_retry_resets_the_count(env: Env) -> None:
    p = env.peer
    p.one(M.MAVLink_mission_count_message(1, 1, 3, 0))
    for _ in range(4):
        env.poll(0.5)  # 4 retries of item 0
    assert p.one(p.item(0, wp_int(0, 0, 5))).seq == 1
    for _ in range(5):
        env.poll(0.5)
    assert p.replies[-1].get_type() == "MISSION_REQUEST_INT"  # 5 retries allowed again for item 1
    assert p.one(p.item(1, wp_int(1, 0, 5))).seq == 2
    assert p.one(p.item(2, wp_int(2, 0, 5))).type == R.MAV_MISSION_ACCEPTED


def test_repeated_count_restarts_the_upload(env: Env) -> None:
    p = env.peer
    p.one(M.MAVLink_mission_count_message(1, 1, 3, 0))
    p.one(p.item(0, wp_int(0, 0, 5)))
    assert p.one(M.MAVLink_mission_count_message(1, 1, 2, 0)).seq == 0  # again from the start
    assert p.upload([wp_int(7, 0, 5), wp_int(8, 0, 5)]).type == R.MAV_MISSION_ACCEPTED
    assert len(env.mission().items) == 2


def test_lost_final_ack_is_repeated_for_a_resent_last_item(env: Env) -> None:
    items = [wp_int(0, 0, 5), wp_int(1, 0, 5)]
    env.peer.upload(items)
    mid = env.mission().mission_id
    again = env.peer.one(env.peer.item(1, items[1]))
    assert (again.get_type(), again.type) == ("MISSION_ACK", R.MAV_MISSION_ACCEPTED)
    assert env.mission().mission_id == mid  # not a new mission
    stray = env.peer.one(env.peer.item(0, items[0]))
    assert stray.type == R.MAV_MISSION_ERROR  # an item outside any transfer


def test_second_client_is_denied_while_an_upload_runs(env: Env) -> None:
    env.peer.one(M.MAVLink_mission_count_message(1, 1, 2, 0))
    other = Peer(env.proto, 245, 190)
    ack = other.one(M.MAVLink_mission_count_message(1, 1, 1, 0))
    assert (ack.type, ack.target_system) == (R.MAV_MISSION_DENIED, 245)
    assert other.one(M.MAVLink_mission_clear_all_message(1, 1, 0)).type == R.MAV_MISSION_DENIED
    assert other.one(M.MAVLink_mission_clear_all_message(1, 1, 2)).type == R.MAV_MISSION_ACCEPTED  # other type
    assert other.one(other.item(0, wp_int(0, 0, 5))).type == R.MAV_MISSION_DENIED
    assert other.one(M.MAVLink_mission_request_list_message(1, 1, 0)).count == 0  # downloads still work
    p = env.peer
    assert p.one(p.item(0, wp_int(0, 0, 5))).seq == 1
    assert p.one(p.item(1, wp_int(1, 0, 5))).type == R.MAV_MISSION_ACCEPTED
    assert other.upload([wp_int(3, 3, 3)]).type == R.MAV_MISSION_ACCEPTED  # free again


def test_client_without_request_int_gets_legacy_requests(env: Env) -> None:
    p = env.peer
    assert p.one(M.MAVLink_mission_count_message(1, 1, 1, 0)).get_type() == "MISSION_REQUEST_INT"
    req = p.one(M.MAVLink_mission_ack_message(1, 1, R.MAV_MISSION_UNSUPPORTED, 0))
    assert (req.get_type(), req.seq) == ("MISSION_REQUEST", 0)
    lat, lon = latlon_e7(3, 4)
    ack = p.one(p.item(0, (3, 16, 0.0, 1.0, 0.0, NAN, lat * 1e-7, lon * 1e-7, 5.0), legacy=True))
    assert ack.type == R.MAV_MISSION_ACCEPTED


# --------------------------------------------------------------------------- a window of requests


def _requests(out: list[Any]) -> list[int]:
    return [m.seq for m in out if m.get_type() == "MISSION_REQUEST_INT"]


def _upload_answering_every_request(p: Peer, items: list[tuple[Any, ...]]) -> Any:
    pending = list(p.send(M.MAVLink_mission_count_message(1, 1, len(items), 0)))
    while pending[0].get_type() == "MISSION_REQUEST_INT":
        req = pending.pop(0)
        pending += p.send(p.item(req.seq, items[req.seq]))
    return pending[0]


def test_windowed_upload_asks_for_several_items_and_takes_them_in_order() -> None:
    env = Env(request_window=4)
    p = env.peer
    items = [wp_int(i, 0, 5) for i in range(10)]
    assert _requests(p.send(M.MAVLink_mission_count_message(1, 1, 10, 0))) == [0, 1, 2, 3]
    asked = [4, 5, 6, 7, 8, 9]
    for seq in range(10):
        out = p.send(p.item(seq, items[seq]))
        if seq < 9:
            assert _requests(out) == asked[:1]  # one in, one more asked for: 4 outstanding
            asked = asked[1:]
    assert out[-1].type == R.MAV_MISSION_ACCEPTED and len(env.mission().items) == 10


def test_windowed_upload_parks_items_behind_a_lost_one_and_re_asks_only_that_one() -> None:
    env = Env(request_window=4)
    p = env.peer
    items = [wp_int(i, 0, 5) for i in range(6)]
    p.send(M.MAVLink_mission_count_message(1, 1, 6, 0))
    assert _requests(p.send(p.item(0, items[0]))) == [4]
    for seq in (2, 3, 4):  # item 1 was lost on the way: these wait, nothing new is asked for
        assert p.send(p.item(seq, items[seq])) == []
    n = len(p.replies)
    env.poll(0.6)
    assert _requests(p.replies[n:]) == [1]
    out = p.send(p.item(1, items[1]))  # the gap filled: 1..4 taken, the last one asked for
    assert _requests(out) == [5]
    assert p.one(p.item(5, items[5])).type == R.MAV_MISSION_ACCEPTED
    assert [round(it.x * 1e7) for it in env.proto.items()] == [it[6] for it in items]  # in order


def test_windowed_upload_refuses_an_item_beyond_the_window_and_a_bad_parked_item_at_its_seq() -> None:
    env = Env(request_window=3)
    p = env.peer
    assert _upload_answering_every_request(p, MISSION_5).type == R.MAV_MISSION_ACCEPTED
    before = env.mission()
    items = [wp_int(i, 0, 5) for i in range(8)]
    p.send(M.MAVLink_mission_count_message(1, 1, 8, 0))
    ack = p.one(p.item(5, items[5]))  # never asked for
    assert (ack.type, before is env.mission()) == (R.MAV_MISSION_INVALID_SEQUENCE, True)
    p.send(M.MAVLink_mission_count_message(1, 1, 8, 0))
    assert p.send(p.item(2, (3, 16, 0.0, 1.0, 0.0, NAN, NAN, 8.5, 5.0), legacy=True)) == []  # bad, parked
    p.send(p.item(0, items[0]))
    out = p.send(p.item(1, items[1]))
    ack = out[-1]
    assert (ack.get_type(), ack.type) == ("MISSION_ACK", R.MAV_MISSION_INVALID_PARAM5_X)
    # the refused item is asked for once more just before the ACK: the last request a client answered
    # names it, as with one request at a time
    assert [(m.get_type(), m.seq) for m in out[-2:-1]] == [("MISSION_REQUEST_INT", 2)]
    assert "item 2" in env.texts.drain()[-1].text and env.mission() is before
    # the client still answers the request we sent before the refusal (3; the window reached 0..3):
    # silence, not an ERROR for each
    assert p.send(p.item(3, items[3])) == []
    assert p.one(p.item(4, items[4])).type == R.MAV_MISSION_ERROR  # never asked for: no upload runs


def test_partial_lists_are_unsupported(env: Env) -> None:
    for cls in (M.MAVLink_mission_request_partial_list_message, M.MAVLink_mission_write_partial_list_message):
        ack = env.peer.one(cls(1, 1, 0, 2, 1))
        assert (ack.type, ack.mission_type) == (R.MAV_MISSION_UNSUPPORTED, 1)


# --------------------------------------------------------------------------- clear and set current


def test_clear_per_type_and_all(env: Env) -> None:
    env.peer.upload(MISSION_5)
    env.peer.upload([(3, 5100, 0, 0, 0, 0, *latlon_e7(9, 9), 15.0)], 2)
    env.peer.upload([(0, 5003, 30.0, 0, 0, 0, *latlon_e7(0, 0), 0.0)], 1)
    ack = env.peer.one(M.MAVLink_mission_clear_all_message(1, 1, 2))
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, 2)
    assert env.peer.download(2) == [] and len(env.peer.download(1)) == 1 and len(env.peer.download(0)) == 6
    mid = env.mission().mission_id
    ack = env.peer.one(M.MAVLink_mission_clear_all_message(1, 1, 255))
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, 255)
    assert all(env.peer.download(t) == [] for t in (0, 1, 2))
    m = env.mission()
    assert m.items == () and m.mission_id > mid  # the navigator learns the mission is gone
    assert env.peer.one(M.MAVLink_mission_clear_all_message(1, 1, 9)).type == R.MAV_MISSION_UNSUPPORTED
    # an empty upload is a clear too
    env.peer.upload(MISSION_5)
    assert env.peer.upload([]).type == R.MAV_MISSION_ACCEPTED and env.mission().items == ()


def test_set_current_publishes_do_set_mission_current_with_the_local_index(env: Env) -> None:
    env.peer.upload(MISSION_5)  # seqs 0 1 [2 = speed] 3 4 5 -> local 0 1 2 3 4
    env.cmds.drain()
    cur = env.peer.one(M.MAVLink_mission_set_current_message(1, 1, 3))
    assert (cur.get_type(), cur.seq, cur.total) == ("MISSION_CURRENT", 3, 6)  # what MAVSDK waits for
    (cmd,) = env.cmds.drain()
    assert (cmd.command, cmd.param1) == (CommandId.SET_MISSION_CURRENT, 2.0)  # local index of seq 3
    cur = env.peer.one(M.MAVLink_mission_set_current_message(1, 1, 2))  # the speed item: next nav item
    assert cur.seq == 2 and env.cmds.drain()[0].param1 == 2.0
    out = env.poll()
    assert of_type(out, "MISSION_CURRENT")[-1].seq == 2
    # the navigator takes it: progress now speaks in local indices, reported as seqs
    t = env.t
    env.pub("mission_progress", MissionProgress(t, t, env.mission().mission_id, 2, -1, False))
    assert of_type(env.poll(), "MISSION_CURRENT")[-1].seq == 3
    bad = env.peer.one(M.MAVLink_mission_set_current_message(1, 1, 6))
    assert bad.get_type() == "MISSION_CURRENT" and bad.seq == 3 and env.cmds.drain() == []
    assert "cannot set current" in env.texts.drain()[-1].text


# --------------------------------------------------------------------------- progress


def test_mission_current_and_item_reached_in_mavlink_seqs(env: Env) -> None:
    assert env.proto.mission_current().mission_state == M.MISSION_STATE_NO_MISSION
    env.peer.upload(MISSION_5)
    out = env.poll()
    mc = of_type(out, "MISSION_CURRENT")[-1]
    assert (mc.seq, mc.total, mc.mission_state) == (0, 6, M.MISSION_STATE_NOT_STARTED)
    assert env.poll() == []  # only on change
    t, mid = env.t, env.mission().mission_id
    env.pub("vehicle_status", VehicleStatus(t, t, True, NavState.AUTO_MISSION))
    env.pub("mission_progress", MissionProgress(t, t, mid, 3, 2, False))  # local 3 = seq 4, local 2 = seq 3
    out = env.poll()
    mc = of_type(out, "MISSION_CURRENT")[-1]
    assert (mc.seq, mc.total, mc.mission_state, mc.mission_mode) == (4, 6, M.MISSION_STATE_ACTIVE, 1)
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [3]
    env.pub("mission_progress", MissionProgress(t, t, mid, 3, 2, False))  # republished: nothing new
    assert env.poll() == []
    env.pub("mission_progress", MissionProgress(t, t, mid, 4, 4, True))
    out = env.poll()
    assert of_type(out, "MISSION_CURRENT")[-1].mission_state == M.MISSION_STATE_COMPLETE
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [5]
    env.pub("vehicle_status", VehicleStatus(t, t, True, NavState.AUTO_LOITER))
    env.pub("mission_progress", MissionProgress(t, t, mid, 1, 0, False))
    assert of_type(env.poll(), "MISSION_CURRENT")[-1].mission_state == M.MISSION_STATE_PAUSED


def test_jump_loops_report_each_reached_item(env: Env) -> None:
    env.peer.upload([wp_int(0, 0, 5), wp_int(9, 0, 5), (2, 177, 0.0, 1.0, 0, 0, 0, 0, NAN)])
    m = env.mission()
    assert len(m.items) == 4
    env.poll()
    seen = []
    for i in range(4):
        env.pub("mission_progress", MissionProgress(env.t, env.t, m.mission_id, min(i + 1, 3), i, i == 3))
        seen += [r.seq for r in of_type(env.poll(), "MISSION_ITEM_REACHED")]
    assert seen == [0, 1, 0, 1]


def test_a_mission_published_by_someone_else_reports_index_as_seq(env: Env) -> None:
    """The MavlinkModule's own contract (tests/mavlink/test_streams.py) for a bus-published mission."""
    t = env.t
    items = tuple(MissionItem((float(i), 0.0, -5.0)) for i in range(5))
    env.pub("mission", Mission(t, t, items, mission_id=7))
    env.pub("vehicle_status", VehicleStatus(t, t, True, NavState.AUTO_MISSION))
    env.pub("mission_progress", MissionProgress(t, t, 7, 2, 1, False))
    out = env.poll()
    mc = of_type(out, "MISSION_CURRENT")[-1]
    assert (mc.seq, mc.total, mc.mission_state, mc.mission_mode) == (2, 5, M.MISSION_STATE_ACTIVE, 1)
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [1]
    env.pub("mission_progress", MissionProgress(t, t, 7, 4, 4, True))
    out = env.poll()
    assert (of_type(out, "MISSION_CURRENT")[-1].seq, of_type(out, "MISSION_CURRENT")[-1].mission_state) == (
        4, M.MISSION_STATE_COMPLETE)
    assert [m.seq for m in of_type(out, "MISSION_ITEM_REACHED")] == [4]


# --------------------------------------------------------------------------- origin, home, persistence


def test_upload_before_the_origin_is_known_is_published_later() -> None:
    env = Env(ref=False)
    assert env.peer.upload(MISSION_5).type == R.MAV_MISSION_ACCEPTED
    assert env.mission() is None
    assert env.proto.mission_current().total == 6  # stored, not started
    env.pub("vehicle_local_position", VehicleLocalPosition(env.t, env.t, (0, 0, 0), (0, 0, 0)))  # NaN origin
    env.poll()
    assert env.mission() is None
    env.set_ref()
    env.poll()
    m = env.mission()
    assert m is not None and len(m.items) == 5
    assert all(abs(a - b) < 0.01 for a, b in zip(m.items[1].position_ned_m, (10.0, 0.0, -5.0)))


def test_relative_items_follow_home(env: Env) -> None:
    env.peer.upload([wp_int(10, 0, 5)])
    first = env.mission()
    assert first.items[0].position_ned_m[2] == pytest.approx(-5.0)
    t = env.t
    env.pub("home_position", HomePosition(t, t, REF[0], REF[1], REF[2] + 0.01))  # 1 cm: not worth a restart
    env.poll()
    assert env.mission() is first
    env.pub("home_position", HomePosition(t, t, REF[0], REF[1], REF[2] + 3.0, (0.0, 0.0, -3.0)))  # set on a hill
    env.pub("mission_progress", MissionProgress(t, t, first.mission_id, 0, -1, False))
    env.poll()
    m = env.mission()
    assert m.mission_id > first.mission_id and m.items[0].position_ned_m[2] == pytest.approx(-8.0, abs=0.01)
    env.pub("mission_progress", MissionProgress(t, t, m.mission_id, 0, 0, True))
    env.pub("home_position", HomePosition(t, t, REF[0], REF[1], REF[2] + 6.0))
    env.poll()
    assert env.mission() is m  # a finished mission is not flown again


def test_persistence_across_instances(tmp_path: Path) -> None:
    path = tmp_path / "state" / "mission.json"
    env = Env(path)
    env.peer.upload(MISSION_5)
    fence = [(0, 5003, 30.0, 0, 0, 0, *latlon_e7(0, 0), 0.0)]
    rally = [(3, 5100, 0, 0, 0, 0, *latlon_e7(9, 9), 15.0)]
    env.peer.upload(fence, 1)
    env.peer.upload(rally, 2)
    data = json.loads(path.read_text())  # strict JSON (NaN stored as null)
    assert data["format"] == "mavfc-mission" and len(data["mission"]) == 6 and data["mission"][5]["params"][0] is None
    assert sorted(p.name for p in path.parent.iterdir()) == ["mission.json", "mission.json.bak"]  # no temp file

    env2 = Env(path, ref=False)  # a restart: the origin comes later
    for t in (0, 1, 2):
        assert [mi.item_to_json(i) for i in env2.proto.items(t)] == [mi.item_to_json(i) for i in env.proto.items(t)]
    assert env2.mission() is None
    env2.set_ref()
    env2.poll()
    assert repr(env2.mission().items) == repr(env.mission().items)  # repr: NaN == NaN
    got = env2.peer.download(0)
    assert all(_same(_fields(g), (mi.wire_frame(s[0], True), *s[1:])) for g, s in zip(got, MISSION_5, strict=True))
    env2.peer.one(M.MAVLink_mission_clear_all_message(1, 1, 255))
    env3 = Env(path)
    assert all(env3.proto.items(t) == () for t in (0, 1, 2)) and env3.mission() is None


def test_a_bad_storage_file_is_reported_not_fatal(tmp_path: Path) -> None:
    path = tmp_path / "mission.json"
    path.write_text("{not json")
    env = Env(path)
    assert env.proto.items() == () and "unreadable" in env.texts.drain()[-1].text
    assert env.peer.upload([wp_int(1, 1, 5)]).type == R.MAV_MISSION_ACCEPTED  # and it is rewritten
    assert json.loads(path.read_text())["mission"]
    good = json.loads(path.read_text())
    good["fence"] = [{"command": 5003, "frame": 0, "params": [-5, 0, 0, 0, 47.3, 8.5, 0], "autocontinue": 1}]
    path.write_text(json.dumps(good))
    env = Env(path)
    assert len(env.proto.items(0)) == 1 and env.proto.items(1) == ()  # the bad list only is skipped
    assert "fence" in env.texts.drain()[-1].text


def test_a_truncated_file_falls_back_to_the_last_good_copy(tmp_path: Path) -> None:
    path = tmp_path / "mission.json"
    env = Env(path)
    env.peer.upload(MISSION_5)
    env.peer.upload([wp_int(1, 1, 5)])  # the MISSION_5 file is now the .bak
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # a power cut mid-write (no fsync'd rename)
    env2 = Env(path)
    assert len(env2.proto.items()) == len(MISSION_5)  # the last good copy
    said = " ".join(t.text for t in env2.texts.drain())
    assert "unreadable" in said and "last good copy" in said


def test_unwritable_storage_still_accepts_and_warns(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    env = Env(blocker / "mission.json")  # parent is a file: cannot be created
    assert env.peer.upload([wp_int(1, 1, 5)]).type == R.MAV_MISSION_ACCEPTED
    assert env.proto.save_errors == 1 and env.texts.drain()[-1].severity == 2


# --------------------------------------------------------------------------- through the MAVLink module (UDP)


def test_upload_and_download_through_the_mavlink_module_over_udp() -> None:
    v = Vehicle()
    g = Gcs(v.port)
    try:
        assert v.mod.mission.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        t = v.now()
        v.publish("vehicle_local_position", VehicleLocalPosition(t, t, (0, 0, 0), (0, 0, 0), ref_lat_deg=REF[0],
                                                                 ref_lon_deg=REF[1], ref_alt_amsl_m=REF[2]))
        g.heartbeat()
        items = [wp_int(10, 0, 5, frame=3), SPEED_3, wp_int(20, 0, 5, frame=3), RTL]
        g.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))
        for seq in range(len(items)):
            req = g.wait(v, "MISSION_REQUEST_INT", lambda m, s=seq: m.seq == s)
            assert (req.target_system, req.target_component) == (GCS_SYSID, GCS_COMPID)
            frame, cmd, p1, p2, p3, p4, x, y, z = items[seq]
            g.send(M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, 0, 1, p1, p2, p3, p4, x, y, z, 0))
        ack = g.wait(v, "MISSION_ACK")
        assert ack.type == R.MAV_MISSION_ACCEPTED
        m = v.bus.latest("mission")
        assert [i.kind for i in m.items] == [16, 16, 20] and m.items[1].speed_m_s == 3.0
        mc = g.wait(v, "MISSION_CURRENT", lambda m: m.total == 4)
        assert mc.mission_state == M.MISSION_STATE_NOT_STARTED
        g.send(M.MAVLink_mission_request_list_message(1, 1, 0))
        assert g.wait(v, "MISSION_COUNT").count == 4
        g.send(M.MAVLink_mission_request_int_message(1, 1, 2, 0))
        it = g.wait(v, "MISSION_ITEM_INT")
        assert (it.seq, it.frame, it.x, it.y) == (2, 6, *latlon_e7(20, 0))
        g.send(M.MAVLink_mission_ack_message(1, 1, 0, 0))
        g.send(M.MAVLink_mission_set_current_message(1, 1, 2))
        assert g.wait(v, "MISSION_CURRENT", lambda m: m.seq == 2).total == 4
        assert v.mod.handler_errors == 0
    finally:
        g.close()
        v.close()


# --------------------------------------------------------------------------- the real clients (real time)


def _free_port(kind: int) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class _RealtimeVehicle:
    """The MAVLink module ticking at 100 Hz in a thread on the wall clock, with an origin and a home."""

    def __init__(self, client_port: int) -> None:
        from mavfc.clock import MonotonicClock
        from mavfc.hal.base import Hal
        from mavfc.loop import Autopilot
        from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module

        self.clock = MonotonicClock()
        mv = make_mavlink_module(MavlinkConfig(
            links=(UdpLinkSpec(0, ("127.0.0.1", client_port), "127.0.0.1", profile="onboard"),),
            wall_clock=self.clock))
        self.ap = Autopilot(Hal(), self.clock, [mv])
        self.commands: list[Any] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        bus = self.ap.bus
        cmds = bus.subscription("vehicle_command")
        n = 0
        while not self._stop.is_set():
            if n % 10 == 0:
                t = self.clock.now_us()
                bus.publication("vehicle_status").publish(VehicleStatus(t, t, False, NavState.POSCTL))
                bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
                    t, t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ref_lat_deg=REF[0], ref_lon_deg=REF[1],
                    ref_alt_amsl_m=REF[2]))
                bus.publication("home_position").publish(HomePosition(t, t, *REF))
            self.commands += cmds.drain()
            self.ap.tick()
            n += 1
            time.sleep(0.01)

    def mission(self) -> Mission | None:
        return self.ap.bus.latest("mission")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.ap.module("mavlink").close()


@pytest.fixture
def rt() -> Iterator[tuple[_RealtimeVehicle, int]]:
    port = _free_port(socket.SOCK_DGRAM)
    v = _RealtimeVehicle(port)
    yield v, port
    v.close()


def _lat_lon(north: float, east: float) -> tuple[float, float]:
    lat, lon, _ = frames.local_ned_to_global((north, east, 0.0), REF[0], REF[1], REF[2])
    return lat, lon


def test_mavsdk_native_41_mission_fence_rally(rt: tuple[_RealtimeVehicle, int]) -> None:
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.mission import Mission as MavsdkMission
    from mavsdk.plugins.mission import MissionItem as MavsdkItem
    from mavsdk.plugins.mission import MissionPlan
    from mavsdk.plugins.mission_raw import MissionItem as RawMavsdkItem
    from mavsdk.plugins.mission_raw import MissionRaw

    v, port = rt
    with NativeSession(port, 5.0) as native:
        mission, raw = native.plugin(MavsdkMission), native.plugin(MissionRaw)
        time.sleep(0.5)  # AUTOPILOT_VERSION (MISSION_INT capability) first
        plan = [MavsdkItem(*_lat_lon(10.0 * i, 0.0), 5.0, 2.0 if i == 2 else None, True,
                           acceptance_radius_m=1.5) for i in range(1, 4)]
        mission.upload_mission(MissionPlan(plan))
        local = v.mission()
        assert local is not None and [i.kind for i in local.items] == [16, 16, 16]
        assert all(abs(a - b) < 0.01 for a, b in zip(local.items[1].position_ned_m, (20.0, 0.0, -5.0)))
        assert local.items[2].speed_m_s == 2.0  # MAVSDK's speed item after waypoint 2 folds into 3
        back = mission.download_mission().mission_items
        assert len(back) == 3 and abs(back[2].latitude_deg - plan[2].latitude_deg) < 1e-7
        assert back[1].speed_m_s == pytest.approx(2.0) and back[0].relative_altitude_m == pytest.approx(5.0)
        mission.set_current_mission_item(2)  # user item 2 = seq 3 (after the speed item) = local index 2
        deadline = time.monotonic() + 1.0
        while not v.commands and time.monotonic() < deadline:
            time.sleep(0.02)
        assert [(c.command, c.param1) for c in v.commands] == [(CommandId.SET_MISSION_CURRENT, 2.0)]

        def vertex(seq: int, n: float, e: float) -> Any:
            lat, lon = _lat_lon(n, e)
            return RawMavsdkItem(seq, 5, 5001, 0, 1, 3.0, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), 0.0, 1)

        raw.upload_geofence([vertex(0, 0, 0), vertex(1, 50, 0), vertex(2, 0, 50)])
        assert [i.command for i in raw.download_geofence()] == [5001] * 3
        lat, lon = _lat_lon(30, 30)
        raw.upload_rally_points([RawMavsdkItem(0, 6, 5100, 0, 1, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7),
                                               20.0, 2)])
        (rp,) = raw.download_rallypoints()
        assert (rp.command, rp.frame, rp.z) == (5100, 6, 20.0)
        mission.clear_mission()
        assert v.mission().items == ()


def test_mavsdk_grpc_405_mission(rt: tuple[_RealtimeVehicle, int]) -> None:
    mavsdk_grpc = pytest.importorskip("mavsdk_grpc")
    from mavsdk_grpc.mission import MissionItem as GrpcItem
    from mavsdk_grpc.mission import MissionPlan as GrpcPlan

    v, port = rt

    async def main() -> None:
        drone = mavsdk_grpc.System(port=_free_port(socket.SOCK_STREAM))
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 10)

            async def connected() -> None:
                async for st in drone.core.connection_state():
                    if st.is_connected:
                        return

            await asyncio.wait_for(connected(), 10)
            await asyncio.sleep(0.5)
            nan = float("nan")
            ca, va = GrpcItem.CameraAction.NONE, GrpcItem.VehicleAction.NONE
            items = [GrpcItem(*_lat_lon(10.0 * i, 5.0), 6.0, nan, i != 2, nan, nan, ca, nan, nan, 1.0, nan, nan, va)
                     for i in range(1, 3)]
            await asyncio.wait_for(drone.mission.upload_mission(GrpcPlan(items)), 10)
            back = await asyncio.wait_for(drone.mission.download_mission(), 10)
            assert len(back.mission_items) == 2
            assert abs(back.mission_items[1].latitude_deg - items[1].latitude_deg) < 1e-7
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 40))
    local = v.mission()
    assert local is not None and len(local.items) == 2
    assert all(abs(a - b) < 0.01 for a, b in zip(local.items[0].position_ned_m, (10.0, 5.0, -6.0)))
    assert local.items[1].hold_time_s == 0.5  # not fly-through: MAVSDK's 0.5 s hold
