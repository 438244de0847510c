"""mavsdk-grpc 4.0.5 (its bundled mavsdk_server) flying mavfc in SIL: the asyncio API most MAVSDK
scripts written for PX4 SITL use."""

from __future__ import annotations

import asyncio
import socket

import pytest

from tests.e2e.conftest import Vehicle

mavsdk_grpc = pytest.importorskip("mavsdk_grpc")


def _tcp_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


async def _first(gen, pred, timeout: float):  # type: ignore[no-untyped-def]
    async def run():  # type: ignore[no-untyped-def]
        async for x in gen:
            if pred(x):
                return x
    return await asyncio.wait_for(run(), timeout)


def test_grpc_takeoff_hold_land_and_params(vehicle: Vehicle) -> None:
    async def main() -> None:
        drone = mavsdk_grpc.System(port=_tcp_port())
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{vehicle.client_port}"), 10)
            await _first(drone.core.connection_state(), lambda s: s.is_connected, 10)
            await _first(drone.telemetry.health_all_ok(), bool, 15)
            # parameters: float and int, set and read back
            await drone.param.set_param_float("MPC_XY_CRUISE", 1.5)
            assert await drone.param.get_param_float("MPC_XY_CRUISE") == pytest.approx(1.5)
            await drone.param.set_param_int("COM_ACRO_ALTH", 1)
            assert await drone.param.get_param_int("COM_ACRO_ALTH") == 1
            await drone.action.set_takeoff_altitude(3.0)
            await drone.action.arm()
            await drone.action.takeoff()
            await _first(drone.telemetry.position(), lambda p: abs(p.relative_altitude_m - 3.0) < 0.2, 20)
            await drone.action.hold()
            fm = await _first(drone.telemetry.flight_mode(), lambda f: f.name == "HOLD", 5)
            assert fm.name == "HOLD"
            await drone.action.land()
            await _first(drone.telemetry.armed(), lambda a: not a, 40)
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 90))
    assert vehicle.server.sil.ap.params.get("MPC_XY_CRUISE") == pytest.approx(1.5)
    assert abs(vehicle.sim_state.position_ned[2]) < 0.05
