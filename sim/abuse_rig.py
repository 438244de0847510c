"""The rig for abuse and load runs: ``mavfc sil`` (the vehicle app on the simulator, estimator in
the loop) stepped in lockstep as fast as the CPU allows, with UDP ground stations, a fuzz UDP
port and optionally a serial (pty) link, hovering in Hold with a mission, a fence and a rally
point stored. Shared by ``tests/safety/test_abuse.py`` and ``mavfc bench --only abuse``.

The rig measures what the tests judge and the bench reports: a snapshot of everything an input
could change (armed, mode, failsafe, home, the stored plans and the published mission, every
parameter, the signing key), the largest distance of the true position from where it hovered,
the inner loop's rate on the autopilot clock (IMU samples in, mixer outputs out, skipped periods),
error counters, and the wall time of every tick (for the real-time figures: a tick longer than
the 4 ms period is one a real-time runner would start late).
"""

from __future__ import annotations

import dataclasses
import math
import socket
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mavfc import frames
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.config import SerialLinkSpec, UdpLinkSpec
from mavfc.msgs import NavState

from .abuse import HOME, SerialFeeder
from .sil_server import SilServer

NAN = math.nan


def _latlon_e7(north: float, east: float) -> tuple[int, int]:
    lat, lon, _ = frames.local_ned_to_global((north, east, 0.0), HOME[0], HOME[1], HOME[2])
    return round(lat * 1e7), round(lon * 1e7)


def _item(seq: int, frame: int, cmd: int, p: tuple[float, float, float, float], x: int, y: int, z: float,
          mtype: int) -> Any:
    return M.MAVLink_mission_item_int_message(1, 1, seq, frame, cmd, int(seq == 0), 1, *p, x, y, z, mtype)


def waypoints(n: int, radius_m: float = 20.0, alt_m: float = 10.0) -> list[Any]:
    """``n`` MISSION_ITEM_INT waypoints on a circle around home (relative altitude)."""
    out = []
    for i in range(n):
        a = 2 * math.pi * i / n
        x, y = _latlon_e7(radius_m * math.cos(a), radius_m * math.sin(a))
        out.append(_item(i, 6, 16, (0.0, 1.0, 0.0, NAN), x, y, alt_m, 0))
    return out


def plans() -> dict[int, list[Any]]:
    """A mission, an inclusion circle (80 m around home) and a rally point, as the GCS uploads them."""
    x0, y0 = _latlon_e7(0.0, 0.0)
    xr, yr = _latlon_e7(20.0, 0.0)
    return {0: waypoints(4),
            1: [_item(0, 5, 5003, (80.0, 0.0, 0.0, 0.0), x0, y0, 0.0, 1)],
            2: [_item(0, 6, 5100, (0.0, 0.0, 0.0, 0.0), xr, yr, 15.0, 2)]}


