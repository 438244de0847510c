"""MAVLink transports: one UDP socket per peer on a fixed local port, and a serial port.

Each link owns its own pymavlink parser and its own packers (one per source component, because
MAVLink sequence numbers are per component), counts what it receives and sends, and meters its
output through a token bucket so a 57600-baud telemetry radio is never overrun.

Design points, each for a reason:

* **UDP: one datagram, one parse.** A truncated or corrupt datagram is discarded whole and the
  parser is reset, so bad bytes can never glue onto the next datagram and wedge the link.
* **UDP: fixed local port, learned peers.** MAVSDK and QGroundControl learn *our* address from our
  packets and reply to it, so the local port must not change. We send to the configured default
  remote until someone writes to us, then to everyone who wrote within ``peer_timeout_s``
  (PX4 SITL behaviour: bind 18570+N send 14550; bind 14580+N send 14540+N).
* **Serial: a byte stream.** The parser keeps its state between reads and pymavlink's robust
  mode skips garbage up to the next start byte, so the link resynchronises by itself.
  Writes are non-blocking ``os.write`` calls with a small backlog for partial writes: a frame is
  never cut in the middle (that would corrupt the stream), and a full backlog drops whole frames.
* **Budget.** ``Priority.ALWAYS`` (heartbeat, command acks, replies) is always sent and may drive
  the bucket negative; ``Priority.NORMAL`` (telemetry streams) is sent only when tokens cover the
  frame. The long-run byte rate is therefore bounded by the budget as long as replies alone fit.
"""

from __future__ import annotations

import contextlib
import errno
import os
import socket
from dataclasses import dataclass, fields
from enum import IntEnum
from typing import Any

from mavfc.clock import Clock, WallClock
from mavfc.mavlink_dialect import mavlink

MAX_DATAGRAM = 65535
MAX_FRAME = 280  # MAVLink 2 header + 255 payload + CRC + signature


class Priority(IntEnum):
    NORMAL = 0  # skipped when the link budget is exhausted
    ALWAYS = 1  # sent regardless (consumes budget, may go into debt)


@dataclass(slots=True)
class LinkStats:
    rx_bytes: int = 0
    rx_packets: int = 0
    rx_errors: int = 0  # bad CRC, bad length, truncated frames, garbage runs, exceptions in parsing
    rx_garbage_bytes: int = 0  # bytes skipped while looking for a start byte
    rx_unknown: int = 0  # well-formed frames of message ids our dialect does not know
    rx_lost: int = 0  # gaps in the senders' sequence numbers
    rx_signature_refused: int = 0  # unsigned where signing is required, bad signature, replayed
    tx_bytes: int = 0
    tx_packets: int = 0
    tx_errors: int = 0  # socket / tty errors
    tx_skipped: int = 0  # frames not sent because of the budget or a full backlog

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class _Parser(mavlink.MAVLink):  # type: ignore[misc,name-defined]
    """pymavlink's parser, with one fix to its signature check: pymavlink records a stream's
    timestamp *before* it verifies the signature, so one forged frame with a far-future timestamp
    would make every genuine frame of that stream look like a replay. The spec says never to update
    from a badly signed packet; here a failed check leaves the replay table as it was."""

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:  # noqa: N803
        key = (msgbuf[-13], srcSystem, srcComponent)
        table = self.signing.stream_timestamps
        before = table.get(key)
        ok = bool(super().check_signature(msgbuf, srcSystem, srcComponent))
        if not ok:
            if before is None:
                table.pop(key, None)
            else:
                table[key] = before
        return ok


def _new_parser(signing: Any) -> Any:
    mav = _Parser(None, 0, 0)
    mav.robust_parsing = True  # return BAD_DATA objects instead of raising on garbage
    mav.signing = signing
    return mav


