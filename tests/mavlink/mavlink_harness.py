"""Harness for the MAVLink tests: the module alone on a bare Autopilot, driven faster than real time.

Both clocks are LockstepClocks advanced together by :meth:`Vehicle.step`, so stream rates, budgets
and timeouts are exact and a "10 s" test takes milliseconds. The peer is a pymavlink client on a
UDP loopback socket with an ephemeral port (the vehicle binds port 0 too, so nothing collides with
a real QGroundControl on 14550 or MAVSDK on 14540). Loopback datagrams are queued by the kernel
before ``sendto`` returns, so a message sent before a step is seen by that step.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterable
from typing import Any

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from mavfc.msgs import NavState, VehicleStatus

GCS_SYSID, GCS_COMPID = 255, 190


class Vehicle:
    def __init__(self, links: Iterable[Any] | None = None, param_overrides: dict[str, float] | None = None,
                 extra_modules: Iterable[type] = (), hal: Hal | None = None, **cfg: Any) -> None:
        self.clock = LockstepClock(1_000_000)
        self.wall = LockstepClock(5_000_000)
        specs = tuple(links) if links is not None else (UdpLinkSpec(0, None, "127.0.0.1"),)
        cfg.setdefault("unix_clock", None)
        self.module_type = make_mavlink_module(MavlinkConfig(links=specs, wall_clock=self.wall, **cfg))
        self.ap = Autopilot(hal if hal is not None else Hal(), self.clock, [self.module_type, *extra_modules],
                            param_overrides=param_overrides)
        self.mod: Any = self.ap.module("mavlink")
        self.bus = self.ap.bus
        self._pubs: dict[str, Any] = {}

    @property
    def port(self) -> int:
        return self.mod.links[0].local_port

    def step(self, n: int = 1, dt_us: int = 10_000) -> None:
        for _ in range(n):
            self.clock.advance_us(dt_us)
            self.wall.advance_us(dt_us)
            self.ap.tick()

    def now(self) -> int:
        return self.clock.now_us()

    def publish(self, topic: str, msg: Any) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            pub = self._pubs[topic] = self.bus.publication(topic)
        pub.publish(msg)

    def status(self, armed: bool = False, nav: NavState = NavState.MANUAL, **kw: Any) -> VehicleStatus:
        t = self.now()
        st = VehicleStatus(t, t, armed, nav, **kw)
        self.publish("vehicle_status", st)
        return st

    def close(self) -> None:
        self.mod.close()


class Gcs:
    """A pymavlink peer on a loopback UDP socket."""

    def __init__(self, vehicle_port: int, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", vehicle_port)
        self.mav = M.MAVLink(None, sysid, compid)
        self.parser = M.MAVLink(None, 0, 0)
        self.parser.robust_parsing = True
        self.received: list[Any] = []
        self.rx_bytes = 0

    def send(self, msg: Any) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sock.sendto(buf, self.addr)

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)

    def heartbeat(self) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    def command_long(self, command: int, *params: float, target: tuple[int, int] = (1, 1),
                     confirmation: int = 0) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(M.MAVLink_command_long_message(target[0], target[1], command, confirmation, *p))

    def poll(self) -> list[Any]:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            self.rx_bytes += len(data)
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    out.append(m)
        self.received.extend(out)
        return out

    def collect(self, vehicle: Vehicle, steps: int, dt_us: int = 10_000) -> list[Any]:
        """Step the vehicle ``steps`` times and return everything received meanwhile."""
        out = self.poll()
        for _ in range(steps):
            vehicle.step(1, dt_us)
            out.extend(self.poll())
        return out

    def wait(self, vehicle: Vehicle, mtype: str, pred: Callable[[Any], bool] = lambda m: True,
             max_steps: int = 300) -> Any:
        for m in self.poll():
            if m.get_type() == mtype and pred(m):
                return m
        for _ in range(max_steps):
            vehicle.step()
            for m in self.poll():
                if m.get_type() == mtype and pred(m):
                    return m
        raise AssertionError(f"no {mtype} within {max_steps} steps")

    def close(self) -> None:
        self.sock.close()


def of_type(msgs: Iterable[Any], mtype: str) -> list[Any]:
    return [m for m in msgs if m.get_type() == mtype]


