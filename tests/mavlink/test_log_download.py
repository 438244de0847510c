"""Log download (LOG_*) with pymavlink as the client, on the lockstep harness."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.log import store
from mavfc.log.store import LogStore, time_utc_of
from mavfc.mavlink_dialect import mavlink as M


def _make_logs(d: Path, sizes: tuple[int, ...] = (1000, 200_003)) -> list[Path]:
    out = []
    for i, n in enumerate(sizes):
        p = d / "2026-12-15" / f"19_4{i}_07.ulg"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(os.urandom(n))
        out.append(p)
    return out


@pytest.fixture
def logs(tmp_path: Path) -> tuple[Vehicle, Gcs, list[Path]]:
    paths = _make_logs(tmp_path)
    v = Vehicle(log_store=LogStore(tmp_path))
    g = Gcs(v.port)
    g.heartbeat()
    v.step()
    yield v, g, paths
    g.close()
    v.close()


def _download(v: Vehicle, g: Gcs, log_id: int, ofs: int, count: int, steps: int = 400) -> list[Any]:
    g.send(M.MAVLink_log_request_data_message(1, 1, log_id, ofs, count))
    return of_type(g.collect(v, steps), "LOG_DATA")


def test_list(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, paths = logs
    g.send(M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
    entries = of_type(g.collect(v, 10), "LOG_ENTRY")
    assert [(e.id, e.num_logs, e.last_log_num, e.size) for e in entries] == [(0, 2, 1, 1000), (1, 2, 1, 200_003)]
    assert entries[0].time_utc == time_utc_of(paths[0]) > 1_700_000_000
    g.send(M.MAVLink_log_request_list_message(1, 1, 1, 1))
    assert [e.id for e in of_type(g.collect(v, 10), "LOG_ENTRY")] == [1]


def test_list_without_logs(tmp_path: Path) -> None:
    v = Vehicle(log_store=LogStore(tmp_path / "none"))
    g = Gcs(v.port)
    try:
        g.send(M.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))
        entries = of_type(g.collect(v, 5), "LOG_ENTRY")
        assert [(e.id, e.num_logs, e.size) for e in entries] == [(0, 0, 0)]
    finally:
        g.close()
        v.close()


def fetch(v: Vehicle, g: Gcs, log_id: int, size: int) -> bytes:
    """A client as QGC/MAVSDK do it: request everything, then re-request the first gap (a lossy
    loopback socket drops datagrams when its receive buffer is full)."""
    bins: dict[int, bytes] = {}
    ofs = 0
    for _ in range(50):
        data = _download(v, g, log_id, ofs, size - ofs, 60)
        for d in data:
            assert d.ofs % 90 == 0 and d.id == log_id
            bins[d.ofs] = bytes(d.data[:d.count])
        missing = [o for o in range(0, size, 90) if o not in bins]
        if not missing:
            return b"".join(bins[o] for o in range(0, size, 90))
        ofs = missing[0]
    raise AssertionError("download did not complete")


def test_whole_file_byte_for_byte(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, paths = logs
    assert fetch(v, g, 1, 200_003) == paths[1].read_bytes()
    last = _download(v, g, 1, 200_003 - 200_003 % 90, 90, 5)
    assert [d.count for d in last] == [200_003 % 90]  # the last packet is short


def test_ranges_and_past_the_end(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, paths = logs
    raw = paths[0].read_bytes()
    d = _download(v, g, 0, 900, 180, 20)
    assert [(x.ofs, x.count) for x in d] == [(900, 90), (990, 10)]  # clipped at EOF (1000 bytes)
    assert bytes(d[1].data[:10]) == raw[990:] and bytes(d[1].data[10:]) == bytes(80)  # zero-filled
    d = _download(v, g, 0, 1000, 90, 20)
    assert [(x.ofs, x.count) for x in d] == [(1000, 0)]
    d = _download(v, g, 0, 50_000, 90, 20)
    assert [(x.ofs, x.count) for x in d] == [(50_000, 0)]
    d = _download(v, g, 7, 0, 90, 20)  # no such log
    assert [(x.id, x.count) for x in d] == [(7, 0)]


def test_new_request_replaces_and_end_stops(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, paths = logs
    v.mod.on_params()
    v.mod.links[0].set_budget(20_000, 2000)  # slow link: the transfer takes many runs
    g.send(M.MAVLink_log_request_data_message(1, 1, 1, 0, 0xFFFFFFFF))
    first = of_type(g.collect(v, 5), "LOG_DATA")
    assert first and max(d.ofs for d in first) < 100_000
    g.send(M.MAVLink_log_request_data_message(1, 1, 1, 180_000, 180))
    after = of_type(g.collect(v, 20), "LOG_DATA")
    assert sorted(d.ofs for d in after if d.ofs >= 180_000) == [180_000, 180_090]
    assert len([d for d in after if d.ofs < 180_000]) <= 25  # the old transfer stopped (in flight only)
    g.send(M.MAVLink_log_request_data_message(1, 1, 1, 0, 0xFFFFFFFF))
    g.collect(v, 2)
    g.send(M.MAVLink_log_request_end_message(1, 1))
    g.collect(v, 2)
    assert of_type(g.collect(v, 20), "LOG_DATA") == []


def test_within_the_link_budget(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, _ = logs
    budget = 0.8 * 57600 / 10  # what a 57600 radio gets
    v.mod.links[0].set_budget(budget, 600)
    g.collect(v, 100)  # let the streams settle
    g.send(M.MAVLink_log_request_data_message(1, 1, 1, 0, 0xFFFFFFFF))
    g.collect(v, 10)
    before = g.rx_bytes
    msgs = g.collect(v, 300)  # 3 s
    rate = (g.rx_bytes - before) / 3.0
    assert rate <= budget * 1.05
    assert len(of_type(msgs, "LOG_DATA")) * 90 > 0.5 * 3.0 * budget  # most of it is log data


def test_erase_keeps_the_active_log(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, paths = logs
    store.ACTIVE.add(paths[1])
    try:
        g.send(M.MAVLink_log_erase_message(1, 1))
        g.collect(v, 2)
        assert not paths[0].exists() and paths[1].exists()
    finally:
        store.ACTIVE.discard(paths[1])
    g.send(M.MAVLink_log_erase_message(1, 1))
    g.collect(v, 2)
    assert not paths[1].exists() and not paths[1].parent.exists()


def test_other_targets_ignored(logs: tuple[Vehicle, Gcs, list[Path]]) -> None:
    v, g, paths = logs
    g.send(M.MAVLink_log_erase_message(2, 1))
    g.send(M.MAVLink_log_request_list_message(1, 50, 0, 0xFFFF))
    assert of_type(g.collect(v, 5), "LOG_ENTRY") == []
    assert all(p.exists() for p in paths)


def test_a_failing_transfer_does_not_stop_the_streams(logs: tuple[Vehicle, Gcs, list[Path]],
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    v, g, _ = logs

    def boom(*_a: object) -> None:
        raise RuntimeError("disk gone")

    monkeypatch.setattr(v.mod.log_proto, "_send_data", boom)
    g.send(M.MAVLink_log_request_data_message(1, 1, 1, 0, 0xFFFFFFFF))
    msgs = g.collect(v, 150)
    assert v.mod.log_proto.errors == 1 and of_type(msgs, "HEARTBEAT")
    assert v.mod.log_proto._links[0].transfer is None
