"""What the slow I2C sensor drivers (BMP280, QMC5883L, HMC5883L) share: an error-counting register
accessor and a health record.

Why a private file: engineer "drivers" owns ``mavfc/drivers/base.py`` (``DriverError`` and its
own error-counting helper) on another branch; these drivers use this small copy with the same
names so the integrator can point the imports at ``base.py`` without touching the logic.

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

from mavfc.msgs import DeviceHealth


class DriverError(Exception):
    """A device that cannot be used: absent, wrong identity, or configuration refused."""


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
        self.reason = ""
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

    def check_stuck(self, raw: Sequence[int]) -> None:
        if raw == self._last_raw:
            self._same_count += 1
            if self._same_count >= self.stuck_after and not self.stuck:
                self.stuck = True
        else:
            self._same_count = 0
            self.stuck = False
            self._last_raw = raw

    def health(self, extra_reason: str = "") -> DeviceHealth:
        healthy = self.present and not self.failed and not self.stuck and not extra_reason
        reason = self.reason or (f"{self.chip}: stuck, {self._same_count} identical samples" if self.stuck
                                 else extra_reason)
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
