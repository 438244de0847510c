"""``mavfc-gcs drag`` on real mavfc ULogs: in-process SIL flights (ESKF, no truth in the loop) with
mavfc's logger; the fit finds the simulated airframe's drag coefficient and the wind blowing, and
says when a flight cannot tell them apart (a hover in wind)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

pytest.importorskip("pyulog", reason="drag needs pyulog (pip install pyulog)")

from gcs_tools.__main__ import main  # noqa: E402
from gcs_tools.drag import fit, read_samples  # noqa: E402

pytestmark = pytest.mark.e2e

SQUARE = [(12.0, 0.0), (12.0, 12.0), (0.0, 12.0), (0.0, 0.0)]


def _flight(tmp_path: Path, wind: tuple[float, float, float], legs: list[tuple[float, float]],
            hover_s: float = 8.0) -> tuple[Path, float]:
    """Take off to 3 m, hover, fly ``legs`` in POSCTL (6 s each), forced disarm: the log, and the
    airframe's true coefficient."""
    from tests.log.sil_flight import fly, make_sil

    sil, pilot, _ = make_sil(tmp_path / "logs", feedback="eskf", sil_config={"wind_ned_m_s": wind, "seed": 3})
    fly(sil, pilot, hover_s=hover_s, alt_m=3.0, legs=legs)
    sil.ap.module("logger").close()
    logs = sorted((tmp_path / "logs").rglob("*.ulg"))
    assert logs, "the logger wrote no file"
    return logs[-1], sil.sim.params.momentum_drag_1_s


def test_a_square_in_wind_gives_the_coefficient_and_the_wind(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    log, true_c = _flight(tmp_path, (2.0, -1.5, 0.0), SQUARE)
    r = fit(read_samples(log))
    print(f"\nsquare in wind: MCOEF {r['mcoef_1_s']:.4f} (true {true_c:.4f}, sigma {r['mcoef_sigma_1_s']:.4f}), "
          f"wind {r['wind_ne_m_s'][0]:.2f}, {r['wind_ne_m_s'][1]:.2f}; {r['samples']} samples")
    assert r["usable"]
    assert r["mcoef_1_s"] == pytest.approx(true_c, rel=0.05)
    assert math.hypot(r["wind_ne_m_s"][0] - 2.0, r["wind_ne_m_s"][1] + 1.5) < 0.3
    assert r["samples"] > 200  # 10 Hz local position, in the air only
    capsys.readouterr()
    assert main(["drag", str(log), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mcoef_1_s"] == pytest.approx(r["mcoef_1_s"])


def test_a_hover_in_wind_cannot_tell_drag_from_wind(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = _flight(tmp_path, (3.0, 0.0, 0.0), [], hover_s=25.0)
    r = fit(read_samples(log))
    assert not r["usable"]
    assert main(["drag", str(log)]) == 1
    assert "not determined" in capsys.readouterr().out


def test_calm_legs_with_calm(tmp_path: Path) -> None:
    log, true_c = _flight(tmp_path, (0.0, 0.0, 0.0), SQUARE[:2])
    r = fit(read_samples(log), calm=True)
    assert r["usable"] and r["mcoef_1_s"] == pytest.approx(true_c, rel=0.05)
    assert r["wind_ne_m_s"] == [0.0, 0.0]


def test_a_file_that_is_no_log_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "x.ulg"
    bad.write_bytes(b"not a ulog at all")
    assert main(["drag", str(bad)]) == 1
    assert "error:" in capsys.readouterr().err
    assert main(["drag", str(tmp_path / "missing.ulg")]) == 1
