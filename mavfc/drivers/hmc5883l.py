"""Honeywell HMC5883L magnetometer over I2C.

Registers (HMC5883L datasheet): CRA 0x00 (averaging 6:5, data rate 4:2, bias 1:0), CRB 0x01
(gain 7:5), MODE 0x02 (0 continuous), data 0x03..0x08 big-endian signed in the order **X, Z, Y**,
STATUS 0x09 (bit0 RDY, bit1 LOCK), identification 0x0A..0x0C = ``'H' '4' '3'``.

Why status and data are two transactions: in the data registers the chip's pointer rolls from
0x08 back to 0x03, so a 7-byte burst from 0x03 never reaches the status register. An axis that
reads -4096 has overflowed (the gain is too high for the field): the sample is dropped and
counted. ``read()`` returns the field in the CHIP frame, gauss.
"""

from __future__ import annotations

from typing import Any

from mavfc.drivers._i2c_common import DriverError, I2cDevice, guarded, s16_be
from mavfc.hal.base import MagSample
from mavfc.msgs import DeviceHealth

REG_CRA = 0x00
REG_CRB = 0x01
REG_MODE = 0x02
REG_DATA = 0x03
REG_STATUS = 0x09
REG_ID = 0x0A
IDENT = b"H43"
STATUS_RDY = 0x01
OVERFLOW = -4096

# gain field -> (full scale gauss, LSB per gauss), datasheet table 9
GAINS = {0: (0.88, 1370.0), 1: (1.3, 1090.0), 2: (1.9, 820.0), 3: (2.5, 660.0), 4: (4.0, 440.0),
         5: (4.7, 390.0), 6: (5.6, 330.0), 7: (8.1, 230.0)}
RATES = {0.75: 0, 1.5: 1, 3.0: 2, 7.5: 3, 15.0: 4, 30.0: 5, 75.0: 6}
AVERAGING = {1: 0, 2: 1, 4: 2, 8: 3}


class Hmc5883l:
    """Continuous mode at ``rate_hz`` with ``averaging`` samples. Raises :class:`DriverError` if
    the chip is absent or does not identify as ``H43``; afterwards ``read()`` never raises."""

    def __init__(self, bus: Any, address: int = 0x1E, *, clock: Any, gain: int = 1, rate_hz: float = 75.0,
                 averaging: int = 8, name: str = "mag", fail_after: int = 5, stuck_after: int = 100) -> None:
        if gain not in GAINS or float(rate_hz) not in RATES or averaging not in AVERAGING:
            raise ValueError(f"HMC5883L: gain in 0..7, rate_hz in {sorted(RATES)}, averaging in {sorted(AVERAGING)}")
        self.range_gauss, self.lsb_per_gauss = GAINS[gain]
        self.cra = (AVERAGING[averaging] << 5) | (RATES[float(rate_hz)] << 2)
        self.crb = gain << 5
        self.dev = I2cDevice(bus, address, name, "hmc5883l", fail_after=fail_after, stuck_after=stuck_after)
        self.clock = clock
        self.data_timeout_us = 500_000  # no sample for this long: unhealthy
        self.overflows = 0
        try:
            self._configure()
        except OSError as exc:
            self.dev.count_error(exc)
            raise DriverError("hmc5883l", bus, address, f"does not answer ({exc})") from exc
        self.dev.start(clock.now_us())

    def _configure(self) -> None:
        ident = bytes(self.dev.read_block(REG_ID, 3))
        if ident != IDENT:
            raise DriverError("hmc5883l", self.dev.bus, self.dev.address,
                              "wrong identification (a QMC5883L answers at 0x0D instead)", seen=ident, expected=IDENT)
        self.dev.write_byte(REG_CRA, self.cra)
        self.dev.write_byte(REG_CRB, self.crb)
        self.dev.write_byte(REG_MODE, 0x00)
        got = bytes(self.dev.read_block(REG_CRA, 3))
        if got != bytes([self.cra, self.crb, 0x00]):
            raise DriverError("hmc5883l", self.dev.bus, self.dev.address, "configuration not taken (CRA, CRB, MODE)",
                              seen=tuple(got), expected=(self.cra, self.crb, 0x00))

    def read(self) -> MagSample | None:
        dev = self.dev
        if dev.reinit_if_needed(self.clock.now_us(), self.data_timeout_us, self._configure):  # failed or silent
            return None
        status = guarded(dev, lambda: dev.read_byte(REG_STATUS))
        if status is None or not status & STATUS_RDY:
            return None
        raw = guarded(dev, lambda: dev.read_block(REG_DATA, 6))
        if raw is None:
            return None
        x, z, y = s16_be(raw[0], raw[1]), s16_be(raw[2], raw[3]), s16_be(raw[4], raw[5])
        if OVERFLOW in (x, y, z):
            self.overflows += 1
            return None
        dev.check_stuck((x, y, z), self.clock.now_us())
        k = 1.0 / self.lsb_per_gauss
        return MagSample(self.clock.now_us(), (x * k, y * k, z * k))

    def health(self) -> DeviceHealth:
        return self.dev.health(self.clock.now_us(), self.data_timeout_us)
