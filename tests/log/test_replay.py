"""``mavfc replay``: a SIL flight logged with the replay profile, replayed with its own parameters,
reproduces the logged estimates, setpoints and actuator outputs bit for bit (same timestamps, same
float32 values); other parameters or another estimator change them; bad logs are refused with a
message a person can act on."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mavfc.cli import main as cli_main
from mavfc.msgs import CommandId, NavState
from mavfc.replay import ReplayError, read_log, replay, shortest_double
from tests.log.sil_flight import make_sil

pyulog = pytest.importorskip("pyulog")

REPLAY_PROFILE = {"SDLOG_PROFILE": 11, "SDLOG_MODE": 1}  # PX4 topics + loop rate + debug (replay inputs), from boot
COMPARED = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position", "vehicle_attitude_setpoint",
            "vehicle_rates_setpoint", "actuator_outputs", "actuator_motors", "actuator_controls")


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Takeoff to 2 m in POSCTL on the ESKF (no truth), a 1 m step north, a gain changed in the
    air, forced disarm."""
    d = tmp_path_factory.mktemp("replay") / "logs"
    sil, pilot, _cfg = make_sil(d, params=dict(REPLAY_PROFILE), feedback="estimator", lossless=True)
    n = [0]

    def tick(_s: Any) -> None:
        n[0] += 1
        if n[0] % 25 == 0:
            pilot.refresh()

    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -2.0), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    sil.run_for(3.0, tick)
    pilot.set(position_ned_m=(1.0, 0.0, -2.0), yaw_rad=0.0)
    sil.run_for(1.0, tick)
    assert sil.ap.params.set("MC_ROLLRATE_P", 0.21).ok  # in flight: the log records the change
    sil.run_for(1.0, tick)
    pilot.command(CommandId.ARM_DISARM, 0.0, 21196.0)
    sil.run_for(0.2)
    for m in sil.ap.modules:
        if m.NAME == "logger":
            m.close()  # type: ignore[attr-defined]
    logs = sorted(d.rglob("*.ulg"))
    assert len(logs) == 1
    return logs[0]


def _data(path: Path, topic: str) -> dict[str, np.ndarray]:
    return pyulog.ULog(str(path), [topic]).get_dataset(topic).data


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f":
        return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))
    return bool(np.array_equal(a, b))


def test_the_flight_flew(flight: Path) -> None:
    lp = _data(flight, "vehicle_local_position")
    st = _data(flight, "vehicle_status")
    assert st["arming_state"].max() == 2
    assert lp["z"].min() < -1.5 and lp["x"].max() > 0.5


def test_unchanged_parameters_reproduce_the_flight_bit_for_bit(flight: Path, tmp_path: Path) -> None:
    r = replay(flight, tmp_path / "replayed.ulg")
    assert r.module_errors == {}
    for topic in COMPARED:
        a, b = _data(flight, topic), _data(r.out, topic)
        assert len(a["timestamp"]) > 100 if topic != "vehicle_local_position" else len(a["timestamp"]) > 40
        # The recorded log starts at boot, the replay at the first IMU sample: compare from there.
        start = b["timestamp"][0]
        keep = a["timestamp"] >= start
        assert _same(a["timestamp"][keep], b["timestamp"]), topic
        for k in a:
            assert _same(a[k][keep], b[k]), f"{topic}.{k}"
    # the in-flight gain change was replayed at its time: with it ignored, the outputs differ after it
    changed = pyulog.ULog(str(flight)).changed_parameters
    assert any(name == "MC_ROLLRATE_P" for _t, name, _v in changed)


def test_other_gains_change_the_outputs_not_the_estimate(flight: Path, tmp_path: Path) -> None:
    r = replay(flight, tmp_path / "gains.ulg", params={"MC_ROLLRATE_P": 0.5, "MC_PITCHRATE_P": 0.5})
    a, b = _data(flight, "actuator_outputs"), _data(r.out, "actuator_outputs")
    keep = a["timestamp"] >= b["timestamp"][0]
    assert not _same(a["output[0]"][keep], b["output[0]"])
    # open loop: the recorded sensors do not react to the new outputs, so the estimate is the flight's
    a, b = _data(flight, "vehicle_attitude"), _data(r.out, "vehicle_attitude")
    keep = a["timestamp"] >= b["timestamp"][0]
    assert _same(a["q[1]"][keep], b["q[1]"])


