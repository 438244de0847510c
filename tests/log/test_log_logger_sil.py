"""The logger module in an in-process SIL flight: what pyulog reads back."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from mavfc.log.topics import PROFILE_DEBUG, PROFILE_DEFAULT
from mavfc.modules.logger import LoggerModule

from .sil_flight import fly, make_sil
from .ulog_scan import check_plotjuggler_rules


def _logs(d: Path) -> list[Path]:
    return sorted(d.rglob("*.ulg"))


def _logger(sil) -> LoggerModule:  # type: ignore[no-untyped-def]
    m = sil.ap.module("logger")
    assert isinstance(m, LoggerModule)
    return m


def test_flight_log_has_px4_topics_fields_and_rates(tmp_path: Path) -> None:
    sil, pilot, _ = make_sil(tmp_path)
    lg = _logger(sil)
    sil.run_for(0.3)
    assert _logs(tmp_path) == []  # SDLOG_MODE 0: nothing before arming
    fly(sil, pilot, hover_s=3.0)
    lg.close()
    logs = _logs(tmp_path)
    assert len(logs) == 1 and logs[0].parent.name.count("-") == 2  # logs/YYYY-MM-DD/HH_MM_SS.ulg
    data = logs[0].read_bytes()
    check_plotjuggler_rules(data)
    u = ULog(str(logs[0]))
    assert not u.file_corruption and u.dropouts == []
    names = {d.name for d in u.data_list}
    for t in ("vehicle_attitude", "vehicle_attitude_setpoint", "vehicle_angular_velocity", "vehicle_rates_setpoint",
              "vehicle_local_position", "vehicle_local_position_setpoint", "sensor_combined", "actuator_outputs",
              "vehicle_status", "battery_status", "vehicle_attitude_groundtruth",
              "vehicle_local_position_groundtruth"):
        assert t in names, t
    att = u.get_dataset("vehicle_attitude").data
    q = np.stack([att[f"q[{i}]"] for i in range(4)])
    assert np.allclose(np.linalg.norm(q, axis=0), 1.0, atol=1e-4)
    for t in ("vehicle_attitude", "sensor_combined", "vehicle_angular_velocity"):
        ts = u.get_dataset(t).data["timestamp"]
        assert np.all(np.diff(ts.astype(np.int64)) > 0)
        hz = 1e6 / np.median(np.diff(ts.astype(np.int64)))
        assert hz == pytest.approx(50, rel=0.05), (t, hz)  # SDLOG_FAST_HZ default
    lp = u.get_dataset("vehicle_local_position").data
    hz = 1e6 / np.median(np.diff(lp["timestamp"].astype(np.int64)))
    assert hz == pytest.approx(10, rel=0.05)
    assert lp["z"].min() < -1.5  # it took off towards 2 m
    gt = u.get_dataset("vehicle_local_position_groundtruth").data
    assert abs(gt["z"][-1] - lp["z"][-1]) < 0.2
    st = u.get_dataset("vehicle_status").data
    assert 2 in st["arming_state"] and 2 in st["nav_state"]  # armed, PX4 POSCTL
    sc = u.get_dataset("sensor_combined").data
    assert np.median(sc["accelerometer_m_s2[2]"]) == pytest.approx(-9.8, abs=0.5)
    assert set(sc["gyro_integral_dt"]) == {4000}  # the IMU sample's period at 250 Hz (PX4's meaning)
    out = u.get_dataset("actuator_outputs").data
    assert out["noutputs"][0] == 4 and out["output[0]"].max() > 1100 and out["output[5]"].max() == 0
    from pyulog.px4 import PX4ULog

    PX4ULog(u).add_roll_pitch_yaw()  # what Flight Review does: roll/pitch/yaw from q, *_d from q_d
    sp = u.get_dataset("vehicle_attitude_setpoint").data
    assert np.all(np.isfinite(sp["roll_d"])) and np.all(np.abs(sp["pitch_d"]) < 0.5)
    assert np.all(np.abs(u.get_dataset("vehicle_attitude").data["roll"]) < 0.5)
    assert u.initial_parameters["MAV_TYPE"] == 2
    assert "IMU_RATE_HZ" in u.initial_parameters and u.initial_parameters["SDLOG_MODE"] == 0
    assert u.msg_info_dict["sys_name"] == "mavfc"


def test_param_changes_and_status_texts_are_logged(tmp_path: Path) -> None:
    sil, pilot, _ = make_sil(tmp_path, {"SDLOG_MODE": 1})
    lg = _logger(sil)
    sil.run_for(0.2)
    sil.ap.params.set("SDLOG_SLOW_HZ", 5)
    sil.ap.statustext(4, "low battery test")
    sil.run_for(0.2)
    lg.close()
    u = ULog(str(_logs(tmp_path)[0]))
    assert set(u.get_dataset("actuator_outputs").data["output[0]"]) == {900}  # disarmed (PX4's PWM)
    assert ("SDLOG_SLOW_HZ", 5) in [(n, v) for _, n, v in u.changed_parameters]
    assert ("WARNING", "low battery test") in [(m.log_level_str(), m.message) for m in u.logged_messages]


def test_one_file_per_flight_and_profiles(tmp_path: Path) -> None:
    sil, pilot, _ = make_sil(tmp_path, {"SDLOG_PROFILE": PROFILE_DEFAULT | PROFILE_DEBUG})
    lg = _logger(sil)
    fly(sil, pilot, hover_s=0.3)
    fly(sil, pilot, hover_s=0.3)
    lg.close()
    logs = _logs(tmp_path)
    assert len(logs) == 2
    for p in logs:
        names = {d.name for d in ULog(str(p)).data_list}
        assert "actuator_controls" in names and "vehicle_attitude_groundtruth" not in names


def test_full_buffer_drops_and_records_a_dropout(tmp_path: Path) -> None:
    sil, pilot, _ = make_sil(tmp_path, {"SDLOG_MODE": 1, "SDLOG_BUF_KB": 16})
    lg = _logger(sil)
    sil.run_for(0.02)
    assert lg.writer.flush()  # header written
    disk = threading.Event()
    drain = lg.writer._drain
    lg.writer._drain = lambda: (disk.wait(), drain())  # type: ignore[method-assign]  # a stalled disk
    sil.run_for(1.0)
    assert lg.writer.dropouts >= 1 and lg.writer.dropped_bytes > 0
    disk.set()  # the disk catches up
    assert lg.writer.flush()
    sil.run_for(0.2)
    lg.close()
    u = ULog(str(_logs(tmp_path)[0]))
    assert not u.file_corruption
    assert len(u.dropouts) >= 1 and all(d.duration > 0 for d in u.dropouts)


def test_lossless_waits_for_a_slow_disk_instead_of_dropping(tmp_path: Path) -> None:
    """Lockstep SIL / replay: a full buffer makes the control side wait, nothing is dropped."""
    sil, pilot, _ = make_sil(tmp_path, {"SDLOG_MODE": 1, "SDLOG_BUF_KB": 16}, lossless=True)
    lg = _logger(sil)
    drain = lg.writer._drain
    lg.writer._drain = lambda: (time.sleep(0.02), drain())  # type: ignore[method-assign]  # a slow disk
    sil.run_for(1.0)
    lg.close()
    u = ULog(str(_logs(tmp_path)[0]))
    assert lg.writer.dropouts == 0 and lg.writer.dropped_bytes == 0 and not u.dropouts
    ts = u.get_dataset("sensor_combined").data["timestamp"]
    assert len(ts) > 0 and ts[-1] >= 900_000  # the whole second is on disk


def test_disabled_writes_nothing(tmp_path: Path) -> None:
    sil, pilot, _ = make_sil(tmp_path, {"SDLOG_MODE": -1})
    fly(sil, pilot, hover_s=0.2)
    _logger(sil).close()
    assert _logs(tmp_path) == []


def test_unwritable_log_dir_does_not_stop_the_vehicle(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    sil, pilot, _ = make_sil(blocker / "logs")
    fly(sil, pilot, hover_s=1.0)
    lg = _logger(sil)
    lg.close()
    assert lg.writer.write_errors >= 1 and lg.errors == 0
    assert sil.sim.state.position_ned[2] < -0.5  # it still flew
