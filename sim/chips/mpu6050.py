"""Register-level MPU-6050 emulator, fed by the simulator's IMU model.

What it does as the chip does (``sim-logs-formats.md`` section 8.1), because the driver must not be
able to tell the difference:

* WHO_AM_I (configurable, to test a mismatch or a clone), power-on SLEEP, DEVICE_RESET that
  takes a couple of PWR_MGMT_1 reads to self-clear and restores the power-on registers;
* samples only while awake, at gyro-output-rate / (1 + SMPLRT_DIV), the gyro output rate being
  8 kHz for DLPF_CFG 0/7 and 1 kHz otherwise; a first-order low-pass at the configured DLPF
  bandwidth (a stand-in for the chip's filter: the simulator's own IMU low-pass is switched off by
  the emulation so the chip's configuration is what filters);
* the board mounting: ``feed()`` gives body-frame (FRD) values and the chip measures
  ``body_to_sensor(rotation, v)``;
* scaling by the configured full scale, saturation at int16, big-endian data registers 0x3B-0x48;
* INT_STATUS DATA_RDY / FIFO_OFLOW (when enabled in INT_ENABLE), cleared when INT_STATUS is read;
* the 1024-byte FIFO with the records FIFO_EN selects (register order: accel, temp, gyro X/Y/Z),
  FIFO_COUNT, FIFO_R_W reads that do not auto-increment, USER_CTRL FIFO_RESET, and overflow
  (oldest bytes lost, FIFO_OFLOW set, ``overflows`` counted).

Samples are produced lazily up to ``clock_us()`` on every bus access; the emulation also calls
:meth:`Mpu6050Chip.advance` after each physics step so each sample sees that step's feed.
``freeze()`` makes the data registers stop changing while DATA_RDY keeps firing (a hung ADC).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from mavfc.lib.board_rotation import apply, rotation_matrix, transpose
from sim.chips.i2c import RegisterFile

Vec3 = tuple[float, float, float]
Feed = Callable[[], tuple[Vec3, Vec3, float]]

SMPLRT_DIV, CONFIG, GYRO_CONFIG, ACCEL_CONFIG, FIFO_EN = 0x19, 0x1A, 0x1B, 0x1C, 0x23
INT_PIN_CFG, INT_ENABLE, INT_STATUS, DATA = 0x37, 0x38, 0x3A, 0x3B
USER_CTRL, PWR_MGMT_1, FIFO_COUNTH, FIFO_COUNTL, FIFO_R_W, WHO_AM_I = 0x6A, 0x6B, 0x72, 0x73, 0x74, 0x75
GYRO_BW_HZ = (256.0, 188.0, 98.0, 42.0, 20.0, 10.0, 5.0, 256.0)  # by DLPF_CFG
ACCEL_BW_HZ = (260.0, 184.0, 94.0, 44.0, 21.0, 10.0, 5.0, 260.0)
GYRO_LSB_DPS = (131.0, 65.5, 32.8, 16.4)
ACCEL_LSB_G = (16384.0, 8192.0, 4096.0, 2048.0)
G = 9.80665
FIFO_SIZE = 1024
MAX_CATCH_UP = 200  # samples generated at most per access after a long pause


def _i16(x: float) -> int:
    v = int(round(x)) if math.isfinite(x) else 0
    return 32767 if v > 32767 else (-32768 if v < -32768 else v)


def _be(v: int) -> tuple[int, int]:
    v &= 0xFFFF
    return v >> 8, v & 0xFF


class Mpu6050Chip(RegisterFile):
    def __init__(self, feed: Feed, clock_us: Callable[[], int], *, rotation: int = 0, who_am_i: int = 0x68) -> None:
        super().__init__()
        self.feed = feed
        self.clock_us = clock_us
        self.rotation = rotation
        self._body_to_sensor = transpose(rotation_matrix(rotation))
        self.who_am_i = who_am_i
        self.fifo = bytearray()
        self.samples = 0
        self.overflows = 0
        self.resets = 0
        self.frozen = False
        self._reset_reads_left = 0
        self._next_us: int | None = None
        self._lp: tuple[Vec3, Vec3] | None = None
        self._power_on()

    def _power_on(self) -> None:
        self.regs[:] = bytes(256)
        self.regs[PWR_MGMT_1] = 0x40  # SLEEP after power-up
        self.regs[WHO_AM_I] = self.who_am_i
        self.fifo.clear()
        self._next_us = None
        self._lp = None

    def freeze(self, frozen: bool = True) -> None:
        self.frozen = frozen

    # ------------------------------------------------------------------ timing
    @property
    def sample_period_us(self) -> float:
        cfg = self.regs[CONFIG] & 7
        out_hz = 8000.0 if cfg in (0, 7) else 1000.0
        return 1e6 * (1 + self.regs[SMPLRT_DIV]) / out_hz

    def advance(self) -> None:
        """Produce every sample due up to now."""
        if self.regs[PWR_MGMT_1] & 0xC0 or self._reset_reads_left:  # asleep or resetting
            self._next_us = None
            return
        now = self.clock_us()
        period = self.sample_period_us
        if self._next_us is None:
            self._next_us = now + period
            return
        due = int((now - self._next_us) // period) + 1
        if due <= 0:
            return
        if due > MAX_CATCH_UP:
            self._next_us += (due - MAX_CATCH_UP) * period
            due = MAX_CATCH_UP
        for _ in range(due):
            self._sample(period)
        self._next_us += due * period

    def _sample(self, period_us: float) -> None:
        regs = self.regs
        self.samples += 1
        if not self.frozen:
            gyro_b, accel_b, temp_c = self.feed()
            gyro = apply(self._body_to_sensor, gyro_b)
            accel = apply(self._body_to_sensor, accel_b)
            cfg = regs[CONFIG] & 7
            if self._lp is None:
                self._lp = (gyro, accel)
            else:
                ag = 1.0 - math.exp(-2.0 * math.pi * GYRO_BW_HZ[cfg] * period_us * 1e-6)
                aa = 1.0 - math.exp(-2.0 * math.pi * ACCEL_BW_HZ[cfg] * period_us * 1e-6)
                g0, a0 = self._lp
                self._lp = (tuple(p + ag * (v - p) for p, v in zip(g0, gyro)),  # type: ignore[assignment]
                            tuple(p + aa * (v - p) for p, v in zip(a0, accel)))
            gyro, accel = self._lp  # type: ignore[misc]
            kg = GYRO_LSB_DPS[(regs[GYRO_CONFIG] >> 3) & 3] * 180.0 / math.pi
            ka = ACCEL_LSB_G[(regs[ACCEL_CONFIG] >> 3) & 3] / G
            raw = [_i16(accel[0] * ka), _i16(accel[1] * ka), _i16(accel[2] * ka),
                   _i16((temp_c - 36.53) * 340.0),
                   _i16(gyro[0] * kg), _i16(gyro[1] * kg), _i16(gyro[2] * kg)]
            for i, v in enumerate(raw):
                regs[DATA + 2 * i], regs[DATA + 2 * i + 1] = _be(v)
        if regs[INT_ENABLE] & 0x01:
            regs[INT_STATUS] |= 0x01
        if regs[USER_CTRL] & 0x40:
            self._push_fifo()

    def _push_fifo(self) -> None:
        regs, en = self.regs, self.regs[FIFO_EN]
        rec = bytearray()
        if en & 0x08:
            rec += regs[DATA:DATA + 6]
        if en & 0x80:
            rec += regs[DATA + 6:DATA + 8]
        for bit, off in ((0x40, 8), (0x20, 10), (0x10, 12)):
            if en & bit:
                rec += regs[DATA + off:DATA + off + 2]
        if not rec:
            return
        self.fifo += rec
        extra = len(self.fifo) - FIFO_SIZE
        if extra > 0:  # the chip overwrites its oldest bytes and flags the overflow
            del self.fifo[:extra]
            self.overflows += 1
            if regs[INT_ENABLE] & 0x10:
                regs[INT_STATUS] |= 0x10

    # ------------------------------------------------------------------ bus side
    def read(self, reg: int, n: int) -> bytes:
        self.advance()
        if reg == FIFO_R_W:  # FIFO_R_W does not auto-increment: n bytes out of the FIFO
            out = bytes(self.fifo[:n]).ljust(n, b"\x00")
            del self.fifo[:n]
            return out
        return super().read(reg, n)

    def write(self, reg: int, data: bytes) -> None:
        self.advance()
        super().write(reg, data)

    def on_read(self, reg: int) -> int:
        regs = self.regs
        v = regs[reg]
        if reg == PWR_MGMT_1 and self._reset_reads_left:
            self._reset_reads_left -= 1
            if self._reset_reads_left == 0:
                regs[PWR_MGMT_1] = 0x40
            return v
        if reg == INT_STATUS or regs[INT_PIN_CFG] & 0x10:  # INT_RD_CLEAR = 1: any read clears
            regs[INT_STATUS] = 0
        if reg == FIFO_COUNTH:
            return (len(self.fifo) >> 8) & 0xFF
        if reg == FIFO_COUNTL:
            return len(self.fifo) & 0xFF
        return v

    def on_write(self, reg: int, value: int) -> None:
        regs = self.regs
        if reg in (WHO_AM_I, INT_STATUS, FIFO_COUNTH, FIFO_COUNTL) or DATA <= reg < DATA + 14:
            return  # read-only
        if reg == PWR_MGMT_1:
            if value & 0x80:
                self.resets += 1
                self._power_on()
                regs[PWR_MGMT_1] = 0xC0  # reset in progress
                self._reset_reads_left = 2
                return
            regs[PWR_MGMT_1] = value
            return
        if reg == USER_CTRL:
            if value & 0x04:
                self.fifo.clear()
            regs[USER_CTRL] = value & ~0x05  # FIFO_RESET and SIG_COND_RESET self-clear
            return
        if reg == FIFO_R_W:
            self.fifo.append(value)
            return
        regs[reg] = value
