"""Harness for the MAVLink tests: the module alone on a bare Autopilot, driven faster than real time.

Both clocks are LockstepClocks advanced together by :meth:`Vehicle.step`, so stream rates, budgets
and timeouts are exact and a "10 s" test takes milliseconds. The peer is a pymavlink client on a
UDP loopback socket with an ephemeral port (the vehicle binds port 0 too, so nothing collides with
a real QGroundControl on 14550 or MAVSDK on 14540). Loopback datagrams are queued by the kernel
before ``sendto`` returns, so a message sent before a step is seen by that step.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from mavfc.msgs import NavState, VehicleStatus
from sim.abuse_rig import UdpPeer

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


class Gcs(UdpPeer):
    """A pymavlink peer on a loopback UDP socket (the simulator's abuse-rig peer, which the load
    tests use too) with the test helpers: everything received is also kept in ``received``."""

    def __init__(self, vehicle_port: int, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> None:
        super().__init__(vehicle_port, sysid, compid)
        self.received: list[Any] = []

    def heartbeat(self) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    def command_long(self, command: int, *params: float, target: tuple[int, int] = (1, 1),
                     confirmation: int = 0) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(M.MAVLink_command_long_message(target[0], target[1], command, confirmation, *p))

    def poll(self) -> list[Any]:
        out = super().poll()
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


def of_type(msgs: Iterable[Any], mtype: str) -> list[Any]:
    return [m for m in msgs if m.get_type() == mtype]




def dropped_then_recovers(v: Vehicle, g: Gcs, bad: Any, good: Any, topic: str, inp: Any, text: str) -> None:
    """An input decoder (``vision.DecodedInput``) drops ``bad``: nothing reaches ``topic``, the drop
    is counted and said (a STATUSTEXT containing ``text``); the ``good`` message after it goes through."""
    sub = v.bus.subscription(topic)
    g.send(bad)
    texts = [m.text for m in g.collect(v, 5) if m.get_type() == "STATUSTEXT"]
    assert sub.latest() is None  # nothing reached the topic
    assert inp.accepted == 0 and sum(inp.dropped.values()) == 1
    assert any(text in t for t in texts)
    g.send(good)
    v.step(2)
    assert sub.latest() is not None and inp.accepted == 1
