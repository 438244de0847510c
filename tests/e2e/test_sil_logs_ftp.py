"""`mavfc sil --log-dir` as a user runs it (a subprocess): a pymavlink GCS flies takeoff, hover and
land; the flight's log then lies in the log directory and is listed over LOG_REQUEST_LIST and over
MAVLink FTP (ListDirectory of /fs/microsd/log), which AUTOPILOT_VERSION announces."""

from __future__ import annotations

import math
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import ftp as F
from tests.e2e.conftest import wait_for, wait_ready_to_arm

ROOT = Path(__file__).resolve().parents[2]


def _port_free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("0.0.0.0", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def _free_instance() -> int:
    """An instance whose two PX4 SITL ports (18570+N, 14580+N) are free (other runs use low N)."""
    rng = random.Random()
    for _ in range(50):
        n = rng.randrange(20, 250)  # sysid N+1 must stay <= 254
        if _port_free(18570 + n) and _port_free(14580 + n):
            return n
    raise AssertionError("no free SITL instance ports")


def _recv(conn: Any, type_: str, timeout: float = 10.0, cond: Any = lambda m: True) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type=type_, blocking=True, timeout=0.2)
        if m is not None and m.get_srcComponent() == 1 and cond(m):
            return m
        conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    raise AssertionError(f"no {type_}")


def _ftp_list(conn: Any, sysid: int, path: str, seq: int) -> list[str]:
    p = F.HEADER.pack(seq, 0, F.OP_LIST_DIRECTORY, len(path), 0, 0, 0) + path.encode()
    conn.mav.file_transfer_protocol_send(0, sysid, 1, list(p + bytes(251 - len(p))))
    # the reply carries seq + 1, as PX4's
    m = _recv(conn, "FILE_TRANSFER_PROTOCOL", cond=lambda m: F.HEADER.unpack_from(bytes(m.payload))[0] == seq + 1)
    b = bytes(m.payload)
    h = F.HEADER.unpack_from(b)
    assert h[2] == F.OP_ACK, h
    return [e for e in b[12:12 + h[3]].decode().split("\0") if e]


@pytest.mark.e2e
def test_mavfc_sil_logs_a_flight_listed_by_log_download_and_ftp(tmp_path: Path) -> None:
    n = _free_instance()
    sysid = n + 1
    log_dir, state_dir = tmp_path / "logs", tmp_path / "state"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.Popen([sys.executable, "-m", "mavfc.cli", "sil", "--instance", str(n), "--speed", "4",
                             "--log-dir", str(log_dir), "--state-dir", str(state_dir)], cwd=tmp_path, env=env,
                            stdout=(tmp_path / "sil.out").open("w"), stderr=subprocess.STDOUT)
    conn = None
    try:
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{18570 + n}", source_system=255, source_component=190)
        conn.mav = M.MAVLink(conn, srcSystem=255, srcComponent=190)
        conn.mav.robust_parsing = True
        conn.first_byte = False
        _recv(conn, "HEARTBEAT", timeout=30)
        wait_ready_to_arm(conn, timeout=20)
        conn.mav.command_long_send(sysid, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        assert _recv(conn, "AUTOPILOT_VERSION").capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP
        conn.mav.command_long_send(sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        _recv(conn, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM and m.result == 0)
        conn.mav.command_long_send(sysid, 1, M.MAV_CMD_NAV_TAKEOFF, 0, *[math.nan] * 7)
        _recv(conn, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_NAV_TAKEOFF and m.result == 0)
        _recv(conn, "GLOBAL_POSITION_INT", timeout=30, cond=lambda m: m.relative_alt > 2000)  # > 2 m
        time.sleep(0.5)  # hover (2 s simulated)
        conn.mav.command_long_send(sysid, 1, M.MAV_CMD_NAV_LAND, 0, *[math.nan] * 7)
        _recv(conn, "COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_NAV_LAND and m.result == 0)
        _recv(conn, "HEARTBEAT", timeout=40, cond=lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        # SDLOG_MODE 0: the log runs from arming to disarming, and is finished by now
        path = wait_for(lambda: next(iter(log_dir.rglob("*.ulg")), None), 10, "a log in --log-dir")
        wait_for(lambda: path.stat().st_size > 10_000, 10, "the log written")
        conn.mav.log_request_list_send(sysid, 1, 0, 0xFFFF)
        entry = _recv(conn, "LOG_ENTRY", cond=lambda m: m.num_logs >= 1)
        assert entry.num_logs == 1 and entry.size == path.stat().st_size
        assert f"D{path.parent.name}" in _ftp_list(conn, sysid, "/fs/microsd/log", 1)
        day = _ftp_list(conn, sysid, f"/fs/microsd/log/{path.parent.name}", 3)
        assert f"F{path.name}\t{path.stat().st_size}" in day
    finally:
        if conn is not None:
            conn.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        print((tmp_path / "sil.out").read_text())
    out = (tmp_path / "sil.out").read_text()
    assert proc.returncode == 0, out
    assert f"logs in {log_dir}" in out
