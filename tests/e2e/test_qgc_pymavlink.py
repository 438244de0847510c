"""pymavlink standing in for QGroundControl against the whole vehicle (mavfc sil): the connect
sequence, SET_MODE, the virtual joystick (MANUAL_CONTROL), and bad input while flying."""

from __future__ import annotations

import math
import os
import random
import socket
import time

from pymavlink import mavutil

from mavfc.frames import local_ned_to_global
from mavfc.mavlink_dialect import mavlink as M
from tests.e2e.conftest import Vehicle, wait_for, wait_ready_to_arm

POSCTL = 3 << 16


def _gcs(v: Vehicle) -> mavutil.mavfile:
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{v.client_port}", source_system=255, source_component=190)
    # QGC knows PROTOCOL_VERSION; pymavlink's stock common does not, so decode with our dialect
    conn.mav = M.MAVLink(conn, srcSystem=255, srcComponent=190)
    conn.mav.robust_parsing = True
    conn.first_byte = False  # else mavutil swaps its stock dialect back in on the first byte
    assert conn.wait_heartbeat(timeout=10) is not None
    wait_ready_to_arm(conn)
    return conn


def _recv(conn, type_, timeout=5.0, cond=lambda m: True):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type=type_, blocking=True, timeout=0.2)
        if m is not None and cond(m):
            return m
        conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    raise AssertionError(f"no {type_}")


def _drain(conn) -> int:  # type: ignore[no-untyped-def]
    """Read whatever waits on the GCS socket, as QGroundControl's link thread always does. A test
    that stops reading for seconds (waiting on the simulator) lets the kernel's buffer fill with
    telemetry, and then it drops what comes next: the COMMAND_ACK (seen: 28-57 datagrams dropped
    there while the vehicle's own socket dropped none)."""
    n = 0
    while conn.recv_match(blocking=False) is not None:
        n += 1
    return n


def _command(conn, command: int, *params: float):  # type: ignore[no-untyped-def]
    """COMMAND_LONG as QGroundControl sends it: resent with confirmation + 1 while no COMMAND_ACK
    has come; (the ack of any try, the number of tries)."""
    p = list(params) + [0.0] * (7 - len(params))
    for confirmation in range(5):
        conn.mav.command_long_send(1, 1, command, confirmation, *p)
        try:
            return _recv(conn, "COMMAND_ACK", timeout=1.5, cond=lambda m: m.command == command), confirmation + 1
        except AssertionError:
            continue
    raise AssertionError(f"no COMMAND_ACK for {command} after 5 tries")


def test_qgc_connect_sequence_and_set_mode(vehicle: Vehicle) -> None:
    conn = _gcs(vehicle)
    hb = _recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
    assert hb.autopilot == M.MAV_AUTOPILOT_PX4 and hb.type == M.MAV_TYPE_QUADROTOR
    conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    ver = _recv(conn, "AUTOPILOT_VERSION")
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 300, 0, 0, 0, 0, 0, 0)
    _recv(conn, "PROTOCOL_VERSION")
    # full parameter download: every index once, a stable count
    conn.mav.param_request_list_send(1, 1)
    seen: dict[int, str] = {}
    count = None
    deadline = time.monotonic() + 20
    while (count is None or len(seen) < count) and time.monotonic() < deadline:
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if m is not None:
            count = m.param_count if count is None else count
            assert m.param_count == count
            seen[m.param_index] = m.param_id
    assert count is not None and len(seen) == count and count > 100
    assert "MIS_TAKEOFF_ALT" in seen.values() and "MC_ROLLRATE_P" in seen.values()
    for mtype in (0, 1, 2):  # mission, fence, rally downloads complete
        conn.mav.mission_request_list_send(1, 1, mtype)
        c = _recv(conn, "MISSION_COUNT", cond=lambda m, t=mtype: m.mission_type == t)
        assert c.count == 0
    # QGC changes mode with the SET_MODE message, echoing our base_mode
    conn.mav.set_mode_send(1, hb.base_mode | 1, 5 << 16)  # ACRO
    _recv(conn, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1 and m.custom_mode == 5 << 16)


