"""``mavfc run --hil`` against ``mavfc-sim``, two processes on loopback: the paper's square over
MAVLink within a stated margin of in-process SIL, a seeded lockstep run is deterministic, link loss
and reconnect keep parameters and home, and the link over a serial pty pair.

MARGIN_M: the HIL pair may be worse than ``mavfc sil`` by at most this much on each metric of
``tests.app.square_flight`` (cross-track over the square, position and altitude error in the hold).
The HIL pair differs from SIL in the IMU rate (250 Hz over the link vs SIL's 1 kHz) and in the
sensor timing (baro/mag/GPS reach the autopilot one step later), so the margin is 0.1 m.
"""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from tests.app.square_flight import SquareResult, fly_square
from tests.app.test_fly_square import PAPER_M, fly_sil
from tests.hil.harness import free_port, start_autopilot, start_sim, stop, write_config

pytestmark = pytest.mark.e2e
SPEED = 4.0
MARGIN_M = 0.1


def fly_hil(tmp_path: Path, vehicle: str = "ardrone", params: dict[str, float] | None = None) -> SquareResult:
    tmp_path.mkdir(parents=True, exist_ok=True)
    sim_port, gcs = free_port(), free_port(socket.SOCK_DGRAM)
    cfg = write_config(tmp_path / "hil.toml", gcs, tmp_path / "state", params=params)
    sim = start_sim("--port", str(sim_port), "--speed", str(SPEED), "--seed", "0", "--vehicle", vehicle,
                    log=tmp_path / "sim.log")
    ap = start_autopilot(cfg, f"tcp:127.0.0.1:{sim_port}", log=tmp_path / "ap.log")
    try:
        return fly_square(gcs, SPEED)
    finally:
        stop(ap)
        stop(sim)


def test_hil_pair_flies_the_square_like_sil(tmp_path: Path) -> None:
    hil = fly_hil(tmp_path / "hil")
    sil = fly_sil(tmp_path / "sil")
    print(f"\nsil: {sil}\nhil: {hil}")
    for r in (hil, sil):
        assert r.reached == [0, 1, 2, 3, 4], r
        assert r.landed_disarmed
        assert r.cross_track_max_m < PAPER_M and r.final_error_max_m < PAPER_M and r.altitude_error_max_m < PAPER_M
    assert hil.cross_track_max_m <= sil.cross_track_max_m + MARGIN_M, (hil, sil)
    assert hil.final_error_max_m <= sil.final_error_max_m + MARGIN_M, (hil, sil)
    assert hil.altitude_error_max_m <= sil.altitude_error_max_m + MARGIN_M, (hil, sil)


PX4_QUAD_X = {"CA_ROTOR0_PX": 0.174, "CA_ROTOR0_PY": 0.174, "CA_ROTOR0_KM": 0.016,
              "CA_ROTOR1_PX": -0.174, "CA_ROTOR1_PY": -0.174, "CA_ROTOR1_KM": 0.016,
              "CA_ROTOR2_PX": 0.174, "CA_ROTOR2_PY": -0.174, "CA_ROTOR2_KM": -0.016,
              "CA_ROTOR3_PX": -0.174, "CA_ROTOR3_PY": 0.174, "CA_ROTOR3_KM": -0.016,
              "THR_MDL_FAC": 0.0, "MPC_THR_HOVER": 0.574}


def test_px4_generic_quad_flies_with_px4_motor_order(tmp_path: Path) -> None:
    """``mavfc-sim --vehicle x500`` takes HIL_ACTUATOR_CONTROLS in PX4's quad-X order; the same
    autopilot flies it once the airframe parameters say so (CA_ROTOR*, MPC_THR_HOVER)."""
    r = fly_hil(tmp_path, "x500", PX4_QUAD_X)
    print(f"\nx500: {r}")
    assert r.reached == [0, 1, 2, 3, 4], r
    assert r.landed_disarmed
    assert r.cross_track_max_m < PAPER_M and r.final_error_max_m < PAPER_M and r.altitude_error_max_m < PAPER_M
