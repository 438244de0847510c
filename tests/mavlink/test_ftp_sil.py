"""End to end in one process: a SIL flight with the logger (replay profile) and the MAVLink module
serving FTP; the flight's log is listed and fetched with BurstReadFile, equals the file on disk, and
the fetched copy replays to the flight's own actuator outputs."""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Any

import numpy as np
from pyulog import ULog

from mavfc.clock import LockstepClock
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.logger import LoggerConfig, LoggerModule
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from mavfc.modules.mavlink import ftp as F
from mavfc.replay import replay
from sim.experiments import Pilot
from sim.sil import Sil, SilConfig
from tests.log.sil_flight import fly


def test_fly_fetch_over_ftp_and_replay(tmp_path: Path) -> None:
    wall = LockstepClock()
    cfg = LoggerConfig(log_dir=tmp_path / "logs", lossless=True)  # lockstep: no drops, or no identical replay
    state = tmp_path / "state"
    state.mkdir()
    mav = make_mavlink_module(MavlinkConfig(links=(UdpLinkSpec(0, None, "127.0.0.1"),), wall_clock=wall,
                                            unix_clock=None, ftp=F.FtpConfig.for_vehicle(cfg.log_dir, state)))
    sil = Sil(SilConfig(feedback="estimator", params={"SDLOG_PROFILE": 11, "SDLOG_MODE": 1}),
              extra_modules=[LoggerModule.configure(cfg), mav])
    fly(sil, Pilot(sil), hover_s=2.0)
    sil.ap.module("logger").close()  # type: ignore[attr-defined]
    path = next(cfg.log_dir.rglob("*.ulg"))
    port = sil.ap.module("mavlink").links[0].local_port  # type: ignore[attr-defined]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    gcs, parser = M.MAVLink(None, 255, 190), M.MAVLink(None, 0, 0)
    seq = [0]

    def request(op: int, data: bytes = b"", offset: int = 0, size: int | None = None) -> None:
        seq[0] += 1
        p = F.HEADER.pack(seq[0], 0, op, len(data) if size is None else size, 0, 0, offset) + data
        sock.sendto(M.MAVLink_file_transfer_protocol_message(0, 1, 1, p + bytes(251 - len(p))).pack(gcs),
                    ("127.0.0.1", port))

    def step(n: int) -> list[tuple[Any, ...]]:
        got = []
        for _ in range(n):
            wall.advance_us(sil.period_us)
            sil.step()
            while True:
                try:
                    raw = sock.recv(65535)
                except BlockingIOError:
                    break
                for m in parser.parse_buffer(raw) or []:
                    if m.get_type() == "FILE_TRANSFER_PROTOCOL":
                        b = bytes(m.payload)
                        h = F.HEADER.unpack_from(b)
                        got.append((*h, b[12:12 + h[3]]))
        return got

    try:
        day = path.parent.name
        request(F.OP_LIST_DIRECTORY, f"/fs/microsd/log/{day}".encode())
        (listing,) = step(5)
        assert listing[7] == f"F{path.name}\t{path.stat().st_size}\0".encode()
        request(F.OP_OPEN_FILE_RO, f"/fs/microsd/log/{day}/{path.name}".encode())
        (opened,) = step(5)
        assert opened[2] == F.OP_ACK
        size = path.stat().st_size
        request(F.OP_BURST_READ_FILE, offset=0, size=239)
        chunks: dict[int, bytes] = {}
        for _ in range(100):
            replies = step(10)
            chunks.update({r[6]: r[7] for r in replies if r[2] == F.OP_ACK})
            ends = [r[6] + len(r[7]) for r in replies if r[5]]  # burst_complete: EOF or one burst's end
            if ends and max(ends) >= size:
                break
            if ends:  # as clients do: the next burst from where this one ended
                request(F.OP_BURST_READ_FILE, offset=max(ends), size=239)
        request(F.OP_TERMINATE_SESSION)
        step(3)
    finally:
        sock.close()
        sil.ap.module("mavlink").close()  # type: ignore[attr-defined]
    data = b"".join(chunks[k] for k in sorted(chunks))
    assert data == path.read_bytes()
    fetched = tmp_path / "fetched.ulg"
    fetched.write_bytes(data)
    r = replay(fetched, tmp_path / "replayed.ulg")
    assert not ULog(str(path), ["actuator_outputs"]).dropouts  # lossless: the flight log is complete
    a = ULog(str(path), ["actuator_outputs"]).get_dataset("actuator_outputs").data
    b = ULog(str(r.out), ["actuator_outputs"]).get_dataset("actuator_outputs").data
    keep = a["timestamp"] >= b["timestamp"][0]
    assert a["output[0]"].max() > 1000  # flown, not idle
    for k in a:
        assert np.array_equal(a[k][keep], b[k]), k