def test_another_estimator(flight: Path, tmp_path: Path) -> None:
    r = replay(flight, tmp_path / "madgwick.ulg", feedback="madgwick")
    a, b = _data(flight, "vehicle_attitude"), _data(r.out, "vehicle_attitude")
    common = np.intersect1d(a["timestamp"], b["timestamp"])
    ia, ib = np.searchsorted(a["timestamp"], common), np.searchsorted(b["timestamp"], common)
    assert len(common) > 1000
    qa = np.stack([a[f"q[{i}]"][ia] for i in range(4)])
    qb = np.stack([b[f"q[{i}]"][ib] for i in range(4)])
    assert not _same(qa, qb)
    tail = slice(-250, None)  # last second: both filters settled on the same sensors
    angle = 2 * np.degrees(np.arccos(np.clip(np.abs(np.sum(qa[:, tail] * qb[:, tail], axis=0)), 0, 1)))
    assert angle.max() < 5.0, angle.max()


def test_cli(flight: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli.ulg"
    assert cli_main(["replay", str(flight), "--out", str(out), "--param", "MC_YAWRATE_P=0.3"]) == 0
    assert "replayed" in capsys.readouterr().out and out.exists()
    assert cli_main(["replay", str(flight), "--param", "NOPE=1", "--out", str(tmp_path / "x.ulg")]) == 2
    assert "unknown parameter" in capsys.readouterr().out
    assert cli_main(["replay", str(flight), "--param", "MC_YAWRATE_P", "--out", str(tmp_path / "x.ulg")]) == 2


def test_a_log_without_the_replay_profile_is_refused(tmp_path: Path) -> None:
    d = tmp_path / "logs"
    sil, pilot, _ = make_sil(d, params={"SDLOG_MODE": 1})
    sil.run_for(0.5)
    for m in sil.ap.modules:
        if m.NAME == "logger":
            m.close()  # type: ignore[attr-defined]
    with pytest.raises(ReplayError, match="SDLOG_PROFILE 11"):
        read_log(next(d.rglob("*.ulg")))
    (tmp_path / "junk.ulg").write_bytes(b"not a log")
    with pytest.raises(ReplayError, match="not a ULog"):
        read_log(tmp_path / "junk.ulg")


def test_a_log_cut_short_still_replays(flight: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.ulg"
    data = flight.read_bytes()
    cut.write_bytes(data[:len(data) * 2 // 3 + 7])  # mid-message
    r = replay(cut, tmp_path / "cut_replay.ulg")
    a, b = _data(flight, "actuator_outputs"), _data(r.out, "actuator_outputs")
    n = len(b["timestamp"])
    keep = np.flatnonzero(a["timestamp"] >= b["timestamp"][0])[:n]
    assert n > 100 and _same(a["output[1]"][keep], b["output[1]"])


@pytest.mark.parametrize("value", [0.15, 3.2, 0.123, 1e-4, 250.0, -9.81, 0.0])
def test_float32_parameters_come_back_exact(value: float) -> None:
    import struct
    v32 = struct.unpack("<f", struct.pack("<f", value))[0]
    assert shortest_double(v32) == value
    assert math.isnan(shortest_double(float("nan")))


def test_a_madgwick_flight_replays_identically_with_its_feedback(tmp_path: Path) -> None:
    d = tmp_path / "logs"
    sil, pilot, _ = make_sil(d, params=dict(REPLAY_PROFILE), feedback="madgwick", lossless=True)
    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -2.0), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    sil.run_for(2.0)
    for m in sil.ap.modules:
        if m.NAME == "logger":
            m.close()  # type: ignore[attr-defined]
    log = next(d.rglob("*.ulg"))
    r = replay(log, tmp_path / "m.ulg", feedback="madgwick")
    for topic in ("vehicle_attitude", "vehicle_local_position", "actuator_outputs"):
        a, b = _data(log, topic), _data(r.out, topic)
        keep = a["timestamp"] >= b["timestamp"][0]
        assert all(_same(a[k][keep], b[k]) for k in a), topic
    # and another attitude law on the same data changes the rate setpoints
    r2 = replay(log, tmp_path / "e.ulg", params={"MC_ATT_CTRL": 0}, feedback="madgwick")
    a, b = _data(log, "vehicle_rates_setpoint"), _data(r2.out, "vehicle_rates_setpoint")
    keep = a["timestamp"] >= b["timestamp"][0]
    assert not _same(a["roll"][keep], b["roll"])
