"""The MAVLink side every gcs_tools subcommand shares: connect, wait for the autopilot, send a
command and read its COMMAND_ACK in words, PX4 custom modes, progress lines.

Why a module of its own: each tool must speak *only* MAVLink (pymavlink's bundled ``common``
dialect), never mavfc internals, so the tools double as an outside test of the wire protocol.
Each connection gets its own MAVLink 2 ``pymavlink.dialects.v20.common`` codec (``mission_type``
and other extension fields are dropped from MAVLink 1 frames); mavutil only carries the bytes, so
the process-wide dialect that mavutil keeps is never switched (other pymavlink users in the same
process are not affected).

Connection strings are MAVProxy's: ``udpin:0.0.0.0:14550`` (listen; the vehicle's GCS link sends
there, QGroundControl's port), ``udpin:0.0.0.0:14540`` (the API link, MAVSDK's port),
``udpout:127.0.0.1:18570`` (write to the vehicle's GCS port first), ``/dev/ttyUSB0,57600`` (a
radio). The default is :data:`DEFAULT_URL`, or the ``MAVFC_GCS_URL`` environment variable.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as M

DEFAULT_URL = os.environ.get("MAVFC_GCS_URL", "udpin:0.0.0.0:14550")
GCS_SYSID, GCS_COMPID = 255, 190  # as QGroundControl
AUTOPILOT_COMPID = 1

#: PX4 custom modes (main, sub); mavlink-contract.md section 3.
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "READY": (4, 1), "TAKEOFF": (4, 2),
    "HOLD": (4, 3), "LOITER": (4, 3), "MISSION": (4, 4), "RTL": (4, 5), "RETURN": (4, 5), "LAND": (4, 6),
    "ACRO": (5, 0), "OFFBOARD": (6, 0), "STABILIZED": (7, 0),
}
_MODE_NAMES = {"LOITER": "HOLD", "RETURN": "RTL"}

RESULT_WORDS = {
    0: "accepted", 1: "temporarily rejected (try again in a moment)", 2: "denied",
    3: "unsupported (this vehicle does not implement that command)", 4: "failed", 5: "in progress",
    6: "cancelled",
}


class GcsError(RuntimeError):
    """An error a person can act on; the CLI prints it and exits 1 (no traceback)."""


def open_connection(url: str, sysid: int = GCS_SYSID, compid: int = GCS_COMPID) -> Any:
    """A pymavlink connection from a MAVProxy-style string; ``DEVICE,BAUD`` for serial ports."""
    kwargs: dict[str, Any] = {}
    if "," in url and not url.startswith(("udp", "tcp")):
        url, baud = url.rsplit(",", 1)
        try:
            kwargs["baud"] = int(baud)
        except ValueError:
            raise GcsError(f"bad baud rate {baud!r} in {url},{baud} (write /dev/ttyUSB0,57600)") from None
    try:
        conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid,
                                          autoreconnect=False, **kwargs)
    except OSError as exc:
        raise GcsError(f"cannot open {url}: {exc} (is another program, e.g. QGroundControl, already "
                       f"listening on that port? use --url to pick another)") from None
    conn.mav = M.MAVLink(conn, srcSystem=sysid, srcComponent=compid)
    conn.mav.robust_parsing = True
    conn.first_byte = False  # else mavutil swaps its own global dialect back in on the first byte
    conn.WIRE_PROTOCOL_VERSION = "2.0"
    return conn


def mode_name(custom_mode: int) -> str:
    """'POSCTL', 'HOLD', ... from a heartbeat's custom_mode ('0x...' if unknown)."""
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    for name, (m, s) in PX4_MODES.items():
        if name not in _MODE_NAMES and (m, s) == (main, sub):
            return name
    return f"0x{custom_mode:08x}"


def custom_mode_of(name: str) -> tuple[int, int]:
    try:
        return PX4_MODES[name.upper()]
    except KeyError:
        names = ", ".join(n for n in PX4_MODES if n not in _MODE_NAMES)
        raise GcsError(f"unknown mode {name!r}: choose one of {names}") from None


