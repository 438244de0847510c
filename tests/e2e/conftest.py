"""A running ``mavfc sil`` (SilServer in a thread, faster than real time) on free UDP ports."""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from mavfc.frames import euler_from_q
from mavfc.modules.mavlink.config import UdpLinkSpec
from sim.sil_server import SilServer
from tests.native_mavsdk import NativeSession

SPEED = 4.0  # MAVSDK's timeouts are on the wall clock; the simulation runs 4x faster than that


def _free_port(kind: int) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def free_udp_port() -> int:
    return _free_port(socket.SOCK_DGRAM)


def free_tcp_port() -> int:
    """For mavsdk_grpc's mavsdk_server gRPC port."""
    return _free_port(socket.SOCK_STREAM)


class Vehicle:
    def __init__(self, state_dir: Path, client_port: int, speed: float = SPEED,
                 wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.client_port = client_port
        self.state_dir = state_dir
        # The vehicle's own link binds an ephemeral port, which the OS may pick from the ports just
        # released, the client's among them: then the client (mavsdk_server) fails with "Address in
        # use" and its connect hangs. Holding the client's port while the vehicle binds rules it out.
        hold = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            hold.bind(("127.0.0.1", client_port))
        except OSError:  # already taken again (a restart): the vehicle cannot get it either
            pass
        try:
            self.server = SilServer(instance=0, speed=speed, state_dir=state_dir, links=(
                UdpLinkSpec(0, ("127.0.0.1", client_port), "127.0.0.1", profile="onboard"),), wind_ned_m_s=wind_ned_m_s)
        finally:
            hold.close()
        self._stop = threading.Event()
        self.errors: list[BaseException] = []
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self.server.run(None, self._stop.is_set)
        except BaseException as exc:  # noqa: BLE001 - surfaced by the test
            self.errors.append(exc)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.server.close()

    @property
    def sim_state(self):  # type: ignore[no-untyped-def]
        return self.server.sil.sim.state

    @property
    def yaw_rad(self) -> float:
        """The simulated vehicle's true heading (ZYX yaw of its attitude)."""
        return euler_from_q(self.sim_state.q_wxyz)[2]


@pytest.fixture
def vehicle(tmp_path: Path) -> Iterator[Vehicle]:
    v = Vehicle(tmp_path / "state", free_udp_port())
    yield v
    v.stop()
    assert not v.errors, v.errors


@pytest.fixture
def native(vehicle: Vehicle) -> Iterator[NativeSession]:
    """MAVSDK 4.1 (native) as a PX4 script uses it before arming: a ground station on the vehicle's
    client port, connected to the autopilot, its Telemetry (``native.tel``) reporting "health all
    ok". Make every further plugin with ``native.plugin(Cls)``: the teardown destroys them, then
    the Mavsdk instance, also when the test failed (see tests/native_mavsdk.py for why), and
    before the vehicle stops."""
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.telemetry import Telemetry

    with NativeSession(vehicle.client_port, 10.0) as s:
        s.tel = s.plugin(Telemetry)
        wait_for(s.tel.health_all_ok, 10, "health all ok")
        yield s


async def first_of(gen, pred, timeout: float):  # type: ignore[no-untyped-def]
    """mavsdk-grpc: the first item of the async stream ``gen`` that satisfies ``pred``, within ``timeout`` s."""
    async def run():  # type: ignore[no-untyped-def]
        async for x in gen:
            if pred(x):
                return x
    return await asyncio.wait_for(run(), timeout)


def wait_for(pred, timeout: float, what: str, poll: float = 0.05):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def wait_ready_to_arm(conn, timeout: float = 10.0) -> None:  # type: ignore[no-untyped-def]
    """What a GCS user waits for ("Ready to fly"): SYS_STATUS reporting the pre-arm checks healthy.
    With the position estimator that is after the first good GPS fix (~0.25 s after boot)."""
    from mavfc.mavlink_dialect import mavlink as M

    bit = M.MAV_SYS_STATUS_PREARM_CHECK
    wait_for(lambda: (m := conn.recv_match(type="SYS_STATUS", blocking=True, timeout=0.2)) is not None
             and m.onboard_control_sensors_health & bit, timeout, "pre-arm checks healthy", poll=0.0)
