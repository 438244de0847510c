"""Register-level BMP280 emulator: the driver's transactions in, raw ADC words out.

Why invert the compensation instead of storing pressure directly: the driver must be tested on
what a real chip gives, raw 20-bit ADC counts that only the chip's own trim turns into pascals.
So the emulator holds a trim set (the datasheet's worked-example chip, a real part), and for each
conversion finds the raw counts whose datasheet compensation gives the fed pressure and
temperature (bisection: the compensation is monotonic in each count), quantised to the
resolution the configured oversampling gives (16 + osrs - 1 bits; 20 bits with the IIR on).

Also emulated: chip id, soft reset (registers back to power-on values), sleep / forced / normal
mode with the datasheet's measurement and standby times on ``clock_us``, skipped measurements
(0x80000), and the IIR filter on the raw counts, as the chip applies it.
"""

from __future__ import annotations

from collections.abc import Callable

from mavfc.drivers.bmp280 import (
    CHIP_ID,
    REG_CALIB,
    REG_CONFIG,
    REG_CTRL_MEAS,
    REG_DATA,
    REG_ID,
    REG_RESET,
    RESET_WORD,
    SKIPPED,
    Trim,
    compensate_double,
    compensate_int,
    encode_trim,
    measurement_time_us,
)

from .i2c import RegisterFile

# The trim words of the datasheet's worked example (BST-BMP280-DS001, section 3.12).
DATASHEET_TRIM = Trim(27504, 26435, -1000, 36477, -10685, 3024, 2855, 140, -7, 15500, -14600, 6000)
_OSRS = (0, 1, 2, 4, 8, 16, 16, 16)
_IIR = (1, 2, 4, 8, 16, 16, 16, 16)  # filter field -> coefficient (1 = off)
_STANDBY_US = (500, 62500, 125000, 250000, 500000, 1000000, 2000000, 4000000)


def raw_temperature(trim: Trim, temp_c: float) -> float:
    """Continuous adc_T whose (double) compensation gives ``temp_c``."""
    lo, hi = 0.0, float((1 << 20) - 1)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if compensate_double(trim, mid, 0.0)[0] < temp_c:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def raw_pressure(trim: Trim, adc_t: int, pressure_pa: float) -> float:
    """Continuous adc_P whose (double) compensation at ``adc_t`` gives ``pressure_pa`` (pressure
    falls as adc_P rises)."""
    lo, hi = 0.0, float((1 << 20) - 1)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if compensate_double(trim, float(adc_t), mid)[1] > pressure_pa:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


