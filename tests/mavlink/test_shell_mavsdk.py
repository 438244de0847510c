"""The MAVLink shell through MAVSDK's Shell plugin (mavsdk 4.1 native): listener, top, param.
Real time: the vehicle (MAVLink module + a publisher of vehicle_attitude) ticks at 100 Hz."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from mavfc.clock import MonotonicClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from mavfc.msgs import VehicleAttitude
from tests.native_mavsdk import NativeSession


class _Vehicle:
    def __init__(self, client_port: int) -> None:
        self.clock = MonotonicClock()
        mv = make_mavlink_module(MavlinkConfig(
            links=(UdpLinkSpec(0, ("127.0.0.1", client_port), "127.0.0.1", profile="onboard"),),
            wall_clock=self.clock))
        self.ap = Autopilot(Hal(), self.clock, [mv])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        att = self.ap.bus.publication("vehicle_attitude")
        while not self._stop.is_set():
            t = self.clock.now_us()
            att.publish(VehicleAttitude(t, t, (1.0, 0.0, 0.0, 0.0)))
            self.ap.tick()
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.ap.module("mavlink").close()  # type: ignore[attr-defined]


@pytest.fixture
def vehicle() -> Iterator[tuple[_Vehicle, int]]:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    v = _Vehicle(port)
    yield v, port
    v.close()


def test_mavsdk_shell(vehicle: tuple[_Vehicle, int]) -> None:
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.shell import Device, Shell

    v, port = vehicle
    with NativeSession(port, 5.0) as native:
        shell = native.plugin(Shell)
        got: list[str] = []
        lock = threading.Lock()

        def on_receive(rx: object, _ud: object) -> None:
            with lock:
                got.append(getattr(rx, "data", str(rx)))

        shell.subscribe_receive(on_receive)

        def ask(cmd: str, want: str, timeout: float = 5.0) -> str:
            with lock:
                got.clear()
            shell.send(cmd + "\n", Device.SHELL)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                with lock:
                    text = "".join(got)
                if want in text and text.rstrip().endswith("nsh>"):
                    return text
                time.sleep(0.05)
            mod: Any = v.ap.module("mavlink")
            raise AssertionError(f"{cmd!r}: no {want!r} in {text!r}; shell ran {mod.shell.commands} commands, "
                                 f"unhandled {mod.incoming.unhandled}")

        out = ask("listener vehicle_attitude -n 2", "TOPIC: vehicle_attitude")
        assert ask("listener vehicle_attitude -n 2", "q_wxyz").count("TOPIC: vehicle_attitude") == 2
        assert "mavlink" in ask("top", "mavlink")
        assert "SYS_AUTOSTART" in ask("param show SYS_AUTO*", "SYS_AUTOSTART")
        ask("param set SYS_AUTOSTART 4010", "4010")
        assert v.ap.params.get("SYS_AUTOSTART") == 4010
        assert out
