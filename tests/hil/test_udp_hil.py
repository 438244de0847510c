"""The HIL link over UDP, PX4's ``-u`` roles: the autopilot binds and waits, the simulator speaks
first (``mavfc-sim --udp HOST:PORT``), and the pair takes off in lockstep."""

from __future__ import annotations

import math
import socket
from pathlib import Path

import pytest

from mavfc.mavlink_dialect import mavlink as M
from tests.app.square_flight import Gcs
from tests.hil.harness import free_port, start_autopilot, start_sim, stop, write_config

pytestmark = pytest.mark.e2e


def test_udp_hil_link(tmp_path: Path) -> None:
    hil_port, gcs_port = free_port(socket.SOCK_DGRAM), free_port(socket.SOCK_DGRAM)
    cfg = write_config(tmp_path / "hil.toml", gcs_port, tmp_path / "state")
    ap = start_autopilot(cfg, f"udp:127.0.0.1:{hil_port}", log=tmp_path / "ap.log")
    sim = start_sim("--udp", f"127.0.0.1:{hil_port}", "--speed", "4", log=tmp_path / "sim.log")
    g = Gcs(gcs_port)
    try:
        g.wait(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health
               & M.MAV_SYS_STATUS_PREARM_CHECK, 30, "pre-arm checks healthy over UDP")
        g.command(400, 1)
        g.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        g.wait(lambda m: m.get_type() == "SIM_STATE" and g.truth[-1][3] < -2.3, 30, "takeoff over UDP")
    finally:
        g.close()
        stop(ap)
        stop(sim)
