"""``plot`` on a real mavfc ULog: a short in-process SIL flight with mavfc's logger (branch
``logger``), a 1 m position step in POSCTL, then the tool's summary and figures."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

pytest.importorskip("pyulog", reason="plot needs pyulog (pip install pyulog)")
pytest.importorskip("mavfc.modules.logger", reason="mavfc's ULog logger is not on this branch yet")

from gcs_tools.__main__ import main  # noqa: E402
from gcs_tools.plot import analyse  # noqa: E402

pytestmark = pytest.mark.e2e


def test_plot_a_mavfc_sil_flight(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mavfc.msgs import NavState
    from tests.log.sil_flight import make_sil

    sil, pilot, _ = make_sil(tmp_path / "logs", feedback="truth")
    n = [0]

    def tick(_s: object) -> None:
        n[0] += 1
        if n[0] % 25 == 0:
            pilot.refresh()

    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -2.0), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    sil.run_for(8.0, tick)
    pilot.set(position_ned_m=(1.0, 0.0, -2.0), yaw_rad=0.0)
    sil.run_for(8.0, tick)
    pilot.command(400, 0.0, 21196.0)
    sil.run_for(0.2)
    sil.ap.module("logger").close()  # finish the file (the app does this on exit)
    logs = sorted((tmp_path / "logs").rglob("*.ulg"))
    assert logs, "the logger wrote no file"

    result = analyse(logs[-1])
    assert not result["notes"], result["notes"]  # all six tracking topics are in a mavfc log
    e = result["errors"]
    for key in ("attitude.roll", "attitude.pitch", "rates.roll", "position.x", "position.z"):
        assert math.isfinite(e[key]["rms"]) and e[key]["n"] > 50, key
    step = result["steps"]["position"]
    assert step["axis"] == "x" and step["to"] == pytest.approx(1.0, abs=0.05)
    assert 0.1 < step["rise_time_s"] < 5.0
    assert main(["plot", str(logs[-1]), "--out", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    assert "step position.x" in out and "position.x" in out
    assert {p.name for p in (tmp_path / "figs").iterdir()} == {"attitude.png", "rates.png", "position.png",
                                                               "trajectory.png", "step_response.png", "wind.png"}
    # the drag wind estimate is in every mavfc log (in still air here: near zero)
    assert result["wind"] is not None and result["wind"]["max_speed_m_s"] < 0.5
    assert "wind (estimated): mean" in out
