"""What every I2C chip driver shares: a readable :class:`DriverError`, an error-counting register
accessor (:class:`I2CDevice`) and a stuck-sensor detector (:class:`StuckDetector`).

Why one accessor for every chip: the failure policy must be the same for the IMU, the barometer
and the PWM chip, or the pre-arm check and SYS_STATUS would mean different things per device:

* every ``OSError`` from the bus is counted (``errors`` never decreases: the "since boot" figure
  that :class:`mavfc.msgs.DeviceHealth` carries);
* a failed transaction is retried at once, up to ``retries`` times (a glitch on a long cable
  usually costs one retry, not a sample);
* ``max_errors`` consecutive failed attempts declare the device *failed*; the driver then stops
  trusting it (``read()`` returns ``None``) until it has re-identified and re-configured the chip
  (it may have browned out and lost its registers);
* a sensor whose raw sample is bit-identical ``stuck_samples`` times in a row is *stuck*: a real
  ADC always shows a few LSB of noise, so a frozen value means a hung chip or a bus returning a
  latch.

Drivers take a ``clock`` (anything with ``now_us()``) and never read the wall clock, so the same
driver runs on the monotonic clock on the Pi and on the lockstep clock against the emulators.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

from mavfc.msgs import DeviceHealth

try:  # smbus2 is the Pi dependency; only transfers longer than 32 bytes (MPU-6050 FIFO) need it
    from smbus2 import i2c_msg
except ImportError:  # pragma: no cover - a Pi install always has it
    i2c_msg = None


class Clock(Protocol):
    def now_us(self) -> int: ...


class DriverError(Exception):
    """A device that cannot be used: absent, wrong identity, refused configuration, or failed.

    The message names the chip, the bus, the address and what was seen against what was expected,
    because it ends up in a STATUSTEXT or on the console of someone holding a soldering iron."""

    def __init__(self, chip: str, bus: object, address: int, what: str, *, seen: object = None,
                 expected: object = None) -> None:
        self.chip, self.bus, self.address, self.what = chip, bus, address, what
        self.seen, self.expected = seen, expected
        msg = f"{chip} on {describe_bus(bus)} at 0x{address:02x}: {what}"
        if seen is not None or expected is not None:
            msg += f" (seen {_fmt(seen)}, expected {_fmt(expected)})"
        super().__init__(msg)


def _fmt(v: object) -> str:
    if isinstance(v, int) and not isinstance(v, bool):
        return f"0x{v:02x}"
    if isinstance(v, (tuple, list)) and v and all(isinstance(x, int) for x in v):
        return "/".join(f"0x{x:02x}" for x in v)
    return str(v)


def describe_bus(bus: object) -> str:
    """``i2c-1`` for bus 1 (an int, or an object with a ``bus`` number like the emulated bus)."""
    n = bus if isinstance(bus, int) else getattr(bus, "bus", None)
    return f"i2c-{n}" if isinstance(n, int) else "i2c"


class I2CDevice:
    """One chip at one address on an ``smbus2.SMBus``-like bus, with error counting and retries.

    Transfers raise ``OSError`` after the last retry (so a driver can decide what a lost transfer
    means); :attr:`failed` is set once ``max_errors`` consecutive attempts have failed."""

    def __init__(self, bus: Any, address: int, *, chip: str, max_errors: int = 10, retries: int = 2,
                 bus_id: int | None = None) -> None:
        if max_errors < 1:
            raise ValueError("max_errors must be >= 1")
        self.bus = bus
        self.address = address
        self.chip = chip
        self.bus_id = bus_id if bus_id is not None else getattr(bus, "bus", None)
        self.max_errors = max_errors
        self.retries = max(0, retries)
        self.errors = 0  # every OSError since boot
        self.consecutive_errors = 0
        self.failed = False
        self.failures = 0  # times the device was declared failed
        self.last_error = ""
        self.transfers = 0  # successful calls into the bus (what a sample costs, for the bench)

    def error(self, what: str, *, seen: object = None, expected: object = None) -> DriverError:
        return DriverError(self.chip, self.bus_id if self.bus_id is not None else self.bus, self.address, what,
                           seen=seen, expected=expected)

    def call(self, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)`` (a bus method) under the error policy: counted, retried, failure declared."""
        for attempt in range(self.retries + 1):
            try:
                out = fn(*args)
            except OSError as exc:
                self.errors += 1
                self.consecutive_errors += 1
                self.last_error = f"{exc.strerror or exc}" if isinstance(exc.strerror, str) else str(exc)
                if self.consecutive_errors >= self.max_errors and not self.failed:
                    self.failed = True
                    self.failures += 1
                if attempt == self.retries or self.failed:
                    raise
                continue
            self.consecutive_errors = 0
            self.transfers += 1
            return out
        raise AssertionError("unreachable")  # pragma: no cover

    def mark_recovered(self) -> None:
        """The driver re-identified and re-configured the chip: trust it again."""
        self.failed = False
        self.consecutive_errors = 0

    # ------------------------------------------------------------------ register access
    def read_byte(self, register: int) -> int:
        return self.call(self.bus.read_byte_data, self.address, register)

    def write_byte(self, register: int, value: int) -> None:
        self.call(self.bus.write_byte_data, self.address, register, value & 0xFF)

    def read_block(self, register: int, length: int) -> Sequence[int]:
        """``length`` bytes from ``register`` on: one SMBus block read up to 32 bytes (a list),
        else one combined write-register / read transfer (``i2c_rdwr``, no 32-byte limit; the
        reply as ``bytes``, copied out of the kernel buffer in one go: iterating an
        ``i2c_msg`` costs ~0.3 us per byte in Python)."""
        if length <= 32:
            return self.call(self.bus.read_i2c_block_data, self.address, register, length)
        if i2c_msg is None:  # pragma: no cover
            raise RuntimeError("smbus2 is needed for transfers over 32 bytes")

        def rdwr() -> bytes:
            w, r = i2c_msg.write(self.address, [register]), i2c_msg.read(self.address, length)
            self.bus.i2c_rdwr(w, r)
            return bytes(r)

        return self.call(rdwr)

    def write_block(self, register: int, data: Sequence[int]) -> None:
        self.call(self.bus.write_i2c_block_data, self.address, register, [d & 0xFF for d in data])


