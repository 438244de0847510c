"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as PX4's ``mavlink_ftp`` serves it, over served roots only.

Clients: MAVSDK's Ftp plugin, pymavlink's ``mavftp`` (MAVProxy's ``ftp`` module), QGroundControl.

Payload (251 bytes): ``seq u16, session u8, opcode u8, size u8, req_opcode u8, burst_complete u8,
padding u8, offset u32, data[239]``. A reply carries ``seq + 1``, ``req_opcode`` = the request's
opcode and opcode ACK (128) or NAK (129); a NAK's data[0] is the error code (``size`` 1).

What a client sees:
* ``ListDirectory(path, offset)``: entries from index ``offset`` as ``F<name>\\t<size>\\0`` and
  ``D<name>\\0``, as many as fit; past the end -> NAK EOF.
* ``OpenFileRO`` -> session + file size (u32); ``ReadFile(session, offset, size)``;
  ``BurstReadFile`` streams ACKs from ``offset``, up to ``BURST_MAX_FRAMES`` of them or to EOF (the
  last one ``burst_complete``; the client asks again from there), at
  ``Priority.NORMAL`` so a burst never exceeds the link's byte budget: a burst frame that does
  not fit waits for the next MAVLink run.
* ``CreateFile`` (truncate) / ``OpenFileWO`` -> session; ``WriteFile(session, offset, data)``;
  ``TruncateFile(path, offset)``; ``RemoveFile``; ``CreateDirectory``; ``RemoveDirectory``;
  ``Rename("old\\0new")``; ``CalcFileCRC32`` -> u32 (PX4's ``crc32part``: reflected 0xEDB88320,
  initial 0, no final xor; MAVSDK's ``are_files_identical`` compares with the same sum);
  ``TerminateSession``; ``ResetSessions``.
* A retried request (same ``seq`` as the last one on that link) gets the cached reply again, so
  a lost ACK never makes a remove or a write happen twice (PX4 does the same).

Served roots. The file system a client sees is virtual: each root maps one client path (PX4's
``/fs/microsd/log`` for the logs, ``/state`` for parameters and missions) onto a directory; their
parent paths list as directories. A path with ``..``, a path outside every root, or one whose
real path (symlinks resolved) leaves its root is refused with NAK ``FailFileProtected``; so are
hidden files (the signing key: it lives in the state directory but must never leave the vehicle)
and removing or renaming the log being written.
"""

from __future__ import annotations

import contextlib
import os
import struct
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavfc.log.store import ACTIVE
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import Link, Priority

# opcodes
(OP_NONE, OP_TERMINATE_SESSION, OP_RESET_SESSIONS, OP_LIST_DIRECTORY, OP_OPEN_FILE_RO, OP_READ_FILE,
 OP_CREATE_FILE, OP_WRITE_FILE, OP_REMOVE_FILE, OP_CREATE_DIRECTORY, OP_REMOVE_DIRECTORY, OP_OPEN_FILE_WO,
 OP_TRUNCATE_FILE, OP_RENAME, OP_CALC_FILE_CRC32, OP_BURST_READ_FILE) = range(16)
OP_ACK, OP_NAK = 128, 129
# NAK error codes (data[0])
(ERR_NONE, ERR_FAIL, ERR_FAIL_ERRNO, ERR_INVALID_DATA_SIZE, ERR_INVALID_SESSION, ERR_NO_SESSIONS_AVAILABLE,
 ERR_EOF, ERR_UNKNOWN_COMMAND, ERR_FAIL_FILE_EXISTS, ERR_FAIL_FILE_PROTECTED, ERR_FILE_NOT_FOUND) = range(11)

HEADER = struct.Struct("<HBBBBBxI")  # 12 bytes
PAYLOAD_LEN = 251
MAX_DATA = PAYLOAD_LEN - HEADER.size  # 239
BURST_FRAMES_PER_POLL = 100  # per MAVLink run (100 Hz): ~2.4 MB/s ceiling; more overflows a Python client's socket
# Frames per BurstReadFile request: the last one carries burst_complete and the client asks for the
# next burst from where it got to (ArduPilot does the same; MAVSDK, QGC and mavftp all continue).
# Why not one burst to EOF: pymavlink's mavftp times a transfer out when it has *sent* nothing for
# idle_detection_time (3.7 s), so a long single burst on a slow or loaded link fails as
# RemoteReplyTimeout although every frame arrives.
BURST_MAX_FRAMES = 200  # ~48 kB per burst
IDS = (M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL,)


def px4_crc32(data: bytes, crc: int = 0) -> int:
    """PX4's ``crc32part`` (and MAVSDK's ``Crc32``): zlib's CRC-32 without the pre/post inversion."""
    return (zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF) & 0xFFFFFFFF


class Refused(Exception):
    """An operation refused with a NAK code (and nothing changed)."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


@dataclass(frozen=True)
class FtpConfig:
    """``roots``: client path -> directory, e.g. ``{"/fs/microsd/log": log_dir, "/state": state_dir}``.
    ``hidden``: files never listed, read, written or removed (the signing key). ``read_only``: client
    paths of roots that can be listed and read but not changed (the component metadata)."""

    roots: tuple[tuple[str, Path], ...]
    hidden: tuple[Path, ...] = ()
    read_only: tuple[str, ...] = ()

    def with_root(self, mount: str, directory: Path, read_only: bool = False) -> FtpConfig:
        """This configuration with one more root."""
        return FtpConfig(self.roots + ((mount, Path(directory)),), self.hidden,
                         self.read_only + ((mount,) if read_only else ()))

    @classmethod
    def for_vehicle(cls, log_dir: Path | str | None, state_dir: Path | str | None,
                    hidden: Iterable[Path | str | None] = ()) -> FtpConfig:
        roots = []
        if log_dir is not None:
            roots.append(("/fs/microsd/log", Path(log_dir)))
        if state_dir is not None:
            roots.append(("/state", Path(state_dir)))
        return cls(tuple(roots), tuple(Path(h) for h in hidden if h is not None))


@dataclass
class _Session:
    fd: int
    path: Path
    writable: bool
    link_id: int
    sid: int = 0
    burst: tuple[int, int, int, int, int] | None = None  # (seq, offset, chunk, target, frames left) while streaming


@dataclass
class _LinkState:
    last_request: bytes = b""  # the whole payload: a retry repeats it exactly (a new client's seq 0 does not)
    last_reply: Any = None


def _errno_code(exc: OSError) -> int:
    import errno
    if exc.errno == errno.ENOENT:
        return ERR_FILE_NOT_FOUND
    if exc.errno == errno.EEXIST:
        return ERR_FAIL_FILE_EXISTS
    if exc.errno in (errno.EACCES, errno.EPERM):
        return ERR_FAIL_FILE_PROTECTED
    return ERR_FAIL


class FtpServer:
    def __init__(self, config: FtpConfig | None, sysid: int, compid: int) -> None:
        self.config = config
        self.sysid, self.compid = sysid, compid
        self.roots = [(p.rstrip("/") or "/", d) for p, d in (config.roots if config else ())]
        self.sessions: dict[int, _Session] = {}  # by link id: one session per link, as PX4
        self._links: dict[int, _LinkState] = {}
        self._link_objs: dict[int, Link] = {}
        self.refused = 0
        self.errors = 0

    @property
    def enabled(self) -> bool:
        return bool(self.roots)

    # ------------------------------------------------------------------ paths
    def _resolve(self, raw: bytes) -> tuple[Path | None, list[str]]:
        """(real path, None) inside a root; (None, children) for a virtual parent directory."""
        text = raw.split(b"\0", 1)[0].decode("utf-8", "strict") if raw else ""
        parts = [p for p in text.split("/") if p not in ("", ".")]
        if ".." in parts:
            raise Refused(ERR_FAIL_FILE_PROTECTED)
        norm = "/" + "/".join(parts)
        for mount, directory in self.roots:
            if norm == mount or norm.startswith(mount + "/"):
                rel = norm[len(mount):].lstrip("/")
                base = directory.resolve()
                real = (base / rel).resolve() if rel else base
                if real != base and base not in real.parents:
                    raise Refused(ERR_FAIL_FILE_PROTECTED)  # a symlink out of the root
                if any(real == h.resolve() for h in self.config.hidden):  # type: ignore[union-attr]
                    raise Refused(ERR_FAIL_FILE_PROTECTED)
                return real, []
        children = sorted({m[len(norm):].lstrip("/").split("/")[0] for m, _ in self.roots
                           if m.startswith(norm.rstrip("/") + "/")})
        if not children:
            raise Refused(ERR_FAIL_FILE_PROTECTED if norm != "/" else ERR_FILE_NOT_FOUND)
        return None, children

    def _real(self, raw: bytes, writing: bool = False) -> Path:
        real, _ = self._resolve(raw)
        if real is None or (writing and any(real == d.resolve() for _, d in self.roots)):
            raise Refused(ERR_FAIL_FILE_PROTECTED)  # a virtual directory or a root itself
        if writing and any(real == d.resolve() or d.resolve() in real.parents
                           for m, d in self.roots if m in self.config.read_only):  # type: ignore[union-attr]
            raise Refused(ERR_FAIL_FILE_PROTECTED)  # a read-only root (the component metadata)
        return real

    def _not_active(self, path: Path) -> None:
        if any(path == a.resolve() for a in ACTIVE):
            raise Refused(ERR_FAIL_FILE_PROTECTED)

    # ------------------------------------------------------------------ incoming
    def handle(self, link: Link, msg: Any) -> bool:
        if msg.target_system not in (0, self.sysid) or msg.target_component not in (0, self.compid):
            return False
        if not self.enabled:
            return False  # no FTP: no reply at all (clients see the missing capability first)
        payload = bytes(msg.payload)
        if len(payload) < HEADER.size:
            return False
        seq, session, opcode, size, _req, _burst, offset = HEADER.unpack_from(payload)
        data = payload[HEADER.size:HEADER.size + min(size, MAX_DATA)]
        st = self._links.setdefault(link.link_id, _LinkState())
        self._link_objs[link.link_id] = link
        target = (msg.get_srcSystem(), msg.get_srcComponent())
        if payload == st.last_request and st.last_reply is not None and opcode != OP_BURST_READ_FILE:
            link.send(st.last_reply)  # a retry: the same answer, the operation is not repeated
            return True
        try:
            rsession, roffset, rdata = self._op(link, opcode, session, size, offset, data, seq, target)
            reply = self._frame(target, seq + 1, rsession, OP_ACK, opcode, roffset, rdata)
        except _NoReply:
            st.last_request, st.last_reply = b"", None
            return True
        except Refused as r:
            self.refused += 1
            reply = self._frame(target, seq + 1, session, OP_NAK, opcode, offset, bytes((r.code,)))
        except OSError as exc:
            self.refused += 1
            reply = self._frame(target, seq + 1, session, OP_NAK, opcode, offset, bytes((_errno_code(exc),)))
        except (UnicodeDecodeError, RuntimeError, ValueError):  # bad UTF-8, a symlink loop
            reply = self._frame(target, seq + 1, session, OP_NAK, opcode, offset, bytes((ERR_FAIL,)))
        st.last_request, st.last_reply = payload, reply
        link.send(reply)
        return True

    def _frame(self, target: tuple[int, int], seq: int, session: int, opcode: int, req: int, offset: int,
               data: bytes, burst_complete: int = 0) -> Any:
        hdr = HEADER.pack(seq & 0xFFFF, session & 0xFF, opcode, len(data), req, burst_complete, offset & 0xFFFFFFFF)
        payload = hdr + data + bytes(PAYLOAD_LEN - HEADER.size - len(data))
        return M.MAVLink_file_transfer_protocol_message(0, target[0], target[1], payload)

    def _session(self, sid: int, link: Link) -> _Session:
        s = self.sessions.get(link.link_id)
        if s is None or sid != s.sid:
            raise Refused(ERR_INVALID_SESSION)
        return s

    def _open(self, path: Path, flags: int, writable: bool, link: Link, sid: int) -> int:
        """One session per link, as PX4 has one per MAVLink instance; a second open is refused
        until it is terminated or reset. Its id is the one the open request carried: MAVSDK 4.1
        always uses 0 and ignores the id in the ACK, pymavlink's mavftp picks a new id after each
        session and expects it echoed (ArduPilot's behaviour); PX4 answers 0, which is what both
        send when they start."""
        if link.link_id in self.sessions:
            raise Refused(ERR_NO_SESSIONS_AVAILABLE)
        if path.is_dir():
            raise Refused(ERR_FAIL)
        fd = os.open(path, flags, 0o644)
        self.sessions[link.link_id] = _Session(fd, path, writable, link.link_id, sid)
        return sid

    def _close(self, link_id: int) -> None:
        s = self.sessions.pop(link_id, None)
        if s is not None:
            with contextlib.suppress(OSError):
                os.close(s.fd)

    def close(self) -> None:
        for link_id in list(self.sessions):
            self._close(link_id)

    def _op(self, link: Link, op: int, sid: int, size: int, offset: int, data: bytes, seq: int,
            target: tuple[int, int]) -> tuple[int, int, bytes]:
        """One request; returns (session, offset, data) of the ACK or raises Refused."""
        if op == OP_NONE:
            raise Refused(ERR_UNKNOWN_COMMAND)
        if op == OP_TERMINATE_SESSION:
            self._session(sid, link)
            self._close(link.link_id)
            return sid, 0, b""
        if op == OP_RESET_SESSIONS:
            self._close(link.link_id)
            return sid, 0, b""
        if op == OP_LIST_DIRECTORY:
            return sid, offset, self._list(data, offset)
        if op == OP_OPEN_FILE_RO:
            path = self._real(data)
            new = self._open(path, os.O_RDONLY, False, link, sid)
            return new, 0, struct.pack("<I", os.fstat(self.sessions[link.link_id].fd).st_size & 0xFFFFFFFF)
        if op in (OP_CREATE_FILE, OP_OPEN_FILE_WO):
            path = self._real(data, writing=True)
            self._not_active(path)
            flags = os.O_WRONLY | os.O_CREAT | (os.O_TRUNC if op == OP_CREATE_FILE else 0)
            return self._open(path, flags, True, link, sid), 0, b""
        if op == OP_READ_FILE:
            s = self._session(sid, link)
            chunk = os.pread(s.fd, min(size or MAX_DATA, MAX_DATA), offset)
            if not chunk:
                raise Refused(ERR_EOF)
            return sid, offset, chunk
        if op == OP_BURST_READ_FILE:
            s = self._session(sid, link)
            if offset >= os.fstat(s.fd).st_size:
                raise Refused(ERR_EOF)
            s.burst = (seq + 1, offset, min(size or MAX_DATA, MAX_DATA), (target[0] << 8) | target[1],
                       BURST_MAX_FRAMES)
            raise _NoReply
        if op == OP_WRITE_FILE:
            s = self._session(sid, link)
            if not s.writable:
                raise Refused(ERR_FAIL)
            if len(data) != size:
                raise Refused(ERR_INVALID_DATA_SIZE)
            os.pwrite(s.fd, data, offset)
            return sid, offset, b""
        if op == OP_REMOVE_FILE:
            path = self._real(data, writing=True)
            self._not_active(path)
            if path.is_dir():
                raise Refused(ERR_FAIL)
            os.unlink(path)
            return sid, 0, b""
        if op == OP_CREATE_DIRECTORY:
            os.mkdir(self._real(data, writing=True))
            return sid, 0, b""
        if op == OP_REMOVE_DIRECTORY:
            os.rmdir(self._real(data, writing=True))
            return sid, 0, b""
        if op == OP_TRUNCATE_FILE:
            path = self._real(data, writing=True)
            self._not_active(path)
            os.truncate(path, offset)
            return sid, 0, b""
        if op == OP_RENAME:
            old, _, new = data.partition(b"\0")
            src, dst = self._real(old, writing=True), self._real(new, writing=True)
            self._not_active(src)
            os.rename(src, dst)
            return sid, 0, b""
        if op == OP_CALC_FILE_CRC32:
            return sid, 0, struct.pack("<I", self._crc(self._real(data)))
        raise Refused(ERR_UNKNOWN_COMMAND)

    def _crc(self, path: Path) -> int:
        crc = 0
        with open(path, "rb") as f:
            while block := f.read(65536):
                crc = px4_crc32(block, crc)
        return crc

    def _list(self, raw: bytes, offset: int) -> bytes:
        real, children = self._resolve(raw)
        if real is None:
            entries = [f"D{c}" for c in children]
        else:
            if not real.is_dir():
                raise Refused(ERR_FILE_NOT_FOUND)
            hidden = {h.resolve() for h in self.config.hidden}  # type: ignore[union-attr]
            entries = []
            for e in sorted(os.scandir(real), key=lambda e: e.name):
                with contextlib.suppress(OSError):
                    p = Path(e.path).resolve()
                    if p in hidden or (p != real and real not in p.parents):
                        continue  # hidden, or a symlink out of the root: not shown
                    if e.is_dir():
                        entries.append(f"D{e.name}")
                    elif e.is_file():
                        entries.append(f"F{e.name}\t{e.stat().st_size}")
        if offset >= len(entries):
            raise Refused(ERR_EOF)
        out = b""
        for text in entries[offset:]:
            item = text.encode("utf-8", "replace") + b"\0"
            if len(out) + len(item) > MAX_DATA:
                break
            out += item
        return out

    # ------------------------------------------------------------------ bursts (each MAVLink run)
    def poll(self) -> None:
        for s in list(self.sessions.values()):
            if s.burst is None:
                continue
            link = self._link_objs.get(s.link_id)
            if link is None:
                s.burst = None
                continue
            try:
                self._burst(s.sid, s, link)
            except OSError:
                self.errors += 1
                s.burst = None

    def _burst(self, sid: int, s: _Session, link: Link) -> None:
        assert s.burst is not None
        seq, offset, chunk, tgt, left = s.burst
        target = (tgt >> 8, tgt & 0xFF)
        size = os.fstat(s.fd).st_size
        for _ in range(BURST_FRAMES_PER_POLL):
            if offset >= size:
                s.burst = None
                return
            data = os.pread(s.fd, chunk, offset)
            if not data:
                s.burst = None
                return
            last = offset + len(data) >= size or left <= 1  # EOF, or the end of this burst
            frame = self._frame(target, seq, sid, OP_ACK, OP_BURST_READ_FILE, offset, data, int(last))
            if not link.send(frame, Priority.NORMAL):
                break  # over budget: the rest on a later run
            seq, offset, left = seq + 1, offset + len(data), left - 1
            if last:
                s.burst = None
                return
        s.burst = (seq, offset, chunk, tgt, left)


class _NoReply(Refused):
    """A burst's replies come from :meth:`FtpServer.poll`, not from the request."""

    def __init__(self) -> None:
        super().__init__(ERR_NONE)
