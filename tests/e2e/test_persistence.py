"""Parameters set over MAVLink survive a restart of ``mavfc sil`` and a PREFLIGHT_REBOOT_SHUTDOWN."""

from __future__ import annotations

import math
import time

import pytest
from pymavlink import mavutil

from tests.e2e.conftest import Vehicle, free_udp_port, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.param import Param, ParamError  # noqa: E402


def test_params_survive_restart(tmp_path) -> None:  # type: ignore[no-untyped-def]
    state = tmp_path / "state"
    port = free_udp_port()
    v = Vehicle(state, port)
    try:
        with NativeSession(v.client_port, 10.0) as native:
            param = native.plugin(Param)
            param.set_param_float("MPC_XY_VEL_P", 3.25)
            param.set_param_int("COM_ACRO_ALTH", 1)
            with pytest.raises(ParamError):  # out of range: refused, old value kept
                param.set_param_float("MPC_TILTMAX_AIR", 500.0)
    finally:
        v.stop()
    assert (state / "params.txt").exists()
    v2 = Vehicle(state, port)
    try:
        p = v2.server.sil.ap.params
        assert p.get("MPC_XY_VEL_P") == pytest.approx(3.25)
        assert p.get("COM_ACRO_ALTH") == 1
        assert p.get("MPC_TILTMAX_AIR") == pytest.approx(45.0)  # the default (PX4's): the refused 500 not saved
        with NativeSession(v2.client_port, 10.0) as native:
            param = native.plugin(Param)
            assert param.get_param_float("MPC_XY_VEL_P") == pytest.approx(3.25)
            assert param.get_param_int("COM_ACRO_ALTH") == 1
    finally:
        v2.stop()


def test_reboot_command_restarts_autopilot_with_saved_params(vehicle: Vehicle) -> None:
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{vehicle.client_port}", source_system=255,
                                      source_component=190)
    conn.wait_heartbeat(timeout=10)
    conn.mav.param_set_send(1, 1, b"MPC_XY_CRUISE", 2.5, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    wait_for(lambda: vehicle.server.sil.ap.params.get("MPC_XY_CRUISE") == 2.5, 5, "param set")
    conn.mav.command_long_send(1, 1, 246, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
    assert ack is not None and ack.command == 246 and ack.result == 0
    wait_for(lambda: vehicle.server.reboots == 1, 5, "reboot")
    time.sleep(0.3)
    assert vehicle.server.sil.ap.params.get("MPC_XY_CRUISE") == 2.5
    assert conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None  # talking again


def test_mission_survives_restart(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from mavfc.mavlink_dialect import mavlink as M

    state, port = tmp_path / "state", free_udp_port()

    def gcs() -> mavutil.mavfile:
        c = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190)
        c.mav = M.MAVLink(c, srcSystem=255, srcComponent=190)
        c.first_byte = False
        assert c.wait_heartbeat(timeout=10) is not None
        return c

    lat0, lon0 = 47.397742, 8.545594
    v = Vehicle(state, port)
    try:
        c = gcs()
        c.mav.mission_count_send(1, 1, 3, 0)
        for _ in range(3):
            req = c.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST"], blocking=True, timeout=5)
            assert req is not None
            s = req.seq
            c.mav.mission_item_int_send(1, 1, s, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1, 0, 0.5, 0, math.nan,
                                        int((lat0 + 1e-4 * s) * 1e7), int(lon0 * 1e7), 5.0 + s, 0)
        ack = c.recv_match(type="MISSION_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
        c.close()
    finally:
        v.stop()
    v2 = Vehicle(state, port)
    try:
        wait_for(lambda: v2.server.sil.bus.latest("mission") is not None, 5, "stored mission published")
        assert len(v2.server.sil.bus.latest("mission").items) == 3
        c = gcs()
        c.mav.mission_request_list_send(1, 1, 0)
        cnt = c.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        assert cnt is not None and cnt.count == 3
        c.mav.mission_request_int_send(1, 1, 2, 0)
        item = c.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=5)
        assert item is not None and item.x == int((lat0 + 2e-4) * 1e7) and item.z == 7.0
        c.close()
    finally:
        v2.stop()
