"""Byte transports for the autopilot's side of the PX4 simulator API (``mavfc run --hil``).

Who listens, as PX4's ``SimulatorMavlink`` does it (``/work/shared/docs/sim-logs-formats.md`` 1.1):

* ``tcp:HOST:PORT`` -- the **simulator is the server**; the autopilot connects as the client and
  retries until accepted (PX4 retries every 0.5 ms; we retry every ``retry_s``, 0.1 s by default,
  which is plenty for a simulator that is still starting), with ``TCP_NODELAY``.
* ``udp:HOST:PORT`` -- the autopilot **binds** HOST:PORT and waits; the simulator speaks first and
  the autopilot replies to the source of the last datagram (PX4's ``-u`` mode, and how jMAVSim
  reaches a Pi over Ethernet: ``jmavsim -i <Pi IP> -p 14577``).
* ``serial:DEV:BAUD`` -- a board on a cable: the port is opened at once; the simulator must send
  first (a HEARTBEAT), as with jMAVSim ``-serial``.

Every transport only moves bytes; MAVLink framing is pymavlink's (:mod:`mavfc.hal.hil`). A drop
(the peer closed the socket, a serial error) makes :meth:`recv` return ``None`` and
``connected`` false; the next :meth:`poll_connect` tries again.
"""

from __future__ import annotations

import os
import select
import socket
import time
from dataclasses import dataclass
from typing import Any


def send_all(sock: socket.socket, data: bytes) -> None:
    """``sendall`` on a non-blocking socket without toggling it (two syscalls saved per frame):
    the kernel takes a small frame at once; a full buffer waits for room, up to 1 s."""
    view = memoryview(data)
    while view:
        try:
            n = sock.send(view)
        except BlockingIOError:
            n = 0
        view = view[n:]
        if view and not select.select([], [sock], [], 1.0)[1]:
            raise OSError("send timed out: the peer is not reading")


@dataclass(frozen=True)
class HilEndpoint:
    kind: str  # "tcp", "udp" or "serial"
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def describe(self) -> str:
        if self.kind == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def parse_endpoint(text: str) -> HilEndpoint:
    """``tcp:HOST:PORT``, ``udp:HOST:PORT`` or ``serial:DEV:BAUD`` (DEV may contain ':' only before
    the last field). Raises ValueError with what was expected."""
    kind, _, rest = text.partition(":")
    head, _, tail = rest.rpartition(":")
    if kind in ("tcp", "udp") and head and tail.isdigit() and 0 < int(tail) < 65536:
        return HilEndpoint(kind, host=head, port=int(tail))
    if kind == "serial" and head and tail.isdigit() and int(tail) > 0:
        return HilEndpoint(kind, device=head, baud=int(tail))
    raise ValueError(f"expected tcp:HOST:PORT, udp:HOST:PORT or serial:DEV:BAUD, got {text!r}")


class Transport:
    """What :class:`mavfc.hal.hil.HilInterface` needs from a link."""

    connected: bool = False
    drops: int = 0

    def poll_connect(self) -> bool:
        """Try to (re)establish the link without blocking long; True once it is up."""
        raise NotImplementedError

    def recv(self, timeout_s: float) -> bytes | None:
        """Bytes received within ``timeout_s`` (b"" if none), or None if the link dropped."""
        raise NotImplementedError

    def send(self, data: bytes) -> bool:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def _dropped(self) -> None:
        self.connected = False
        self.drops += 1


class TcpClientTransport(Transport):
    def __init__(self, host: str, port: int, retry_s: float = 0.1) -> None:
        self.addr = (host, port)
        self.retry_s = retry_s
        self._sock: socket.socket | None = None
        self._next_try = 0.0
        self.connected = False
        self.drops = 0

    def poll_connect(self) -> bool:
        if self.connected:
            return True
        now = time.monotonic()
        if now < self._next_try:
            time.sleep(min(self._next_try - now, 0.05))
            return False
        self._next_try = now + self.retry_s
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.settimeout(1.0)
        try:
            s.connect(self.addr)
        except OSError:
            s.close()
            return False
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        s.setblocking(False)
        self._sock = s
        self.connected = True
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        s = self._sock
        if s is None or not self.connected:
            return None
        r, _, _ = select.select([s], [], [], timeout_s)
        if not r:
            return b""
        try:
            data = s.recv(65536)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:  # orderly close or reset: the simulator went away
            self._close_sock()
            self._dropped()
            return None
        return data

    def send(self, data: bytes) -> bool:
        s = self._sock
        if s is None or not self.connected:
            return False
        try:
            send_all(s, data)  # a frame is small; never send half of one
            return True
        except OSError:
            self._close_sock()
            self._dropped()
            return False

    def _close_sock(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def close(self) -> None:
        self._close_sock()
        self.connected = False


class UdpTransport(Transport):
    """Bind and wait; reply to whoever sent the last datagram (the simulator talks first)."""

    def __init__(self, host: str, port: int) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((host, port))
        self._sock.setblocking(False)
        self.remote: tuple[str, int] | None = None
        self.connected = False
        self.drops = 0

    def poll_connect(self) -> bool:
        return True  # nothing to establish: connected means "heard from the simulator"

    def recv(self, timeout_s: float) -> bytes | None:
        r, _, _ = select.select([self._sock], [], [], timeout_s)
        out = bytearray()
        while r:
            try:
                data, addr = self._sock.recvfrom(65536)
            except (BlockingIOError, ConnectionRefusedError):
                break
            out += data
            self.remote = addr
            self.connected = True
            r = [self._sock]
            if len(out) > 65536:
                break
        return bytes(out)

    def send(self, data: bytes) -> bool:
        if self.remote is None:
            return False
        try:
            self._sock.sendto(data, self.remote)
            return True
        except OSError:
            return False

    def close(self) -> None:
        self._sock.close()


class SerialTransport(Transport):
    def __init__(self, device: str, baud: int) -> None:
        self.device, self.baud = device, baud
        self._port: Any = None
        self.connected = False
        self.drops = 0
        self._next_try = 0.0

    def poll_connect(self) -> bool:
        if self.connected:
            return True
        now = time.monotonic()
        if now < self._next_try:
            time.sleep(min(self._next_try - now, 0.05))
            return False
        self._next_try = now + 0.5
        import serial  # lazily: pyserial is needed only for a cable

        try:
            self._port = serial.Serial(self.device, self.baud, timeout=0)
        except (OSError, serial.SerialException):
            return False
        self.connected = True
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        if not self.connected:
            return None
        try:
            fd = self._port.fileno()
            r, _, _ = select.select([fd], [], [], timeout_s)
            if not r:
                return b""
            return os.read(fd, 65536)
        except OSError:
            self._port.close()
            self._dropped()
            return None

    def send(self, data: bytes) -> bool:
        if not self.connected:
            return False
        try:
            self._port.write(data)
            return True
        except OSError:
            self._port.close()
            self._dropped()
            return False

    def close(self) -> None:
        if self._port is not None:
            self._port.close()
        self.connected = False


def open_transport(ep: HilEndpoint) -> Transport:
    if ep.kind == "tcp":
        return TcpClientTransport(ep.host, ep.port)
    if ep.kind == "udp":
        return UdpTransport(ep.host, ep.port)
    return SerialTransport(ep.device, ep.baud)
