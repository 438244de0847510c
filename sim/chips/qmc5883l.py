"""Register-level QMC5883L emulator: CHIP_ID, soft reset, CNTL1 range / rate / mode, and the data
registers filled at the configured output rate on ``clock_us`` with DRDY, OVL (an axis beyond
the selected range) and DOR (a sample overwritten unread), little-endian X, Y, Z.

``feed()`` gives the field in the body frame (gauss); ``rotation`` (a PX4 rotation number) says
how the chip is mounted, so the chip sees ``body_to_sensor(rotation, field)``.
"""

from __future__ import annotations

from collections.abc import Callable

from mavfc.drivers.qmc5883l import (
    CHIP_ID,
    REG_CHIP_ID,
    REG_CNTL1,
    REG_CNTL2,
    REG_DATA,
    REG_STATUS,
    SOFT_RST,
    STATUS_DOR,
    STATUS_DRDY,
    STATUS_OVL,
)
from mavfc.lib.board_rotation import body_to_sensor

from .i2c import RegisterFile

Vec3 = tuple[float, float, float]
_LSB_PER_GAUSS = (12000.0, 3000.0, 12000.0, 3000.0)  # RNG field (2 and 3 reserved)
_FULL_SCALE = (2.0, 8.0, 2.0, 8.0)
_ODR_HZ = (10, 50, 100, 200)


class Qmc5883lChip(RegisterFile):
    def __init__(self, feed: Callable[[], Vec3], clock_us: Callable[[], int], rotation: int = 0,
                 chip_id: int = CHIP_ID) -> None:
        super().__init__()
        self.feed = feed
        self.clock_us = clock_us
        self.rotation = rotation
        self.chip_id = chip_id
        self.samples = 0
        self._power_on()

    def _power_on(self) -> None:
        self.regs[:] = bytes(256)
        self.regs[REG_CHIP_ID] = self.chip_id
        self._next_us: int | None = None

    def _advance(self) -> None:
        cntl1 = self.regs[REG_CNTL1]
        if cntl1 & 0x03 != 0x01:  # standby
            self._next_us = None
            return
        now = self.clock_us()
        period = 1_000_000 // _ODR_HZ[(cntl1 >> 2) & 3]
        if self._next_us is None:
            self._next_us = now + period
            return
        if now < self._next_us:
            return
        missed = (now - self._next_us) // period  # samples the chip made and overwrote since
        self._next_us = now + period if missed else self._next_us + period
        rng = (cntl1 >> 4) & 3
        field = body_to_sensor(self.rotation, self.feed())
        status = self.regs[REG_STATUS]
        if status & STATUS_DRDY or missed:
            status |= STATUS_DOR
        status |= STATUS_DRDY
        if any(abs(b) > _FULL_SCALE[rng] for b in field):
            status |= STATUS_OVL
        else:
            status &= ~STATUS_OVL
        lsb = _LSB_PER_GAUSS[rng]
        for i, b in enumerate(field):
            raw = max(-32768, min(32767, int(round(b * lsb))))
            self.regs[REG_DATA + 2 * i:REG_DATA + 2 * i + 2] = (raw & 0xFFFF).to_bytes(2, "little")
        self.regs[REG_STATUS] = status
        self.samples += 1

    def read(self, reg: int, n: int) -> bytes:
        self._advance()
        out = super().read(reg, n)
        if reg <= REG_STATUS and reg + n > REG_DATA:  # reading data clears DRDY and DOR
            self.regs[REG_STATUS] &= ~(STATUS_DRDY | STATUS_DOR)
        return out

    def on_write(self, reg: int, value: int) -> None:
        if reg == REG_CNTL2 and value & SOFT_RST:
            self._power_on()
            return
        if reg in (REG_CHIP_ID, REG_STATUS) or reg < REG_STATUS:
            return
        self.regs[reg] = value
