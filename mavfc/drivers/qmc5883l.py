"""QST QMC5883L magnetometer over I2C (the chip most "HMC5883L" boards carry today).

Registers (QMC5883L datasheet, as PX4's driver uses them): data 0x00..0x05 X, Y, Z little-endian
signed; STATUS 0x06 (bit0 DRDY, bit1 OVL, bit2 DOR); CNTL1 0x09 (OSR 7:6, RNG 5:4, ODR 3:2,
MODE 1:0); CNTL2 0x0A (bit7 SOFT_RST, bit6 ROL_PNT); SET/RESET period 0x0B <- 0x01 (the datasheet
asks for it); CHIP_ID 0x0D = 0xFF.

One 7-byte burst from 0x00 per poll gives the data and the status latched with it: no DRDY means
nothing new (``None``); OVL means an axis saturated (the sample is dropped and counted, as PX4
does). ``read()`` returns the field in the CHIP frame, gauss; the sensors module applies the
mounting rotation (``CAL_MAG0_ROT``) and the calibration.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from mavfc.drivers._i2c_common import DriverError, I2cDevice, guarded, s16_le
from mavfc.hal.base import MagSample
from mavfc.msgs import DeviceHealth

REG_DATA = 0x00
REG_STATUS = 0x06
REG_CNTL1 = 0x09
REG_CNTL2 = 0x0A
REG_SET_RESET = 0x0B
REG_CHIP_ID = 0x0D
CHIP_ID = 0xFF
STATUS_DRDY, STATUS_OVL, STATUS_DOR = 0x01, 0x02, 0x04
SOFT_RST = 0x80

RANGES = {2: (0b00, 12000.0), 8: (0b01, 3000.0)}  # full scale gauss -> (RNG field, LSB per gauss)
ODRS = {10: 0b00, 50: 0b01, 100: 0b10, 200: 0b11}
OSRS = {512: 0b00, 256: 0b01, 128: 0b10, 64: 0b11}
MODE_CONTINUOUS = 0b01


class Qmc5883l:
    """Continuous mode at ``odr_hz``. Raises :class:`DriverError` at construction if the chip is
    absent or not a QMC5883L; afterwards ``read()`` never raises."""

    def __init__(self, bus: Any, address: int = 0x0D, *, clock: Any, range_gauss: int = 2, odr_hz: int = 50,
                 oversampling: int = 512, name: str = "mag", fail_after: int = 5, stuck_after: int = 100,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if range_gauss not in RANGES or odr_hz not in ODRS or oversampling not in OSRS:
            raise ValueError(f"QMC5883L: range_gauss in {sorted(RANGES)}, odr_hz in {sorted(ODRS)}, "
                             f"oversampling in {sorted(OSRS)}")
        rng, self.lsb_per_gauss = RANGES[range_gauss]
        self.cntl1 = (OSRS[oversampling] << 6) | (rng << 4) | (ODRS[odr_hz] << 2) | MODE_CONTINUOUS
        self.dev = I2cDevice(bus, address, name, "qmc5883l", fail_after=fail_after, stuck_after=stuck_after)
        self.clock = clock
        self.data_timeout_us = 500_000  # no sample for this long: unhealthy
        self._sleep = sleep
        self.overflows = 0  # samples dropped because an axis saturated (OVL)
        self.data_overruns = 0  # DOR: the chip overwrote data we had not read (polling too slowly)
        try:
            self._configure()
        except OSError as exc:
            self.dev.count_error(exc)
            raise DriverError("qmc5883l", bus, address, f"does not answer ({exc})") from exc
        self.dev.start(clock.now_us())

    def _configure(self, reset: bool = True) -> None:
        """Identify, soft-reset (at boot only: its 10 ms wait must not stall the loop in flight,
        and a chip that browned out is at its power-on state anyway), configure, check."""
        chip_id = self.dev.read_byte(REG_CHIP_ID)
        if chip_id != CHIP_ID:
            raise DriverError("qmc5883l", self.dev.bus, self.dev.address, "wrong chip id", seen=chip_id,
                              expected=CHIP_ID)
        if reset:
            self.dev.write_byte(REG_CNTL2, SOFT_RST)
            self._sleep(0.01)  # power-on reset after SOFT_RST
        self.dev.write_byte(REG_SET_RESET, 0x01)
        self.dev.write_byte(REG_CNTL1, self.cntl1)
        got = self.dev.read_byte(REG_CNTL1)
        if got != self.cntl1:
            raise DriverError("qmc5883l", self.dev.bus, self.dev.address, "CNTL1 not taken", seen=got,
                              expected=self.cntl1)

    def read(self) -> MagSample | None:
        dev = self.dev
        reconfigure = lambda: self._configure(reset=False)  # noqa: E731
        if dev.reinit_if_needed(self.clock.now_us(), self.data_timeout_us, reconfigure):  # failed or silent
            return None
        raw = guarded(dev, lambda: dev.read_block(REG_DATA, 7))
        if raw is None:
            return None
        status = raw[6]
        if not status & STATUS_DRDY:
            return None
        if status & STATUS_DOR:
            self.data_overruns += 1
        if status & STATUS_OVL:
            self.overflows += 1
            return None
        x, y, z = s16_le(raw[0], raw[1]), s16_le(raw[2], raw[3]), s16_le(raw[4], raw[5])
        dev.check_stuck((x, y, z), self.clock.now_us())
        k = 1.0 / self.lsb_per_gauss
        return MagSample(self.clock.now_us(), (x * k, y * k, z * k))

    def health(self) -> DeviceHealth:
        return self.dev.health(self.clock.now_us(), self.data_timeout_us)
