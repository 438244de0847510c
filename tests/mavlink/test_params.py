"""The parameter protocol: list download, read, set (float and bytewise int), refusals."""

from __future__ import annotations

import struct

import pytest
from mavlink_harness import GCS_SYSID, Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.base import Module
from mavfc.modules.mavlink import UdpLinkSpec
from mavfc.modules.mavlink.params_proto import int_to_wire, wire_to_value
from mavfc.params import Param


class _Gains(Module):
    """Stands in for a flight module's parameters (a float with a range, a negative int)."""

    NAME = "gains"
    PARAMS = (Param("MC_ROLLRATE_P", 0.15, 0.0, 0.6), Param("TEST_NEG_INT", -3, -100, 100, type="int"))

    def run(self) -> None:
        pass


@pytest.fixture
def v() -> Vehicle:
    veh = Vehicle(extra_modules=[_Gains])
    yield veh
    veh.close()


@pytest.fixture
def g(v: Vehicle) -> Gcs:
    c = Gcs(v.port)
    c.heartbeat()
    v.step()
    yield c
    c.close()


def _as_int(pv) -> int:
    return struct.unpack("<i", struct.pack("<f", pv.param_value))[0]


def test_bytewise_helpers() -> None:
    for i in (0, 1, 4001, -1, -3, 1310988, 2**31 - 1, -(2**31)):
        assert wire_to_value(int_to_wire(i), M.MAV_PARAM_TYPE_INT32) == i
    assert wire_to_value(int_to_wire(200), M.MAV_PARAM_TYPE_UINT8) == 200
    assert wire_to_value(2.5, M.MAV_PARAM_TYPE_REAL32) == 2.5
    assert wire_to_value(1.0, M.MAV_PARAM_TYPE_INT64) is None


def test_full_download_stable_count_and_indices(v: Vehicle, g: Gcs) -> None:
    n = len(v.ap.params)
    g.send(M.MAVLink_param_request_list_message(1, 0))  # QGC may use component 0
    got = of_type(g.collect(v, 100), "PARAM_VALUE")
    assert len(got) == n
    assert sorted(p.param_index for p in got) == list(range(n))
    assert {p.param_count for p in got} == {n}
    names = v.ap.params.names()
    for p in got:
        assert p.param_id == names[p.param_index]
        assert p.param_type in (M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32)
    by = {p.param_id: p for p in got}
    assert "_HASH_CHECK" not in by
    for must in ("MAV_SYS_ID", "SYS_AUTOSTART", "CAL_GYRO0_ID", "CAL_ACC0_ID", "CAL_MAG0_ID",
                 "COM_RC_IN_MODE", "MAV_0_RATE"):
        assert by[must].param_type == M.MAV_PARAM_TYPE_INT32, must
    assert _as_int(by["SYS_AUTOSTART"]) == 4001 and _as_int(by["TEST_NEG_INT"]) == -3
    assert by["MC_ROLLRATE_P"].param_type == M.MAV_PARAM_TYPE_REAL32
    assert abs(by["MC_ROLLRATE_P"].param_value - 0.15) < 1e-6
    # a second download gives the same indices
    g.send(M.MAVLink_param_request_list_message(1, 1))
    again = {p.param_id: p.param_index for p in of_type(g.collect(v, 100), "PARAM_VALUE")}
    assert again == {p.param_id: p.param_index for p in got}


def test_download_is_paced(v: Vehicle, g: Gcs) -> None:
    g.send(M.MAVLink_param_request_list_message(1, 1))
    first = of_type(g.collect(v, 1), "PARAM_VALUE")
    assert 0 < len(first) < len(v.ap.params)  # spread over several runs, not one burst


def test_read_by_name_and_index(v: Vehicle, g: Gcs) -> None:
    g.send(M.MAVLink_param_request_read_message(1, 1, b"MC_ROLLRATE_P", -1))
    p = g.wait(v, "PARAM_VALUE")
    assert p.param_id == "MC_ROLLRATE_P" and p.param_index == v.ap.params.index("MC_ROLLRATE_P")
    g.send(M.MAVLink_param_request_read_message(1, 1, b"", 3))
    p = g.wait(v, "PARAM_VALUE")
    assert p.param_index == 3 and p.param_id == v.ap.params.name_at(3)


def test_unknown_name_param_error_and_hash_check_silent(v: Vehicle, g: Gcs) -> None:
    g.send(M.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
    msgs = g.collect(v, 5)
    err = of_type(msgs, "PARAM_ERROR")
    assert len(err) == 1 and not of_type(msgs, "PARAM_VALUE")
    assert err[0].param_id == "NO_SUCH_PARAM" and err[0].error == M.MAV_PARAM_ERROR_DOES_NOT_EXIST
    assert err[0].target_system == GCS_SYSID
    g.send(M.MAVLink_param_request_read_message(1, 1, b"", 9999))
    assert of_type(g.collect(v, 5), "PARAM_ERROR")[0].param_index == 9999
    g.send(M.MAVLink_param_request_read_message(1, 1, b"_HASH_CHECK", -1))
    msgs = g.collect(v, 20)
    assert not of_type(msgs, "PARAM_VALUE") and not of_type(msgs, "PARAM_ERROR")
    g.send(M.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32))
    msgs = g.collect(v, 5)
    assert len(of_type(msgs, "PARAM_ERROR")) == 1 and not of_type(msgs, "PARAM_VALUE")


