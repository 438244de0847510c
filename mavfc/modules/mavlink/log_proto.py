"""Log download over MAVLink (LOG_REQUEST_LIST / LOG_ENTRY / LOG_REQUEST_DATA / LOG_DATA /
LOG_REQUEST_END / LOG_ERASE), as PX4's ``mavlink_log_handler`` serves QGroundControl's Analyze
view and MAVSDK's LogFiles plugin.

* LIST(start, end): one LOG_ENTRY per log in [start, end] clamped to the existing ids; ids are
  0-based and contiguous (MAVSDK refuses ``id >= num_logs``); no logs -> one LOG_ENTRY with
  ``id 0, num_logs 0``. ``size`` is exact (MAVSDK finishes when it has ``size`` bytes).
* DATA(id, ofs, count): LOG_DATA from ``ofs`` in steps of 90 bytes, ``count = min(90, left)``,
  until ``count`` bytes or the end of the file; ``ofs >= size`` -> one LOG_DATA with count 0. A new
  request replaces the one in progress (that is how clients re-request gaps).
* END: drop the transfer; ERASE: delete every log but the one being written (no reply).

Speed. LOG_DATA goes out at ``Priority.NORMAL``, i.e. only while the link's byte budget has
tokens (the budget refills on the wall clock), in bursts of up to ``MAX_FRAMES_PER_POLL`` frames
per MAVLink run: on UDP (2 MB/s budget by default) a 10 MB log takes about 6 s; on a 57600
radio it shares the ~4.6 kB/s budget with telemetry and never overruns it.
"""

from __future__ import annotations

import contextlib
import os
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavfc.log.store import LogEntry, LogStore
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import Link, Priority

CHUNK = 90
MAX_FRAMES_PER_POLL = 520  # one whole MAVSDK / QGC chunk (512 x 90 B) per run
_ZEROS = bytes(CHUNK)
IDS = (M.MAVLINK_MSG_ID_LOG_REQUEST_LIST, M.MAVLINK_MSG_ID_LOG_REQUEST_DATA, M.MAVLINK_MSG_ID_LOG_REQUEST_END,
       M.MAVLINK_MSG_ID_LOG_ERASE)


@dataclass
class _Transfer:
    link: Link
    entry: LogEntry
    fd: int
    ofs: int
    end: int  # exclusive
    block_ofs: int = -1
    block: bytes = b""
    zero_reply: bool = False  # ofs at/after EOF: one LOG_DATA with count 0

    def chunk(self, ofs: int) -> bytes:
        if not (self.block_ofs <= ofs and ofs + CHUNK <= self.block_ofs + len(self.block)):
            self.block_ofs = ofs
            self.block = os.pread(self.fd, CHUNK * 512, ofs)
        i = ofs - self.block_ofs
        return self.block[i:i + CHUNK]


@dataclass
class _Link:
    link: Link
    entries: deque[Any] = field(default_factory=deque)  # LOG_ENTRY messages still to send
    transfer: _Transfer | None = None


