"""Register-level HMC5883L emulator: identification ``H43``, CRA / CRB / MODE, big-endian data in
the chip's X, Z, Y order at the configured rate, RDY, -4096 on an axis beyond the ADC range, and
the chip's pointer rules (0x08 rolls back to 0x03, 0x0C back to 0x00).

``feed()`` gives the field in the body frame (gauss); the chip is mounted with ``rotation``.
"""

from __future__ import annotations

from collections.abc import Callable

from mavfc.drivers.hmc5883l import GAINS, IDENT, OVERFLOW, REG_CRA, REG_CRB, REG_DATA, REG_ID, REG_MODE, REG_STATUS
from mavfc.lib.board_rotation import body_to_sensor

from .i2c import RegisterFile

Vec3 = tuple[float, float, float]
_RATE_HZ = (0.75, 1.5, 3.0, 7.5, 15.0, 30.0, 75.0, 75.0)


class Hmc5883lChip(RegisterFile):
    def __init__(self, feed: Callable[[], Vec3], clock_us: Callable[[], int], rotation: int = 0,
                 ident: bytes = IDENT) -> None:
        super().__init__()
        self.feed = feed
        self.clock_us = clock_us
        self.rotation = rotation
        self.samples = 0
        self.regs[REG_CRA], self.regs[REG_CRB], self.regs[REG_MODE] = 0x10, 0x20, 0x01  # power-on values
        self.regs[REG_ID:REG_ID + 3] = ident
        self._next_us: int | None = None
        self._single_due_us: int | None = None

    def _measure(self) -> None:
        lsb = GAINS[self.regs[REG_CRB] >> 5][1]
        bx, by, bz = body_to_sensor(self.rotation, self.feed())
        for i, b in enumerate((bx, bz, by)):  # the chip's register order
            raw = int(round(b * lsb))
            if not -2048 <= raw <= 2047:
                raw = OVERFLOW
            self.regs[REG_DATA + 2 * i:REG_DATA + 2 * i + 2] = (raw & 0xFFFF).to_bytes(2, "big")
        self.regs[REG_STATUS] |= 0x01
        self.samples += 1

    def _advance(self) -> None:
        now = self.clock_us()
        mode = self.regs[REG_MODE] & 0x03
        if self._single_due_us is not None and now >= self._single_due_us:
            self._single_due_us = None
            self._measure()
            self.regs[REG_MODE] = 0x03  # idle after a single measurement
        if mode != 0:
            self._next_us = None
            return
        period = int(1e6 / _RATE_HZ[(self.regs[REG_CRA] >> 2) & 7])
        if self._next_us is None:
            self._next_us = now + period
        elif now >= self._next_us:
            self._next_us = now + period if now - self._next_us > period else self._next_us + period
            self._measure()

    def read(self, reg: int, n: int) -> bytes:
        self._advance()
        out = bytearray()
        r = reg
        touched_data = False
        for _ in range(n):
            out.append(self.on_read(r))
            touched_data |= REG_DATA <= r <= REG_DATA + 5
            r = REG_DATA if r == REG_DATA + 5 else (0x00 if r == 0x0C else r + 1)
        if touched_data:
            self.regs[REG_STATUS] &= ~0x01
        return bytes(out)

    def on_write(self, reg: int, value: int) -> None:
        if reg not in (REG_CRA, REG_CRB, REG_MODE):
            return  # data, status and identification are read-only
        self.regs[reg] = value
        if reg == REG_MODE:
            self._next_us = None
            if value & 0x03 == 0x01:
                self._single_due_us = self.clock_us() + 6000
