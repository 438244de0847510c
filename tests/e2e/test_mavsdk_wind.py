"""The wind as MAVSDK reports it (``telemetry.wind``, from WIND_COV) while ``mavfc sil`` hovers in a
simulated 3 m/s wind from the south-west: MAVSDK 4.1 (native) and mavsdk-grpc 4.0.5, both without
asking for the message (it has no rate setter: the API link streams it at PX4's 0.5 Hz)."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.e2e.conftest import Vehicle, first_of, free_tcp_port, free_udp_port, wait_for
from tests.native_mavsdk import NativeSession

WIND = (2.4, 1.8, 0.0)  # air moving north-north-east at 3 m/s


@pytest.fixture
def windy(tmp_path: Path) -> Iterator[Vehicle]:
    v = Vehicle(tmp_path / "state", free_udp_port(), wind_ned_m_s=WIND)
    yield v
    v.stop()
    assert not v.errors, v.errors


def _close(wn: float, we: float) -> bool:
    return math.hypot(wn - WIND[0], we - WIND[1]) < 0.3


def test_native_then_grpc_read_the_wind_while_hovering(windy: Vehicle) -> None:
    """One flight, two clients (one vehicle start instead of two): MAVSDK 4.1 takes off and reads the
    wind, then mavsdk-grpc connects to the hovering vehicle and reads it too."""
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.telemetry import Telemetry

    with NativeSession(windy.client_port, 10.0) as s:
        tel = s.plugin(Telemetry)
        wait_for(tel.health_all_ok, 10, "health all ok")
        assert not math.isfinite(tel.wind().wind_x_ned_m_s) or tel.wind().wind_x_ned_m_s == 0.0  # never flown
        act = s.plugin(Action)
        act.arm()
        act.takeoff()
        w = wait_for(lambda: _close((x := tel.wind()).wind_x_ned_m_s, x.wind_y_ned_m_s) and x, 40, "the wind")
        print(f"\nnative: wind {w.wind_x_ned_m_s:.2f}, {w.wind_y_ned_m_s:.2f} m/s against {WIND[:2]}; "
              f"accuracy {w.horizontal_wind_speed_accuracy_m_s:.3f}, variability "
              f"{w.horizontal_variability_stddev_m_s:.3f} m/s at {w.wind_altitude_msl_m:.1f} m AMSL")
        assert w.wind_z_ned_m_s == 0.0
        assert 0.0 < w.horizontal_wind_speed_accuracy_m_s < 0.5
        assert 0.0 <= w.horizontal_variability_stddev_m_s < 0.5
        home = tel.home().absolute_altitude_m
        assert w.wind_altitude_msl_m == pytest.approx(home + 2.5, abs=1.0)  # the takeoff height

    mavsdk_grpc = pytest.importorskip("mavsdk_grpc")

    async def main() -> None:
        drone = mavsdk_grpc.System(port=free_tcp_port())
        try:
            await asyncio.wait_for(drone.connect(system_address=f"udpin://127.0.0.1:{windy.client_port}"), 10)
            w = await first_of(drone.telemetry.wind(), lambda x: _close(x.wind_x_ned_m_s, x.wind_y_ned_m_s), 20)
            print(f"grpc: wind {w.wind_x_ned_m_s:.2f}, {w.wind_y_ned_m_s:.2f} m/s")
            assert 0.0 < w.horizontal_wind_speed_accuracy_m_s < 0.5
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 60))
