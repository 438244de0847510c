"""One SIL flight with the logger and the MAVLink module in the same autopilot: the flight's log
listed and downloaded over MAVLink (pymavlink) equals the file on disk and parses."""

from __future__ import annotations

import io
import socket
from pathlib import Path

from pyulog import ULog

from mavfc.clock import LockstepClock
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.logger import LoggerConfig, LoggerModule
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from sim.experiments import Pilot
from sim.sil import Sil, SilConfig

from .sil_flight import fly


def _poll(sock: socket.socket, parser: M.MAVLink) -> list:
    out = []
    while True:
        try:
            data = sock.recv(65535)
        except BlockingIOError:
            return out
        out += [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


def test_flight_log_downloads_over_mavlink(tmp_path: Path) -> None:
    wall = LockstepClock()
    cfg = LoggerConfig(log_dir=tmp_path / "logs")
    mav = make_mavlink_module(MavlinkConfig(links=(UdpLinkSpec(0, None, "127.0.0.1"),), wall_clock=wall,
                                            unix_clock=None, log_store=cfg.store()))
    sil = Sil(SilConfig(feedback="sensors"), extra_modules=[LoggerModule.configure(cfg), mav])
    cfg.groundtruth = sil.sim.truth
    fly(sil, Pilot(sil), hover_s=2.0)
    sil.ap.module("logger").close()  # type: ignore[attr-defined]
    path = next((tmp_path / "logs").rglob("*.ulg"))
    port = sil.ap.module("mavlink").links[0].local_port  # type: ignore[attr-defined]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    gcs, parser = M.MAVLink(None, 255, 190), M.MAVLink(None, 0, 0)

    def send(msg: object) -> None:
        sock.sendto(msg.pack(gcs), ("127.0.0.1", port))  # type: ignore[attr-defined]

    def step(n: int) -> list:
        got = []
        for _ in range(n):
            wall.advance_us(sil.period_us)
            sil.step()
            got += _poll(sock, parser)
        return got

    try:
        send(M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
        entries = [m for m in step(10) if m.get_type() == "LOG_ENTRY"]
        assert [(e.id, e.num_logs, e.size) for e in entries] == [(0, 1, path.stat().st_size)]
        size = entries[0].size
        bins: dict[int, bytes] = {}
        for _ in range(20):
            missing = [o for o in range(0, size, 90) if o not in bins]
            if not missing:
                break
            send(M.MAVLink_log_request_data_message(1, 1, 0, missing[0], size - missing[0]))
            for m in step(200):
                if m.get_type() == "LOG_DATA":
                    bins[m.ofs] = bytes(m.data[:m.count])
        data = b"".join(bins[o] for o in range(0, size, 90))
    finally:
        sock.close()
        sil.ap.module("mavlink").close()  # type: ignore[attr-defined]
    assert data == path.read_bytes()
    u = ULog(io.BytesIO(data))
    assert "vehicle_attitude" in {d.name for d in u.data_list}
