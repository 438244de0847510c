"""MAVLink 2 message signing, with pymavlink's own signing (no hand-made SHA-256 here).

One secret key for the vehicle; each link has one ``MAVLinkSigning`` state shared by its parser
and its packers, so the link's outgoing timestamp is monotonic whatever component sends, and the
replay table (last timestamp per (link id, system, component)) survives a parser reset.

Policy (PX4's ``MAV_SIGN_CFG``): 0 = signing off (a stored key is kept but not used); 1 = sign
everything and refuse unsigned messages except on a secure link; 2 = refuse unsigned messages
everywhere. RADIO_STATUS is always accepted unsigned (the radio itself cannot sign). A link may
override the parameter: ``require_signing=True`` always refuses unsigned input once a key is set,
``False`` never does. A link is *secure* when its spec says so (a USB cable) or, for UDP, when the
datagram comes from this host (loopback).

SETUP_SIGNING is accepted only from a secure source, and once a key is set only if it is itself
signed with the current key (otherwise anyone could replace it). An all-zero key with timestamp 0
disables signing. The key is stored owner-only (0600), atomically, file and directory flushed, and
never logged; the timestamp is stored with it at least once a minute and on boot the larger of the
stored value and the clock is used, so a reboot never reuses timestamps.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mavfc.durable import backup_path, fsync_dir, read_with_fallback, write_atomic
from mavfc.mavlink_dialect import mavlink as M

SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01 00:00 GMT
ALWAYS_UNSIGNED = frozenset({M.MAVLINK_MSG_ID_RADIO_STATUS})
SAVE_INTERVAL_US = 60_000_000


def signing_timestamp(unix_us: int) -> int:
    """MAVLink signing time: 10 us units since 2015-01-01."""
    return max(0, (int(unix_us) - SIGNING_EPOCH_UNIX_S * 1_000_000) // 10)


class KeyStore:
    """The key file: JSON ``{"key": hex, "timestamp": int}``, mode 0600, written with
    :func:`mavfc.durable.write_atomic` (the previous key kept as ``.bak``, also 0600)."""

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        self.path = Path(path) if path is not None else None

    @staticmethod
    def _parse(text: str) -> tuple[bytes, int]:
        data = json.loads(text)
        key = bytes.fromhex(data["key"])
        if len(key) != 32:
            raise ValueError("key is not 32 bytes")
        return key, int(data.get("timestamp", 0))

    def load(self) -> tuple[bytes | None, int, str]:
        """(key, timestamp, problem); no file is no key, a bad one falls back or is reported, never fatal."""
        if self.path is None:
            return None, 0, ""

        def parse(text: str) -> tuple[bytes, int]:
            try:
                return self._parse(text)
            except (KeyError, TypeError) as exc:
                raise ValueError(str(exc)) from exc

        got, problem = read_with_fallback(self.path, parse)
        problem = f"Signing: {problem}" if problem else ""
        return (got[0], got[1], problem) if got is not None else (None, 0, problem)

    def save(self, key: bytes | None, timestamp: int) -> None:
        if self.path is None:
            return
        if key is None:
            for p in (self.path, backup_path(self.path)):
                p.unlink(missing_ok=True)
            if self.path.parent.exists():
                fsync_dir(self.path.parent)
            return
        write_atomic(self.path, json.dumps({"key": key.hex(), "timestamp": int(timestamp)}).encode(), mode=0o600)


class VehicleSigning:
    """The vehicle's key and policy, applied to every link's shared signing state."""

    def __init__(self, store: KeyStore, now_unix_us: Callable[[], int] | None) -> None:
        self.store = store
        self._now = now_unix_us
        self.key, stored_ts, self.problem = store.load()
        self.mode = 0  # MAV_SIGN_CFG
        self._links: list[Any] = []
        self._timestamp = max(stored_ts, self._clock_ts())
        self._saved_us = -1
        self.refused = 0  # SETUP_SIGNING refused (insecure source / unsigned while keyed)

    def _clock_ts(self) -> int:
        return signing_timestamp(self._now()) if self._now is not None else 0

    # ------------------------------------------------------------------ policy
    def attach(self, links: list[Any]) -> None:
        self._links = links
        self.apply()

    def active(self) -> bool:
        return self.key is not None and self.mode > 0

    def _enforced(self, link: Any) -> bool:
        if self.key is None:
            return False
        if link.require_signing is not None:
            return bool(link.require_signing)
        return self.mode > 0

    def _allow_unsigned(self, link: Any) -> Callable[[Any, int], bool]:
        def allow(mav: Any, msg_id: int) -> bool:
            if msg_id in ALWAYS_UNSIGNED or not self._enforced(link):
                return True
            return self.mode == 1 and link.require_signing is None and link.rx_secure
        return allow

    def apply(self) -> None:
        """(Re)configure every link: key, link id, outgoing signing, the unsigned-message policy."""
        for link in self._links:
            s = link.signing
            use = self.key is not None and (self.mode > 0 or bool(link.require_signing))
            s.secret_key = self.key if use else None
            s.sign_outgoing = use
            s.link_id = link.link_id & 0xFF
            s.timestamp = max(s.timestamp, self._timestamp)
            s.allow_unsigned_callback = self._allow_unsigned(link)

    # ------------------------------------------------------------------ key changes
    def setup(self, msg: Any, secure: bool) -> str:
        """Handle SETUP_SIGNING; returns the STATUSTEXT to show."""
        if not secure:
            self.refused += 1
            return "SETUP_SIGNING refused: not a secure link"
        if self.key is not None and not msg.get_signed():
            self.refused += 1
            return "SETUP_SIGNING refused: must be signed with the current key"
        key: bytes | None = bytes(msg.secret_key)
        if not any(key) and msg.initial_timestamp == 0:  # type: ignore[arg-type]
            key, timestamp = None, self._timestamp
            text = "Signing disabled"
        else:
            timestamp = max(self._timestamp, int(msg.initial_timestamp), self._clock_ts())
            text = "Signing key set" + ("" if self.mode else " (MAV_SIGN_CFG = 0: not enforced)")
        # stored first: a key that a reboot would lose (read-only or full card) is not taken at all,
        # or the vehicle would sign with one key now and another (or none) after the next boot
        try:
            self.store.save(key, timestamp)
        except OSError as exc:
            self.refused += 1
            return f"SETUP_SIGNING refused: key not saved ({exc.strerror or exc})"
        self.key, self._timestamp = key, timestamp
        for link in self._links:
            link.signing.stream_timestamps.clear()  # a new key starts new streams
            link.signing.timestamp = self._timestamp
        self.apply()
        self._saved_us = self._now() if self._now is not None else 0
        return text

    def tick(self) -> None:
        """Keep the timestamps at least at the clock; store the timestamp once a minute."""
        ts = self._clock_ts()
        for link in self._links:
            ts = max(ts, link.signing.timestamp)
        for link in self._links:
            link.signing.timestamp = max(link.signing.timestamp, self._clock_ts())
        self._timestamp = max(self._timestamp, ts)
        if self.key is not None and self._now is not None:
            now = self._now()
            if self._saved_us < 0 or now - self._saved_us >= SAVE_INTERVAL_US:
                self._saved_us = now
                try:
                    self.store.save(self.key, self._timestamp)
                except OSError:
                    pass  # a full disk must not stop the link; the next minute retries