class Vehicle:
    """One autopilot seen over one MAVLink connection. Keeps the last HEARTBEAT and STATUSTEXTs
    (so a refusal can be explained with the vehicle's own words) while waiting for other messages."""

    def __init__(self, url: str = DEFAULT_URL, timeout_s: float = 5.0, quiet: bool = False) -> None:
        self.url = url
        self.quiet = quiet
        self.conn = open_connection(url)
        self.mav = self.conn.mav
        self.texts: list[str] = []
        self.heartbeat: Any = None
        self.last: dict[str, Any] = {}
        self._last_hb_sent = 0.0
        self.sysid = 0
        self._wait_heartbeat(timeout_s)

    # ------------------------------------------------------------------ receiving
    def _wait_heartbeat(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.keepalive()
            if self.recv("HEARTBEAT", timeout_s=0.2) is not None:
                return
        where = self.url.split(":", 1)[-1]
        raise GcsError(f"no heartbeat from {where} in {timeout_s:g} s: is `mavfc sil` running? (its GCS link "
                       f"sends to UDP 14550, its API link to 14540; pick one with --url)")

    def keepalive(self) -> None:
        """Our own 1 Hz HEARTBEAT, as a GCS sends it (the vehicle's link-loss failsafe watches it,
        and a ``udpout`` link needs it so the vehicle learns our address)."""
        now = time.monotonic()
        if now - self._last_hb_sent >= 1.0:
            self._last_hb_sent = now
            self.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _note(self, msg: Any) -> None:
        t = msg.get_type()
        if t == "HEARTBEAT":
            if msg.get_srcComponent() != AUTOPILOT_COMPID or msg.type == M.MAV_TYPE_GCS:
                return
            if not self.sysid:
                self.sysid = msg.get_srcSystem()
                self.conn.target_system, self.conn.target_component = self.sysid, AUTOPILOT_COMPID
            if msg.get_srcSystem() != self.sysid:
                return
            self.heartbeat = msg
        elif t == "STATUSTEXT":
            text = msg.text.rstrip("\x00")
            self.texts.append(text)
            if not self.quiet:
                print(f"  vehicle says: {text}", file=sys.stderr)
        self.last[t] = msg

    def recv(self, types: str | list[str] | None, timeout_s: float,
             cond: Callable[[Any], bool] = lambda m: True) -> Any:
        """The next message of ``types`` from the autopilot that satisfies ``cond``, or None."""
        want = {types} if isinstance(types, str) else set(types) if types else None
        deadline = time.monotonic() + timeout_s
        while True:
            self.keepalive()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if self.sysid and msg.get_srcSystem() != self.sysid:
                continue
            self._note(msg)
            if (want is None or msg.get_type() in want) and msg.get_srcComponent() == AUTOPILOT_COMPID \
                    and (msg.get_type() != "HEARTBEAT" or msg is self.heartbeat) and cond(msg):
                return msg

    # ------------------------------------------------------------------ state
    @property
    def armed(self) -> bool:
        return bool(self.heartbeat and self.heartbeat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def mode(self) -> str:
        return mode_name(self.heartbeat.custom_mode) if self.heartbeat else "?"

    def wait_until(self, pred: Callable[[], bool], timeout_s: float, what: str,
                   progress: Callable[[], str] | None = None) -> None:
        """Read messages until ``pred()`` holds; raise a GcsError naming ``what`` on timeout."""
        deadline = time.monotonic() + timeout_s
        last_print = 0.0
        while not pred():
            if time.monotonic() > deadline:
                raise GcsError(f"timed out after {timeout_s:g} s waiting for {what} (mode {self.mode}, "
                               f"{'armed' if self.armed else 'disarmed'})")
            self.recv(None, 0.05)
            if progress and time.monotonic() - last_print > 1.0:
                last_print = time.monotonic()
                print(f"  {progress()}", file=sys.stderr)

    # ------------------------------------------------------------------ commands
    def command(self, name: str, cmd: int, *params: float, timeout_s: float = 3.0, retries: int = 2) -> int:
        """COMMAND_LONG, waiting for its COMMAND_ACK; prints the result in words and returns MAV_RESULT.
        Resent (confirmation + 1) when no ACK comes, as the vehicle answers duplicates idempotently."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        first_text = len(self.texts)
        for confirmation in range(retries + 1):
            self.mav.command_long_send(self.sysid, AUTOPILOT_COMPID, cmd, confirmation, *p)
            ack = self.recv("COMMAND_ACK", timeout_s / (retries + 1), cond=lambda m: m.command == cmd)
            while ack is not None and ack.result == M.MAV_RESULT_IN_PROGRESS:
                ack = self.recv("COMMAND_ACK", 10.0, cond=lambda m: m.command == cmd)
            if ack is not None:
                break
        else:
            raise GcsError(f"{name}: no COMMAND_ACK in {timeout_s:g} s (the link may be one-way: check --url)")
        words = RESULT_WORDS.get(ack.result, f"result {ack.result}")
        why = "; ".join(self.texts[first_text:])
        print(f"{name}: {words}" + (f" ({why})" if why and ack.result != 0 else ""))
        return int(ack.result)

    def set_mode(self, name: str) -> int:
        main, sub = custom_mode_of(name)
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        return self.command(f"mode {name.upper()}", M.MAV_CMD_DO_SET_MODE, base, main, sub,
                            math.nan, math.nan, math.nan, math.nan)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Vehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Progress:
    """'label: 12/40' on one line on a terminal, every 10 % otherwise (logs stay short)."""

    def __init__(self, label: str, total: int, stream: Any = sys.stderr) -> None:
        self.label, self.total, self.stream = label, total, stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._shown = -1

    def update(self, done: int) -> None:
        if self.total <= 0:
            return
        if self.tty:
            self.stream.write(f"\r{self.label}: {done}/{self.total}")
            if done >= self.total:
                self.stream.write("\n")
            self.stream.flush()
        else:
            tenth = done * 10 // self.total
            if tenth != self._shown and (tenth > self._shown or done >= self.total):
                self._shown = tenth
                print(f"{self.label}: {done}/{self.total}", file=self.stream)
