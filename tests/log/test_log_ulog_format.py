"""The ULog builders against pyulog (the reference reader) and the PlotJuggler layout rules."""

from __future__ import annotations

import io
import math

import pytest
from pyulog import ULog

from mavfc.log import ulog
from mavfc.log.topics import TABLE, fields
from mavfc.log.ulog import Field, Format

from .ulog_scan import check_plotjuggler_rules, messages


def _file() -> bytes:
    att = Format("vehicle_attitude", fields("uint64_t timestamp;float[4] q;uint8_t n;bool ok"))
    pos = Format("pos", fields("uint64_t timestamp;double lat;int16_t[2] xy"))
    parts = [ulog.header(1000), ulog.flag_bits(), att.format_message(), pos.format_message(),
             ulog.info("sys_name", "mavfc"), ulog.info("ver_data_format", 2, "uint32_t"),
             ulog.info_multiple("perf", "a"), ulog.info_multiple("perf", "b", True),
             ulog.parameter("MC_ROLL_P", 6.5, False), ulog.parameter("SDLOG_MODE", 1, True),
             ulog.default_parameter("MC_ROLL_P", 6.5, False),
             ulog.add_logged(0, "vehicle_attitude"), ulog.add_logged(1, "pos")]
    for i in range(10):
        parts.append(att.data(0, (2000 + i * 4000, 1.0, 0.0, 0.0, 0.1 * i, i, i % 2 == 0)))
        parts.append(pos.data(1, (2000 + i * 4000, 47.5 + i, -3, 4)))
    parts += [ulog.logging(ulog.LOG_INFO, 5000, "Armed"), ulog.logging_tagged(4, 7, 6000, "tagged"),
              ulog.sync(), ulog.dropout(120), ulog.parameter("MC_ROLL_P", 7.0, False)]
    parts.append(att.data(0, (50000, 1.0, 0.0, 0.0, 0.0, 0, True)))
    return b"".join(parts)


def test_pyulog_reads_every_message_type() -> None:
    data = _file()
    u = ULog(io.BytesIO(data))
    assert not u.file_corruption
    assert u.start_timestamp == 1000
    a = u.get_dataset("vehicle_attitude").data
    assert len(a["timestamp"]) == 11 and a["q[3]"][9] == pytest.approx(0.9)
    assert list(a["ok"][:3]) == [1, 0, 1]
    p = u.get_dataset("pos").data
    assert p["lat"][3] == 50.5 and p["xy[0]"][0] == -3 and p["xy[1]"][0] == 4
    assert u.msg_info_dict["sys_name"] == "mavfc" and u.msg_info_dict["ver_data_format"] == 2
    assert u.msg_info_multiple_dict["perf"] == [["a", "b"]]
    assert u.initial_parameters["MC_ROLL_P"] == pytest.approx(6.5)
    assert u.initial_parameters["SDLOG_MODE"] == 1
    assert [(n, round(v, 3)) for _, n, v in u.changed_parameters] == [("MC_ROLL_P", 7.0)]
    assert [(m.log_level_str(), m.message, m.timestamp) for m in u.logged_messages] == [("INFO", "Armed", 5000)]
    assert len(u.logged_messages_tagged[7]) == 1
    assert [d.duration for d in u.dropouts] == [120]
    check_plotjuggler_rules(data)


def test_truncated_file_still_parses() -> None:
    data = _file()
    for cut in (len(data) - 5, len(data) - 40, len(data) // 2):
        u = ULog(io.BytesIO(data[:cut]))
        assert len(u.get_dataset("vehicle_attitude").data["timestamp"]) >= 1


def test_layout_details() -> None:
    assert ulog.header(5)[:8] == b"ULog\x01\x12\x35\x01"
    kinds = [k for k, _ in messages(_file())]
    assert kinds[0] == "B" and kinds.count("S") == 1
    assert ulog.logging(6, 0, "x")[3] == ord("6")
    fmt = Format("t", (Field("uint64_t", "timestamp"), Field("float", "v", 3)))
    assert fmt.message_size == 3 + 2 + 8 + 12 and len(fmt.data(0, (1, 1.0, 2.0, 3.0))) == fmt.message_size


@pytest.mark.parametrize("bad", ["float x;uint64_t timestamp", "uint64_t timestamp;foo x",
                                 "uint64_t timestamp;float x;float x"])
def test_bad_formats_refused(bad: str) -> None:
    with pytest.raises(ValueError):
        Format("t", fields(bad))


def test_every_table_format_is_valid_and_parses() -> None:
    """Each logged topic's format compiles, and one zero sample of it round-trips through pyulog."""
    names: dict[str, Format] = {}
    for t in TABLE:
        names.setdefault(t.ulog_name, t.format())
    parts = [ulog.header(0), ulog.flag_bits(), *(f.format_message() for f in names.values())]
    parts += [ulog.add_logged(i, n) for i, n in enumerate(names)]
    for i, f in enumerate(names.values()):
        n = sum(x.count for x in f.fields)
        vals = [10] + [0] * (n - 1)
        types = [x.type for x in f.fields for _ in range(x.count)]
        vals = [v if t not in ("float", "double") else math.pi for v, t in zip(vals, types, strict=True)]
        vals[0] = 10
        parts.append(f.data(i, vals))
    u = ULog(io.BytesIO(b"".join(parts)))
    assert not u.file_corruption
    assert sorted(d.name for d in u.data_list) == sorted(names)


def test_attitude_setpoint_q_d_matches_frames() -> None:
    """q_d of vehicle_attitude_setpoint equals frames.q_from_euler; NaN yaw takes the heading of
    the attitude queued with it (the logger pairs each setpoint with vehicle_attitude)."""
    from mavfc.frames import q_from_euler
    from mavfc.msgs import VehicleAttitude, VehicleAttitudeSetpoint

    t = next(x for x in TABLE if x.ulog_name == "vehicle_attitude_setpoint")
    fmt = t.format()
    att = VehicleAttitude(0, 0, q_from_euler(0.0, 0.0, 1.2))
    assert t.with_topic == "vehicle_attitude"
    emit = t.emitter(fmt, 0, lambda name: None, {})
    parts = [ulog.header(0), ulog.flag_bits(), fmt.format_message(), ulog.add_logged(0, fmt.name),
             emit((VehicleAttitudeSetpoint(10, 10, 0.1, -0.2, 0.5, 0.0, 0.6), att)),
             emit((VehicleAttitudeSetpoint(20, 20, 0.1, -0.2, math.nan, 0.3, 0.6), att))]
    d = ULog(io.BytesIO(b"".join(parts))).get_dataset(fmt.name).data
    for i, yaw in enumerate((0.5, 1.2)):
        q = q_from_euler(0.1, -0.2, yaw)
        assert [d[f"q_d[{k}]"][i] for k in range(4)] == pytest.approx(q, abs=1e-6)
    assert list(d["thrust_body[2]"]) == pytest.approx([-0.6, -0.6])