class Link:
    """Common part of every transport: parser, packers, counters and the byte budget."""

    kind = "link"

    def __init__(self, name: str, budget_bytes_s: float, burst_bytes: float, profile: str) -> None:
        self.name = name
        self.profile = profile
        self.link_id = -1  # set by the module
        self.stats = LinkStats()
        self.budget_bytes_s = float(budget_bytes_s)
        self.burst_bytes = float(max(burst_bytes, MAX_FRAME))
        self.param_rate_hz = 500.0  # PARAM_VALUE burst rate during a list download
        self._tokens = self.burst_bytes
        self._last_refill_us: int | None = None
        self._sysid = 1
        self._compid = 1
        self._packers: dict[int, Any] = {}
        self.signing = mavlink.MAVLinkSigning()  # shared by the parser and the packers (see signing.py)
        self.secure = False  # a trusted wire (USB): may carry SETUP_SIGNING, unsigned input per policy
        self.require_signing: bool | None = None  # None: MAV_SIGN_CFG decides for this link
        self.rx_secure = False  # the message being handled came from a secure source
        self._parser = _new_parser(self.signing)
        self._last_seq: dict[tuple[int, int], int] = {}
        self.wall: Clock = WallClock()
        self.gcs_last_heartbeat_us: int | None = None  # wall time of the last GCS heartbeat here
        self.blocked = False  # the last send() was refused by the budget

    # ------------------------------------------------------------------ identity and budget
    def set_identity(self, sysid: int, compid: int) -> None:
        self._sysid, self._compid = int(sysid), int(compid)
        self._packers.clear()

    def set_budget(self, budget_bytes_s: float, burst_bytes: float | None = None) -> None:
        self.budget_bytes_s = float(budget_bytes_s)
        if burst_bytes is not None:
            self.burst_bytes = float(max(burst_bytes, MAX_FRAME))
        self._tokens = min(self._tokens, self.burst_bytes)

    def refill(self, now_us: int) -> None:
        """Add the tokens earned since the last call (wall time: the wire runs in real time)."""
        last = self._last_refill_us
        self._last_refill_us = now_us
        if last is None or now_us <= last:
            return
        self._tokens = min(self.burst_bytes, self._tokens + self.budget_bytes_s * (now_us - last) * 1e-6)

    def can_send(self, nbytes: int) -> bool:
        return self._tokens >= nbytes

    @property
    def tokens(self) -> float:
        return self._tokens

    def _packer(self, compid: int) -> Any:
        p = self._packers.get(compid)
        if p is None:
            p = self._packers[compid] = mavlink.MAVLink(None, self._sysid, compid)
            p.signing = self.signing
        return p

    # ------------------------------------------------------------------ sending
    def send(self, msg: Any, priority: Priority = Priority.ALWAYS, compid: int | None = None) -> bool:
        """Pack ``msg`` from (sysid, compid) and send it. Returns False when it was not sent."""
        self.blocked = False
        if not self.is_open():
            self.stats.tx_skipped += 1
            return False
        packer = self._packer(self._compid if compid is None else compid)
        try:
            buf = msg.pack(packer)
        except Exception:  # noqa: BLE001 - a field out of range must cost one frame, not the run
            self.stats.tx_errors += 1
            return False
        n = len(buf) * self._fanout()
        if n == 0:
            return False
        if priority is Priority.NORMAL and self._tokens < n:
            self.stats.tx_skipped += 1
            self.blocked = True  # over budget: the caller may retry on a later run
            return False
        if not self._write(buf):
            return False
        packer.seq = (packer.seq + 1) & 0xFF
        self._tokens -= n
        self.stats.tx_packets += 1
        self.stats.tx_bytes += n
        return True

    def _fanout(self) -> int:
        """How many copies a send produces (UDP sends to every live peer)."""
        return 1

    def _write(self, buf: bytes) -> bool:
        raise NotImplementedError

    # ------------------------------------------------------------------ receiving
    def poll(self, max_bytes: int = 65536) -> list[Any]:
        """Every complete, valid message received since the last call (non-blocking, bounded)."""
        raise NotImplementedError

    def _reset_parser(self) -> None:
        self._parser = _new_parser(self.signing)

    def _parse(self, data: bytes) -> list[Any]:
        """Parse ``data`` message by message. When a frame fails (bad CRC / length), its first byte
        was probably a stray start byte inside garbage: the parser restarts one byte later, so a
        real frame hidden in the bogus frame's span is not lost (pymavlink alone would skip the
        whole span). The same is done for frames of unknown id (no CRC check is possible), which
        is what a stray start byte usually decodes to; the price is that a genuine message from a
        foreign dialect is also counted as garbage."""
        st = self.stats
        st.rx_bytes += len(data)
        out: list[Any] = []
        try:
            m = self._parser.parse_char(data)
            rescans = 0
            while m is not None:
                t = m.get_type()
                rescan = False
                if t == "BAD_DATA":
                    st.rx_errors += 1
                    if getattr(m, "reason", "") == "Invalid signature":
                        st.rx_signature_refused += 1  # a whole, well-formed frame: no rescan
                    elif getattr(m, "reason", "") == "Bad prefix":
                        st.rx_garbage_bytes += len(m.data)
                    else:
                        rescan = True
                elif t.startswith("UNKNOWN_"):
                    st.rx_unknown += 1
                    rescan = self.RESCAN_UNKNOWN
                else:
                    self._accept(m, out)
                if rescan and rescans < 512:
                    rescans += 1
                    p = self._parser
                    rest = bytes(m.get_msgbuf())[1:] + bytes(p.buf[p.buf_index:])
                    self._reset_parser()
                    m = self._parser.parse_char(rest)
                else:
                    m = self._parser.parse_char(b"")
        except Exception:  # noqa: BLE001 - whatever pymavlink throws on hostile input, we go on
            st.rx_errors += 1
            self._reset_parser()
        return out

    RESCAN_UNKNOWN = True

    def _accept(self, m: Any, out: list[Any]) -> None:
        st = self.stats
        st.rx_packets += 1
        key = (m.get_srcSystem(), m.get_srcComponent())
        seq = m.get_seq()
        last = self._last_seq.get(key)
        if last is not None:
            gap = (seq - last - 1) & 0xFF
            if gap < 128:  # larger jumps are restarts / reordering, not loss
                st.rx_lost += gap
        self._last_seq[key] = seq
        m.rx_secure = self.rx_secure  # the handlers' view of where it came from (SETUP_SIGNING)
        out.append(m)

    # ------------------------------------------------------------------ lifecycle
    def is_open(self) -> bool:
        return True

    def close(self) -> None:
        """Release the OS resource."""

    def describe(self) -> str:
        return self.name