class UdpPeer:
    """A ground station on a loopback UDP socket: pymavlink's packer and parser, non-blocking."""

    def __init__(self, vehicle_port: int, sysid: int = 255, compid: int = 190) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", vehicle_port)
        self.mav = M.MAVLink(None, sysid, compid)
        self.parser = M.MAVLink(None, 0, 0)
        self.parser.robust_parsing = True
        self.rx_bytes = 0
        self.keep = True  # parse what arrives (False: count the bytes only)

    def send(self, msg: Any) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sock.sendto(buf, self.addr)

    def send_raw(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.addr)
        except BlockingIOError:
            pass  # the kernel's queue is full: a datagram lost, as on any network

    def poll(self) -> list[Any]:
        out: list[Any] = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                break
            self.rx_bytes += len(data)
            if self.keep:
                out += [m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
        return out

    def close(self) -> None:
        self.sock.close()


class HoverRig:
    """``gcs`` ground stations (UDP), a fuzz UDP port, and ``serial`` (a pty device path) if given."""

    def __init__(self, state_dir: Path, gcs: int = 1, serial: str | None = None, seed: int = 0,
                 params: dict[str, float] | None = None, rx_budget_s: float | None = None) -> None:
        """``rx_budget_s``: the MAVLink module's receive budget per run (None: the vehicle's default;
        0: read everything, so every frame sent is handled whatever this machine's speed)."""
        links: list[Any] = [UdpLinkSpec(0, None, "127.0.0.1", profile="normal", name=f"gcs{i}") for i in range(gcs)]
        links.append(UdpLinkSpec(0, None, "127.0.0.1", profile="normal", name="fuzz"))
        if serial is not None:
            links.append(SerialLinkSpec(serial, 57600, name="radio"))
        self.server = SilServer(speed=math.inf, state_dir=state_dir, links=tuple(links), seed=seed)
        for name, value in (params or {}).items():
            self.server.ap.params.set(name, value)
        mav = self.server.mav
        if rx_budget_s is not None:
            mav.config = dataclasses.replace(mav.config, rx_budget_s=rx_budget_s)
        self.gcs = [UdpPeer(mav.links[i].local_port) for i in range(gcs)]
        self.fuzz_peer = UdpPeer(mav.links[gcs].local_port, sysid=77, compid=77)
        self.fuzz_peer.keep = False
        self.serial_link = mav.links[gcs + 1] if serial is not None else None
        self.tick_ns: list[int] = []
        self._next_hb = 0.0
        self.hold_ned: tuple[float, float, float] | None = None

    # ------------------------------------------------------------------ plumbing
    @property
    def ap(self) -> Any:
        return self.server.ap

    @property
    def mav(self) -> Any:
        return self.server.mav

    def status(self) -> Any:
        return self.server.bus.latest("vehicle_status")

    def truth_ned(self) -> tuple[float, float, float]:
        return tuple(self.server.sim.truth().position_ned_m)  # type: ignore[return-value]

    def step(self, n: int = 1, each: Callable[[int], None] | None = None, timed: bool = False) -> list[Any]:
        """``n`` ticks; the ground stations send a heartbeat every 0.5 s of wall time (the link-loss
        timeout runs on the wall clock) and read what came back (returned, from gcs 0)."""
        out: list[Any] = []
        clock = time.perf_counter_ns
        for i in range(n):
            if each is not None:
                each(i)
            if timed:
                t0 = clock()
                self.server.step()
                self.tick_ns.append(clock() - t0)
            else:
                self.server.step()
            now = time.monotonic()
            if now >= self._next_hb:
                self._next_hb = now + 0.5
                for g in self.gcs:
                    g.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
            if i % 4 == 0 or i == n - 1:
                out += self.gcs[0].poll()
                for g in self.gcs[1:]:
                    g.poll()
                self.fuzz_peer.poll()
        return out

    def step_until(self, pred: Callable[[], bool], max_s: float, what: str) -> None:
        rate = 1_000_000 // self.server.app.period_us
        for _ in range(int(max_s * rate)):
            self.step()
            if pred():
                return
        raise AssertionError(f"not within {max_s} s of simulated time: {what}")

    def command(self, wire: int, *params: float, gcs: int = 0, max_s: float = 3.0) -> Any:
        p = list(params) + [NAN] * (7 - len(params))
        self.gcs[gcs].send(M.MAVLink_command_long_message(1, 1, wire, 0, *p))
        rate = 1_000_000 // self.server.app.period_us
        for _ in range(int(max_s * rate)):
            for m in self.step() if gcs == 0 else (self.step(), self.gcs[gcs].poll())[1]:
                if m.get_type() == "COMMAND_ACK" and m.command == wire:
                    return m
        raise AssertionError(f"no COMMAND_ACK for {wire}")

    def upload(self, items: Sequence[Any], mtype: int, gcs: int = 0, max_s: float = 10.0) -> Any:
        """The client side of an upload, answering each MISSION_REQUEST_INT; the final MISSION_ACK."""
        peer = self.gcs[gcs]
        peer.send(M.MAVLink_mission_count_message(1, 1, len(items), mtype))
        rate = 1_000_000 // self.server.app.period_us
        for _ in range(int(max_s * rate)):
            got = self.step() if gcs == 0 else (self.step(), peer.poll())[1]
            for m in got:
                if m.get_type() == "MISSION_REQUEST_INT" and m.mission_type == mtype:
                    peer.send(items[m.seq])
                elif m.get_type() == "MISSION_ACK" and m.mission_type == mtype:
                    return m
        raise AssertionError("upload did not finish")

    # ------------------------------------------------------------------ the flight
    def take_off_and_hold(self, settle_s: float = 3.0) -> None:
        """Store the plans, arm, take off (MIS_TAKEOFF_ALT) and hover in Hold until settled."""
        self.step(50)
        for mtype, items in plans().items():
            ack = self.upload(items, mtype)
            assert ack.type == M.MAV_MISSION_ACCEPTED, (mtype, ack)
        for _ in range(40):  # ready to arm once the estimate is good
            if self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == M.MAV_RESULT_ACCEPTED:
                break
            self.step(50)
        else:
            raise AssertionError("never ready to arm")
        assert self.command(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
        self.step_until(lambda: self.status().nav_state == NavState.AUTO_LOITER and self.truth_ned()[2] < -2.0,
                        20.0, "takeoff finished, holding")
        self.step(int(settle_s * 1_000_000 // self.server.app.period_us))
        self.hold_ned = self.truth_ned()

    def deviation_m(self) -> tuple[float, float]:
        """(horizontal, vertical) distance of the true position from the hold point."""
        assert self.hold_ned is not None
        n, e, d = self.truth_ned()
        return math.hypot(n - self.hold_ned[0], e - self.hold_ned[1]), abs(d - self.hold_ned[2])

    def snapshot(self) -> dict[str, Any]:
        bus, ap = self.server.bus, self.ap
        st = self.status()
        home = bus.latest("home_position")
        mission = bus.latest("mission")
        return {
            "armed": st.armed, "nav_state": st.nav_state, "failsafe": st.failsafe,
            "geofence_breached": st.geofence_breached,
            "home": None if home is None else (home.lat_deg, home.lon_deg, home.alt_amsl_m),
            "mission_id": None if mission is None else mission.mission_id,
            "stored": tuple(repr(self.mav.mission.items(t)) for t in (0, 1, 2)),
            "params": repr({n: ap.params.get(n) for n in ap.params.names()}),
            "signing_key": self.mav.signing.key is not None,
        }

    def inner_loop(self) -> dict[str, Any]:
        """Counters for the inner loop's rate on the autopilot clock (compare two of these)."""
        ap = self.ap
        st = ap.loop_stats()
        return {"t_us": self.server.clock.now_us(), "ticks": ap.ticks,
                "imu_samples": ap.bus.generation("sensor_imu"),
                "mixer_outputs": ap.bus.generation("actuator_motors"),
                "skipped": {m.name: m.skipped for m in st.modules},
                "overruns": {m.name: m.overruns for m in st.modules},
                "errors": {m.name: m.errors for m in st.modules},
                "mavlink_us_per_run": next(m.time_us for m in st.modules if m.name == "mavlink")}

    def counters(self) -> dict[str, Any]:
        mav = self.mav
        return {"handler_errors": mav.handler_errors, "encode_errors": mav.encode_errors,
                "rx_budget_hits": mav.rx_budget_hits,
                "links": mav.link_stats(), "unhandled": sum(mav.incoming.unhandled.values()),
                "ignored_target": mav.incoming.ignored_target,
                "module_errors": {m.NAME: m.errors for m in self.ap.modules}}

    def close(self) -> None:
        for g in self.gcs:
            g.close()
        self.fuzz_peer.close()
        self.server.close()


def fuzz_flight(rig: HoverRig, udp_frames: Sequence[bytes], serial: SerialFeeder | None,
                serial_frames: Sequence[bytes], seconds: float) -> dict[str, Any]:
    """Feed the frames evenly over ``seconds`` of hover (UDP: one datagram each; serial: one byte
    stream), then a quiet second for the last ones to be read. Returns what was sent and the loop
    counters before and after."""
    rate = 1_000_000 // rig.server.app.period_us
    ticks = int(seconds * rate)
    before = rig.inner_loop()
    worst = [0.0, 0.0]
    sent = {"udp": 0, "serial": 0, "udp_bytes": 0, "serial_bytes": 0}

    def feed(i: int) -> None:
        a, b = len(udp_frames) * i // ticks, len(udp_frames) * (i + 1) // ticks
        for f in udp_frames[a:b]:
            rig.fuzz_peer.send_raw(f)
            sent["udp_bytes"] += len(f)
        sent["udp"] += b - a
        if serial is not None:
            a, b = len(serial_frames) * i // ticks, len(serial_frames) * (i + 1) // ticks
            chunk = b"".join(serial_frames[a:b])
            serial.push(chunk)
            sent["serial"] += b - a
            sent["serial_bytes"] += len(chunk)
        if i % 25 == 0:
            h, v = rig.deviation_m()
            worst[0], worst[1] = max(worst[0], h), max(worst[1], v)

    t0 = time.perf_counter()
    rig.step(ticks, feed, timed=True)
    wall = time.perf_counter() - t0
    # The tail: bytes still in the pty (socat forwards them in its own process), datagrams still
    # queued. At least a second, then until nothing has arrived for 0.2 s of wall time (at most 5 s).
    deadline, quiet_since, last = time.monotonic() + 5.0, time.monotonic(), -1
    for i in range(5 * rate):
        if serial is not None:
            serial.flush()
        rig.step()
        got = sum(link.stats.rx_bytes for link in rig.mav.links)
        now = time.monotonic()
        if got != last or (serial is not None and serial.pending):
            last, quiet_since = got, now
        if i >= rate and (now - quiet_since > 0.2 or now > deadline):
            break
    h, v = rig.deviation_m()
    return {"sent": sent, "fuzz_wall_s": wall, "ticks": ticks, "before": before, "after": rig.inner_loop(),
            "max_horizontal_m": max(worst[0], h), "max_vertical_m": max(worst[1], v)}


def param_ranges(rig: HoverRig) -> dict[str, tuple[float, float]]:
    """Each parameter's declared (min, max), for the fuzzer's out-of-range PARAM_SETs."""
    p = rig.ap.params
    return {n: (p.declaration(n).min, p.declaration(n).max) for n in p.names()}


def load_flight(rig: HoverRig, seconds: float, interval_us: int = 1000, items: int = 100) -> dict[str, Any]:
    """Every ground station asks for every stream at ``interval_us`` (SET_MESSAGE_INTERVAL) and for
    all data streams at 50 Hz (REQUEST_DATA_STREAM); meanwhile gcs 0 downloads every parameter
    (re-reading gaps as QGC does), gcs 1 uploads an ``items``-long mission and gcs 2 downloads the
    stored fence. Returns what each got, and the loop counters before and after."""
    assert len(rig.gcs) >= 3
    rate = 1_000_000 // rig.server.app.period_us
    streamable = sorted(rig.mav.encoders)
    for g in rig.gcs:
        for mid in streamable:
            g.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mid, interval_us,
                                                  0, 0, 0, 0, 0))
        g.send(M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_ALL, 50, 1))
    mission = waypoints(items, radius_m=30.0)
    params: dict[int, tuple[str, float]] = {}
    count: int | None = None
    fence: dict[int, Any] = {}
    fence_count: int | None = None
    acks: dict[str, Any] = {}
    rx = {i: 0 for i in range(len(rig.gcs))}
    t_param = t_mission = t_fence = None
    before = rig.inner_loop()
    rig.gcs[0].send(M.MAVLink_param_request_list_message(1, 1))
    rig.gcs[1].send(M.MAVLink_mission_count_message(1, 1, len(mission), 0))
    rig.gcs[2].send(M.MAVLink_mission_request_list_message(1, 1, 1))
    worst = [0.0, 0.0]
    quiet = 0
    t0 = time.perf_counter()
    for tick in range(int(seconds * rate)):
        t1 = time.perf_counter_ns()
        rig.server.step()
        rig.tick_ns.append(time.perf_counter_ns() - t1)
        if tick % rate == 0:
            for g in rig.gcs:
                g.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))
        if tick % 2:
            continue
        got = [g.poll() for g in rig.gcs]
        for i, msgs in enumerate(got):
            rx[i] += len(msgs)
        n_before = len(params)
        for m in got[0]:
            if m.get_type() == "PARAM_VALUE" and m.get_srcComponent() == 1:
                count = m.param_count
                params[m.param_index] = (m.param_id, m.param_value)
        if count is not None and len(params) == count and t_param is None:
            t_param = tick / rate
        elif count is not None and len(params) < count:
            quiet = quiet + 1 if len(params) == n_before else 0
            if quiet > 25:  # the stream paused: ask for the gaps (QGC's way)
                quiet = 0
                for idx in sorted(set(range(count)) - set(params))[:20]:
                    rig.gcs[0].send(M.MAVLink_param_request_read_message(1, 1, b"", idx))
        for m in got[1]:
            if m.get_type() == "MISSION_REQUEST_INT" and m.mission_type == 0:
                rig.gcs[1].send(mission[m.seq])
            elif m.get_type() == "MISSION_ACK" and m.mission_type == 0 and "mission" not in acks:
                acks["mission"] = m
                t_mission = tick / rate
        for m in got[2]:
            if m.get_type() == "MISSION_COUNT" and m.mission_type == 1 and fence_count is None:
                fence_count = m.count
                for s in range(m.count):
                    rig.gcs[2].send(M.MAVLink_mission_request_int_message(1, 1, s, 1))
            elif m.get_type() == "MISSION_ITEM_INT" and m.mission_type == 1:
                fence[m.seq] = m
                if fence_count is not None and len(fence) == fence_count and t_fence is None:
                    rig.gcs[2].send(M.MAVLink_mission_ack_message(1, 1, 0, 1))
                    t_fence = tick / rate
        if tick % 25 == 0:
            h, v = rig.deviation_m()
            worst[0], worst[1] = max(worst[0], h), max(worst[1], v)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "ticks": int(seconds * rate), "before": before, "after": rig.inner_loop(),
            "params": params, "param_count": count, "param_s": t_param, "mission_ack": acks.get("mission"),
            "mission_s": t_mission, "mission_sent": mission, "fence": fence, "fence_count": fence_count,
            "fence_s": t_fence, "messages_received": rx, "max_horizontal_m": worst[0], "max_vertical_m": worst[1]}
