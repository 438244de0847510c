"""MAVLink FTP at the wire level (lockstep harness, pymavlink frames): every opcode, the NAK codes,
the served roots and their refusals, retries answered from the cache, bursts within the budget,
and the FTP capability announced only when FTP is configured."""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from mavfc.log.store import ACTIVE
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import UdpLinkSpec
from mavfc.modules.mavlink import ftp as F
from tests.mavlink.mavlink_harness import Gcs, Vehicle, of_type


def _crc_table_reference(data: bytes) -> int:
    """PX4's crc32part written out bit by bit (independent of zlib)."""
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


class Client:
    def __init__(self, v: Vehicle, gcs: Gcs) -> None:
        self.v, self.gcs, self.seq = v, gcs, 0

    def send(self, op: int, data: bytes = b"", session: int = 0, offset: int = 0, size: int | None = None,
             seq: int | None = None) -> None:
        if seq is None:
            self.seq += 1
            seq = self.seq
        n = len(data) if size is None else size
        payload = F.HEADER.pack(seq, session, op, n, 0, 0, offset) + data
        payload += bytes(251 - len(payload))
        self.gcs.send(M.MAVLink_file_transfer_protocol_message(0, 1, 1, payload))

    def replies(self, steps: int = 3) -> list[tuple[Any, ...]]:
        out = []
        for m in of_type(self.gcs.collect(self.v, steps), "FILE_TRANSFER_PROTOCOL"):
            p = bytes(m.payload)
            seq, session, opcode, size, req, burst, offset = F.HEADER.unpack_from(p)
            out.append((seq, session, opcode, size, req, burst, offset, p[12:12 + size]))
        return out

    def call(self, op: int, data: bytes = b"", **kw: Any) -> tuple[Any, ...]:
        self.send(op, data, **kw)
        r = self.replies()
        assert len(r) == 1, r
        assert r[0][0] == self.seq + 1 and r[0][4] == op
        return r[0]


@pytest.fixture
def env(tmp_path: Path) -> Iterator[tuple[Client, Path, Path, Vehicle]]:
    logs, state = tmp_path / "logs", tmp_path / "state"
    (logs / "2026-12-15").mkdir(parents=True)
    state.mkdir()
    (logs / "2026-12-15" / "19_42_07.ulg").write_bytes(os.urandom(1000))
    (state / "params.txt").write_text("MC_ROLLRATE_P 0.15\n")
    (state / "signing.key").write_bytes(b"secret")
    (tmp_path / "outside.txt").write_text("not served")
    os.symlink(tmp_path / "outside.txt", state / "escape")
    cfg = F.FtpConfig.for_vehicle(logs, state, hidden=[state / "signing.key"])
    v = Vehicle(links=(UdpLinkSpec(0, None, "127.0.0.1"),), ftp=cfg)
    gcs = Gcs(v.port)
    yield Client(v, gcs), logs, state, v
    gcs.close()
    v.close()


def ack(r: tuple[Any, ...]) -> bytes:
    assert r[2] == F.OP_ACK, f"NAK {r[7]!r}"
    return r[7]


def nak(r: tuple[Any, ...]) -> int:
    assert r[2] == F.OP_NAK and r[3] == 1
    return r[7][0]


def test_crc_is_px4s() -> None:
    for data in (b"", b"a", b"123456789", os.urandom(1000)):
        assert F.px4_crc32(data) == _crc_table_reference(data)
    assert F.px4_crc32(b"123456789") != zlib.crc32(b"123456789")
    a, b = b"hello ", b"world"
    assert F.px4_crc32(b, F.px4_crc32(a)) == F.px4_crc32(a + b)


