"""mavsdk-grpc 4.0.5 (its bundled mavsdk_server) flying mavfc in SIL: the asyncio API most MAVSDK
scripts written for PX4 SITL use."""

from __future__ import annotations

import asyncio

import pytest

from tests.e2e.conftest import Vehicle, first_of, free_tcp_port

mavsdk_grpc = pytest.importorskip("mavsdk_grpc")


def test_grpc_takeoff_hold_land_and_params(vehicle: Vehicle) -> None:
    async def main() -> None:
        drone = mavsdk_grpc.System(port=free_tcp_port())
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{vehicle.client_port}"), 10)
            await first_of(drone.core.connection_state(), lambda s: s.is_connected, 10)
            await first_of(drone.telemetry.health_all_ok(), bool, 15)
            # parameters: float and int, set and read back
            await drone.param.set_param_float("MPC_XY_CRUISE", 1.5)
            assert await drone.param.get_param_float("MPC_XY_CRUISE") == pytest.approx(1.5)
            await drone.param.set_param_int("COM_ACRO_ALTH", 1)
            assert await drone.param.get_param_int("COM_ACRO_ALTH") == 1
            await drone.action.set_takeoff_altitude(3.0)
            await drone.action.arm()
            await drone.action.takeoff()
            await first_of(drone.telemetry.position(), lambda p: abs(p.relative_altitude_m - 3.0) < 0.2, 20)
            await drone.action.hold()
            fm = await first_of(drone.telemetry.flight_mode(), lambda f: f.name == "HOLD", 5)
            assert fm.name == "HOLD"
            await drone.action.land()
            await first_of(drone.telemetry.armed(), lambda a: not a, 40)
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 90))
    assert vehicle.server.sil.ap.params.get("MPC_XY_CRUISE") == pytest.approx(1.5)
    assert abs(vehicle.sim_state.position_ned[2]) < 0.05


def test_grpc_goto_offboard_position_velocity_then_rtl(vehicle: Vehicle) -> None:
    from mavsdk_grpc.offboard import PositionNedYaw, VelocityNedYaw

    async def main() -> None:
        drone = mavsdk_grpc.System(port=free_tcp_port())
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{vehicle.client_port}"), 10)
            await first_of(drone.telemetry.health_all_ok(), bool, 15)
            await drone.action.arm()
            await drone.action.takeoff()
            await first_of(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.2, 20)
            home = await first_of(drone.telemetry.home(), lambda h: True, 5)
            await drone.action.goto_location(home.latitude_deg + 5.0 / 111_195.0, home.longitude_deg,
                                             home.absolute_altitude_m + 3.0, 0.0)
            await first_of(drone.telemetry.position_velocity_ned(),
                         lambda pv: abs(pv.position.north_m - 5.0) < 0.4, 20)
            await drone.offboard.set_position_ned(PositionNedYaw(0.0, 3.0, -3.0, 0.0))
            await drone.offboard.start()
            for _ in range(400):  # stream until there and stopped (at most 20 s of wall time): the step
                await drone.offboard.set_position_ned(PositionNedYaw(0.0, 3.0, -3.0, 0.0))  # is flown at up to
                await asyncio.sleep(0.05)  # MPC_XY_VEL_MAX (12 m/s), so "there" alone may be passing through
                p, vel = vehicle.sim_state.position_ned, vehicle.sim_state.velocity_ned
                if abs(p[0]) < 0.3 and abs(p[1] - 3.0) < 0.3 and abs(vel[0]) + abs(vel[1]) < 0.3:
                    break
            p = vehicle.sim_state.position_ned
            assert abs(p[0]) < 0.4 and abs(p[1] - 3.0) < 0.4
            for _ in range(30):
                await drone.offboard.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
                await asyncio.sleep(0.05)
            assert abs(vehicle.sim_state.velocity_ned[0] - 1.0) < 0.3
            await drone.offboard.stop()
            await drone.action.return_to_launch()
            await first_of(drone.telemetry.armed(), lambda a: not a, 60)
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 120))
    x, y, z = vehicle.sim_state.position_ned
    assert (x * x + y * y) ** 0.5 < 1.0 and abs(z) < 0.05


def test_grpc_params_survive_restart(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from tests.e2e.conftest import free_udp_port

    state, port = tmp_path / "state", free_udp_port()

    async def set_and_get(v: Vehicle, write: bool) -> tuple[float, int]:
        drone = mavsdk_grpc.System(port=free_tcp_port())
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{v.client_port}"), 10)
            await first_of(drone.core.connection_state(), lambda s: s.is_connected, 10)
            if write:
                await drone.param.set_param_float("MC_ROLL_P", 7.25)
                await drone.param.set_param_int("NAV_DLL_ACT", 2)
            return await drone.param.get_param_float("MC_ROLL_P"), await drone.param.get_param_int("NAV_DLL_ACT")
        finally:
            drone._stop_mavsdk_server()

    for write in (True, False):  # set, restart, read back
        v = Vehicle(state, port)
        try:
            f, i = asyncio.run(asyncio.wait_for(set_and_get(v, write), 40))
        finally:
            v.stop()
        assert f == pytest.approx(7.25) and i == 2


def test_grpc_raw_gps_and_ground_truth_on_request(vehicle: Vehicle) -> None:
    """mavsdk_server's raw_gps (GPS_RAW_INT) and ground_truth (HIL_STATE_QUATERNION, only after
    set_rate_ground_truth asks for it) against the simulator's own truth."""
    from mavfc.frames import local_ned_to_global

    cfg = vehicle.server.sil.sim.config

    async def main() -> None:
        drone = mavsdk_grpc.System(port=free_tcp_port())
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{vehicle.client_port}"), 10)
            await first_of(drone.core.connection_state(), lambda s: s.is_connected, 10)
            raw = await first_of(drone.telemetry.raw_gps(), lambda r: r.latitude_deg != 0.0, 10)
            assert raw.altitude_ellipsoid_m - raw.absolute_altitude_m == pytest.approx(cfg.geoid_separation_m,
                                                                                       abs=0.002)
            assert raw.horizontal_uncertainty_m > 0 and raw.vertical_uncertainty_m > 0
            assert raw.velocity_uncertainty_m_s > 0 and 0 < raw.hdop < 10 and 0 < raw.vdop < 10
            await drone.telemetry.set_rate_ground_truth(10.0)
            gt = await first_of(drone.telemetry.ground_truth(), lambda g: g.latitude_deg != 0.0, 10)
            lat, lon, alt = local_ned_to_global(vehicle.sim_state.position_ned, cfg.home_lat_deg, cfg.home_lon_deg,
                                                cfg.home_alt_m)
            assert (gt.latitude_deg, gt.longitude_deg) == pytest.approx((lat, lon), abs=1e-6)
            assert gt.absolute_altitude_m == pytest.approx(alt, abs=0.01)
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 60))
