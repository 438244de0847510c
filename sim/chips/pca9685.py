"""Register-level PCA9685 emulator: what the ESCs would see.

It keeps what matters for the pulses the way the chip does (``sim-logs-formats.md`` section 8.2):
MODE1 power-on SLEEP (outputs off), PRE_SCALE writable only while SLEEP is set (a write while
awake is ignored and counted in ``ignored_prescale_writes``), AI: without auto-increment every
byte of a block write lands on the same register, RESTART self-clearing, per-channel
LEDn_ON/OFF with the full-on / full-off bits, and the ALL_LED registers. :meth:`pulse_us` is the
high time an ESC would measure; ``frequency_hz`` what a scope would show.
"""

from __future__ import annotations

from sim.chips.i2c import RegisterFile

MODE1, MODE2, LED0, ALL_LED, PRE_SCALE = 0x00, 0x01, 0x06, 0xFA, 0xFE
SLEEP, AI, RESTART = 0x10, 0x20, 0x80
OSC_HZ = 25_000_000.0


class Pca9685Chip(RegisterFile):
    def __init__(self) -> None:
        super().__init__()
        self.regs[MODE1] = 0x11  # SLEEP | ALLCALL
        self.regs[MODE2] = 0x04  # OUTDRV
        self.regs[PRE_SCALE] = 0x1E  # 200 Hz
        for ch in range(16):
            self.regs[LED0 + 4 * ch + 3] = 0x10  # full off
        self.ignored_prescale_writes = 0
        self.block_writes = 0

    def write(self, reg: int, data: bytes) -> None:
        self.block_writes += 1
        if self.regs[MODE1] & AI:
            super().write(reg, data)
            return
        for v in data:  # no auto-increment: every byte to the same register
            self.writes.append((reg, v))
            self.on_write(reg, v)

    def on_write(self, reg: int, value: int) -> None:
        if reg == PRE_SCALE:
            if not self.regs[MODE1] & SLEEP:
                self.ignored_prescale_writes += 1
                return
            self.regs[reg] = max(3, value)  # the chip clamps the prescaler to >= 3
            return
        if reg == MODE1:
            self.regs[reg] = value & ~RESTART  # RESTART self-clears once the PWM restarts
            return
        if ALL_LED <= reg <= ALL_LED + 3:  # ALL_LED_*: every channel's same register
            k = reg - ALL_LED
            for ch in range(16):
                self.regs[LED0 + 4 * ch + k] = value
            return
        self.regs[reg] = value

    @property
    def asleep(self) -> bool:
        return bool(self.regs[MODE1] & SLEEP)

    @property
    def frequency_hz(self) -> float:
        return OSC_HZ / (4096.0 * (self.regs[PRE_SCALE] + 1))

    @property
    def period_us(self) -> float:
        return 1e6 / self.frequency_hz

    def counts(self, ch: int) -> tuple[int, int, bool, bool]:
        """(on, off, full_on, full_off) of channel ``ch``."""
        b = LED0 + 4 * ch
        r = self.regs
        return (r[b] | (r[b + 1] & 0x0F) << 8, r[b + 2] | (r[b + 3] & 0x0F) << 8,
                bool(r[b + 1] & 0x10), bool(r[b + 3] & 0x10))

    def pulse_us(self, ch: int) -> float:
        """High time per period on channel ``ch``; 0 while asleep or full-off (full-off wins)."""
        if self.asleep:
            return 0.0
        on, off, full_on, full_off = self.counts(ch)
        if full_off:
            return 0.0
        if full_on:
            return self.period_us
        return ((off - on) % 4096) * self.period_us / 4096.0