class UdpLink(Link):
    """One non-blocking UDP socket bound to a fixed local port, for one peer (or a few)."""

    kind = "udp"

    def __init__(self, bind_port: int, remote: tuple[str, int] | None = None, bind_host: str = "0.0.0.0",
                 *, name: str | None = None, profile: str = "normal", budget_bytes_s: float = 2_000_000.0,
                 peer_timeout_s: float = 10.0, max_peers: int = 8) -> None:
        super().__init__(name or f"udp:{bind_port}", budget_bytes_s, budget_bytes_s * 0.05, profile)
        self.remote = remote
        self.peer_timeout_us = int(peer_timeout_s * 1e6)
        self.max_peers = max_peers
        self.peers: dict[tuple[str, int], int] = {}  # address -> wall time of its last valid packet
        self._sock: socket.socket | None = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((bind_host, int(bind_port)))
        except OSError:
            self._sock.close()
            raise
        self._sock.setblocking(False)
        self.local_address: tuple[str, int] = self._sock.getsockname()

    @property
    def local_port(self) -> int:
        return self.local_address[1]

    def is_open(self) -> bool:
        return self._sock is not None

    def destinations(self) -> list[tuple[str, int]]:
        now = self.wall.now_us()
        if self.peers:
            for addr, t in list(self.peers.items()):
                if now - t > self.peer_timeout_us:
                    del self.peers[addr]
        if self.peers:
            return list(self.peers)
        return [self.remote] if self.remote is not None else []

    def _fanout(self) -> int:
        self._dests = self.destinations()
        return len(self._dests)

    def _write(self, buf: bytes) -> bool:
        sent = False
        assert self._sock is not None
        for d in self._dests:
            try:
                self._sock.sendto(buf, d)
                sent = True
            except BlockingIOError:
                self.stats.tx_skipped += 1
            except OSError:  # unreachable host, no route, ...: count and go on
                self.stats.tx_errors += 1
        return sent

    def poll(self, max_bytes: int = 65536) -> list[Any]:
        out: list[Any] = []
        if self._sock is None:
            return out
        budget = max_bytes
        while budget > 0:
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ECONNREFUSED reported from an earlier send
                self.stats.rx_errors += 1
                continue
            budget -= len(data)
            self.rx_secure = self.secure or addr[0].startswith("127.")  # this host: as trusted as a cable
            msgs = self._parse(data)
            if self._parser.buf_len() > 0:  # a frame cut short by the end of the datagram
                self.stats.rx_errors += 1
                self._reset_parser()
            if msgs:
                self._learn(addr)
                out.extend(msgs)
        return out

    def _learn(self, addr: tuple[str, int]) -> None:
        if addr not in self.peers and len(self.peers) >= self.max_peers:
            oldest = min(self.peers, key=self.peers.__getitem__)
            del self.peers[oldest]
        self.peers[addr] = self.wall.now_us()

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def describe(self) -> str:
        r = f" -> {self.remote[0]}:{self.remote[1]}" if self.remote else ""
        return f"udp {self.local_address[0]}:{self.local_port}{r} ({self.profile})"