def test_virtual_joystick_flies_posctl(vehicle: Vehicle) -> None:
    conn = _gcs(vehicle)
    conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    _recv(conn, "COMMAND_ACK", cond=lambda m: m.command == 400 and m.result == 0)

    def sticks(x: int, y: int, z: int, r: int, until, timeout: float = 20.0) -> None:  # type: ignore[no-untyped-def]
        """Stream the sticks (as QGC's virtual joystick does) until ``until()`` holds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            conn.mav.manual_control_send(1, x, y, z, r, 0)
            conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            time.sleep(0.05)
            if until():
                return
        raise AssertionError("stick manoeuvre did not complete")

    s = vehicle.server.sil.sim
    sticks(0, 0, 1000, 0, lambda: -s.state.position_ned[2] > 2.0)  # full throttle: climb in POSCTL
    sticks(0, 0, 500, 0, lambda: abs(s.state.velocity_ned[2]) < 0.05)  # centred: hold height
    z_hold = s.state.position_ned[2]
    sticks(600, 0, 500, 0, lambda: s.state.position_ned[0] > 2.0)  # pitch forward: fly north
    assert s.state.velocity_ned[0] > 0.5 and abs(s.state.position_ned[1]) < 0.5
    assert abs(s.state.position_ned[2] - z_hold) < 0.5


def test_garbage_nan_and_out_of_range_while_flying(vehicle: Vehicle) -> None:
    conn = _gcs(vehicle)
    conn.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    _recv(conn, "COMMAND_ACK", cond=lambda m: m.command == 400)
    conn.mav.command_long_send(1, 1, 22, 0, *[math.nan] * 7)
    alt = vehicle.server.sil.ap.params.get("MIS_TAKEOFF_ALT")
    wait_for(lambda: _drain(conn) >= 0 and abs(-vehicle.sim_state.position_ned[2] - alt) < 0.05
             and max(map(abs, vehicle.sim_state.velocity_ned)) < 0.05, 30, "settled hover after takeoff")
    before = vehicle.sim_state.position_ned
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = random.Random(7)
    dest = vehicle.server.mav.links[0].local_address  # the vehicle's UDP socket
    for _ in range(200):  # random datagrams and corrupted frames at the vehicle's port
        raw.sendto(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 280))), dest)
    frame = bytearray(conn.mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(conn.mav))
    frame[-1] ^= 0xFF  # bad CRC: a disarm that must be ignored
    raw.sendto(bytes(frame), dest)
    raw.sendto(os.urandom(3), dest)
    # NaN and out-of-range commands and parameters: precise refusals, the first try answered (the
    # command right behind 200 garbage datagrams is not lost: the vehicle's socket holds them all)
    ack, tries = _command(conn, 400, math.nan)
    assert ack.result == M.MAV_RESULT_DENIED and tries == 1
    assert _command(conn, 31999)[0].result == M.MAV_RESULT_UNSUPPORTED
    conn.mav.param_set_send(1, 1, b"MPC_TILTMAX_AIR", math.nan, M.MAV_PARAM_TYPE_REAL32)
    pv = _recv(conn, "PARAM_VALUE", cond=lambda m: m.param_id == "MPC_TILTMAX_AIR")
    assert pv.param_value == 45.0  # NaN refused: the default (PX4's 45 deg) echoed
    conn.mav.set_position_target_local_ned_send(0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1000,
                                                math.nan, 0, -3, 0, 0, 0, 0, 0, 0, 0, 0)
    time.sleep(1.0)
    after = vehicle.sim_state.position_ned
    st = vehicle.server.sil.bus.latest("vehicle_status")
    assert st.armed and st.nav_state != 10  # still flying, not in offboard
    assert math.dist(before, after) < 0.3  # and still holding where it was


def _upload(conn, ref, items: list[tuple[int, int, float, float, float]]) -> None:  # type: ignore[no-untyped-def]
    """A mission as QGroundControl uploads it: MISSION_COUNT, then each MISSION_ITEM_INT asked for;
    items are (command, frame, north m, east m, altitude m above home) about ``ref``."""
    conn.mav.mission_count_send(1, 1, len(items), 0)
    sent = 0
    while sent < len(items):
        req = _recv(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST"])
        cmd, frame, n, e, alt = items[req.seq]
        lat, lon, _ = local_ned_to_global((n, e, 0.0), *ref)
        conn.mav.mission_item_int_send(1, 1, req.seq, frame, cmd, 0, 1, 0, 0.5, 0, math.nan,
                                       round(lat * 1e7), round(lon * 1e7), alt, 0)
        sent = max(sent, req.seq + 1)
    assert _recv(conn, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED


def test_roi_from_the_fly_view_is_faced_by_the_mission_and_cancel_roi_gives_the_leg_back(vehicle: Vehicle) -> None:
    """QGroundControl's Fly View 'ROI' on the map sends DO_SET_ROI_LOCATION as a COMMAND_INT, and
    'Cancel ROI' DO_SET_ROI_NONE: the mission flying north turns to face the point, keeps facing it
    as it passes, and faces its leg again once cancelled. A ROI kind we do not fly (the next
    waypoint) is refused and changes nothing."""
    conn = _gcs(vehicle)
    rel = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    c = vehicle.server.sil.sim.config
    ref = (c.home_lat_deg, c.home_lon_deg, c.home_alt_m)
    _upload(conn, ref, [(22, rel, 0.0, 0.0, 3.0), (16, rel, 100.0, 0.0, 3.0)])
    assert _command(conn, 400, 1)[0].result == M.MAV_RESULT_ACCEPTED
    assert _command(conn, M.MAV_CMD_MISSION_START)[0].result == M.MAV_RESULT_ACCEPTED
    roi = (30.0, 30.0)
    st = vehicle.sim_state

    log: list[tuple[float, float, float]] = []

    def north_of(d: float) -> bool:
        _drain(conn)
        n, e, _ = st.position_ned
        log.append((n, e, vehicle.yaw_rad))
        return n > d

    wait_for(lambda: north_of(5.0), 30, "on the leg north")
    lat, lon, _ = local_ned_to_global((roi[0], roi[1], 0.0), *ref)
    conn.mav.command_int_send(1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, 0, 0,
                              round(lat * 1e7), round(lon * 1e7), 0.0)
    ack = _recv(conn, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_DO_SET_ROI_LOCATION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    wait_for(lambda: north_of(22.0), 30, "beside the ROI")
    ack, _ = _command(conn, M.MAV_CMD_DO_SET_ROI, M.MAV_ROI_WPNEXT)
    assert ack.result == M.MAV_RESULT_UNSUPPORTED
    wait_for(lambda: north_of(35.0), 30, "past the ROI")
    assert _command(conn, M.MAV_CMD_DO_SET_ROI_NONE)[0].result == M.MAV_RESULT_ACCEPTED
    wait_for(lambda: north_of(95.0), 60, "near the last waypoint")
    to_roi = [abs(math.remainder(h - math.atan2(roi[1] - e, roi[0] - n), math.tau)) for n, e, h in log
              if 15.0 < n < 35.0]
    along = [abs(math.remainder(h, math.tau)) for n, e, h in log if 55.0 < n < 95.0]
    print(f"ROI command: heading within {math.degrees(max(to_roi)):.1f} deg of the ROI, then "
          f"{math.degrees(max(along)):.1f} deg of the leg after Cancel ROI")
    assert len(to_roi) > 10 and max(to_roi) < math.radians(10)
    assert len(along) > 10 and max(along) < math.radians(10)
