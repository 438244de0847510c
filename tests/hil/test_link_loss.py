"""The simulator link drops in flight and comes back: the autopilot waits (lockstep: no sensor, no
tick, the simulator's world paused too), reconnects by itself as PX4 does (TCP client, retrying),
sends HEARTBEAT and SET_MESSAGE_INTERVAL again, and flies on. Nothing that should survive is
reset: a parameter set before the drop, the home position, the armed state, the altitude."""

from __future__ import annotations

import math
import socket
import time
from pathlib import Path

import pytest

from mavfc.mavlink_dialect import mavlink as M
from tests.app.square_flight import Gcs
from tests.hil.harness import CutProxy, free_port, start_autopilot, start_sim, stop, write_config

pytestmark = pytest.mark.e2e
SPEED = 4.0


def _param(g: Gcs, name: bytes) -> float:
    for _ in range(5):
        g.conn.mav.param_request_read_send(1, 1, name, -1)
        try:
            m = g.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name.decode(), 1.0, "PARAM_VALUE")
            return float(m.param_value)
        except AssertionError:
            continue
    raise AssertionError(f"no PARAM_VALUE for {name!r}")


def test_link_loss_and_reconnect_keep_the_flight(tmp_path: Path) -> None:
    sim_port, gcs_port = free_port(), free_port(socket.SOCK_DGRAM)
    sim = start_sim("--port", str(sim_port), "--speed", str(SPEED), log=tmp_path / "sim.log")
    proxy = CutProxy(sim_port)
    cfg = write_config(tmp_path / "hil.toml", gcs_port, tmp_path / "state")
    ap = start_autopilot(cfg, f"tcp:127.0.0.1:{proxy.port}", log=tmp_path / "ap.log")
    g = Gcs(gcs_port)
    try:
        g.wait(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health
               & M.MAV_SYS_STATUS_PREARM_CHECK, 30, "pre-arm checks healthy")
        g.conn.mav.param_set_send(1, 1, b"MPC_XY_CRUISE", 2.5, M.MAV_PARAM_TYPE_REAL32)
        assert _param(g, b"MPC_XY_CRUISE") == pytest.approx(2.5)
        g.command(400, 1)
        g.command(22, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)
        g.wait(lambda m: m.get_type() == "SIM_STATE" and g.truth[-1][3] < -2.3, 30, "takeoff")
        home = g.wait(lambda m: m.get_type() == "HOME_POSITION", 10, "home")

        proxy.cut()
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline:  # the link is down: the vehicle is paused with the world
            g.pump()
        n_before = len(g.truth)
        proxy.restore()
        g.wait(lambda m: m.get_type() == "SIM_STATE" and len(g.truth) > n_before + 20, 20, "flying again")
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            g.pump()
        assert proxy.connections >= 2, "the autopilot reconnected"
        _, n, e, d = g.truth[-1]
        assert abs(-d - 2.5) < 0.3 and math.hypot(n, e) < 0.3, g.truth[-1]  # still holding where it was
        hb = g.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, 5, "heartbeat")
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert _param(g, b"MPC_XY_CRUISE") == pytest.approx(2.5)
        home2 = g.wait(lambda m: m.get_type() == "HOME_POSITION", 10, "home")
        assert (home2.latitude, home2.longitude, home2.altitude) == (home.latitude, home.longitude, home.altitude)
        g.command(21, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)  # land where it is (0, 0 is a place)
        g.wait(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
               and not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED, 40, "landed and disarmed")
    finally:
        g.close()
        stop(ap)
        proxy.close()
        stop(sim)
    assert "dropped" in (tmp_path / "ap.log").read_text()
    assert (tmp_path / "sim.log").read_text().count("autopilot connected") >= 2
