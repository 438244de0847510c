"""``plot LOG`` on a ULog with known tracking errors, written here by a minimal ULog writer (test
only; the real writer is mavfc's logger), then read by pyulog inside the tool."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyulog", reason="plot needs pyulog (pip install pyulog)")

from gcs_tools.__main__ import main  # noqa: E402
from gcs_tools.command import quaternion_from_euler  # noqa: E402
from gcs_tools.plot import analyse  # noqa: E402

FORMATS = {
    "vehicle_attitude": ("q", 4), "vehicle_attitude_setpoint": ("q_d", 4),
    "vehicle_angular_velocity": ("xyz", 3),
    "vehicle_rates_setpoint": (("roll", "pitch", "yaw"), 1),
    "vehicle_local_position": (("x", "y", "z"), 1), "vehicle_local_position_setpoint": (("x", "y", "z"), 1),
}


def _msg(kind: str, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def write_ulog(path: Path, samples: dict[str, list[tuple[int, list[float]]]]) -> None:
    """Header, flag bits, formats, subscriptions, data: the layout of sim-logs-formats.md 3.6."""
    out = bytearray(b"ULog\x01\x12\x35\x01" + struct.pack("<Q", 0))
    out += _msg("B", bytes(40))
    for name, (fields, n) in FORMATS.items():
        body = (f"float[{n}] {fields};" if isinstance(fields, str) else "".join(f"float {f};" for f in fields))
        out += _msg("F", f"{name}:uint64_t timestamp;{body}".encode())
    for msg_id, name in enumerate(FORMATS):
        out += _msg("A", struct.pack("<BH", 0, msg_id) + name.encode())
    rows = sorted((t, msg_id, values) for msg_id, name in enumerate(FORMATS) for t, values in samples[name])
    for t, msg_id, values in rows:
        out += _msg("D", struct.pack("<HQ", msg_id, t) + struct.pack(f"<{len(values)}f", *values))
    path.write_bytes(bytes(out))


def _flight() -> tuple[dict[str, list[tuple[int, list[float]]]], dict[str, np.ndarray]]:
    """20 s at 100 Hz (setpoints at 50 Hz) with known errors:
    roll: a 5 deg step at 5 s answered by a first-order lag (tau 0.2 s); pitch: 0.5 deg constant error;
    yaw: setpoint 179 deg, measured -179 deg (a 2 deg error across the wrap);
    roll rate: 0.2 deg/s constant error around a 10 deg/s step at 8 s;
    x: a 0 -> 2 m step at 10 s, first-order lag tau 0.5 s (rise 10-90 % = 0.5 ln 9 s); no x setpoint before 2 s."""
    s: dict[str, list[tuple[int, list[float]]]] = {n: [] for n in FORMATS}
    expected: dict[str, list[float]] = {"roll": [], "x": []}
    r = math.radians
    for k in range(2000):
        t = k / 100
        us = k * 10_000
        roll_sp = 5.0 if t >= 5 else 0.0
        roll = 5.0 * (1 - math.exp(-(t - 5) / 0.2)) if t >= 5 else 0.0
        x_sp = 2.0 if t >= 10 else 0.0
        x = 2.0 * (1 - math.exp(-(t - 10) / 0.5)) if t >= 10 else 0.0
        rate_sp = 10.0 if t >= 8 else 0.0
        s["vehicle_attitude"].append((us, quaternion_from_euler(r(roll), r(1.5), r(-179.0))))
        s["vehicle_angular_velocity"].append((us, [r(rate_sp + 0.2), 0.0, 0.0]))
        s["vehicle_local_position"].append((us, [x, 0.0, -2.0]))
        expected["roll"].append(roll - roll_sp)
        if t >= 2:
            expected["x"].append(x - x_sp)
        if k % 2 == 0:
            s["vehicle_attitude_setpoint"].append((us, quaternion_from_euler(r(roll_sp), r(1.0), r(179.0))))
            s["vehicle_rates_setpoint"].append((us, [r(rate_sp), 0.0, 0.0]))
            s["vehicle_local_position_setpoint"].append((us, [x_sp if t >= 2 else math.nan, 0.0, -2.0]))
    return s, {k: np.array(v) for k, v in expected.items()}


def test_tracking_errors_and_steps_are_measured(tmp_path: Path) -> None:
    samples, expected = _flight()
    write_ulog(tmp_path / "flight.ulg", samples)
    result = analyse(tmp_path / "flight.ulg")
    e = result["errors"]
    assert e["attitude.roll"]["max"] == pytest.approx(5.0, abs=1e-3)
    assert e["attitude.roll"]["rms"] == pytest.approx(float(np.sqrt(np.mean(expected["roll"] ** 2))), abs=1e-3)
    assert e["attitude.pitch"]["max"] == pytest.approx(0.5, abs=1e-3)
    assert e["attitude.yaw"]["max"] == pytest.approx(2.0, abs=1e-3)  # wrapped, not 358
    assert e["rates.roll"]["max"] == pytest.approx(0.2, abs=1e-4) and e["rates.roll"]["rms"] == pytest.approx(0.2,
                                                                                                           abs=1e-4)
    assert e["position.x"]["n"] == expected["x"].size  # NaN setpoints (before 2 s) are not errors
    assert e["position.x"]["rms"] == pytest.approx(float(np.sqrt(np.mean(expected["x"] ** 2))), abs=1e-4)
    assert e["position.z"]["max"] == pytest.approx(0.0, abs=1e-6)
    step = result["steps"]["position"]
    assert (step["axis"], step["from"], step["to"], step["t_s"]) == ("x", 0.0, 2.0, 10.0)
    assert step["rise_time_s"] == pytest.approx(0.5 * math.log(9), abs=0.02)
    assert step["overshoot_pct"] == pytest.approx(0.0, abs=1e-6)
    assert result["steps"]["attitude"]["axis"] == "roll"
    assert result["steps"]["attitude"]["rise_time_s"] == pytest.approx(0.2 * math.log(9), abs=0.02)


def test_plot_cli_writes_the_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    samples, _ = _flight()
    write_ulog(tmp_path / "flight.ulg", samples)
    assert main(["plot", str(tmp_path / "flight.ulg"), "--out", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    assert "attitude.roll" in out and "step position.x: 0 -> 2 m at 10.00 s: rise time (10-90 %) 1.1" in out
    for name in ("attitude", "rates", "position", "trajectory", "step_response"):
        png = tmp_path / "figs" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000, name


def test_plot_says_what_is_missing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(tmp_path / "nope.ulg")]) == 1
    assert "nope.ulg: no such file" in capsys.readouterr().err
    (tmp_path / "junk.ulg").write_bytes(b"not a log")  # was a pyulog traceback
    assert main(["plot", str(tmp_path / "junk.ulg")]) == 1
    assert "junk.ulg: cannot read it as a ULog" in capsys.readouterr().err
    samples, _ = _flight()
    only = {n: (v if n in ("vehicle_attitude", "vehicle_attitude_setpoint") else []) for n, v in samples.items()}
    write_ulog(tmp_path / "partial.ulg", only)
    assert main(["plot", str(tmp_path / "partial.ulg"), "--no-png"]) == 0
    out = capsys.readouterr().out
    assert "attitude.roll" in out and "note: vehicle_local_position: not in the log" in out
