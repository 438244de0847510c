"""A bounded log buffer filled on the control thread and written to disk by a writer thread.

Why a thread (the rest of mavfc is single-threaded on purpose): a file write can stall for tens
to hundreds of milliseconds (SD-card garbage collection on a Raspberry Pi, page-cache writeback,
``fsync``), and the inner loop has 4 ms. PX4's logger has a writer thread for the same reason.
The control thread only appends finished ``bytes`` messages to a ``deque`` (atomic under the
GIL, no lock) and counts them; the writer thread joins and writes them in chunks and releases the
GIL inside ``os.write`` / ``os.fsync``, so the control loop keeps running while the disk is slow.

Bounded: when more than ``capacity_bytes`` are queued (the disk fell behind), new messages are
dropped, and the gap is recorded as a ULog dropout (``O``) message, with its duration on the
control clock, as soon as there is room again. Each counter is written by one thread only
(``queued`` = enqueued - dequeued), so no lock is needed on the fast path either.

Crash safety: chunks go to the kernel with ``os.write`` at least every ``flush_interval_s``, and
``fsync`` runs every ``fsync_interval_s``. A killed process therefore loses at most what was still
queued; everything before is whole ULog messages (a reader tolerates a truncated last message),
with a sync (``S``) message every second so a reader can resynchronise after a damaged region.
"""

from __future__ import annotations

import atexit
import os
import threading
import time
import weakref
from collections import deque
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

from mavfc.log import store, ulog


class _Open:
    __slots__ = ("log_dir", "when", "definitions", "flat")

    def __init__(self, log_dir: Path, when: datetime, definitions: Callable[[], bytes], flat: bool) -> None:
        self.log_dir, self.when, self.definitions, self.flat = log_dir, when, definitions, flat


class _Close:
    __slots__ = ()


def log_path(log_dir: Path, when: datetime, flat: bool = False) -> Path:
    """``log_dir/2026-12-15/19_42_07.ulg`` (PX4's layout) or ``log_dir/2026-12-15_19_42_07.ulg``;
    a ``_1``, ``_2``... suffix if that second is taken."""
    stem = when.strftime("%H_%M_%S")
    base = log_dir / when.strftime("%Y-%m-%d")
    if flat:
        base, stem = log_dir, when.strftime("%Y-%m-%d_") + stem
    path = base / f"{stem}.ulg"
    n = 0
    while path.exists():
        n += 1
        path = base / f"{stem}_{n}.ulg"
    return path


def _shutdown_at_exit(ref: weakref.ref[LogWriter]) -> None:
    w = ref()
    if w is not None:
        w.shutdown(2.0)


