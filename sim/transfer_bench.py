"""Transfer timings on UDP against a running ``mavfc sil``: the full parameter download and a
100-item mission upload, each measured with pymavlink and with MAVSDK, next to issue 9's targets
(< 0.3 s and < 1 s).

What is measured, and why this way:

* **The vehicle is a separate process** (a ``SilServer`` in real time, ``--speed 1``, as a user
  runs ``mavfc sil``) so the clients' Python never competes with the vehicle for the GIL. It has
  two UDP links on ephemeral ports, one per client (pymavlink on the GCS stream profile, MAVSDK on
  the onboard one, as PX4 SITL's two ports), and it learns each client's address from its packets.
* **pymavlink** is the generated dialect's own parser and packer over a plain socket (the layer
  under ``mavutil``, and what QGroundControl's protocol does): PARAM_REQUEST_LIST, then every
  index until all ``param_count`` are in (missing ones re-read with PARAM_REQUEST_READ, counted as
  ``retries``); MISSION_COUNT, each MISSION_REQUEST_INT answered with its MISSION_ITEM_INT, until
  MISSION_ACK ACCEPTED. The clock runs from the first request sent to the last message received.
* **MAVSDK** (native 4.1): ``Param.get_all_params()`` and ``MissionRaw.upload_mission()`` with the
  same 100 items (MissionRaw so the count on the wire is exactly 100), timed around the call.
* Each transfer is repeated ``repeats`` times; the median is judged against the target and the
  spread (min, max) is reported beside it.
"""

from __future__ import annotations

import math
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mavfc.mavlink_dialect import mavlink as M

PARAM_TARGET_S = 0.3
MISSION_TARGET_S = 1.0
MISSION_ITEMS = 100
HOME = (47.397742, 8.545594, 488.0)
GCS_SYSID, GCS_COMPID = 255, 190


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


# --------------------------------------------------------------------------- the vehicle process


def serve(pymavlink_port: int, mavsdk_port: int, state_dir: str, speed: float = 1.0) -> None:
    """The vehicle: ``mavfc sil`` with one UDP link per client, until stdin closes or SIGTERM."""
    import signal
    import threading

    from mavfc.modules.mavlink.config import UdpLinkSpec

    from .sil_server import SilServer

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    server = SilServer(speed=speed, state_dir=Path(state_dir), links=(
        UdpLinkSpec(0, ("127.0.0.1", pymavlink_port), "127.0.0.1", profile="normal", name="gcs"),
        UdpLinkSpec(0, ("127.0.0.1", mavsdk_port), "127.0.0.1", profile="onboard", name="api")))
    try:
        server.run(None, stop.is_set)
    finally:
        server.close()


class VehicleProcess:
    """``serve()`` in a child process, stopped by closing its stdin (or terminated)."""

    def __init__(self, speed: float = 1.0) -> None:
        self.pymavlink_port = _free_udp_port()
        self.mavsdk_port = _free_udp_port()
        self._dir = tempfile.TemporaryDirectory(prefix="mavfc-transfer-bench-")
        code = (f"from sim.transfer_bench import serve; serve({self.pymavlink_port}, {self.mavsdk_port}, "
                f"{self._dir.name!r}, {speed!r})")
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parent.parent)  # this checkout first, as the caller has it
        env["PYTHONPATH"] = os.pathsep.join([p for p in (root, env.get("PYTHONPATH")) if p])
        self.proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, env=env)

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                self.proc.wait(5)
        self._dir.cleanup()

    def __enter__(self) -> VehicleProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------- pymavlink client


