"""The log writer's deferred runs: packed on the writer thread, in order, within the buffer's bound."""

from __future__ import annotations

import threading
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from mavfc.log import ulog
from mavfc.log.topics import fields
from mavfc.log.ulog import Format
from mavfc.log.writer import LogWriter

FMT = Format("t", fields("uint64_t timestamp;float x"))
WHEN = datetime(2026, 12, 22, 9, 0, 0, tzinfo=timezone.utc)


def _open(tmp_path: Path, capacity: int = 4096) -> LogWriter:
    w = LogWriter(capacity)
    w.open(tmp_path, WHEN, lambda: ulog.header(0), flat=True)
    return w


def test_deferred_runs_are_packed_on_the_writer_thread_in_order(tmp_path: Path) -> None:
    w = _open(tmp_path)
    threads: list[str] = []
    pack = FMT.packer(0)

    def emit(m: Any) -> bytes:
        threads.append(threading.current_thread().name)
        return pack(m[0], m[1])

    size = FMT.message_size
    text = ulog.logging(6, 5, "between")
    assert w.write_deferred([(emit, (1, 0.5)), text, (emit, (2, 1.5))], 2 * size + len(text))
    assert w.write_deferred([(emit, (3, 2.5))], size)
    assert threads == []  # nothing packed by the caller (the control thread)
    w.shutdown()
    assert threads == ["mavfc-log-writer"] * 3
    data = (tmp_path / "2026-12-22_09_00_00.ulg").read_bytes()
    assert data == ulog.header(0) + pack(1, 0.5) + text + pack(2, 1.5) + pack(3, 2.5)
    assert w.queued_bytes == 0 and w.pack_errors == 0


def test_a_record_that_cannot_be_packed_loses_its_message_only(tmp_path: Path) -> None:
    w = _open(tmp_path)
    pack = FMT.packer(0)

    def emit(m: Any) -> bytes:
        return pack(*m)  # a wrong-length record raises struct.error

    size = FMT.message_size
    assert w.write_deferred([(emit, (1, 0.5)), (emit, (2,)), (emit, (3, 1.0))], 3 * size)
    w.shutdown()
    data = (tmp_path / "2026-12-22_09_00_00.ulg").read_bytes()
    assert data == ulog.header(0) + pack(1, 0.5) + pack(3, 1.0)
    assert w.pack_errors == 1 and w.queued_bytes == 0  # the bound's accounting is whole again


def test_a_full_buffer_refuses_the_whole_run_and_records_a_dropout(tmp_path: Path) -> None:
    w = LogWriter(100)
    gate = threading.Event()
    drain = w._drain
    w._drain = lambda: (gate.wait(), drain())  # type: ignore[method-assign]  # a stalled disk
    w.open(tmp_path, WHEN, lambda: ulog.header(0), flat=True)
    pack = FMT.packer(0)
    size = FMT.message_size
    run = [(lambda m: pack(*m), (k, 0.0)) for k in range(4)]
    assert size == 17 and w.write_deferred(run, 4 * size)  # 68 bytes fit in 100
    assert not w.write_deferred(run, 4 * size)  # 136 would not: none of it is queued
    assert w.dropouts == 1 and w.dropped_bytes == 4 * size and w.queued_bytes == 4 * size
    gate.set()
    w.shutdown()
