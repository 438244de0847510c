"""The MAVLink parameter protocol over :class:`~mavfc.params.ParamRegistry`.

* Indices and count are the registry's (sorted names), so they are stable for a given build
  and independent of module load order; QGC and MAVSDK finish a download when they have every
  index 0..N-1.
* Integers travel **bytewise** as MAV_PARAM_TYPE_INT32: the int's four bytes are reinterpreted as
  the float field (we advertise PARAM_ENCODE_BYTEWISE). Floats are REAL32. Caveat of carrying the
  bits through a Python float: the int patterns that are *signalling* NaNs as floats
  (2139095041..2143289343 and -8388607..-4194305) get quieted by the float round trip; keep int
  parameters out of those ranges.
* A list request streams PARAM_VALUE at half the link's byte budget (at least ``link.param_rate_hz``,
  at most 20 per run) and only while the budget has room, so a parameter download cannot starve
  the heartbeat on a radio and takes ~0.1 s on UDP.
* PARAM_SET is validated by the registry (type, finiteness, range). On refusal we send
  PARAM_ERROR (MAVSDK v4 maps it at once), then the *old* value in PARAM_VALUE (QGC reverts its
  field from it), and a STATUSTEXT saying why (QGC ignores PARAM_ERROR). Unknown names get
  PARAM_ERROR DOES_NOT_EXIST and no PARAM_VALUE. ``_HASH_CHECK`` is never answered (QGC would try
  its cache and never finish the download).
* A value changed by anyone else (CLI, a mission, another link) is broadcast as PARAM_VALUE on
  every link, as PX4 does, so every ground station stays in sync.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import Link, Priority
from mavfc.params import ParamRegistry

_F = struct.Struct("<f")
_I = struct.Struct("<i")
_INT_TYPES = {
    M.MAV_PARAM_TYPE_UINT8: ("<B", 1), M.MAV_PARAM_TYPE_INT8: ("<b", 1),
    M.MAV_PARAM_TYPE_UINT16: ("<H", 2), M.MAV_PARAM_TYPE_INT16: ("<h", 2),
    M.MAV_PARAM_TYPE_UINT32: ("<I", 4), M.MAV_PARAM_TYPE_INT32: ("<i", 4),
}
HASH_CHECK = "_HASH_CHECK"
PARAM_VALUE_BYTES = 37.0  # a MAVLink 2 PARAM_VALUE frame at most (25-byte payload + header + CRC)
PARAM_BUDGET_SHARE = 0.5  # of a link's byte budget for a list download (the rest: heartbeat, streams)
MAX_PARAMS_PER_RUN = 20.0  # PX4 sends at most 20 per mavlink iteration on UDP/USB: no datagram storm


def int_to_wire(v: int) -> float:
    """An int32 carried bytewise in PARAM_VALUE.param_value."""
    return _F.unpack(_I.pack(int(v)))[0]


def wire_to_value(value: float, param_type: int) -> float | None:
    """Decode PARAM_SET.param_value by its type (bytewise ints); None for types we do not take."""
    if param_type in (M.MAV_PARAM_TYPE_REAL32, M.MAV_PARAM_TYPE_REAL64):
        return float(value)
    spec = _INT_TYPES.get(param_type)
    if spec is None:
        return None
    fmt, n = spec
    try:
        raw = _F.pack(value)
    except (OverflowError, struct.error):
        return None
    return float(struct.unpack(fmt, raw[:n])[0])


def _name_bytes(name: str) -> bytes:
    return name.encode("ascii", errors="replace")[:16]


class ParamProtocol:
    def __init__(self, params: ParamRegistry, sysid: int, compid: int,
                 statustext: Callable[[int, str], None]) -> None:
        self.params = params
        self.sysid = sysid
        self.compid = compid
        self._statustext = statustext
        self._lists: dict[int, list[Any]] = {}  # link_id -> [link, next index, credit]
        self._last_poll_us: int | None = None
        self._own_set: str | None = None  # name being set by a PARAM_SET (echoed on its own link)
        self._own_link: int = -1
        self._broadcast: Callable[[Any, int], None] | None = None
        self.refused = 0
        params.on_change(self._on_change)

    def set_broadcast(self, broadcast: Callable[[Any, int], None]) -> None:
        """``broadcast(msg, except_link_id)`` sends on every link but one."""
        self._broadcast = broadcast

    # ------------------------------------------------------------------ encoding
    def value_message(self, name: str) -> Any:
        p = self.params.declaration(name)
        v = self.params.get(name)
        if p.is_int:
            wire, ptype = int_to_wire(int(v)), M.MAV_PARAM_TYPE_INT32
        else:
            wire, ptype = float(v), M.MAV_PARAM_TYPE_REAL32
        return M.MAVLink_param_value_message(_name_bytes(name), wire, ptype, len(self.params),
                                             self.params.index(name))

    def _error(self, link: Link, msg: Any, name: str, index: int, code: int) -> None:
        link.send(M.MAVLink_param_error_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                _name_bytes(name), max(-1, min(index, 32767)), code))

    def _for_us(self, msg: Any) -> bool:
        return msg.target_system in (0, self.sysid) and msg.target_component in (0, self.compid)

    # ------------------------------------------------------------------ handlers
    def handle(self, link: Link, msg: Any) -> None:
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            self.on_request_list(link, msg)
        elif t == "PARAM_REQUEST_READ":
            self.on_request_read(link, msg)
        elif t == "PARAM_SET":
            self.on_set(link, msg)

    def on_request_list(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg):
            return
        # A new request restarts the stream: clients re-request on timeouts anyway.
        self._lists[link.link_id] = [link, 0, 1.0]

    def on_request_read(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg):
            return
        idx = int(msg.param_index)
        name = msg.param_id
        if idx >= 0:
            if idx >= len(self.params):
                self._error(link, msg, name, idx, M.MAV_PARAM_ERROR_DOES_NOT_EXIST)
                return
            name = self.params.name_at(idx)
        elif name == HASH_CHECK:
            return
        elif name not in self.params:
            self._error(link, msg, name, -1, M.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            return
        link.send(self.value_message(name))

    def on_set(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg):
            return
        name = msg.param_id
        if name not in self.params:
            self._error(link, msg, name, -1, M.MAV_PARAM_ERROR_DOES_NOT_EXIST)
            return
        value = wire_to_value(msg.param_value, int(msg.param_type))
        if value is None or not math.isfinite(value):
            self._refuse(link, msg, name, f"{name}: bad value or type {int(msg.param_type)}")
            return
        self._own_set, self._own_link = name, link.link_id
        try:
            r = self.params.set(name, value)
        finally:
            self._own_set, self._own_link = None, -1
        if not r.ok:
            # a store that cannot be written (read-only card) is no fault of the value
            self._refuse(link, msg, name, r.reason,
                         M.MAV_PARAM_ERROR_PERMISSION_DENIED if r.unsaved else M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE)
            return
        link.send(self.value_message(name))

    def _refuse(self, link: Link, msg: Any, name: str, reason: str,
                error: int = M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE) -> None:
        self.refused += 1
        self._error(link, msg, name, self.params.index(name), error)
        link.send(self.value_message(name))
        self._statustext(4, f"param refused: {reason}"[:100])

    def _on_change(self, name: str, value: float) -> None:
        if not name or self._broadcast is None or name not in self.params:
            return
        except_link = self._own_link if name == self._own_set else -1
        self._broadcast(self.value_message(name), except_link)

    # ------------------------------------------------------------------ list streaming
    def poll(self, now_us: int) -> None:
        """Send the next slice of every list download in progress (wall-clock pacing)."""
        last, self._last_poll_us = self._last_poll_us, now_us
        dt = 0.0 if last is None else max(0.0, (now_us - last) * 1e-6)
        names = None
        for lid in list(self._lists):
            st = self._lists[lid]
            link, idx, credit = st
            # Half the link's byte budget, or its own param rate if higher, at most PX4's 20 per run
            # (its UDP/USB burst): the budget follows MAV_i_RATE, and a fast link is not held to a
            # fixed rate (500/s made a 180-parameter download on UDP take 0.36 s).
            rate = max(link.param_rate_hz, PARAM_BUDGET_SHARE * link.budget_bytes_s / PARAM_VALUE_BYTES)
            credit = min(credit + rate * dt, max(1.0, min(MAX_PARAMS_PER_RUN, rate * 0.05)))
            n = len(self.params)
            while credit >= 1.0 and idx < n:
                if names is None:
                    names = self.params.names()
                msg = self.value_message(names[idx])
                if not link.send(msg, Priority.NORMAL):
                    break
                idx += 1
                credit -= 1.0
            if idx >= n:
                del self._lists[lid]
            else:
                st[1], st[2] = idx, credit

    def busy(self) -> bool:
        return bool(self._lists)
