"""``mavfc sil`` link options: PX4 SITL instance ports and an extra serial link at 57600 baud."""

from __future__ import annotations

import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.config import SerialLinkSpec
from sim.sil_server import SilServer, parse_home, parse_serial, parse_speed
from tests.e2e.conftest import wait_ready_to_arm


def _run(server: SilServer, seconds: float) -> threading.Thread:
    stop = time.monotonic() + seconds
    t = threading.Thread(target=server.run, args=(None, lambda: time.monotonic() > stop), daemon=True)
    t.start()
    return t


def test_instance_offsets_sysid_and_ports(tmp_path: Path) -> None:
    server = SilServer(instance=3, speed=2.0, state_dir=tmp_path)
    try:
        ports = sorted(link.local_address[1] for link in server.mav.links)
        assert ports == [14583, 18573] and server.mav.sysid == 4
        conn = mavutil.mavlink_connection("udpin:127.0.0.1:14543")  # MAVSDK's port for instance 3
        t = _run(server, 3.0)
        hb = conn.wait_heartbeat(timeout=3)
        assert hb is not None and hb.get_srcSystem() == 4
        t.join(5)
        conn.close()
    finally:
        server.close()


def test_serial_telemetry_link_at_57600(tmp_path: Path) -> None:
    socat = shutil.which("socat")
    if socat is None:
        pytest.skip("socat not installed (apt-get install -y socat)")
    a, b = str(tmp_path / "ttyA"), str(tmp_path / "ttyB")
    proc = subprocess.Popen([socat, f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(50):
            if os.path.exists(a) and os.path.exists(b):
                break
            time.sleep(0.05)
        server = SilServer(instance=0, speed=1.0, state_dir=tmp_path / "s", links=(SerialLinkSpec(a, 57600),))
        radio = mavutil.mavlink_connection(b, baud=57600, source_system=255, source_component=190)
        radio.mav = M.MAVLink(radio, srcSystem=255, srcComponent=190)
        radio.first_byte = False
        t = _run(server, 4.0)
        try:
            hb = radio.wait_heartbeat(timeout=3)
            assert hb is not None and hb.autopilot == M.MAV_AUTOPILOT_PX4
            wait_ready_to_arm(radio)
            radio.write(os.urandom(64))  # line noise first: the parser resynchronises
            ack = None
            # A noise byte that looks like a frame start with a long length holds the next frames in
            # the parser until enough bytes arrive to reject it; a GCS keeps sending heartbeats and
            # retries its command, which is what flushes it.
            for _ in range(10):
                radio.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                radio.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                ack = radio.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.3)
                if ack is not None:
                    break
            assert ack is not None and ack.command == 400 and ack.result == 0
        finally:
            t.join(6)
            server.close()
            radio.close()
    finally:
        proc.terminate()
        proc.wait(5)


def test_cli_argument_parsing() -> None:
    assert parse_speed("max") == float("inf") and parse_speed("10") == 10.0
    with pytest.raises(ValueError):
        parse_speed("0")
    assert parse_home("47.1,8.2,400") == (47.1, 8.2, 400.0)
    with pytest.raises(ValueError):
        parse_home("95,0,0")
    s = parse_serial("/dev/ttyUSB0:57600")
    assert (s.device, s.baud) == ("/dev/ttyUSB0", 57600)