def test_virtual_tree_and_listing(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, logs, state, _ = env
    assert ack(c.call(F.OP_LIST_DIRECTORY, b"/")) == b"Detc\0Dfs\0Dstate\0"  # etc/extras: the component metadata
    assert ack(c.call(F.OP_LIST_DIRECTORY, b"/fs/microsd")) == b"Dlog\0"
    assert ack(c.call(F.OP_LIST_DIRECTORY, b"/fs/microsd/log")) == b"D2026-12-15\0"
    assert ack(c.call(F.OP_LIST_DIRECTORY, b"/fs/microsd/log/2026-12-15")) == b"F19_42_07.ulg\t1000\0"
    # the key and the symlink out of the root are not shown
    assert ack(c.call(F.OP_LIST_DIRECTORY, b"/state")) == b"Fparams.txt\t19\0"
    assert nak(c.call(F.OP_LIST_DIRECTORY, b"/state", offset=1)) == F.ERR_EOF
    assert nak(c.call(F.OP_LIST_DIRECTORY, b"/state/nope")) == F.ERR_FILE_NOT_FOUND


def test_listing_pages_by_entry_offset(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, logs, _, _ = env
    for i in range(40):
        (logs / f"f{i:02d}.ulg").write_bytes(b"x" * i)
    got: list[bytes] = []
    while True:
        r = c.call(F.OP_LIST_DIRECTORY, b"/fs/microsd/log", offset=len(got))
        if r[2] == F.OP_NAK:
            assert r[7][0] == F.ERR_EOF
            break
        assert len(r[7]) <= F.MAX_DATA
        got += [e for e in r[7].split(b"\0") if e]
    assert len(got) == 41 and got[0] == b"D2026-12-15" and got[-1] == b"Ff39.ulg\t39"


@pytest.mark.parametrize("path", [b"/state/../outside.txt", b"/state/escape", b"/etc/passwd",
                                  b"/fs/microsd/log/../../x",
                                  b"/state/signing.key", b"/fs"])
def test_paths_outside_the_roots_are_refused(env: tuple[Client, Path, Path, Vehicle], path: bytes) -> None:
    c, _, state, _ = env
    assert nak(c.call(F.OP_OPEN_FILE_RO, path)) in (F.ERR_FAIL_FILE_PROTECTED, F.ERR_FAIL)
    assert nak(c.call(F.OP_REMOVE_FILE, path)) == F.ERR_FAIL_FILE_PROTECTED
    assert nak(c.call(F.OP_CREATE_FILE, path)) == F.ERR_FAIL_FILE_PROTECTED
    assert nak(c.call(F.OP_CALC_FILE_CRC32, path)) in (F.ERR_FAIL_FILE_PROTECTED, F.ERR_FAIL)
    assert (state.parent / "outside.txt").read_text() == "not served"
    assert (state / "signing.key").read_bytes() == b"secret"
    assert not c.v.mod.ftp.sessions


def test_read_write_crc_remove_rename(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, logs, state, _ = env
    src = logs / "2026-12-15" / "19_42_07.ulg"
    r = c.call(F.OP_OPEN_FILE_RO, b"/fs/microsd/log/2026-12-15/19_42_07.ulg")
    sid = r[1]
    assert struct.unpack("<I", ack(r)) == (1000,)
    data = b""
    while True:
        r = c.call(F.OP_READ_FILE, session=sid, offset=len(data), size=239)
        if r[2] == F.OP_NAK:
            assert r[7][0] == F.ERR_EOF
            break
        assert r[6] == len(data)
        data += r[7]
    assert data == src.read_bytes()
    ack(c.call(F.OP_TERMINATE_SESSION, session=sid))
    assert nak(c.call(F.OP_READ_FILE, session=sid, size=10)) == F.ERR_INVALID_SESSION
    crc = struct.unpack("<I", ack(c.call(F.OP_CALC_FILE_CRC32, b"/fs/microsd/log/2026-12-15/19_42_07.ulg")))[0]
    assert crc == _crc_table_reference(src.read_bytes())
    # upload
    blob = os.urandom(600)
    sid = c.call(F.OP_CREATE_FILE, b"/state/mission.plan")[1]
    for ofs in range(0, len(blob), 239):
        ack(c.call(F.OP_WRITE_FILE, blob[ofs:ofs + 239], session=sid, offset=ofs))
    ack(c.call(F.OP_TERMINATE_SESSION, session=sid))
    assert (state / "mission.plan").read_bytes() == blob
    sid = c.call(F.OP_OPEN_FILE_WO, b"/state/mission.plan")[1]
    ack(c.call(F.OP_WRITE_FILE, b"ZZ", session=sid, offset=1))
    ack(c.call(F.OP_TERMINATE_SESSION, session=sid))
    assert (state / "mission.plan").read_bytes() == blob[:1] + b"ZZ" + blob[3:]
    ack(c.call(F.OP_TRUNCATE_FILE, b"/state/mission.plan", offset=10))
    assert (state / "mission.plan").stat().st_size == 10
    ack(c.call(F.OP_RENAME, b"/state/mission.plan\0/state/m2.plan"))
    assert (state / "m2.plan").exists() and not (state / "mission.plan").exists()
    ack(c.call(F.OP_CREATE_DIRECTORY, b"/state/sub"))
    assert nak(c.call(F.OP_CREATE_DIRECTORY, b"/state/sub")) == F.ERR_FAIL_FILE_EXISTS
    ack(c.call(F.OP_REMOVE_DIRECTORY, b"/state/sub"))
    ack(c.call(F.OP_REMOVE_FILE, b"/state/m2.plan"))
    assert nak(c.call(F.OP_REMOVE_FILE, b"/state/m2.plan")) == F.ERR_FILE_NOT_FOUND
    # read-only session refuses writes; unknown opcode
    sid = c.call(F.OP_OPEN_FILE_RO, b"/state/params.txt")[1]
    assert nak(c.call(F.OP_WRITE_FILE, b"x", session=sid)) == F.ERR_FAIL
    ack(c.call(F.OP_RESET_SESSIONS))
    assert not c.v.mod.ftp.sessions
    assert nak(c.call(99)) == F.ERR_UNKNOWN_COMMAND
    assert (state / "params.txt").read_text() == "MC_ROLLRATE_P 0.15\n"


def test_one_session_per_link_as_px4(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, _, _, _ = env
    assert c.call(F.OP_OPEN_FILE_RO, b"/state/params.txt")[1] == 0
    assert nak(c.call(F.OP_OPEN_FILE_RO, b"/state/params.txt")) == F.ERR_NO_SESSIONS_AVAILABLE
    assert nak(c.call(F.OP_READ_FILE, session=1, size=4)) == F.ERR_INVALID_SESSION
    assert ack(c.call(F.OP_READ_FILE, session=0, size=4)) == b"MC_R"
    ack(c.call(F.OP_TERMINATE_SESSION))
    assert c.call(F.OP_OPEN_FILE_RO, b"/state/params.txt", session=7)[1] == 7  # the client's id, echoed
    assert ack(c.call(F.OP_READ_FILE, session=7, size=2)) == b"MC"


def test_retry_gets_the_cached_answer(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, _, state, _ = env
    (state / "x").write_text("1")
    ack(c.call(F.OP_REMOVE_FILE, b"/state/x"))
    c.send(F.OP_REMOVE_FILE, b"/state/x", seq=c.seq)  # the ACK was "lost": same seq again
    r = c.replies()
    assert len(r) == 1 and r[0][2] == F.OP_ACK and r[0][0] == c.seq + 1


def test_active_log_is_protected(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, logs, _, _ = env
    p = logs / "2026-12-15" / "19_42_07.ulg"
    ACTIVE.add(p)
    try:
        assert nak(c.call(F.OP_REMOVE_FILE, b"/fs/microsd/log/2026-12-15/19_42_07.ulg")) == F.ERR_FAIL_FILE_PROTECTED
        assert p.exists()
    finally:
        ACTIVE.discard(p)


def test_burst_read_within_the_budget(tmp_path: Path) -> None:
    (tmp_path / "big.bin").write_bytes(blob := os.urandom(50_000))
    budget = 5760.0 * 0.8  # a 57600-baud radio
    v = Vehicle(links=(UdpLinkSpec(0, None, "127.0.0.1", budget_bytes_s=budget),),
                ftp=F.FtpConfig((("/state", tmp_path),)))
    gcs = Gcs(v.port)
    c = Client(v, gcs)
    try:
        sid = c.call(F.OP_OPEN_FILE_RO, b"/state/big.bin")[1]
        gcs.rx_bytes = 0
        c.send(F.OP_BURST_READ_FILE, session=sid, offset=0, size=239)
        got: dict[int, bytes] = {}
        steps = bursts = 0
        last = None
        while steps < 3000 and last is None:
            if steps % 100 == 0:
                gcs.heartbeat()  # a real client keeps the link's peer alive
            for r in c.replies(10):
                assert r[2] == F.OP_ACK and r[4] == F.OP_BURST_READ_FILE
                got[r[6]] = r[7]
                if r[5]:  # burst_complete: EOF, or the end of one burst (then ask from there, as clients do)
                    bursts += 1
                    end = r[6] + len(r[7])
                    if end >= len(blob):
                        last = r
                    else:
                        assert bursts * F.BURST_MAX_FRAMES * 239 == end  # bursts are BURST_MAX_FRAMES long
                        c.send(F.OP_BURST_READ_FILE, session=sid, offset=end, size=239)
            steps += 10
        assert last is not None
        assert bursts == -(-len(blob) // (F.BURST_MAX_FRAMES * 239))
        assert b"".join(got[k] for k in sorted(got)) == blob
        seconds = steps * 0.01
        assert gcs.rx_bytes <= budget * seconds + 1000  # never beyond the budget (+ the burst allowance)
        assert seconds < 2 * len(blob) / budget  # and not much slower than it allows
        assert nak(c.call(F.OP_BURST_READ_FILE, session=sid, offset=len(blob))) == F.ERR_EOF
    finally:
        gcs.close()
        v.close()


def test_no_ftp_no_capability_and_silence(tmp_path: Path) -> None:
    for cfg, expect in ((None, False), (F.FtpConfig((("/state", tmp_path),)), True)):
        v = Vehicle(ftp=cfg)
        gcs = Gcs(v.port)
        try:
            gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            av = gcs.wait(v, "AUTOPILOT_VERSION")
            assert bool(av.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP) is expect
            c = Client(v, gcs)
            c.send(F.OP_LIST_DIRECTORY, b"/")
            assert bool(c.replies()) is expect
        finally:
            gcs.close()
            v.close()


def test_other_targets_and_bad_paths_change_nothing(env: tuple[Client, Path, Path, Vehicle]) -> None:
    c, _, state, _ = env
    (state / "keep").write_text("k")
    payload = F.HEADER.pack(50, 0, F.OP_REMOVE_FILE, 11, 0, 0, 0) + b"/state/keep"
    c.gcs.send(M.MAVLink_file_transfer_protocol_message(0, 7, 1, payload + bytes(251 - len(payload))))
    assert c.replies() == [] and (state / "keep").exists()
    os.symlink(state / "loop", state / "loop")
    assert nak(c.call(F.OP_OPEN_FILE_RO, b"/state/loop")) in (F.ERR_FAIL, F.ERR_FAIL_FILE_PROTECTED)
    assert nak(c.call(F.OP_OPEN_FILE_RO, b"/state/\xff\xfe")) in (F.ERR_FAIL, F.ERR_FILE_NOT_FOUND)
    assert nak(c.call(F.OP_REMOVE_DIRECTORY, b"/state")) == F.ERR_FAIL_FILE_PROTECTED  # a root itself
    assert nak(c.call(F.OP_WRITE_FILE, b"x", session=0)) == F.ERR_INVALID_SESSION
    assert state.is_dir() and (state / "keep").read_text() == "k"
    assert c.v.mod.handler_errors == 0
