"""Parameters set over MAVLink survive a restart of ``mavfc sil`` and a PREFLIGHT_REBOOT_SHUTDOWN."""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from tests.e2e.conftest import Vehicle, free_udp_port, wait_for

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.param import Param, ParamError  # noqa: E402


def _param_client(v: Vehicle):  # type: ignore[no-untyped-def]
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    m.add_any_connection(f"udpin://127.0.0.1:{v.client_port}")
    system = m.first_autopilot(10.0)
    assert system is not None
    return m, Param(system)


def test_params_survive_restart(tmp_path) -> None:  # type: ignore[no-untyped-def]
    state = tmp_path / "state"
    port = free_udp_port()
    v = Vehicle(state, port)
    try:
        m, param = _param_client(v)
        param.set_param_float("MPC_XY_VEL_P", 3.25)
        param.set_param_int("COM_ACRO_ALTH", 1)
        with pytest.raises(ParamError):  # out of range: refused, old value kept
            param.set_param_float("MPC_TILTMAX_AIR", 500.0)
        del m
    finally:
        v.stop()
    assert (state / "params.txt").exists()
    v2 = Vehicle(state, port)
    try:
        p = v2.server.sil.ap.params
        assert p.get("MPC_XY_VEL_P") == pytest.approx(3.25)
        assert p.get("COM_ACRO_ALTH") == 1
        assert p.get("MPC_TILTMAX_AIR") == pytest.approx(30.0)
        m, param = _param_client(v2)
        assert param.get_param_float("MPC_XY_VEL_P") == pytest.approx(3.25)
        assert param.get_param_int("COM_ACRO_ALTH") == 1
        del m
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