class LogProtocol:
    def __init__(self, store: LogStore | None, sysid: int, compid: int) -> None:
        self.store = store
        self.sysid, self.compid = sysid, compid
        self._links: dict[int, _Link] = {}
        self.sent_data = 0
        self.erased = 0
        self.errors = 0

    def _state(self, link: Link) -> _Link:
        st = self._links.get(link.link_id)
        if st is None:
            st = self._links[link.link_id] = _Link(link)
        return st

    def _for_us(self, msg: Any) -> bool:
        return msg.target_system in (0, self.sysid) and msg.target_component in (0, self.compid)

    # ------------------------------------------------------------------ incoming
    def handle(self, link: Link, msg: Any) -> bool:
        """One LOG_* message; False if it is not for us."""
        if not self._for_us(msg):
            return False
        mid = msg.get_msgId()
        if mid == M.MAVLINK_MSG_ID_LOG_REQUEST_LIST:
            self._list(link, msg.start, msg.end)
        elif mid == M.MAVLINK_MSG_ID_LOG_REQUEST_DATA:
            self._request(link, msg.id, msg.ofs, msg.count)
        elif mid == M.MAVLINK_MSG_ID_LOG_REQUEST_END:
            self._end(link)
        elif mid == M.MAVLINK_MSG_ID_LOG_ERASE:
            self._end(link)
            if self.store is not None:
                self.erased += self.store.erase_all()
        else:
            return False
        return True

    def _entries(self) -> list[LogEntry]:
        return self.store.entries() if self.store is not None else []

    def _list(self, link: Link, start: int, end: int) -> None:
        st = self._state(link)
        st.entries.clear()
        entries = self._entries()
        n = len(entries)
        if n == 0:
            st.entries.append(M.MAVLink_log_entry_message(0, 0, 0, 0, 0))
            return
        last = n - 1
        for e in entries[min(start, n):min(end, last) + 1]:
            st.entries.append(M.MAVLink_log_entry_message(e.id, n, last, e.time_utc & 0xFFFFFFFF,
                                                          e.size & 0xFFFFFFFF))

    def _request(self, link: Link, log_id: int, ofs: int, count: int) -> None:
        st = self._state(link)
        entries = self._entries()
        old = st.transfer
        if old is not None and old.entry.id == log_id and 0 <= log_id < len(entries) \
                and old.entry.path == entries[log_id].path:
            fd, entry = old.fd, old.entry  # the same file: keep it open across chunk requests
        else:
            self._end(link)
            if not 0 <= log_id < len(entries):  # no such log: "end of log" at once
                st.transfer = _Transfer(link, LogEntry(log_id, Path(), 0, 0), -1, ofs, ofs, zero_reply=True)
                return
            entry = entries[log_id]
            try:
                fd = os.open(entry.path, os.O_RDONLY)
            except OSError:
                st.transfer = _Transfer(link, entry, -1, ofs, ofs, zero_reply=True)
                return
        size = os.fstat(fd).st_size
        end = min(size, ofs + count)
        st.transfer = _Transfer(link, entry, fd, ofs, end, zero_reply=ofs >= size)

    def _end(self, link: Link) -> None:
        st = self._links.get(link.link_id)
        if st is None or st.transfer is None:
            return
        if st.transfer.fd >= 0:
            with contextlib.suppress(OSError):
                os.close(st.transfer.fd)
        st.transfer = None

    # ------------------------------------------------------------------ outgoing (each MAVLink run)
    def poll(self) -> None:
        """Called every MAVLink run; a failure ends that link's transfer, never the run."""
        for st in self._links.values():
            try:
                if st.entries:
                    self._send_entries(st)
                t = st.transfer
                if t is not None and (t.zero_reply or t.ofs < t.end):
                    self._send_data(t)
            except Exception:  # noqa: BLE001 - the streams after us must still go out
                self.errors += 1
                st.entries.clear()
                self._end(st.link)

    def _send_entries(self, st: _Link) -> None:
        while st.entries:
            if not st.link.send(st.entries[0], Priority.NORMAL):
                return
            st.entries.popleft()

    def _send_data(self, t: _Transfer) -> None:
        link = t.link
        if t.zero_reply:
            if link.send(M.MAVLink_log_data_message(t.entry.id, t.ofs, 0, _ZEROS), Priority.NORMAL):
                t.zero_reply = False
                t.end = t.ofs
            return
        for _ in range(MAX_FRAMES_PER_POLL):
            if t.ofs >= t.end:
                return
            n = min(CHUNK, t.end - t.ofs)
            try:
                data = t.chunk(t.ofs)[:n]
            except OSError:
                t.end = t.ofs
                return
            n = len(data)
            if n == 0:  # the file shrank (erased by hand)
                t.end = t.ofs
                return
            if not link.send(M.MAVLink_log_data_message(t.entry.id, t.ofs, n, data + _ZEROS[n:]),
                             Priority.NORMAL):
                return  # over budget: continue on the next run
            t.ofs += n
            self.sent_data += 1
