"""The simulator's side of the links (``mavfc-sim``): who listens is PX4's rule.

* TCP: the **simulator is the server** (port 4560, loopback unless ``--host``); one autopilot at a
  time, as Gazebo classic's bridge and jMAVSim accept one connection. After a drop it accepts the
  next one.
* UDP: the simulator **speaks first** to the autopilot's bound port (PX4 ``-u``; jMAVSim ``-i IP -p
  PORT``) and answers whatever source replies.
* Serial: a board on a cable; the simulator opens the port and speaks first.

Bytes only; framing is pymavlink's (``sim/hil/server.py``).
"""

from __future__ import annotations

import os
import select
import socket
from typing import Any

from mavfc.hal.hil_link import send_all  # one non-blocking send for both ends of the link


class ServerTransport:
    connected: bool = False
    accepted: int = 0  # connections (or link (re)starts) so far

    def wait_peer(self, timeout_s: float) -> bool:
        raise NotImplementedError

    def recv(self, timeout_s: float) -> bytes | None:
        """Bytes (b"" if none within timeout), or None when the peer dropped."""
        raise NotImplementedError

    def send(self, data: bytes) -> bool:
        raise NotImplementedError

    def drop(self) -> None:
        """Close the current peer (tests use it to cut the link); a TCP server accepts again."""

    def close(self) -> None:
        raise NotImplementedError

    def describe(self) -> str:
        raise NotImplementedError


class TcpServer(ServerTransport):
    def __init__(self, host: str = "127.0.0.1", port: int = 4560) -> None:
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._srv.bind((host, port))
        self._srv.listen(1)
        self.host, self.port = host, self._srv.getsockname()[1]
        self._conn: socket.socket | None = None
        self.connected = False
        self.accepted = 0

    def describe(self) -> str:
        return f"tcp server {self.host}:{self.port}"

    def wait_peer(self, timeout_s: float) -> bool:
        if self.connected:
            return True
        r, _, _ = select.select([self._srv], [], [], timeout_s)
        if not r:
            return False
        conn, _ = self._srv.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(False)
        self._conn = conn
        self.connected = True
        self.accepted += 1
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        c = self._conn
        if c is None:
            return None
        r, _, _ = select.select([c], [], [], timeout_s)
        if not r:
            return b""
        try:
            data = c.recv(65536)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self.drop()
            return None
        return data

    def send(self, data: bytes) -> bool:
        c = self._conn
        if c is None:
            return False
        try:
            send_all(c, data)  # a frame is small; never send half of one
            return True
        except OSError:
            self.drop()
            return False

    def drop(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self.connected = False

    def close(self) -> None:
        self.drop()
        self._srv.close()


class UdpClient(ServerTransport):
    def __init__(self, remote_host: str, remote_port: int, local_port: int = 0) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("0.0.0.0" if remote_host not in ("127.0.0.1", "localhost") else "127.0.0.1", local_port))
        self._sock.setblocking(False)
        self.remote = (remote_host, remote_port)
        self.connected = False
        self.accepted = 0

    def describe(self) -> str:
        return f"udp to {self.remote[0]}:{self.remote[1]}"

    def wait_peer(self, timeout_s: float) -> bool:
        if not self.connected:  # nothing to accept: we speak first
            self.connected = True
            self.accepted += 1
        return True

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
            if len(out) > 65536:
                break
        return bytes(out)

    def send(self, data: bytes) -> bool:
        try:
            self._sock.sendto(data, self.remote)
            return True
        except OSError:  # nobody bound there yet (ICMP refused): keep going, as UDP does
            return False

    def close(self) -> None:
        self._sock.close()


class SerialPort(ServerTransport):
    def __init__(self, device: str, baud: int) -> None:
        import serial

        self.device, self.baud = device, baud
        self._port: Any = serial.Serial(device, baud, timeout=0)
        self.connected = False
        self.accepted = 0

    def describe(self) -> str:
        return f"serial {self.device} at {self.baud} baud"

    def wait_peer(self, timeout_s: float) -> bool:
        if not self.connected:
            self.connected = True
            self.accepted += 1
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        fd = self._port.fileno()
        try:
            r, _, _ = select.select([fd], [], [], timeout_s)
            return os.read(fd, 65536) if r else b""
        except OSError:
            return b""

    def send(self, data: bytes) -> bool:
        try:
            self._port.write(data)
            return True
        except OSError:
            return False

    def close(self) -> None:
        self._port.close()
