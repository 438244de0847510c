"""What the slow I2C sensor drivers (BMP280, QMC5883L, HMC5883L) share: an error-counting register
accessor and a health record.

Why a private file next to ``mavfc/drivers/base.py``: ``base.I2CDevice`` retries inside each
transfer and raises after the last retry (right for the IMU, whose driver decides per transfer);
these slow sensors want "count, give up this poll, try again next poll" and a silence watchdog.
``DriverError`` is the shared one from ``base.py``.

The policy, one place for all three chips:

* every bus ``OSError`` is counted (``errors`` never decreases: it is the "since boot" figure
  SYS_STATUS and the pre-arm check report);
* ``fail_after`` consecutive failed transactions declare the device failed (``healthy`` False
  with a reason); the driver keeps retrying, and the first good read after a failure
  re-configures the chip (it may have browned out and lost its registers) before it is trusted;
* ``stuck_after`` identical raw samples in a row declare it stuck (a real ADC always shows a
  few LSB of noise; a frozen value means a hung chip or a dead bus returning a latch).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from mavfc.drivers.base import DriverError
from mavfc.msgs import DeviceHealth

__all__ = ["DriverError", "I2cDevice", "guarded", "s16_be", "s16_le"]


class I2cDevice:
    """One chip on one bus: register reads and writes that count errors instead of raising."""

    def __init__(self, bus: Any, address: int, name: str, chip: str, *, fail_after: int = 5,
                 stuck_after: int = 100) -> None:
        self.bus = bus
        self.address = address
        self.name = name
        self.chip = chip
        self.fail_after = fail_after
        self.stuck_after = stuck_after
        self.errors = 0  # bus errors since boot
        self.consecutive_errors = 0
        self.failed = False  # fail_after consecutive errors seen; cleared by a successful re-init
        self.failures = 0  # how many times the device was declared failed
        self.present = False  # identified at least once
        self.started_us = 0
        self._reinit_us = -(1 << 62)
        self.reinits = 0  # configurations after boot (after a failure or a silence)
        self.reason = ""
        self.last_sample_us: int | None = None  # when the last good sample was read
        self._last_raw: Sequence[int] | None = None
        self._same_count = 0
        self.stuck = False

    # ------------------------------------------------------------------ raw access (raise OSError)
    def read_block(self, register: int, length: int) -> list[int]:
        return self.bus.read_i2c_block_data(self.address, register, length)

    def read_byte(self, register: int) -> int:
        return self.bus.read_byte_data(self.address, register)

    def write_byte(self, register: int, value: int) -> None:
        self.bus.write_byte_data(self.address, register, value & 0xFF)

    # ------------------------------------------------------------------ bookkeeping
    def start(self, now_us: int) -> None:
        """The chip was identified and configured."""
        self.present = True
        self.started_us = now_us

    def needs_reinit(self, now_us: int, timeout_us: int) -> bool:
        """Failed (every poll retries), or silent for ``timeout_us`` (a brown-out leaves a chip
        answering but idle; retried at most once per ``timeout_us``): configure it again."""
        if self.failed:
            return True
        silent = now_us - (self.last_sample_us or self.started_us) > timeout_us
        if not silent or now_us - self._reinit_us < timeout_us:
            return False
        self._reinit_us = now_us
        self.reinits += 1
        return True

    def reinit_if_needed(self, now_us: int, timeout_us: int, configure: Callable[[], None]) -> bool:
        """The poll's first step for every slow sensor: when failed or silent (see
        :meth:`needs_reinit`), run ``configure`` and spend this poll on it (True: read nothing now).
        A bus error during it is counted; a wrong answer (``DriverError``) is left for the next try."""
        if not self.needs_reinit(now_us, timeout_us):
            return False
        try:
            configure()
        except (OSError, DriverError) as exc:
            if isinstance(exc, OSError):
                self.count_error(exc)
            return True
        self.recovered()
        return True

    def count_error(self, exc: OSError) -> None:
        self.errors += 1
        self.consecutive_errors += 1
        if not self.failed and self.consecutive_errors >= self.fail_after:
            self.failed = True
            self.failures += 1
            self.reason = f"{self.chip} at 0x{self.address:02x}: {self.consecutive_errors} bus errors in a row ({exc})"

    def count_success(self) -> None:
        self.consecutive_errors = 0

    def recovered(self) -> None:
        """The chip answered and was re-configured after a failure."""
        self.failed = False
        self.reason = ""

    def check_stuck(self, raw: Sequence[int], now_us: int) -> None:
        """A new sample arrived (its raw words): note the time and whether it is frozen."""
        self.last_sample_us = now_us
        if raw == self._last_raw:
            self._same_count += 1
            if self._same_count >= self.stuck_after and not self.stuck:
                self.stuck = True
        else:
            self._same_count = 0
            self.stuck = False
            self._last_raw = raw

    def health(self, now_us: int, timeout_us: int) -> DeviceHealth:
        """Failed, stuck, or silent for ``timeout_us`` (a chip that stopped converting raises no
        bus error: only the missing samples show it)."""
        if self.reason:
            reason = self.reason
        elif self.stuck:
            reason = f"{self.chip}: stuck, {self._same_count} identical samples"
        elif self.present and now_us - (self.last_sample_us or self.started_us) > timeout_us:
            reason = f"{self.chip}: no data for {timeout_us / 1e6:.1f} s"
        else:
            reason = ""
        healthy = self.present and not self.failed and not reason
        return DeviceHealth(self.name, self.chip, self.present, True, healthy, self.errors, "" if healthy else reason)


def guarded(dev: I2cDevice, op: Callable[[], Any]) -> Any:
    """Run one bus operation; on ``OSError`` count it and return ``None`` (never raise)."""
    try:
        out = op()
    except OSError as exc:
        dev.count_error(exc)
        return None
    dev.count_success()
    return out


def s16_le(lo: int, hi: int) -> int:
    v = lo | (hi << 8)
    return v - 0x10000 if v & 0x8000 else v


def s16_be(hi: int, lo: int) -> int:
    v = (hi << 8) | lo
    return v - 0x10000 if v & 0x8000 else v
