"""Each gcs_tools subcommand that talks to a vehicle, against one real ``mavfc sil`` (4x real time),
run in-process through the CLI entry point exactly as a user types it."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from gcs_tools import params as gp
from gcs_tools import plan_files as pf
from gcs_tools.__main__ import main
from tests.e2e.conftest import Vehicle, free_udp_port

pytestmark = pytest.mark.e2e
DATA = Path(__file__).parent / "data"


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out + out.err


def test_mission_plan_upload_download_equal(url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out = _run(capsys, "mission", "--url", url, "upload", str(DATA / "square.plan"))
    assert code == 0, out
    assert "mission: uploaded 8 items, accepted" in out and "fence: uploaded 5" in out and "rally: uploaded 2" in out
    code, out = _run(capsys, "mission", "--url", url, "download", str(tmp_path / "back.plan"))
    assert code == 0, out
    sent, back = pf.load(DATA / "square.plan"), pf.load(tmp_path / "back.plan")
    for t in (pf.MISSION, pf.FENCE, pf.RALLY):
        assert back.items(t) == [it.on_wire() for it in sent.items(t)], pf.TYPE_NAMES[t]
    assert back.home is not None and abs(back.home[0] - 47.397742) < 0.01  # the vehicle's HOME_POSITION

    # a refused upload names the item in the file and changes nothing on the vehicle
    bad = (DATA / "square.plan").read_text().replace('"command": 19,', '"command": 183,')  # DO_SET_SERVO
    (tmp_path / "bad.plan").write_text(bad)
    code, out = _run(capsys, "mission", "--url", url, "upload", str(tmp_path / "bad.plan"))
    assert code == 1
    assert "bad.plan: mission.items[5]: the vehicle refused the mission: command not supported" in out, out
    _run(capsys, "mission", "--url", url, "download", str(tmp_path / "after.plan"))
    assert pf.load(tmp_path / "after.plan").mission == back.mission

    # QGC WPL 110: upload -> download equal
    code, out = _run(capsys, "mission", "--url", url, "upload", str(DATA / "square.waypoints"))
    assert code == 0 and "mission: uploaded 5 items, accepted" in out, out
    code, out = _run(capsys, "mission", "--url", url, "download", str(tmp_path / "back.waypoints"))
    assert code == 0, out
    assert pf.load(tmp_path / "back.waypoints").mission == [it.on_wire() for it in
                                                            pf.load(DATA / "square.waypoints").mission]

    code, out = _run(capsys, "mission", "--url", url, "clear", "--type", "all")
    assert code == 0 and "mission: cleared" in out and "rally: cleared" in out, out
    _run(capsys, "mission", "--url", url, "download", str(tmp_path / "empty.plan"))
    empty = pf.load(tmp_path / "empty.plan")
    assert (empty.mission, empty.fence, empty.rally) == ([], [], [])


def test_params_dump_diff_load_set(url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    txt, qgc = tmp_path / "vehicle.txt", tmp_path / "vehicle.params"
    assert _run(capsys, "params", "--url", url, "dump", str(txt))[0] == 0
    assert _run(capsys, "params", "--url", url, "dump", str(qgc))[0] == 0
    from_txt, from_qgc = gp.read_file(txt), gp.read_file(qgc)
    assert len(from_txt) > 100 and from_txt.keys() == from_qgc.keys()
    assert all(abs(from_txt[n][0] - from_qgc[n][0]) <= 1e-6 * max(1, abs(from_qgc[n][0])) for n in from_txt)
    assert from_qgc["SYS_AUTOSTART"][1] == 6 and from_txt["SYS_AUTOSTART"][0] == 4001  # INT32, bytewise on the wire
    qgc_line = next(ln for ln in qgc.read_text().splitlines() if "\tMC_ROLLRATE_P\t" in ln)
    assert qgc_line.split("\t")[0:2] == ["1", "1"] and qgc_line.split("\t")[4] == "9"

    code, out = _run(capsys, "params", "--url", url, "diff", str(txt))
    assert code == 0 and "(no differences)" in out, out
    edited = txt.read_text().replace("MC_ROLLRATE_P ", "MC_ROLLRATE_P 0.21 #", 1)
    txt.write_text(edited)
    code, out = _run(capsys, "params", "diff", str(txt), str(qgc))  # two files, no vehicle
    assert code == 0 and "MC_ROLLRATE_P" in out and "0.21" in out and out.count("\n") == 2, out
    code, out = _run(capsys, "params", "--url", url, "load", str(txt))
    assert code == 0 and "MC_ROLLRATE_P: 0.3 -> 0.21" in out and "1 differed, 1 set, 0 refused" in out, out
    code, out = _run(capsys, "params", "--url", url, "diff", str(txt))
    assert "(no differences)" in out, out

    code, out = _run(capsys, "params", "--url", url, "set", "MC_ROLLRATE_P", "99")  # above its maximum (50)
    assert code == 1 and "refused 99; the vehicle kept 0.21" in out, out
    code, out = _run(capsys, "params", "--url", url, "set", "MC_ROLLRATE_P", "0.3")
    assert code == 0 and "0.21 -> 0.3" in out
    code, out = _run(capsys, "params", "--url", url, "set", "NO_SUCH_PARAM", "1")
    assert code == 1 and "the vehicle has no parameter NO_SUCH_PARAM" in out
    code, out = _run(capsys, "params", "--url", url, "get", "SYS_AUTOSTART")
    assert code == 0 and "SYS_AUTOSTART = 4001 (INT32)" in out


def test_command_sender_flies_the_paper_modes(sil: Vehicle, url: str, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    code, out = _run(capsys, "command", "--url", url, "status")
    assert code == 0 and "vehicle 1 on udpin:127.0.0.1:" in out and "ready to arm" in out, out
    assert "m above home" in out and "local NED" in out
    code, out = _run(capsys, "command", "--url", url, "mode", "NOSUCH")
    assert code == 1 and "unknown mode 'NOSUCH': choose one of MANUAL, ALTCTL, POSCTL" in out
    code, out = _run(capsys, "command", "--url", url, "takeoff", "2")
    assert code == 0 and "arm: accepted" in out and "takeoff: accepted" in out, out
    assert -sil.sim_state.position_ned[2] > 1.7
    code, out = _run(capsys, "command", "--url", url, "goto", "1.5", "-1", "-2.5", "--radius", "0.2")
    assert code == 0 and "mode OFFBOARD: accepted" in out, out
    assert math.dist(sil.sim_state.position_ned, (1.5, -1, -2.5)) < 0.35
    code, out = _run(capsys, "command", "--url", url, "rates", "0", "0", "20", "--duration", "0.5")
    assert code == 0 and "done:" in out, out
    yaw_rate = float(out.split("done:")[1].split("deg/s")[0].split()[-1])
    assert 14 < yaw_rate < 26, out  # the RATE setpoint (deg/s), held
    code, out = _run(capsys, "command", "--url", url, "angle", "3", "0", "--duration", "0.7")
    assert code == 0, out
    roll = float(out.split("done: roll")[1].split()[0])
    assert 2.0 < roll < 4.0, out  # the ANGLE setpoint, held
    (tmp_path / "pts.txt").write_text("# north east down\n0 0 -2\n1,1,-2\n")
    code, out = _run(capsys, "command", "--url", url, "trajectory", "-0.5,1,-2", "--file", str(tmp_path / "pts.txt"))
    assert code == 0 and "point 1/3: (-0.5, 1, -2)" in out and "point 3/3: (1, 1, -2)" in out, out
    assert "trajectory done: 3 points" in out
    assert math.dist(sil.sim_state.position_ned, (1, 1, -2)) < 0.45
    code, out = _run(capsys, "command", "--url", url, "mode", "POSCTL")
    assert code == 0 and "mode POSCTL: accepted" in out
    code, out = _run(capsys, "command", "--url", url, "land")
    assert code == 0 and "land: accepted" in out and "landed and disarmed" in out, out
    code, out = _run(capsys, "command", "--url", url, "disarm")  # already disarmed: still accepted
    assert code == 0 and "disarm: accepted" in out


def test_no_vehicle_error_says_what_to_do(capsys: pytest.CaptureFixture[str]) -> None:
    port = free_udp_port()
    code, out = _run(capsys, "command", "--url", f"udpin:127.0.0.1:{port}", "--connect-timeout", "0.5", "arm")
    assert code == 1 and f"no heartbeat from 127.0.0.1:{port} in 0.5 s: is `mavfc sil` running?" in out


def test_pilot_alias_still_works(url: str, capsys: pytest.CaptureFixture[str]) -> None:
    from gcs_tools.pilot import main as pilot

    assert pilot(["--url", url, "mode", "HOLD"]) == 0
    assert "mode HOLD: accepted" in capsys.readouterr().out


def test_attitude_state_from_mavfc_sil(sil: Vehicle, url: str) -> None:
    import json
    import threading
    import time
    import urllib.request

    from gcs_tools import attitude

    telemetry = attitude.Telemetry(url)
    server = attitude.make_server(telemetry, "127.0.0.1", 0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        deadline = time.monotonic() + 10
        while True:
            with urllib.request.urlopen(f"http://127.0.0.1:{server.server_address[1]}/state", timeout=5) as r:
                s = json.loads(r.read())
            if s["connected"] and s["sysid"] is not None and s["relative_alt_m"] is not None \
                    or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        assert s["connected"] and s["sysid"] == 1 and s["mode"] in ("POSCTL", "HOLD", "LAND"), s
        assert abs(s["relative_alt_m"] + sil.sim_state.position_ned[2]) < 0.5 and abs(s["roll_deg"]) < 5, s
    finally:
        server.stopping = True  # type: ignore[attr-defined]
        server.shutdown()
        server.server_close()
        telemetry.close()


def test_udpout_writes_to_the_vehicle_first(sil: Vehicle, capsys: pytest.CaptureFixture[str]) -> None:
    """MAVProxy's ``udpout:``: we send first (our heartbeat); the vehicle answers whoever writes."""
    port = sil.server.mav.links[0].local_port
    code, out = _run(capsys, "command", "--url", f"udpout:127.0.0.1:{port}", "status")
    assert code == 0 and "vehicle 1 on udpout:" in out and "mode " in out, out


def test_interactive_command_sender(url: str, capsys: pytest.CaptureFixture[str],
                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO("status\nmode ALTCTL\nmode NOSUCH\nfly away\nmode POSCTL\nquit\n"))
    code, out = _run(capsys, "command", "--url", url, "interactive")
    assert "mode ALTCTL: accepted" in out and "mode POSCTL: accepted" in out and "unknown mode 'NOSUCH'" in out
    assert "? " in out and code == 1  # two bad lines; the session went on after them
