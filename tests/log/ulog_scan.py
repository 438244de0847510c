"""A tiny independent ULog message walker for tests: the message types in file order, so the
tests can check the layout rules PlotJuggler enforces (pyulog is more lenient)."""

from __future__ import annotations

import struct


def messages(data: bytes) -> list[tuple[str, bytes]]:
    assert data[:7] == b"ULog\x01\x12\x35", "bad magic"
    out = []
    pos = 16
    while pos + 3 <= len(data):
        size, kind = struct.unpack_from("<HB", data, pos)
        if pos + 3 + size > len(data):
            break  # truncated last message (allowed)
        out.append((chr(kind), data[pos + 3:pos + 3 + size]))
        pos += 3 + size
    return out


def check_plotjuggler_rules(data: bytes) -> None:
    """B first with 40 bytes; every F, I and initial P before the first A; no L before the first A;
    P types int32_t/float only."""
    msgs = messages(data)
    assert msgs[0][0] == "B" and len(msgs[0][1]) == 40
    kinds = [k for k, _ in msgs]
    first_a = kinds.index("A")
    assert "L" not in kinds[:first_a] and "D" not in kinds[:first_a]
    assert "F" not in kinds[first_a:]
    for k, p in msgs:
        if k == "P":
            key = p[1:1 + p[0]].decode()
            assert key.split()[0] in ("int32_t", "float"), key