class PymavlinkGcs:
    """A ground station on one UDP port: pymavlink's generated parser and packer, nothing else."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.mav = M.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.mav.robust_parsing = True
        self.peer: tuple[str, int] | None = None
        self._pending: list[Any] = []

    def close(self) -> None:
        self.sock.close()

    def send(self, msg: Any) -> None:
        assert self.peer is not None
        self.sock.sendto(msg.pack(self.mav), self.peer)

    def recv(self, timeout: float) -> Any | None:
        """The next message from the autopilot (sysid 1, compid 1), or None after ``timeout``."""
        deadline = time.perf_counter() + timeout
        while True:
            while self._pending:
                m = self._pending.pop(0)
                if m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
                    return m
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            self.sock.settimeout(left)
            try:
                data, addr = self.sock.recvfrom(65535)
            except TimeoutError:
                return None
            self.peer = addr
            self._pending.extend(m for m in (self.mav.parse_buffer(data) or []) if m.get_type() != "BAD_DATA")

    def wait_heartbeat(self, timeout: float = 20.0) -> None:
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            m = self.recv(0.5)
            if m is not None and m.get_type() == "HEARTBEAT":
                return
        raise TimeoutError("no HEARTBEAT from the vehicle")

    def drain(self, seconds: float = 0.05) -> None:
        while self.recv(seconds) is not None:
            pass

    def param_download(self, timeout: float = 10.0) -> dict[str, Any]:
        """PARAM_REQUEST_LIST and every index in; re-reads gaps once the stream pauses (QGC's way)."""
        self.drain()
        got: set[int] = set()
        count = None
        retries = 0
        t0 = time.perf_counter()
        self.send(M.MAVLink_param_request_list_message(1, 1))
        t_last = t0
        while time.perf_counter() - t0 < timeout:
            m = self.recv(0.1)
            if m is None:
                if count is None:
                    continue
                for idx in sorted(set(range(count)) - got)[:10]:  # the stream paused: ask for gaps
                    retries += 1
                    self.send(M.MAVLink_param_request_read_message(1, 1, b"", idx))
                continue
            if m.get_type() != "PARAM_VALUE":
                continue
            count = m.param_count
            if 0 <= m.param_index < count:
                got.add(m.param_index)
                t_last = time.perf_counter()
            if len(got) == count:
                return {"seconds": t_last - t0, "params": count, "retries": retries}
        raise TimeoutError(f"parameter download incomplete: {len(got)} of {count}")

    def mission_upload(self, items: list[Any], timeout: float = 20.0) -> dict[str, Any]:
        self.drain()
        t0 = time.perf_counter()
        self.send(M.MAVLink_mission_count_message(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION))
        answered = 0
        while time.perf_counter() - t0 < timeout:
            m = self.recv(1.0)
            if m is None:
                continue
            t = m.get_type()
            if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and m.mission_type == M.MAV_MISSION_TYPE_MISSION:
                self.send(items[m.seq])
                answered += 1
            elif t == "MISSION_ACK" and m.mission_type == M.MAV_MISSION_TYPE_MISSION:
                t_end = time.perf_counter()
                if m.type != M.MAV_MISSION_ACCEPTED:
                    raise RuntimeError(f"mission upload refused: MISSION_ACK type {m.type}")
                return {"seconds": t_end - t0, "items": len(items), "requests_answered": answered}
        raise TimeoutError("mission upload: no MISSION_ACK")


def mission_points(n: int = MISSION_ITEMS) -> list[tuple[float, float, float]]:
    """``n`` waypoints (lat, lon, relative alt) on a 20 m circle around home, 10 m up."""
    m_lat = 111_195.0
    m_lon = m_lat * math.cos(math.radians(HOME[0]))
    return [(HOME[0] + 20.0 * math.cos(2 * math.pi * i / n) / m_lat,
             HOME[1] + 20.0 * math.sin(2 * math.pi * i / n) / m_lon, 10.0) for i in range(n)]


def _pymavlink_items(points: list[tuple[float, float, float]]) -> list[Any]:
    return [M.MAVLink_mission_item_int_message(
        1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.5, 0.0, math.nan,
        int(round(lat * 1e7)), int(round(lon * 1e7)), alt, M.MAV_MISSION_TYPE_MISSION)
        for seq, (lat, lon, alt) in enumerate(points)]


# --------------------------------------------------------------------------- MAVSDK client


def _mavsdk_measure(port: int, points: list[tuple[float, float, float]], repeats: int
                    ) -> dict[str, Any]:
    try:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
        from mavsdk.plugins.param import Param
    except ImportError as exc:
        return {"skipped": f"mavsdk not installed ({exc}); pip install \"mavfc-sim[bench]\""}
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    m.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = m.first_autopilot(20.0)
    if system is None:
        return {"error": "MAVSDK found no autopilot"}
    param, mission = Param(system), MissionRaw(system)
    items = [MissionItem(seq=i, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=M.MAV_CMD_NAV_WAYPOINT,
                         current=int(i == 0), autocontinue=1, param1=0.0, param2=0.5, param3=0.0,
                         param4=math.nan, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=alt,
                         mission_type=M.MAV_MISSION_TYPE_MISSION)
             for i, (lat, lon, alt) in enumerate(points)]
    counts: list[int] = []

    def download() -> None:
        p = param.get_all_params()
        counts.append(len(p.int_params) + len(p.float_params) + len(p.custom_params))

    params = _repeat(download, repeats)
    upload = _repeat(lambda: mission.upload_mission(items), repeats)
    del m
    return {"param_download": {**params, "params": counts[-1] if counts else 0},
            "mission_upload": {**upload, "items": len(items)}}


def _repeat(fn: Callable[[], Any], repeats: int) -> dict[str, Any]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return _stats(times)


def _stats(times: list[float]) -> dict[str, Any]:
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times), "runs": len(times)}


def _judge(entry: dict[str, Any], target: float) -> dict[str, Any]:
    if "median_s" in entry:
        entry["target_s"] = target
        entry["pass"] = entry["median_s"] < target
    return entry


def transfer_bench(repeats: int = 5, speed: float = 1.0) -> dict[str, Any]:
    """Both transfers with both clients against one vehicle process; each number beside its target."""
    points = mission_points()
    with VehicleProcess(speed) as vehicle:
        gcs = PymavlinkGcs(vehicle.pymavlink_port)
        try:
            gcs.wait_heartbeat()
            pd = [gcs.param_download() for _ in range(repeats)]
            items = _pymavlink_items(points)
            mu = [gcs.mission_upload(items) for _ in range(repeats)]
        finally:
            gcs.close()
        mavsdk = _mavsdk_measure(vehicle.mavsdk_port, points, repeats)
    out: dict[str, Any] = {
        "param_download": {"pymavlink": _judge({**_stats([r["seconds"] for r in pd]), "params": pd[-1]["params"],
                                                "retries": sum(r["retries"] for r in pd)}, PARAM_TARGET_S)},
        "mission_upload_100": {"pymavlink": _judge({**_stats([r["seconds"] for r in mu]),
                                                    "items": mu[-1]["items"]}, MISSION_TARGET_S)},
        "vehicle_speed": speed,
    }
    if "param_download" in mavsdk:
        out["param_download"]["mavsdk"] = _judge(mavsdk["param_download"], PARAM_TARGET_S)
        out["mission_upload_100"]["mavsdk"] = _judge(mavsdk["mission_upload"], MISSION_TARGET_S)
    else:
        out["param_download"]["mavsdk"] = out["mission_upload_100"]["mavsdk"] = mavsdk
    return out


if __name__ == "__main__":  # python -m sim.transfer_bench
    import json

    print(json.dumps(transfer_bench(), indent=1))