def test_set_float_round_trip(v: Vehicle, g: Gcs) -> None:
    g.send(M.MAVLink_param_set_message(1, 1, b"MC_ROLLRATE_P", 0.2, M.MAV_PARAM_TYPE_REAL32))
    p = g.wait(v, "PARAM_VALUE")
    assert p.param_id == "MC_ROLLRATE_P" and p.param_type == M.MAV_PARAM_TYPE_REAL32
    assert abs(p.param_value - 0.2) < 1e-6 and abs(v.ap.params.get("MC_ROLLRATE_P") - 0.2) < 1e-6


def test_set_int_bytewise_round_trip(v: Vehicle, g: Gcs) -> None:
    g.send(M.MAVLink_param_set_message(1, 1, b"SYS_AUTOSTART", int_to_wire(4002), M.MAV_PARAM_TYPE_INT32))
    p = g.wait(v, "PARAM_VALUE")
    assert p.param_type == M.MAV_PARAM_TYPE_INT32 and _as_int(p) == 4002
    assert v.ap.params.get("SYS_AUTOSTART") == 4002 and isinstance(v.ap.params.get("SYS_AUTOSTART"), int)
    g.send(M.MAVLink_param_set_message(1, 1, b"TEST_NEG_INT", int_to_wire(-42), M.MAV_PARAM_TYPE_INT32))
    assert _as_int(g.wait(v, "PARAM_VALUE")) == -42


@pytest.mark.parametrize("name,wire,ptype", [
    ("MC_ROLLRATE_P", 5.0, M.MAV_PARAM_TYPE_REAL32),  # above max
    ("MC_ROLLRATE_P", float("nan"), M.MAV_PARAM_TYPE_REAL32),
    ("MC_ROLLRATE_P", float("inf"), M.MAV_PARAM_TYPE_REAL32),
    ("SYS_AUTOCONFIG", int_to_wire(7), M.MAV_PARAM_TYPE_INT32),  # above max
    ("SYS_AUTOCONFIG", 1.5, M.MAV_PARAM_TYPE_REAL32),  # not an integer
    ("SYS_AUTOCONFIG", 1.0, M.MAV_PARAM_TYPE_INT64),  # type we do not take
])
def test_refused_set_echoes_old_value(v: Vehicle, g: Gcs, name: str, wire: float, ptype: int) -> None:
    old = v.ap.params.get(name)
    texts = v.bus.subscription("statustext")
    g.send(M.MAVLink_param_set_message(1, 1, name.encode(), wire, ptype))
    msgs = g.collect(v, 3)
    kinds = [m.get_type() for m in msgs if m.get_type() in ("PARAM_ERROR", "PARAM_VALUE")]
    assert kinds == ["PARAM_ERROR", "PARAM_VALUE"]
    assert of_type(msgs, "PARAM_ERROR")[0].error == M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
    pv = of_type(msgs, "PARAM_VALUE")[0]
    decoded = _as_int(pv) if pv.param_type == M.MAV_PARAM_TYPE_INT32 else pv.param_value
    assert abs(decoded - old) < 1e-6 and v.ap.params.get(name) == old
    assert any("refused" in t.text for t in texts.drain())
    assert of_type(msgs, "STATUSTEXT")


def test_a_set_that_cannot_be_saved_is_refused_and_changes_nothing(v: Vehicle, g: Gcs, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A read-only card: QGroundControl's edit is answered PARAM_ERROR (permission denied) and the
    old value, said in a STATUSTEXT; the vehicle keeps flying with the old value."""
    (tmp_path / "blocker").write_text("")
    v.ap.params.autosave_path = tmp_path / "blocker" / "params.txt"
    old = v.ap.params.get("MC_ROLLRATE_P")
    g.send(M.MAVLink_param_set_message(1, 1, b"MC_ROLLRATE_P", old + 0.01, M.MAV_PARAM_TYPE_REAL32))
    msgs = g.collect(v, 3)
    assert of_type(msgs, "PARAM_ERROR")[0].error == M.MAV_PARAM_ERROR_PERMISSION_DENIED
    assert of_type(msgs, "PARAM_VALUE")[0].param_value == pytest.approx(old)
    assert v.ap.params.get("MC_ROLLRATE_P") == old
    assert any("not saved" in m.text for m in of_type(msgs, "STATUSTEXT"))


def test_change_is_broadcast_on_other_links() -> None:
    v = Vehicle(links=[UdpLinkSpec(0, None, "127.0.0.1"), UdpLinkSpec(0, None, "127.0.0.1")],
                extra_modules=[_Gains])
    a, b = Gcs(v.mod.links[0].local_port), Gcs(v.mod.links[1].local_port)
    try:
        a.heartbeat()
        b.heartbeat()
        v.step()
        a.send(M.MAVLink_param_set_message(1, 1, b"MC_ROLLRATE_P", 0.3, M.MAV_PARAM_TYPE_REAL32))
        on_a = of_type(a.collect(v, 3), "PARAM_VALUE")
        on_b = of_type(b.poll(), "PARAM_VALUE")
        assert len(on_a) == 1 and len(on_b) == 1  # the setter gets its echo once, the other link the news
        v.ap.params.set("MC_ROLLRATE_P", 0.25)  # a change from elsewhere (CLI, file)
        v.step()
        assert len(of_type(a.poll(), "PARAM_VALUE")) == 1 and len(of_type(b.poll(), "PARAM_VALUE")) == 1
    finally:
        a.close()
        b.close()
        v.close()
