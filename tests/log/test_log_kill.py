"""A log survives ``kill -9`` of the autopilot process mid-flight: the file still parses and holds
everything but the last buffer."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from pyulog import ULog

from .ulog_scan import check_plotjuggler_rules

_CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from tests.log.sil_flight import make_sil
    from mavfc.msgs import NavState
    sil, pilot, _ = make_sil(Path(sys.argv[1]))
    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -2.0), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    while True:  # hover until killed, at about real time so the writer thread runs as on a vehicle
        pilot.refresh()
        sil.run_for(0.1)
        time.sleep(0.02)
""")


def test_kill_9_mid_log_leaves_a_parsable_file(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root))
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(tmp_path)], cwd=root, env=env)
    try:
        deadline = time.monotonic() + 60
        path = None
        while time.monotonic() < deadline:
            logs = list(tmp_path.rglob("*.ulg"))
            if logs and logs[0].stat().st_size > 150_000:
                path = logs[0]
                break
            assert proc.poll() is None, "child died"
            time.sleep(0.1)
        assert path is not None, "no log grew"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    data = path.read_bytes()
    check_plotjuggler_rules(data)
    u = ULog(str(path))
    att = u.get_dataset("vehicle_attitude").data["timestamp"]
    assert len(att) > 200
    lp = u.get_dataset("vehicle_local_position").data
    assert lp["z"].min() < -1.0  # the flight is in it


def test_normal_exit_without_close_finishes_the_file(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[2]
    child = textwrap.dedent("""
        import sys
        from pathlib import Path
        from tests.log.sil_flight import make_sil
        sil, pilot, _ = make_sil(Path(sys.argv[1]), {"SDLOG_MODE": 1})
        sil.run_for(2.0)
        print(sil.clock.now_us())
    """)
    out = subprocess.run([sys.executable, "-c", child, str(tmp_path)], cwd=root, capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(root)), timeout=60, check=True)
    end_us = int(out.stdout.split()[-1])
    u = ULog(str(next(tmp_path.rglob("*.ulg"))))
    ts = u.get_dataset("vehicle_attitude").data["timestamp"]
    assert end_us - int(ts[-1]) <= 40_000  # nothing but the last (unsampled) tick is missing
