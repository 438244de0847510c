"""The real clients against the MAVLink module alone (no flight stack): ``mavsdk`` 4.1 (native
binding, in process via ctypes, no server) and ``mavsdk_grpc`` 4.0.5 (spawns its bundled
``mavsdk_server`` binary and talks gRPC to it).

These run in real time (MAVSDK has wall-clock timeouts): the vehicle ticks in a thread at 100 Hz
with a MonotonicClock and a fake commander that answers ARM. Each test takes 2-4 s.
"""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from collections.abc import Iterator

import pytest

from mavfc.clock import MonotonicClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from mavfc.msgs import (
    CommandId,
    CommandResult,
    HomePosition,
    NavState,
    SensorBaro,
    SensorGps,
    SensorImu,
    SensorMag,
    VehicleAttitude,
    VehicleCommandAck,
    VehicleLandDetected,
    VehicleLocalPosition,
    VehicleStatus,
)
from tests.native_mavsdk import NativeSession

REF = (47.397742, 8.545594, 488.0)


def _free_port(kind: int) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class RealtimeVehicle:
    """The module on a real-time Autopilot, ticking in a thread, with a fake commander for ARM."""

    def __init__(self, client_port: int) -> None:
        self.clock = MonotonicClock()
        mv = make_mavlink_module(MavlinkConfig(
            links=(UdpLinkSpec(0, ("127.0.0.1", client_port), "127.0.0.1", profile="onboard"),),
            wall_clock=self.clock))
        self.ap = Autopilot(Hal(), self.clock, [mv])
        self.armed = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _publish(self) -> None:
        bus, t = self.ap.bus, self.clock.now_us()
        bus.publication("vehicle_status").publish(VehicleStatus(t, t, self.armed, NavState.POSCTL))
        bus.publication("sensor_imu").publish(SensorImu(t, t, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81)))
        bus.publication("sensor_mag").publish(SensorMag(t, t, (0.2, 0.0, 0.4)))
        bus.publication("sensor_baro").publish(SensorBaro(t, t, 95000.0, 20.0, REF[2]))
        bus.publication("sensor_gps").publish(SensorGps(t, t, *REF, (0.0, 0.0, 0.0), 3, 10, 0.8, 1.0))
        bus.publication("vehicle_attitude").publish(VehicleAttitude(t, t, (1.0, 0.0, 0.0, 0.0)))
        bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
            t, t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ref_lat_deg=REF[0], ref_lon_deg=REF[1], ref_alt_amsl_m=REF[2]))
        bus.publication("home_position").publish(HomePosition(t, t, *REF))
        bus.publication("vehicle_land_detected").publish(VehicleLandDetected(t, t, True))

    def _loop(self) -> None:
        cmds = self.ap.bus.subscription("vehicle_command")
        acks = self.ap.bus.publication("vehicle_command_ack")
        n = 0
        while not self._stop.is_set():
            for c in cmds.drain():  # the fake commander
                result = CommandResult.UNSUPPORTED
                if c.command == CommandId.ARM_DISARM:
                    self.armed, result = c.param1 == 1.0, CommandResult.ACCEPTED
                t = self.clock.now_us()
                acks.publish(VehicleCommandAck(t, t, c.command, result, c.source_system, c.source_component,
                                               c.link_id, "", c.request_id))
            if n % 10 == 0:
                self._publish()
            self.ap.tick()
            n += 1
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.ap.module("mavlink").close()


@pytest.fixture
def rt() -> Iterator[tuple[RealtimeVehicle, int]]:
    port = _free_port(socket.SOCK_DGRAM)
    v = RealtimeVehicle(port)
    yield v, port
    v.close()


def test_mavsdk_native_41(rt: tuple[RealtimeVehicle, int]) -> None:
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.info import Info
    from mavsdk.plugins.param import Param
    from mavsdk.plugins.telemetry import Telemetry

    assert mavsdk.__version__.startswith("4.")
    v, port = rt
    with NativeSession(port, 5.0) as native:
        tel, info, param, action = (native.plugin(Telemetry), native.plugin(Info), native.plugin(Param),
                                    native.plugin(Action))
        deadline = time.monotonic() + 5.0
        while not tel.health_all_ok() and time.monotonic() < deadline:
            time.sleep(0.1)
        h = tel.health()
        assert h.is_global_position_ok and h.is_home_position_ok and h.is_armable and tel.health_all_ok()
        for _ in range(20):  # get_version waits at most 0.5 s for AUTOPILOT_VERSION
            try:
                ver = info.get_version()
                break
            except Exception:  # noqa: BLE001 - InformationNotReceivedYet
                time.sleep(0.2)
        assert (ver.flight_sw_major, ver.flight_sw_minor) == (1, 15)
        assert abs(tel.position().latitude_deg - REF[0]) < 1e-6
        assert param.get_param_int("SYS_AUTOSTART") == 4001
        param.set_param_int("SYS_AUTOSTART", 4002)
        assert v.ap.params.get("SYS_AUTOSTART") == 4002
        action.arm()  # COMMAND_LONG 400 -> bus -> fake commander -> one COMMAND_ACK
        deadline = time.monotonic() + 3.0
        while not tel.armed() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert tel.armed()


def test_mavsdk_grpc_405(rt: tuple[RealtimeVehicle, int]) -> None:
    mavsdk_grpc = pytest.importorskip("mavsdk_grpc")
    v, port = rt

    async def main() -> None:
        drone = mavsdk_grpc.System(port=_free_port(socket.SOCK_STREAM))  # spawns bin/mavsdk_server
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{port}"), 10)

            async def connected() -> None:
                async for st in drone.core.connection_state():
                    if st.is_connected:
                        return

            await asyncio.wait_for(connected(), 10)
            ver = await asyncio.wait_for(drone.info.get_version(), 10)
            assert (ver.flight_sw_major, ver.flight_sw_minor) == (1, 15)

            async def healthy() -> None:
                async for ok in drone.telemetry.health_all_ok():
                    if ok:
                        return

            await asyncio.wait_for(healthy(), 10)
            async for fm in drone.telemetry.flight_mode():
                assert fm.name == "POSCTL"
                break
            assert await drone.param.get_param_int("SYS_AUTOSTART") == 4001
            await asyncio.wait_for(drone.action.arm(), 10)
            async for armed in drone.telemetry.armed():
                if armed:
                    break
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 40))
    assert v.armed
