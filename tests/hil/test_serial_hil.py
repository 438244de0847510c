"""The HIL link on a serial cable, over a socat pty pair (as a board on /dev/ttyACM0 would be):
``mavfc-sim --serial A:921600`` speaks first, ``mavfc run --hil serial:B:921600`` answers, and the
pair takes off in lockstep."""

from __future__ import annotations

import math
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest

from mavfc.mavlink_dialect import mavlink as M
from tests.app.square_flight import Gcs
from tests.hil.harness import free_port, start_autopilot, start_sim, stop, write_config

pytestmark = pytest.mark.e2e


def test_serial_hil_link_over_a_pty_pair(tmp_path: Path) -> None:
    socat = shutil.which("socat")
    if socat is None:
        pytest.skip("socat not installed (apt-get install -y socat)")
    a, b = tmp_path / "ttySim", tmp_path / "ttyBoard"
    pty = subprocess.Popen([socat, f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 5
    while not (a.exists() and b.exists()):
        assert time.monotonic() < deadline, "socat did not create the pty pair"
        time.sleep(0.05)
    gcs_port = free_port(socket.SOCK_DGRAM)
    cfg = write_config(tmp_path / "hil.toml", gcs_port, tmp_path / "state")
    ap = start_autopilot(cfg, f"serial:{b}:921600", log=tmp_path / "ap.log")
    sim = start_sim("--serial", f"{a}:921600", "--speed", "4", log=tmp_path / "sim.log")
    g = Gcs(gcs_port)
    try:
        g.wait(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health
               & M.MAV_SYS_STATUS_PREARM_CHECK, 30, "pre-arm checks healthy over serial")
        g.command(400, 1)
        g.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        g.wait(lambda m: m.get_type() == "SIM_STATE" and g.truth[-1][3] < -2.3, 30, "takeoff over serial")
    finally:
        g.close()
        stop(ap)
        stop(sim)
        stop(pty)
    assert "serial" in (tmp_path / "sim.log").read_text()
