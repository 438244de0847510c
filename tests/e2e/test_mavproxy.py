"""MAVProxy against ``mavfc sil``, driven as a user types at its prompt: parameters (one refused and
left unchanged), arm, PX4's mode names for takeoff and landing, with the vehicle's truth and bus as
the judge. MAVProxy is ArduPilot's ground station but speaks to PX4 too; what it sends that a PX4
autopilot must take (PARAM_SET, arming, DO_SET_MODE with PX4's custom modes, REQUEST_DATA_STREAM) is
what this test covers, and what it sends in ArduPilot's form only (its ``takeoff``) is refused
with the reason.

MAVProxy's own dependencies pull VTK, OpenCV and matplotlib (for its map and 3D modules, several
hundred MB) that its console does not use, so CI installs it with ``--no-deps`` beside the three it
needs (``.ci/run``); without it the test is skipped.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.e2e.conftest import Vehicle, wait_for

MAVPROXY = shutil.which("mavproxy.py")
pytestmark = [pytest.mark.e2e,
              pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy not installed (see .ci/run)")]


def test_mavproxy_sets_parameters_arms_takes_off_and_lands(vehicle: Vehicle, tmp_path: Path) -> None:
    log = (tmp_path / "mavproxy.out").open("w")
    proc = subprocess.Popen([sys.executable, str(MAVPROXY), f"--master=udpin:127.0.0.1:{vehicle.client_port}",
                             "--nowait"], stdin=subprocess.PIPE, stdout=log, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path)
    bus, params = vehicle.server.sil.bus, vehicle.server.sil.ap.params

    def type_(line: str) -> None:
        assert proc.stdin is not None
        proc.stdin.write(line + "\n")
        proc.stdin.flush()

    def status():  # type: ignore[no-untyped-def]
        return bus.latest("vehicle_status")

    try:
        wait_for(lambda: (t := bus.latest("telemetry_status")) is not None and t.gcs_seen, 20,
                 "MAVProxy's heartbeat")
        out = tmp_path / "mavproxy.out"
        wait_for(lambda: "Received" in out.read_text() and "parameters" in out.read_text(), 30,
                 "MAVProxy's parameter download")  # it names only parameters it has fetched
        type_("param set MPC_XY_CRUISE 4.5")
        wait_for(lambda: params.get("MPC_XY_CRUISE") == 4.5, 10, "MPC_XY_CRUISE 4.5")
        type_("param set MPC_XY_CRUISE 99")  # above its range (20 m/s): refused, nothing changes
        time.sleep(1.0)
        assert params.get("MPC_XY_CRUISE") == 4.5
        wait_for(lambda: status().prearm_ok, 10, "ready to arm")
        type_("arm throttle")
        wait_for(lambda: status().armed, 10, "armed")
        # MAVProxy's own "takeoff N" sends ArduPilot's form (latitude and longitude 0, N metres above
        # home in the AMSL field): refused with the reason, and nothing moves
        type_("takeoff 3")
        wait_for(lambda: "NAV_TAKEOFF: DENIED" in out.read_text(), 10, "the takeoff refused")
        assert status().nav_state.name == "POSCTL" and -vehicle.sim_state.position_ned[2] < 0.3
        # and its "mode X" cannot reach a PX4 autopilot (pymavlink hands set_mode the mode tuple), so
        # a PX4 user of MAVProxy sends DO_SET_MODE with PX4's custom mode: AUTO (4) / TAKEOFF (2)
        type_("long DO_SET_MODE 1 4 2")
        wait_for(lambda: -vehicle.sim_state.position_ned[2] > 2.2, 20, "taken off to MIS_TAKEOFF_ALT")
        wait_for(lambda: status().nav_state.name == "AUTO_LOITER", 10, "Hold after the takeoff")
        type_("long NAV_LAND 0 0 0 nan nan nan nan")
        wait_for(lambda: not status().armed, 30, "landed and disarmed")
        assert -vehicle.sim_state.position_ned[2] < 0.3
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()
    text = out.read_text()
    assert "MPC_XY_CRUISE: 99 outside [0.1, 20]" in text  # the refusal's STATUSTEXT reached MAVProxy