class LogWriter:
    """One writer thread; logs are opened and closed in order through the same queue as the data,
    so a new flight's file never receives the end of the previous one."""

    def __init__(self, capacity_bytes: int = 256 * 1024, flush_interval_s: float = 0.05,
                 fsync_interval_s: float = 1.0, sync_interval_s: float = 1.0) -> None:
        self.capacity_bytes = int(capacity_bytes)
        self.flush_interval_s = flush_interval_s
        self.fsync_interval_s = fsync_interval_s
        self.sync_interval_s = sync_interval_s
        self._q: deque[bytes | tuple[int, list[Any]] | _Open | _Close] = deque()
        self._enq = 0  # bytes enqueued (control thread only)
        self._deq = 0  # bytes written (writer thread only)
        self._wake = threading.Event()
        self._stop = False
        self._thread: threading.Thread | None = None
        self.now_us = 0  # the control clock, set by the logger once per run (dropout durations)
        self._drop_start_us: int | None = None
        self.dropped_bytes = 0
        self.dropouts = 0
        self.written_bytes = 0
        self.write_errors = 0
        self.pack_errors = 0
        self.path: Path | None = None  # the file being written (set by the writer thread)
        self.closed_paths: list[Path] = []
        self._fd: int | None = None
        self.active = False  # a log is open on the control side (between open() and close())
        self._kicked = False
        # Lockstep simulation and replay: wait for the writer instead of dropping when the buffer is
        # full. Their time is virtual, so waiting costs the flight nothing, and a replay needs every
        # sample (a dropped IMU sample makes the replayed estimate differ from the flight's).
        self.lossless = False
        self.lossless_timeout_s = 5.0  # a stuck disk still drops, after this long

    # ------------------------------------------------------------------ control thread
    def open(self, log_dir: Path, when: datetime, definitions: Callable[[], bytes], flat: bool = False) -> None:
        """Start a new log. ``definitions`` builds the header and definitions on the writer thread
        (hundreds of parameters: too slow for a control tick)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="mavfc-log-writer", daemon=True)
            self._thread.start()
            ref = weakref.ref(self)
            atexit.register(_shutdown_at_exit, ref)  # a normal exit finishes the file too
        self._drop_start_us = None
        self._q.append(_Open(Path(log_dir), when, definitions, flat))
        self.active = True
        self._wake.set()

    def write(self, msg: bytes) -> bool:
        """The fast path: queue one finished ULog message. False = dropped (buffer full)."""
        n = len(msg)
        if self._enq - self._deq + n > self.capacity_bytes and not self._wait_for_space(n):
            return self._drop(n)
        if self._drop_start_us is not None:
            self._end_dropout()
        self._q.append(msg)
        self._enq += n
        return True

    def write_many(self, msgs: list[bytes]) -> bool:
        """The fast path, batched: queue one run's messages (all or, when full, none)."""
        n = sum(map(len, msgs))
        queued = self._enq - self._deq
        if queued + n > self.capacity_bytes and not self._wait_for_space(n):
            return self._drop(n)
        if self._drop_start_us is not None:
            self._end_dropout()
        self._q.extend(msgs)
        self._enq += n
        if queued > self._kick_bytes and not self._kicked:
            self._kicked = True  # the buffer fills faster than the flush interval: wake the writer now
            self._wake.set()
        return True

    def write_deferred(self, items: list[Any], n: int) -> bool:
        """The logger's fast path: queue one run's messages, packed later on the writer thread.
        Each item is a finished message (``bytes``) or ``(emit, record)``, where ``emit(record)``
        is the message and ``n`` the total size of them all (the emitters' sizes are fixed, so the
        buffer's bound holds without packing here). The records are immutable bus records, so the
        writer thread packing them later reads what was published, not a later value. All or, when
        full, none."""
        queued = self._enq - self._deq
        if queued + n > self.capacity_bytes and not self._wait_for_space(n):
            return self._drop(n)
        if self._drop_start_us is not None:
            self._end_dropout()
        self._q.append((n, items))
        self._enq += n
        if queued > self._kick_bytes and not self._kicked:
            self._kicked = True
            self._wake.set()
        return True

    def _drop(self, n: int) -> bool:
        """Count ``n`` refused bytes; the first refusal of a run opens a dropout (and wakes the
        writer, whose drain ends it). Always False, the fast path's answer."""
        self.dropped_bytes += n
        if self._drop_start_us is None:
            self._drop_start_us = self.now_us
            self.dropouts += 1
            self._wake.set()
        return False

    def _end_dropout(self) -> None:
        """The first message accepted after a dropout records its length, as PX4's logger does."""
        ms = max(1, (self.now_us - self._drop_start_us) // 1000)  # type: ignore[operator]
        self._drop_start_us = None
        o = ulog.dropout(ms)
        self._q.append(o)
        self._enq += len(o)

    def _wait_for_space(self, n: int) -> bool:
        """Lossless mode only: block until ``n`` more bytes fit, or the queue is empty (an oversized
        batch), and return True; False after the timeout."""
        if not self.lossless:
            return False
        deadline = time.monotonic() + self.lossless_timeout_s
        while self._enq - self._deq > max(0, self.capacity_bytes - n):
            if time.monotonic() >= deadline:
                return False
            self._wake.set()
            time.sleep(0.001)
        return True

    def close(self) -> None:
        """End the current log (the writer drains it, fsyncs and closes the file)."""
        if self.active:
            self._q.append(_Close())
            self.active = False
            self._wake.set()

    @property
    def _kick_bytes(self) -> int:
        return self.capacity_bytes // 4

    @property
    def queued_bytes(self) -> int:
        return self._enq - self._deq

    def shutdown(self, timeout_s: float = 5.0) -> None:
        """Close the log, drain everything and stop the thread (process exit, reboot)."""
        self.close()
        self._stop = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until everything queued so far is on disk (tests, shutdown)."""
        deadline = time.monotonic() + timeout_s
        while self._q and time.monotonic() < deadline:
            self._wake.set()
            time.sleep(0.002)
        return not self._q

    # ------------------------------------------------------------------ writer thread
    def _run(self) -> None:
        last_fsync = last_sync = time.monotonic()
        while True:
            self._wake.wait(self.flush_interval_s)
            self._wake.clear()
            self._kicked = False
            stop = self._stop
            self._drain()
            now = time.monotonic()
            if self._fd is not None:
                if now - last_sync >= self.sync_interval_s:
                    last_sync = now
                    self._write_raw(ulog.sync())
                if now - last_fsync >= self.fsync_interval_s:
                    last_fsync = now
                    self._fsync()
            if stop and not self._q:
                self._close_file()
                return

    def _drain(self) -> None:
        chunk: list[bytes] = []
        size = 0
        q = self._q
        packed = 0
        while q:
            item = q.popleft()
            if type(item) is bytes:
                chunk.append(item)
                size += len(item)
                if size >= 65536:
                    self._flush_chunk(chunk, size)
                    chunk, size = [], 0
                continue
            if type(item) is tuple:  # a deferred run: pack it here, off the control thread
                n, items = item
                got = self._pack(items, chunk)
                self._deq += n - got  # counted as n when queued; what packs is counted with its chunk
                size += got
                packed += len(items)
                if packed >= 64:
                    packed = 0
                    if self._enq - self._deq < self._kick_bytes:
                        # Hand the GIL back every 64 messages (tens of microseconds): a control thread
                        # that wakes for its tick waits no longer than that, not for the whole backlog
                        # (CPython lets a thread that does not yield keep the GIL for 5 ms). Behind by
                        # more than a quarter of the buffer (a simulation running faster than real
                        # time keeps the GIL busy), catch up instead: yielding then would starve the
                        # writer into dropouts.
                        time.sleep(0)
                if size >= 65536:
                    self._flush_chunk(chunk, size)
                    chunk, size = [], 0
                continue
            self._flush_chunk(chunk, size)
            chunk, size = [], 0
            if isinstance(item, _Open):
                self._close_file()
                self._open_file(item)
            else:
                self._close_file()
        self._flush_chunk(chunk, size)

    def _pack(self, items: list[Any], chunk: list[bytes]) -> int:
        """Pack a deferred run into ``chunk``; returns the bytes added. An emitter that raises
        (a record the table cannot encode) loses its message, counted in ``pack_errors``, and
        never the writer thread."""
        size = 0
        for it in items:
            if type(it) is bytes:
                data = it
            else:
                try:
                    data = it[0](it[1])
                except Exception:  # noqa: BLE001 - the writer thread must outlive a bad record
                    self.pack_errors += 1
                    continue
            chunk.append(data)
            size += len(data)
        return size

    def _flush_chunk(self, chunk: list[bytes], size: int) -> None:
        if not chunk:
            return
        self._write_raw(b"".join(chunk))
        self._deq += size

    def _write_raw(self, data: bytes) -> None:
        if self._fd is None:
            return  # no file (open failed): the data is discarded, counted as written errors
        try:
            view = memoryview(data)
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
            self.written_bytes += len(data)
        except OSError:
            self.write_errors += 1

    def _open_file(self, op: _Open) -> None:
        try:
            path = log_path(op.log_dir, op.when, op.flat)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            self.path = path
            store.ACTIVE.add(path)
            self._write_raw(op.definitions())
        except Exception:  # noqa: BLE001 - a full or read-only disk must not stop the vehicle
            self.write_errors += 1
            self._fd = None

    def _fsync(self) -> None:
        if self._fd is not None:
            try:
                os.fsync(self._fd)
            except OSError:
                self.write_errors += 1

    def _close_file(self) -> None:
        if self._fd is None:
            return
        self._fsync()
        os.close(self._fd)
        self._fd = None
        if self.path is not None:
            self.closed_paths.append(self.path)
            store.ACTIVE.discard(self.path)
