"""MPU-6050 IMU over I2C (InvenSense register map; ``sim-logs-formats.md`` section 8.1).

Boot: WHO_AM_I, device reset (PWR_MGMT_1 bit 7, polled until it clears), wake on the PLL with
the X gyro as clock reference, DLPF, sample-rate divider, gyro and accel full scale, interrupts,
then every configuration register is read back (a chip that ignores a write is caught at boot,
not in flight).

Two read paths, chosen by ``use_fifo``:

* **data-ready polling**: one 15-byte burst from INT_STATUS (0x3A) on, i.e. the status byte and the
  14 data bytes in a single transaction; a sample is taken only when DATA_RDY is set. One I2C
  transaction per call, so it suits 250-500 Hz from Python.
* **FIFO** (up to 1 kHz and more): INT_STATUS for FIFO_OFLOW, FIFO_COUNT, then the whole records in
  one transfer from FIFO_R_W. Samples come out evenly spaced whatever the Linux scheduler does,
  and three or four transfers are shared by every sample since the last call. An overflow is
  counted and the FIFO reset (its byte stream is no longer aligned to records).

Units and frame: :meth:`Mpu6050.read` returns the CHIP frame in SI units (rad/s, m/s^2 specific
force, deg C). The board rotation (``SENS_BOARD_ROT``) and calibration are applied downstream by
the imu module, so this file knows nothing about how the board is mounted.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from mavfc.drivers.base import Clock, DriverError, I2CDevice, StuckDetector, health
from mavfc.hal.base import ImuSample
from mavfc.msgs import DeviceHealth

# registers
SMPLRT_DIV = 0x19
CONFIG = 0x1A
GYRO_CONFIG = 0x1B
ACCEL_CONFIG = 0x1C
FIFO_EN = 0x23
INT_PIN_CFG = 0x37
INT_ENABLE = 0x38
INT_STATUS = 0x3A
ACCEL_XOUT_H = 0x3B
USER_CTRL = 0x6A
PWR_MGMT_1 = 0x6B
FIFO_COUNTH = 0x72
FIFO_R_W = 0x74
WHO_AM_I = 0x75

WHO_AM_I_MPU6050 = 0x68
# Clones and siblings with the same data registers (MPU-6500, MPU-9250/9255, the 0x72 and 0x98
# clones): accepted with a warning, as the register doc advises; anything else is refused.
WHO_AM_I_COMPATIBLE = {0x70: "MPU-6500", 0x71: "MPU-9250", 0x72: "MPU-6050 clone", 0x73: "MPU-9255",
                       0x98: "MPU-6050 clone"}

PWR_RESET = 0x80
PWR_SLEEP = 0x40
CLKSEL_PLL_XGYRO = 0x01
INT_DATA_RDY = 0x01
INT_I2C_BYPASS = 0x02
INT_FIFO_OFLOW = 0x10
USER_FIFO_EN = 0x40
USER_FIFO_RESET = 0x04
FIFO_ACCEL_GYRO = 0x78  # XG, YG, ZG, ACCEL: 12-byte records (accel X,Y,Z then gyro X,Y,Z)
FIFO_RECORD = 12
FIFO_SIZE = 1024

# DLPF bandwidth (either the accel or the gyro figure of the datasheet table) -> DLPF_CFG
DLPF_CFG = {260: 0, 256: 0, 184: 1, 188: 1, 94: 2, 98: 2, 44: 3, 42: 3, 21: 4, 20: 4, 10: 5, 5: 6}
GYRO_FS = {250: (0, 131.0), 500: (1, 65.5), 1000: (2, 32.8), 2000: (3, 16.4)}  # dps: (FS_SEL, LSB/dps)
ACCEL_FS = {2: (0, 16384.0), 4: (1, 8192.0), 8: (2, 4096.0), 16: (3, 2048.0)}  # g: (AFS_SEL, LSB/g)
G = 9.80665
DEG = math.pi / 180.0


def _s16(hi: int, lo: int) -> int:
    v = (hi << 8) | lo
    return v - 0x10000 if v & 0x8000 else v


class Mpu6050:
    """The MPU-6050 as a :class:`mavfc.hal.base.ImuSource` (chip frame, SI units)."""

    CHIP = "mpu6050"

    def __init__(self, bus: Any, address: int = 0x68, *, clock: Clock, sample_rate_hz: int = 1000,
                 dlpf_hz: int = 98, gyro_range_dps: int = 2000, accel_range_g: int = 8,
                 use_fifo: bool = False, max_errors: int = 10, stuck_samples: int = 50,
                 stale_after_us: int = 100_000, recover_every_us: int = 500_000, name: str = "imu",
                 bus_id: int | None = None, i2c_bypass: bool = False,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if dlpf_hz not in DLPF_CFG:
            raise ValueError(f"MPU-6050 DLPF {dlpf_hz} Hz: choose one of {sorted(set(DLPF_CFG))}")
        if gyro_range_dps not in GYRO_FS:
            raise ValueError(f"MPU-6050 gyro range {gyro_range_dps} dps: choose one of {sorted(GYRO_FS)}")
        if accel_range_g not in ACCEL_FS:
            raise ValueError(f"MPU-6050 accel range {accel_range_g} g: choose one of {sorted(ACCEL_FS)}")
        self.dlpf_cfg = DLPF_CFG[dlpf_hz]
        gyro_out_hz = 8000 if self.dlpf_cfg in (0, 7) else 1000
        div = gyro_out_hz / sample_rate_hz - 1 if sample_rate_hz > 0 else -1
        if not (0 <= div <= 255 and div == int(div)):
            raise ValueError(f"MPU-6050 sample rate {sample_rate_hz} Hz is not {gyro_out_hz} Hz / (1 + 0..255) "
                             f"with DLPF {dlpf_hz} Hz")
        self.smplrt_div = int(div)
        self.sample_rate_hz = sample_rate_hz
        self.sample_period_us = int(round(1e6 / sample_rate_hz))
        self.fs_sel, lsb_dps = GYRO_FS[gyro_range_dps]
        self.afs_sel, lsb_g = ACCEL_FS[accel_range_g]
        self.gyro_scale = DEG / lsb_dps  # rad/s per LSB
        self.accel_scale = G / lsb_g  # m/s^2 per LSB
        self.use_fifo = use_fifo
        self.i2c_bypass = i2c_bypass
        self.clock = clock
        self.name = name
        self._sleep = sleep
        self.dev = I2CDevice(bus, address, chip=self.CHIP, max_errors=max_errors, bus_id=bus_id)
        self.stuck = StuckDetector(stuck_samples)
        self.stale_after_us = stale_after_us
        self.recover_every_us = recover_every_us
        self.who_am_i = 0
        self.warning = ""  # a compatible clone answered WHO_AM_I
        self.fifo_overflows = 0
        self.samples = 0
        self.last_temperature_c = math.nan
        self._last_sample_us = -1
        self._next_recover_us = -1
        self.recoveries = 0
        self._fifo_reads = 0
        self._configure()

    # ------------------------------------------------------------------ boot
    def _configure(self) -> None:
        dev = self.dev
        try:
            who = dev.read_byte(WHO_AM_I)
        except OSError as exc:
            raise dev.error(f"no answer to WHO_AM_I ({exc})") from exc
        self.who_am_i = who
        if who != WHO_AM_I_MPU6050:
            if who not in WHO_AM_I_COMPATIBLE:
                raise dev.error("WHO_AM_I is not an MPU-6050", seen=who, expected=WHO_AM_I_MPU6050)
            self.warning = f"WHO_AM_I 0x{who:02x} ({WHO_AM_I_COMPATIBLE[who]}), treated as an MPU-6050"
        try:
            dev.write_byte(PWR_MGMT_1, PWR_RESET)
            for _ in range(100):  # the datasheet allows ~100 ms; the bit self-clears when done
                self._sleep(0.001)
                if not dev.read_byte(PWR_MGMT_1) & PWR_RESET:
                    break
            else:
                raise dev.error("device reset did not complete (PWR_MGMT_1 bit 7 still set after 100 ms)")
            dev.write_byte(PWR_MGMT_1, CLKSEL_PLL_XGYRO)  # SLEEP cleared, PLL with X gyro reference
            self._sleep(0.01)  # PLL settles
            fifo = self.use_fifo
            wanted = [
                (CONFIG, self.dlpf_cfg),
                (SMPLRT_DIV, self.smplrt_div),
                (GYRO_CONFIG, self.fs_sel << 3),
                (ACCEL_CONFIG, self.afs_sel << 3),
                # INT_RD_CLEAR = 0: INT_STATUS clears when it is read; I2C_BYPASS_EN joins the aux
                # bus to the main bus (a magnetometer behind the MPU on GY-86/GY-87 boards)
                (INT_PIN_CFG, INT_I2C_BYPASS if self.i2c_bypass else 0x00),
                (INT_ENABLE, INT_DATA_RDY | (INT_FIFO_OFLOW if fifo else 0)),
                (FIFO_EN, FIFO_ACCEL_GYRO if fifo else 0x00),
            ]
            for reg, val in wanted:
                dev.write_byte(reg, val)
            if fifo:
                dev.write_byte(USER_CTRL, USER_FIFO_RESET)
                dev.write_byte(USER_CTRL, USER_FIFO_EN)
                wanted.append((USER_CTRL, USER_FIFO_EN))
            for reg, val in [(PWR_MGMT_1, CLKSEL_PLL_XGYRO), *wanted]:
                got = dev.read_byte(reg)
                if got != val:
                    raise dev.error(f"register 0x{reg:02x} did not keep its configuration", seen=got, expected=val)
        except OSError as exc:
            raise dev.error(f"bus error during configuration ({exc})") from exc
        self.stuck.reset()

    def _io_failed(self) -> None:
        """If that error declared the chip failed, the first re-configuration attempt is due one
        ``recover_every_us`` later (not at once: a dead bus must not cost a full boot per tick)."""
        if self.dev.failed and self._next_recover_us < 0:
            self._next_recover_us = self.clock.now_us() + self.recover_every_us

    def _try_recover(self) -> None:
        """A failed chip may have browned out: re-identify and re-configure it, at most every
        ``recover_every_us``; on success it is trusted again."""
        now = self.clock.now_us()
        if self._next_recover_us < 0:
            self._next_recover_us = now + self.recover_every_us
        if now < self._next_recover_us:
            return
        self._next_recover_us = now + self.recover_every_us
        dev = self.dev
        saved = dev.max_errors
        try:
            dev.max_errors = 1 << 30  # count the errors, do not re-declare the failure during the attempt
            self._configure()
        except (DriverError, OSError):
            return
        finally:
            dev.max_errors = saved
        dev.mark_recovered()
        self._next_recover_us = -1
        self.recoveries += 1
        self._last_sample_us = now

    # ------------------------------------------------------------------ reading
    def read(self) -> ImuSample | None:
        """The newest sample not yet returned, or ``None`` (no new data, bus error, failed chip).
        With the FIFO, older queued samples are dropped here (use :meth:`read_all` for them)."""
        if self.use_fifo:
            got = self._fetch_fifo()
            if got is None:
                return None
            data, n, now = got
            return self._record(data, (n - 1) * FIFO_RECORD, now)
        if self.dev.failed:
            self._try_recover()
            if self.dev.failed:
                return None
        try:
            b = self.dev.read_block(INT_STATUS, 15)  # INT_STATUS + ACCEL(6) + TEMP(2) + GYRO(6)
        except OSError:
            self._io_failed()
            return None
        if not b[0] & INT_DATA_RDY:
            return None
        now = self.clock.now_us()  # polled: stamped when read (at most one chip period late)
        self._last_sample_us = now
        self.samples += 1
        self.stuck.feed(tuple(b[1:]))
        temp = _s16(b[7], b[8]) / 340.0 + 36.53
        self.last_temperature_c = temp
        a, g = self.accel_scale, self.gyro_scale
        return ImuSample(now, (_s16(b[9], b[10]) * g, _s16(b[11], b[12]) * g, _s16(b[13], b[14]) * g),
                         (_s16(b[1], b[2]) * a, _s16(b[3], b[4]) * a, _s16(b[5], b[6]) * a), temp)

    def read_all(self) -> list[ImuSample]:
        """FIFO mode: every sample queued since the last call, oldest first, stamped back from
        now at the sample period. Polling mode: the newest sample, if any."""
        if not self.use_fifo:
            s = self.read()
            return [] if s is None else [s]
        got = self._fetch_fifo()
        if got is None:
            return []
        data, n, now = got
        period = self.sample_period_us
        return [self._record(data, k * FIFO_RECORD, now - (n - 1 - k) * period) for k in range(n)]

    def _record(self, d: Sequence[int], o: int, t_us: int) -> ImuSample:
        """One 12-byte FIFO record (accel X,Y,Z then gyro X,Y,Z, big-endian) at offset ``o``."""
        a, g = self.accel_scale, self.gyro_scale
        return ImuSample(t_us, (_s16(d[o + 6], d[o + 7]) * g, _s16(d[o + 8], d[o + 9]) * g,
                                _s16(d[o + 10], d[o + 11]) * g),
                         (_s16(d[o], d[o + 1]) * a, _s16(d[o + 2], d[o + 3]) * a, _s16(d[o + 4], d[o + 5]) * a),
                         self.last_temperature_c)

    def _fetch_fifo(self) -> tuple[Sequence[int], int, int] | None:
        """INT_STATUS (overflow?), FIFO_COUNT, then every whole record in one transfer:
        ``(bytes, records, now_us)`` or ``None``."""
        dev = self.dev
        if dev.failed:
            self._try_recover()
            if dev.failed:
                return None
        try:
            status = dev.read_byte(INT_STATUS)
            if status & INT_FIFO_OFLOW:
                self._reset_fifo()
                return None
            hi, lo = dev.read_block(FIFO_COUNTH, 2)
            count = (hi << 8) | lo
            if count >= FIFO_SIZE:  # full: the chip is overwriting; treat as an overflow too
                self._reset_fifo()
                return None
            n = count // FIFO_RECORD
            if n == 0:
                return None
            data = dev.read_block(FIFO_R_W, n * FIFO_RECORD)
        except OSError:
            self._io_failed()
            return None
        self._fifo_reads += 1
        if self._fifo_reads % 100 == 1:  # temperature changes slowly: one extra read in 100
            try:
                self.read_temperature()
            except OSError:
                pass
        feed = self.stuck.feed
        for k in range(n):
            feed(data[k * FIFO_RECORD:(k + 1) * FIFO_RECORD])
        now = self.clock.now_us()
        self._last_sample_us = now
        self.samples += n
        return data, n, now

    def _reset_fifo(self) -> None:
        """After an overflow the byte stream is no longer aligned to records: drop it all."""
        self.fifo_overflows += 1
        self.dev.write_byte(USER_CTRL, USER_FIFO_EN | USER_FIFO_RESET)

    def read_temperature(self) -> float:
        """Die temperature in deg C (FIFO mode keeps only accel and gyro; this reads TEMP_OUT)."""
        hi, lo = self.dev.read_block(0x41, 2)
        self.last_temperature_c = _s16(hi, lo) / 340.0 + 36.53
        return self.last_temperature_c

    # ------------------------------------------------------------------ health
    def health(self) -> DeviceHealth:
        stale = ""
        if self._last_sample_us >= 0:
            age = self.clock.now_us() - self._last_sample_us
            if age > self.stale_after_us:
                stale = f"no data for {age / 1e6:.2f} s"
        return health(self.name, self.dev, self.CHIP, stuck=self.stuck.stuck, stale_reason=stale)