class StuckDetector:
    """Counts bit-identical raw samples in a row; ``stuck`` once there are ``limit`` of them."""

    __slots__ = ("limit", "_last", "_same", "stuck")

    def __init__(self, limit: int = 50) -> None:
        self.limit = max(2, limit)
        self._last: object = None
        self._same = 0
        self.stuck = False

    def feed(self, raw: object) -> bool:
        if raw == self._last:
            self._same += 1
            if self._same + 1 >= self.limit:
                self.stuck = True
        else:
            self._last = raw
            self._same = 0
            self.stuck = False
        return self.stuck

    def reset(self) -> None:
        self._last = None
        self._same = 0
        self.stuck = False


def health(name: str, dev: I2CDevice | None, chip: str, *, present: bool = True, stuck: bool = False,
           stale_reason: str = "", enabled: bool = True) -> DeviceHealth:
    """The DeviceHealth for a device: the first reason that makes it unhealthy wins."""
    if dev is None or not present:
        return DeviceHealth(name, chip, False, enabled, False, 0 if dev is None else dev.errors,
                            stale_reason or "not detected")
    if dev.failed:
        return DeviceHealth(name, chip, True, enabled, False, dev.errors,
                            f"failed after {dev.max_errors} bus errors ({dev.last_error})")
    if stuck:
        return DeviceHealth(name, chip, True, enabled, False, dev.errors, "stuck: identical samples")
    if stale_reason:
        return DeviceHealth(name, chip, True, enabled, False, dev.errors, stale_reason)
    return DeviceHealth(name, chip, True, enabled, True, dev.errors, "")
