"""Bosch BMP280 barometer over I2C (smbus2 surface): identification, soft reset, trim readout,
normal-mode configuration, the 6-byte burst read and the datasheet's compensation.

Why the integer (int32 temperature / int64 pressure) reference code and not the double form:
it is what Bosch's own API and PX4 compute, it has no rounding that depends on the platform, and
Python's integers make it exact (shifts of negative numbers are arithmetic, as the datasheet's
compilers assume; the one division is truncated toward zero as in C). The double form is kept
beside it (:func:`compensate_double`) because the tests check both against the datasheet's
worked example and against each other.

Register map (datasheet BST-BMP280-DS001 section 4): ``id`` 0xD0 = 0x58, ``reset`` 0xE0 <- 0xB6,
``status`` 0xF3 (bit3 measuring, bit0 im_update), ``ctrl_meas`` 0xF4 (osrs_t 7:5, osrs_p 4:2,
mode 1:0), ``config`` 0xF5 (t_sb 7:5, filter 4:2), data 0xF7..0xFC (press msb, lsb, xlsb, temp
msb, lsb, xlsb; 20 bits each), trim 0x88..0x9F little-endian.

``read()`` polls no faster than the chip converts (measurement time plus standby, from the
datasheet's maximum timings), so a 100 Hz sensors module neither re-reads stale registers nor
wastes bus time. Samples are stamped with the time the pressure describes, not the read time
(see ``sample_age_us``): in normal mode with the IIR on, that is over 100 ms earlier.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, NamedTuple

from mavfc.drivers._i2c_common import DriverError, I2cDevice, guarded
from mavfc.hal.base import BaroSample
from mavfc.msgs import DeviceHealth

REG_CALIB = 0x88
REG_ID = 0xD0
REG_RESET = 0xE0
REG_STATUS = 0xF3
REG_CTRL_MEAS = 0xF4
REG_CONFIG = 0xF5
REG_DATA = 0xF7
CHIP_ID = 0x58
BME280_ID = 0x60
RESET_WORD = 0xB6
MODE_NORMAL = 0b11
SKIPPED = 0x80000  # what a skipped (or never converted) measurement reads

OVERSAMPLING_CODES = {0: 0, 1: 1, 2: 2, 4: 3, 8: 4, 16: 5}  # x -> osrs field
IIR_CODES = {0: 0, 2: 1, 4: 2, 8: 3, 16: 4}  # filter coefficient -> filter field
STANDBY_CODES = {0.5: 0, 62.5: 1, 125.0: 2, 250.0: 3, 500.0: 4, 1000.0: 5, 2000.0: 6, 4000.0: 7}


class Trim(NamedTuple):
    """The factory calibration words (datasheet table 17): T1 and P1 unsigned, the rest signed."""

    T1: int
    T2: int
    T3: int
    P1: int
    P2: int
    P3: int
    P4: int
    P5: int
    P6: int
    P7: int
    P8: int
    P9: int


def parse_trim(raw: bytes | list[int]) -> Trim:
    """24 bytes from 0x88, little-endian words: dig_T1 u16, dig_T2..T3 s16, dig_P1 u16, P2..P9 s16."""
    if len(raw) != 24:
        raise ValueError(f"BMP280 trim is 24 bytes, got {len(raw)}")
    words = [raw[i] | (raw[i + 1] << 8) for i in range(0, 24, 2)]
    signed = [w - 0x10000 if w & 0x8000 else w for w in words]
    return Trim(words[0], signed[1], signed[2], words[3], *signed[4:])


def encode_trim(t: Trim) -> bytes:
    """Inverse of :func:`parse_trim` (the chip emulator's register image)."""
    return b"".join((v & 0xFFFF).to_bytes(2, "little") for v in t)


def _div_trunc(a: int, b: int) -> int:
    """C integer division (truncates toward zero; Python's ``//`` floors)."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def t_fine_int32(t: Trim, adc_t: int) -> int:
    var1 = (((adc_t >> 3) - (t.T1 << 1)) * t.T2) >> 11
    d = (adc_t >> 4) - t.T1
    var2 = (((d * d) >> 12) * t.T3) >> 14
    return var1 + var2


def compensate_int(t: Trim, adc_t: int, adc_p: int) -> tuple[int, int, int]:
    """Datasheet section 8.2 reference code: ``(T in 0.01 degC, p in Pa Q24.8, t_fine)``.
    p is 0 when the trim would divide by zero (the datasheet's own guard)."""
    t_fine = t_fine_int32(t, adc_t)
    temp = (t_fine * 5 + 128) >> 8
    var1 = t_fine - 128000
    var2 = var1 * var1 * t.P6
    var2 = var2 + ((var1 * t.P5) << 17)
    var2 = var2 + (t.P4 << 35)
    var1 = ((var1 * var1 * t.P3) >> 8) + ((var1 * t.P2) << 12)
    var1 = (((1 << 47) + var1) * t.P1) >> 33
    if var1 == 0:
        return temp, 0, t_fine
    p = 1048576 - adc_p
    p = _div_trunc(((p << 31) - var2) * 3125, var1)
    var1 = (t.P9 * (p >> 13) * (p >> 13)) >> 25
    var2 = (t.P8 * p) >> 19
    p = ((p + var1 + var2) >> 8) + (t.P7 << 4)
    return temp, p, t_fine


def compensate_double(t: Trim, adc_t: float, adc_p: float) -> tuple[float, float]:
    """Datasheet section 8.1 double-precision form: ``(T degC, p Pa)``; p is NaN on a zero divisor."""
    var1 = (adc_t / 16384.0 - t.T1 / 1024.0) * t.T2
    var2 = (adc_t / 131072.0 - t.T1 / 8192.0) ** 2 * t.T3
    t_fine = var1 + var2
    temp = t_fine / 5120.0
    var1 = t_fine / 2.0 - 64000.0
    var2 = var1 * var1 * t.P6 / 32768.0
    var2 = var2 + var1 * t.P5 * 2.0
    var2 = var2 / 4.0 + t.P4 * 65536.0
    var1 = (t.P3 * var1 * var1 / 524288.0 + t.P2 * var1) / 524288.0
    var1 = (1.0 + var1 / 32768.0) * t.P1
    if var1 == 0.0:
        return temp, float("nan")
    p = 1048576.0 - adc_p
    p = (p - var2 / 4096.0) * 6250.0 / var1
    var1 = t.P9 * p * p / 2147483648.0
    var2 = p * t.P8 / 32768.0
    return temp, p + (var1 + var2 + t.P7) / 16.0


def measurement_time_us(osrs_t: int, osrs_p: int) -> int:
    """Datasheet section 9 (appendix B) maximum: 1.25 + 2.3 osrs_t + (2.3 osrs_p + 0.575) ms."""
    ms = 1.25 + (2.3 * osrs_t if osrs_t else 0.0) + (2.3 * osrs_p + 0.575 if osrs_p else 0.0)
    return int(ms * 1000.0)


class Bmp280:
    """The BMP280 in normal mode. Raises :class:`DriverError` if the chip is absent, answers the
    wrong id, or does not take its configuration; afterwards it never raises."""

    def __init__(self, bus: Any, address: int = 0x76, *, clock: Any, pressure_oversampling: int = 16,
                 temperature_oversampling: int = 2, iir_coefficient: int = 4, standby_ms: float = 0.5,
                 name: str = "baro", fail_after: int = 5, stuck_after: int = 100,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        for what, value, table in (("pressure_oversampling", pressure_oversampling, OVERSAMPLING_CODES),
                                   ("temperature_oversampling", temperature_oversampling, OVERSAMPLING_CODES),
                                   ("iir_coefficient", iir_coefficient, IIR_CODES),
                                   ("standby_ms", float(standby_ms), STANDBY_CODES)):
            if value not in table:
                raise ValueError(f"BMP280 {what} must be one of {sorted(table)}, got {value}")
        if pressure_oversampling == 0:
            raise ValueError("BMP280 pressure_oversampling 0 would skip the pressure measurement")
        self.dev = I2cDevice(bus, address, name, "bmp280", fail_after=fail_after, stuck_after=stuck_after)
        self.clock = clock
        self.data_timeout_us = 500_000  # no sample for this long: unhealthy
        self._sleep = sleep
        self.ctrl_meas = (OVERSAMPLING_CODES[temperature_oversampling] << 5) | \
            (OVERSAMPLING_CODES[pressure_oversampling] << 2) | MODE_NORMAL
        self.config = (STANDBY_CODES[float(standby_ms)] << 5) | (IIR_CODES[iir_coefficient] << 2)
        t_meas = measurement_time_us(temperature_oversampling, pressure_oversampling)
        self.period_us = t_meas + int(standby_ms * 1000)
        # How old the pressure is, on average, when read: half a conversion, half a period (the read
        # falls anywhere after the last conversion ended) and the IIR filter's group delay of
        # (coefficient - 1) conversions. The sample is stamped that much earlier, so the estimator
        # (which fuses the baro at its sample time) sees a ramp where it really was.
        self.sample_age_us = t_meas // 2 + self.period_us // 2 + max(iir_coefficient - 1, 0) * self.period_us
        self.trim: Trim | None = None
        self._next_us = 0
        try:
            self._configure()
        except OSError as exc:
            self.dev.count_error(exc)
            raise DriverError("bmp280", bus, address, f"does not answer ({exc})") from exc
        self.dev.start(clock.now_us())

    def _configure(self, reset: bool = True) -> None:
        """Identify, reset, read the trim, configure (config first: the datasheet says writes to
        ``config`` in normal mode may be ignored), then check what the chip holds. In flight
        (``reset=False``) the reset and its wait are skipped: a chip that browned out is already
        at its power-on state, and the loop must not stall."""
        chip_id = self.dev.read_byte(REG_ID)
        if chip_id != CHIP_ID:
            extra = ": a BME280 (same barometer, but this driver is for the BMP280)" if chip_id == BME280_ID else ""
            raise DriverError("bmp280", self.dev.bus, self.dev.address, f"wrong chip id{extra}", seen=chip_id,
                              expected=CHIP_ID)
        if reset:
            self.dev.write_byte(REG_RESET, RESET_WORD)
            for _ in range(20):  # NVM copy after reset takes about 2 ms (status.im_update)
                self._sleep(0.001)
                if not self.dev.read_byte(REG_STATUS) & 0x01:
                    break
        trim = parse_trim(self.dev.read_block(REG_CALIB, 24))
        if trim.T1 == 0 or trim.P1 == 0:
            raise DriverError("bmp280", self.dev.bus, self.dev.address,
                              f"blank trim (dig_T1={trim.T1}, dig_P1={trim.P1})")
        self.trim = trim
        self.dev.write_byte(REG_CTRL_MEAS, 0x00)  # sleep while configuring
        self.dev.write_byte(REG_CONFIG, self.config)
        self.dev.write_byte(REG_CTRL_MEAS, self.ctrl_meas)
        got = (self.dev.read_byte(REG_CTRL_MEAS), self.dev.read_byte(REG_CONFIG) & 0xFC)
        if got != (self.ctrl_meas, self.config & 0xFC):
            raise DriverError("bmp280", self.dev.bus, self.dev.address, "configuration not taken (ctrl_meas, config)",
                              seen=got, expected=(self.ctrl_meas, self.config & 0xFC))
        self._next_us = self.clock.now_us() + self.period_us

    def read(self) -> BaroSample | None:
        now = self.clock.now_us()
        if now < self._next_us:
            return None
        self._next_us = now + self.period_us
        dev = self.dev
        if dev.reinit_if_needed(now, self.data_timeout_us, lambda: self._configure(reset=False)):  # failed or silent
            return None
        raw = guarded(dev, lambda: dev.read_block(REG_DATA, 6))
        if raw is None:
            return None
        adc_p = (raw[0] << 12) | (raw[1] << 4) | (raw[2] >> 4)
        adc_t = (raw[3] << 12) | (raw[4] << 4) | (raw[5] >> 4)
        if adc_p == SKIPPED or adc_t == SKIPPED:  # no conversion yet
            return None
        dev.check_stuck((adc_p, adc_t), now)
        assert self.trim is not None
        temp, p_q24_8, _ = compensate_int(self.trim, adc_t, adc_p)
        if p_q24_8 == 0:
            return None
        return BaroSample(now - self.sample_age_us, p_q24_8 / 256.0, temp / 100.0)

    def health(self) -> DeviceHealth:
        return self.dev.health(self.clock.now_us(), self.data_timeout_us)