class Bmp280Chip(RegisterFile):
    """``feed()`` -> ``(pressure_pa, temperature_c)``, the simulator's barometer model."""

    def __init__(self, feed: Callable[[], tuple[float, float]], clock_us: Callable[[], int],
                 trim: Trim = DATASHEET_TRIM, chip_id: int = CHIP_ID) -> None:
        super().__init__()
        self.feed = feed
        self.clock_us = clock_us
        self.trim = trim
        self.chip_id = chip_id
        self.conversions = 0
        self._power_on()

    def _power_on(self) -> None:
        self.regs[:] = bytes(256)
        self.regs[REG_ID] = self.chip_id
        self.regs[REG_CALIB:REG_CALIB + 24] = encode_trim(self.trim)
        self.regs[REG_DATA:REG_DATA + 6] = bytes([0x80, 0, 0, 0x80, 0, 0])
        self._filtered: tuple[float, float] | None = None  # IIR state (adc_P, adc_T)
        self._next_us: int | None = None  # next conversion end in normal mode
        self._forced_due_us: int | None = None
        self._last_feed: tuple[int, float, float] | None = None  # (time, pressure, temperature)

    # ------------------------------------------------------------------ timing
    def _fields(self) -> tuple[int, int, int, int, int]:
        meas, cfg = self.regs[REG_CTRL_MEAS], self.regs[REG_CONFIG]
        return _OSRS[meas >> 5], _OSRS[(meas >> 2) & 7], meas & 3, _IIR[(cfg >> 2) & 7], _STANDBY_US[cfg >> 5]

    def _advance(self) -> None:
        """Run every conversion that has finished by now, each on the fed value at its midpoint
        (interpolated between the previous bus access and this one: the emulator is only woken by
        the driver, but a real chip converts on its own schedule, and its IIR steps once per
        conversion)."""
        now = self.clock_us()
        osrs_t, osrs_p, mode, _, standby = self._fields()
        t_meas = measurement_time_us(osrs_t, osrs_p)
        due: list[int] = []
        if self._forced_due_us is not None and now >= self._forced_due_us:
            due.append(self._forced_due_us)
            self._forced_due_us = None
            self.regs[REG_CTRL_MEAS] &= 0xFC  # back to sleep after a forced conversion
        if mode == 3:
            period = t_meas + standby
            if self._next_us is None:
                self._next_us = now + t_meas
            if now - self._next_us > 64 * period:  # long unpolled: only the last few matter
                self._next_us = now - 8 * period
            while self._next_us <= now:
                due.append(self._next_us)
                self._next_us += period
        if not due:
            return
        p_now, t_now = self.feed()
        t0, p0, temp0 = self._last_feed if self._last_feed is not None else (now, p_now, t_now)
        for end in due:
            mid = end - t_meas // 2
            w = 1.0 if now <= t0 else min(1.0, max(0.0, (mid - t0) / (now - t0)))
            self._convert(p0 + w * (p_now - p0), temp0 + w * (t_now - temp0))
        self._last_feed = (now, p_now, t_now)

    def _convert(self, pressure_pa: float, temp_c: float) -> None:
        self.conversions += 1
        osrs_t, osrs_p, _, coeff, _ = self._fields()
        adc_t = raw_temperature(self.trim, temp_c)
        t_int = int(round(adc_t))
        adc_p = raw_pressure(self.trim, t_int, pressure_pa)
        # choose the integer count whose *integer* compensation is closest (what the driver uses)
        base = int(adc_p)
        adc_p_int = min((base, base + 1), key=lambda a: abs(compensate_int(self.trim, t_int, a)[1] / 256.0
                                                           - pressure_pa))
        new = (float(adc_p_int), float(t_int))
        if self._filtered is None or coeff == 1:
            filt = new
        else:
            fp, ft = self._filtered
            filt = ((fp * (coeff - 1) + new[0]) / coeff, (ft * (coeff - 1) + new[1]) / coeff)
        self._filtered = filt
        iir_on = coeff > 1
        self._store(REG_DATA, filt[0], osrs_p, iir_on)
        self._store(REG_DATA + 3, filt[1], osrs_t, iir_on)

    def _store(self, reg: int, value: float, osrs: int, iir_on: bool) -> None:
        if osrs == 0:
            raw = SKIPPED
        else:
            bits = 20 if iir_on else 16 + osrs.bit_length() - 1  # x1 -> 16 bits ... x16 -> 20 bits
            step = 1 << (20 - bits)
            raw = max(0, min((1 << 20) - 1, int(round(value / step)) * step))
        self.regs[reg] = raw >> 12
        self.regs[reg + 1] = (raw >> 4) & 0xFF
        self.regs[reg + 2] = (raw & 0x0F) << 4

    # ------------------------------------------------------------------ bus side
    def read(self, reg: int, n: int) -> bytes:
        if reg <= REG_DATA + 5 and reg + n > REG_DATA:
            self._advance()
        return super().read(reg, n)

    def on_read(self, reg: int) -> int:
        if reg == 0xF3:  # status: measuring while a forced conversion runs
            return 0x08 if self._forced_due_us is not None else 0x00
        return self.regs[reg]

    def on_write(self, reg: int, value: int) -> None:
        if reg == REG_RESET:
            if value == RESET_WORD:
                self._power_on()
            return
        if reg in (REG_ID, 0xF3) or REG_CALIB <= reg < REG_CALIB + 26 or REG_DATA <= reg <= REG_DATA + 5:
            return  # read-only
        self.regs[reg] = value
        if reg == REG_CTRL_MEAS:
            mode = value & 3
            self._next_us = None
            if mode in (1, 2):
                self._forced_due_us = self.clock_us() + measurement_time_us(_OSRS[value >> 5], _OSRS[(value >> 2) & 7])
            if mode == 0:
                self._forced_due_us = None
