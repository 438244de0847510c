"""The ULog file format (PX4's log format) as pure byte builders: no bus, no clock, no I/O.

Why a hand-written encoder and not pyulog's ``write_ulog``: pyulog writes a whole parsed log at
once; an onboard logger appends messages one at a time for hours and must never hold the log in
memory. The layout follows PX4's ``dev_log/ulog_file_format.md`` and what the readers accept
(pyulog 1.3.0, PlotJuggler's ``ulog_parser.cpp``, Flight Review), see
``shared/docs/sim-logs-formats.md`` section 3:

* header (magic, version 1, start time) then ``B`` flag bits (exactly 40 bytes, all zero: no
  appended data, so PlotJuggler and pyulog never refuse the file);
* definitions: every ``F`` format, ``I`` info, ``P`` initial parameters (``int32_t`` or ``float``
  only: PlotJuggler throws on anything else);
* data: one ``A`` per topic before its first ``D`` (and every ``A`` before the first ``L``:
  PlotJuggler stops its definition loop at the first ``A``), then ``D`` data, ``L`` logged
  strings (ASCII level), ``S`` sync, ``O`` dropouts, ``P`` parameter changes.

Every format starts with ``uint64_t timestamp`` (the X axis of every tool) and declares no
trailing padding (pyulog flags a ``D`` that carries declared trailing padding as corrupt).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1
SYNC_MAGIC = bytes((0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12))

# ULog basic types -> struct codes (little-endian, unaligned).
BASIC_TYPES: dict[str, str] = {
    "int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i", "uint32_t": "I",
    "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d", "bool": "?", "char": "c",
}

# MAV_SEVERITY (0 emergency .. 7 debug) is the same scale as ULog's log level; ULog stores it as
# the ASCII digit.
LOG_EMERG, LOG_ALERT, LOG_CRIT, LOG_ERR, LOG_WARNING, LOG_NOTICE, LOG_INFO, LOG_DEBUG = range(8)

_HDR = struct.Struct("<HB")
_MAX_PAYLOAD = 0xFFFF


def _msg(kind: str, payload: bytes) -> bytes:
    if len(payload) > _MAX_PAYLOAD:
        raise ValueError(f"ULog message {kind!r} of {len(payload)} bytes exceeds 65535")
    return _HDR.pack(len(payload), ord(kind)) + payload


@dataclass(frozen=True)
class Field:
    """One field of a format: ``type`` is a basic type; ``count`` > 1 makes it ``type[count]``."""

    type: str
    name: str
    count: int = 1

    def __post_init__(self) -> None:
        if self.type not in BASIC_TYPES:
            raise ValueError(f"unknown ULog type {self.type!r}")
        if not self.name.replace("_", "").isalnum():
            raise ValueError(f"bad ULog field name {self.name!r}")
        if self.count < 1:
            raise ValueError("array count must be >= 1")

    @property
    def decl(self) -> str:
        return f"{self.type}[{self.count}] {self.name}" if self.count > 1 else f"{self.type} {self.name}"

    @property
    def code(self) -> str:
        c = BASIC_TYPES[self.type]
        return f"{self.count}{c}" if self.count > 1 else c


class Format:
    """A message format (``F``) plus the compiled struct for its ``D`` messages.

    ``data(msg_id, values)`` packs header + msg_id + fields in one ``struct.pack`` call: this is
    the logger's per-sample cost, so it does nothing else."""

    __slots__ = ("name", "fields", "payload_size", "_st", "_size")

    def __init__(self, name: str, fields: Sequence[Field]) -> None:
        if not name or not all(c.isalnum() or c in "_-/" for c in name):
            raise ValueError(f"bad ULog format name {name!r}")
        if not fields or fields[0] != Field("uint64_t", "timestamp"):
            raise ValueError(f"{name}: the first field must be 'uint64_t timestamp'")
        names = [f.name for f in fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{name}: duplicate field names")
        self.name = name
        self.fields = tuple(fields)
        body = "".join(f.code for f in fields)
        self.payload_size = struct.calcsize("<" + body)
        self._size = self.payload_size + 2  # + msg_id
        self._st = struct.Struct("<HBH" + body)

    def format_message(self) -> bytes:
        return _msg("F", (self.name + ":" + "".join(f.decl + ";" for f in self.fields)).encode())

    def data(self, msg_id: int, values: Sequence[object]) -> bytes:
        """A complete ``D`` message. ``values`` are flat, in field order (arrays expanded)."""
        return self._st.pack(self._size, 68, msg_id, *values)

    def packer(self, msg_id: int) -> Callable[..., bytes]:
        """``packer(msg_id)(*values)`` == ``data(msg_id, values)``, with the header bound once
        (the logger's per-sample call)."""
        return partial(self._st.pack, self._size, 68, msg_id)

    def compile(self, msg_id: int, expr: str, namespace: dict[str, Any] | None = None,
                prologue: Sequence[str] = ()) -> Callable[[Any], bytes]:
        """A packer for one record ``m`` from a Python expression listing the field values, e.g.
        ``"m.timestamp_us, *m.q_wxyz"``: one call and no intermediate tuple per sample (the
        logger's fast path). ``prologue`` are statements run first (names the expression reuses).
        ``expr`` comes from the topic table in code, never from outside."""
        ns: dict[str, Any] = dict(namespace or {})
        ns["_pack"] = self._st.pack
        body = "".join(f"    {line}\n" for line in prologue)
        src = f"def _emit(m, _pack=_pack):\n{body}    return _pack({self._size}, 68, {int(msg_id)}, {expr})\n"
        exec(compile(src, f"<ulog {self.name}>", "exec"), ns)  # noqa: S102 - generated from mavfc.log.topics
        fn: Callable[[Any], bytes] = ns["_emit"]
        return fn

    @property
    def message_size(self) -> int:
        """Bytes of one ``D`` message including its 3-byte header."""
        return self._size + 3


def header(start_us: int) -> bytes:
    return MAGIC + bytes((VERSION,)) + struct.pack("<Q", start_us)


def flag_bits() -> bytes:
    """``B``: exactly 40 bytes, no compat/incompat flags, no appended offsets."""
    return _msg("B", bytes(40))


def _key_value(type_: str, name: str, value: bytes) -> bytes:
    key = f"{type_} {name}".encode()
    if len(key) > 255:
        raise ValueError("ULog key longer than 255 bytes")
    return bytes((len(key),)) + key + value


def _encode_value(type_: str, value: object) -> tuple[str, bytes]:
    if type_ == "string":
        raw = str(value).encode()
        return f"char[{len(raw)}]", raw
    if type_ not in BASIC_TYPES:
        raise ValueError(f"unknown info type {type_!r}")
    return type_, struct.pack("<" + BASIC_TYPES[type_], value)


def info(name: str, value: object, type_: str = "string") -> bytes:
    """``I`` info: ``type_`` is a ULog basic type or ``"string"`` (stored as ``char[len]``)."""
    t, raw = _encode_value(type_, value)
    return _msg("I", _key_value(t, name, raw))


def info_multiple(name: str, value: object, is_continued: bool = False, type_: str = "string") -> bytes:
    t, raw = _encode_value(type_, value)
    return _msg("M", bytes((int(is_continued),)) + _key_value(t, name, raw))


def parameter(name: str, value: float, is_int: bool) -> bytes:
    """``P``: in the definitions the initial value, in the data section a change."""
    if is_int:
        return _msg("P", _key_value("int32_t", name, struct.pack("<i", int(value))))
    return _msg("P", _key_value("float", name, struct.pack("<f", float(value))))


def default_parameter(name: str, value: float, is_int: bool, default_types: int = 1) -> bytes:
    """``Q``: bit0 = system default, bit1 = current-setup default."""
    t, raw = ("int32_t", struct.pack("<i", int(value))) if is_int else ("float", struct.pack("<f", float(value)))
    return _msg("Q", bytes((default_types,)) + _key_value(t, name, raw))


def add_logged(msg_id: int, name: str, multi_id: int = 0) -> bytes:
    """``A`` subscription: ``msg_id`` 0.. in order, never reused; before the topic's first ``D``."""
    return _msg("A", struct.pack("<BH", multi_id, msg_id) + name.encode())


def logging(level: int, timestamp_us: int, text: str) -> bytes:
    """``L``: ``level`` 0..7 (MAV_SEVERITY scale), written as the ASCII digit."""
    lv = min(max(int(level), 0), 7)
    return _msg("L", struct.pack("<BQ", 0x30 + lv, timestamp_us) + text.encode("utf-8", "replace"))


def logging_tagged(level: int, tag: int, timestamp_us: int, text: str) -> bytes:
    lv = min(max(int(level), 0), 7)
    return _msg("C", struct.pack("<BHQ", 0x30 + lv, tag, timestamp_us) + text.encode("utf-8", "replace"))


def sync() -> bytes:
    return _msg("S", SYNC_MAGIC)


def dropout(duration_ms: int) -> bytes:
    return _msg("O", struct.pack("<H", min(max(int(duration_ms), 0), 0xFFFF)))
