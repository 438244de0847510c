"""MAVLink 2 signing with pymavlink's signing on both sides: SETUP_SIGNING only from a secure
source, unsigned input refused when required, replayed frames refused, forged frames cannot
block a genuine stream, outgoing frames signed, the key persisted 0600."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.signing import signing_timestamp

KEY = bytes(range(1, 33))
NAN = float("nan")


def _sign(g: Gcs, key: bytes = KEY, link_id: int = 7, ts: int = 0) -> None:
    s = g.mav.signing
    s.secret_key, s.sign_outgoing, s.link_id = key, True, link_id
    s.timestamp = ts or signing_timestamp(1_900_000_000_000_000)
    g.parser.signing.secret_key = key  # verify what the vehicle sends


def _setup(v: Vehicle, g: Gcs, key: bytes = KEY) -> None:
    g.send(M.MAVLink_setup_signing_message(1, 1, list(key), signing_timestamp(1_900_000_000_000_000)))
    v.step(2)


def _commands(v: Vehicle, g: Gcs, send: Any) -> int:
    cmds = v.bus.subscription("vehicle_command")
    cmds.drain()
    send()
    v.step(2)
    return len(cmds.drain())


def test_required_signing_refuses_unsigned_and_accepts_signed(tmp_path: Path) -> None:
    v = Vehicle(param_overrides={"MAV_SIGN_CFG": 2}, signing_key_path=str(tmp_path / "signing.key"))
    signed, plain = Gcs(v.port), Gcs(v.port)
    try:
        texts = v.bus.subscription("statustext")
        _setup(v, signed)  # from this host: a secure source
        assert any(t.text == "Signing key set" for t in texts.drain())
        _sign(signed)
        assert _commands(v, signed, lambda: signed.command_long(M.MAV_CMD_NAV_LAND)) == 1
        refused = v.mod.links[0].stats.rx_signature_refused
        assert _commands(v, plain, lambda: plain.command_long(M.MAV_CMD_NAV_TAKEOFF)) == 0
        assert v.mod.links[0].stats.rx_signature_refused == refused + 1
        # what the vehicle sends is signed with the key (the signed client's parser checks it)
        got = [m for m in signed.collect(v, 120) if m.get_type() == "HEARTBEAT"]
        assert got and all(m.get_signed() for m in got)
        # the key is on disk, owner-only, and a reboot enforces it again
        mode = stat.S_IMODE(os.stat(tmp_path / "signing.key").st_mode)
        assert mode == 0o600 and KEY.hex() in (tmp_path / "signing.key").read_text()
    finally:
        signed.close()
        plain.close()
        v.close()
    v2 = Vehicle(param_overrides={"MAV_SIGN_CFG": 2}, signing_key_path=str(tmp_path / "signing.key"))
    plain = Gcs(v2.port)
    try:
        assert _commands(v2, plain, lambda: plain.command_long(M.MAV_CMD_NAV_LAND)) == 0
    finally:
        plain.close()
        v2.close()


def test_replayed_frames_are_refused_and_forgeries_cannot_block_the_stream() -> None:
    v = Vehicle(param_overrides={"MAV_SIGN_CFG": 2})
    g = Gcs(v.port)
    try:
        _setup(v, g)
        _sign(g)
        frame = M.MAVLink_command_long_message(1, 1, M.MAV_CMD_NAV_LAND, 0, *[NAN] * 7).pack(g.mav)
        assert _commands(v, g, lambda: g.send_raw(frame)) == 1
        v.step(700)  # the first copy's ack timed out: a replay would be a new command
        assert _commands(v, g, lambda: g.send_raw(frame)) == 0  # same timestamp: a replay
        # a forged frame on the same stream with a far-future timestamp and a wrong signature ...
        forged = bytearray(M.MAVLink_command_long_message(1, 1, 400, 0, 1, *[NAN] * 6).pack(g.mav))
        forged[-12:-6] = (2**47).to_bytes(6, "little")
        forged[-1] ^= 0xFF
        assert _commands(v, g, lambda: g.send_raw(bytes(forged))) == 0
        # ... does not make the genuine sender's next frame look like a replay
        assert _commands(v, g, lambda: g.command_long(M.MAV_CMD_NAV_TAKEOFF)) == 1
    finally:
        g.close()
        v.close()


def test_setup_signing_only_from_a_secure_source_and_signed_once_keyed() -> None:
    v = Vehicle(param_overrides={"MAV_SIGN_CFG": 1})
    g = Gcs(v.port)
    try:
        texts = v.bus.subscription("statustext")
        msg = M.MAVLink_setup_signing_message(1, 1, list(KEY), 1)
        msg.rx_secure = False  # as if it came over the radio
        v.mod.incoming.on_setup_signing(v.mod.links[0], msg)
        assert v.mod.signing.key is None and "not a secure link" in texts.drain()[-1].text
        _setup(v, g)
        assert v.mod.signing.key == KEY
        other = Gcs(v.port)
        try:
            _setup(v, other, bytes(32 * [9]))  # unsigned: cannot replace the key
            assert v.mod.signing.key == KEY
            assert any("must be signed" in t.text for t in texts.drain())
            # MAV_SIGN_CFG = 1: this host counts as secure, so unsigned commands still pass here
            assert _commands(v, other, lambda: other.command_long(M.MAV_CMD_NAV_LAND)) == 1
        finally:
            other.close()
        _sign(g)
        g.send(M.MAVLink_setup_signing_message(1, 1, [0] * 32, 0))  # signed, all zero: disable
        v.step(2)
        assert v.mod.signing.key is None
        g.poll()  # what was sent before the change
        g.parser.signing.secret_key = None  # now read unsigned frames too
        later = of_type(g.collect(v, 120), "HEARTBEAT")
        assert later and not any(m.get_signed() for m in later)
    finally:
        g.close()
        v.close()


def test_a_key_that_cannot_be_stored_is_not_taken(tmp_path: Path) -> None:
    """A read-only or full card: SETUP_SIGNING is refused (said in a STATUSTEXT) and the vehicle
    neither signs nor requires the key it could not keep across a reboot."""
    (tmp_path / "blocker").write_text("")
    v = Vehicle(param_overrides={"MAV_SIGN_CFG": 2}, signing_key_path=str(tmp_path / "blocker" / "signing.key"))
    g = Gcs(v.port)
    try:
        texts = v.bus.subscription("statustext")
        _setup(v, g)
        assert v.mod.signing.key is None
        assert any("SETUP_SIGNING refused: key not saved" in t.text for t in texts.drain())
        assert _commands(v, g, lambda: g.command_long(M.MAV_CMD_NAV_LAND)) == 1  # still unsigned, still heard
        later = of_type(g.collect(v, 120), "HEARTBEAT")
        assert later and not any(m.get_signed() for m in later)
    finally:
        g.close()
        v.close()