class SerialLink(Link):
    """A serial port (telemetry radio, USB, UART) through pyserial, non-blocking."""

    kind = "serial"
    BACKLOG_MAX = 2048  # bytes of partially written frames we keep before dropping new frames

    def __init__(self, device: str, baud: int = 57600, *, name: str | None = None, profile: str = "serial",
                 budget_bytes_s: float | None = None, reopen_s: float = 1.0) -> None:
        # 10 bits per byte on the wire (8N1); keep 20% headroom for the radio's own framing and the
        # peer's traffic (half-duplex radios share the air time).
        budget = 0.8 * baud / 10.0 if budget_bytes_s is None else budget_bytes_s
        super().__init__(name or f"serial:{device}", budget, max(300.0, budget * 0.1), profile)
        self.device = device
        self.baud = int(baud)
        self.param_rate_hz = max(5.0, 0.5 * budget / 37.0)  # half the budget for a param download
        self.reopen_us = int(reopen_s * 1e6)
        self._port: Any = None
        self._fd: int | None = None
        self._backlog = bytearray()
        self._next_open_us = 0
        self.open_error = ""
        self._open()

    def _open(self) -> None:
        import serial  # pyserial; imported here so UDP-only setups do not need it at import

        try:
            self._port = serial.Serial(self.device, self.baud, timeout=0, write_timeout=0)
            self._fd = self._port.fileno() if hasattr(self._port, "fileno") else None
            self._reset_parser()
            self._backlog.clear()
            self.open_error = ""
        except (OSError, ValueError, serial.SerialException) as exc:
            self._port = None
            self._fd = None
            self.open_error = str(exc)

    def is_open(self) -> bool:
        if self._port is None:
            now = self.wall.now_us()
            if now >= self._next_open_us:
                self._next_open_us = now + self.reopen_us
                self._open()
        return self._port is not None

    def _fail(self) -> None:
        self.stats.tx_errors += 1
        with contextlib.suppress(Exception):
            self._port.close()
        self._port = None
        self._fd = None
        self._next_open_us = self.wall.now_us() + self.reopen_us

    def _flush_backlog(self) -> bool:
        while self._backlog:
            try:
                if self._fd is not None:
                    n = os.write(self._fd, self._backlog)
                else:  # pragma: no cover - platforms without a file descriptor
                    n = self._port.write(bytes(self._backlog)) or 0
            except BlockingIOError:
                return False
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EINTR):
                    return False
                self._fail()
                return False
            if n <= 0:
                return False
            del self._backlog[:n]
        return True

    def _write(self, buf: bytes) -> bool:
        if self._port is None:
            return False
        self._flush_backlog()
        if self._port is None:
            return False
        if len(self._backlog) + len(buf) > self.BACKLOG_MAX:
            self.stats.tx_skipped += 1
            return False
        self._backlog += buf
        self._flush_backlog()
        return True

    def poll(self, max_bytes: int = 65536) -> list[Any]:
        if not self.is_open():
            return []
        self._flush_backlog()
        if self._port is None:
            return []
        try:
            if self._fd is not None:
                data = os.read(self._fd, max_bytes)
            else:  # pragma: no cover
                data = self._port.read(min(max_bytes, self._port.in_waiting))
        except BlockingIOError:
            return []
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EINTR):
                return []
            self.stats.rx_errors += 1
            self._fail()
            return []
        if not data:
            return []
        self.rx_secure = self.secure
        return self._parse(data)

    def close(self) -> None:
        if self._port is not None:
            with contextlib.suppress(Exception):
                self._port.close()
        self._port = None
        self._fd = None

    def describe(self) -> str:
        return f"serial {self.device}@{self.baud} ({self.profile}, {self.budget_bytes_s:.0f} B/s)"
