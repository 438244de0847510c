"""PCA9685 16-channel PWM as the ESC output (``sim-logs-formats.md`` section 8.2).

Boot (ArduPilot's RCOutput_PCA9685 order): all outputs full-off, MODE1 = SLEEP (the prescaler is
writable only while the oscillator sleeps), PRE_SCALE = round(25 MHz / (4096 f)) - 1, wake with
auto-increment, RESTART, MODE2 = OUTDRV (totem-pole, what an ESC input wants), PRE_SCALE read
back, then every motor channel at the disarmed pulse. The pulse-to-count conversion uses the
*actual* period of the chosen prescaler (406.9 Hz for a 400 Hz request), not the requested one.

:meth:`Pca9685.write` implements :class:`mavfc.hal.base.MotorOutput`: per-motor normalised
thrust in [0, 1] becomes ``min_us + u (max_us - min_us)``; disarmed, every channel gets the
disarmed pulse; a NaN entry means "this motor disarmed" (PX4's convention, used by the motor
test). Consecutive channels are written in one auto-increment block so the motors update
together, and an unchanged output is not re-sent (the chip holds its registers).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from mavfc.drivers.base import Clock, I2CDevice, health
from mavfc.msgs import DeviceHealth

MODE1 = 0x00
MODE2 = 0x01
LED0_ON_L = 0x06
ALL_LED_OFF_H = 0xFD
PRE_SCALE = 0xFE
MODE1_RESTART = 0x80
MODE1_AI = 0x20
MODE1_SLEEP = 0x10
MODE2_OUTDRV = 0x04
FULL = 0x10  # bit 4 of LEDn_ON_H / LEDn_OFF_H: full on / full off
OSC_HZ = 25_000_000.0


def prescale_for(frequency_hz: float, osc_hz: float = OSC_HZ) -> int:
    """The PRE_SCALE value for ``frequency_hz``; ``ValueError`` outside the chip's 3..255."""
    if not frequency_hz > 0:
        raise ValueError(f"PWM frequency must be positive, got {frequency_hz}")
    p = round(osc_hz / (4096.0 * frequency_hz)) - 1
    if not 3 <= p <= 255:
        raise ValueError(f"PCA9685 cannot make {frequency_hz} Hz (prescale {p} outside 3..255, ~24..1526 Hz)")
    return p


def _per_channel(v: float | Sequence[float], n: int, what: str) -> tuple[float, ...]:
    vals = tuple(float(x) for x in v) if isinstance(v, Sequence) else (float(v),) * n
    if len(vals) != n:
        raise ValueError(f"{what}: {len(vals)} values for {n} channels")
    return vals


class Pca9685:
    """The PCA9685 as the HAL motor output."""

    CHIP = "pca9685"

    def __init__(self, bus: Any, address: int = 0x40, *, clock: Clock, frequency_hz: float = 400,
                 channels: Sequence[int] = (0, 1, 2, 3), min_us: float | Sequence[float] = 1000,
                 max_us: float | Sequence[float] = 2000, disarmed_us: float | Sequence[float] = 900,
                 max_errors: int = 10, name: str = "motors", bus_id: int | None = None,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        chans = tuple(int(c) for c in channels)
        if not chans or len(set(chans)) != len(chans) or not all(0 <= c <= 15 for c in chans):
            raise ValueError(f"PCA9685 channels must be distinct, in 0..15: {channels}")
        self.channels = chans
        self.clock = clock
        self.name = name
        self.prescale = prescale_for(frequency_hz)
        self.frequency_hz = OSC_HZ / (4096.0 * (self.prescale + 1))  # what the chip really makes
        self.period_us = 1e6 / self.frequency_hz
        self.dev = I2CDevice(bus, address, chip=self.CHIP, max_errors=max_errors, bus_id=bus_id)
        self._min: tuple[float, ...] = ()
        self._max: tuple[float, ...] = ()
        self._dis: tuple[float, ...] = ()
        self.set_pulse_limits(min_us, max_us, disarmed_us)
        self._counts: dict[int, int] = {}  # what the chip holds, per channel
        self.writes = 0
        # runs of consecutive channels, each written as one auto-increment block
        runs: list[list[int]] = []
        for c in sorted(chans):
            if runs and c == runs[-1][-1] + 1 and len(runs[-1]) < 8:  # 8 x 4 bytes = SMBus's 32
                runs[-1].append(c)
            else:
                runs.append([c])
        self._runs = [tuple(r) for r in runs]
        # the hot path of write(): one pre-addressed block when the motors sit on consecutive
        # ascending channels (the usual 0..3)
        self._block_reg = LED0_ON_L + 4 * chans[0] if len(runs) == 1 and self._runs[0] == chans else -1
        self._configure(sleep)

    def _configure(self, sleep: Callable[[float], None]) -> None:
        dev = self.dev
        try:
            dev.read_byte(MODE1)
        except OSError as exc:
            raise dev.error(f"no answer ({exc})") from exc
        try:
            dev.write_byte(ALL_LED_OFF_H, FULL)  # finish pulses: every output off while reconfiguring
            dev.write_byte(MODE1, MODE1_SLEEP)
            dev.write_byte(PRE_SCALE, self.prescale)
            dev.write_byte(MODE1, MODE1_AI)  # wake (SLEEP cleared), register auto-increment
            sleep(0.0005)  # >= 500 us for the oscillator before RESTART
            dev.write_byte(MODE1, MODE1_RESTART | MODE1_AI)
            dev.write_byte(MODE2, MODE2_OUTDRV)
            got = dev.read_byte(PRE_SCALE)
            if got != self.prescale:
                raise dev.error("PRE_SCALE did not take", seen=got, expected=self.prescale)
            mode1 = dev.read_byte(MODE1)
            if mode1 & MODE1_SLEEP or not mode1 & MODE1_AI:
                raise dev.error("MODE1 not awake with auto-increment", seen=mode1, expected=MODE1_AI)
        except OSError as exc:
            raise dev.error(f"bus error during configuration ({exc})") from exc
        self.disarm_all()

    # ------------------------------------------------------------------ limits and pulses
    def set_pulse_limits(self, min_us: float | Sequence[float], max_us: float | Sequence[float],
                         disarmed_us: float | Sequence[float]) -> None:
        """Per-channel (motor order) or common limits; refused whole, changing nothing, unless
        every channel has ``0 <= disarmed``, ``min < max`` and all of them inside one period."""
        n = len(self.channels)
        lo, hi, dis = (_per_channel(min_us, n, "min_us"), _per_channel(max_us, n, "max_us"),
                       _per_channel(disarmed_us, n, "disarmed_us"))
        for i in range(n):
            if not (math.isfinite(lo[i]) and math.isfinite(hi[i]) and math.isfinite(dis[i])):
                raise ValueError(f"motor {i + 1}: pulse limits must be finite")
            if not (0 <= lo[i] < hi[i] <= self.period_us and 0 <= dis[i] <= self.period_us):
                raise ValueError(f"motor {i + 1}: need 0 <= min ({lo[i]}) < max ({hi[i]}) <= period "
                                 f"({self.period_us:.0f} us) and 0 <= disarmed ({dis[i]}) <= period")
        self._min, self._max, self._dis = lo, hi, dis
        k = 4096.0 / self.period_us
        self._lo_k = tuple(x * k for x in lo)
        self._span_k = tuple((h - x) * k for x, h in zip(lo, hi))
        self._dis_c = tuple(self.counts_for(x) for x in dis)
        self._last_out: list[int] | None = None

    @property
    def limits_us(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        return self._min, self._max, self._dis

    def counts_for(self, pulse_us: float) -> int:
        c = int(pulse_us * 4096.0 / self.period_us + 0.5) if pulse_us > 0 else 0
        return 4095 if c > 4095 else c

    def _send(self, counts: dict[int, int], force: bool = False) -> None:
        """Write the channels whose count changed (all of ``counts`` if ``force``), one block per
        run of consecutive channels: ON = 0, OFF = count (full-off for a zero pulse)."""
        held = self._counts
        if not force and all(held.get(c) == v for c, v in counts.items()):
            return
        for run in self._runs:
            if not any(c in counts for c in run):
                continue
            data: list[int] = []
            for c in run:
                v = counts.get(c, held.get(c, 0))
                data += (0, 0, v & 0xFF, (v >> 8) & 0x0F) if v > 0 else (0, 0, 0, FULL)
            try:
                self.dev.write_block(LED0_ON_L + 4 * run[0], data)
            except OSError:
                for c in run:
                    held.pop(c, None)  # unknown now: re-send next time
                continue
            self.writes += 1
            for c in run:
                held[c] = counts.get(c, held.get(c, 0))

    def set_pulse_us(self, channel: int, pulse_us: float) -> None:
        """One PCA9685 channel (0..15, not the motor index) to ``pulse_us``."""
        if channel not in self.channels:
            raise ValueError(f"channel {channel} is not a configured output {self.channels}")
        self._last_out = None
        self._send({channel: self.counts_for(pulse_us)})

    def pulse_us(self, channel: int) -> float:
        """The pulse the chip was last told to make on ``channel`` (after count rounding)."""
        return self._counts.get(channel, 0) * self.period_us / 4096.0

    def write(self, control: Sequence[float], armed: bool) -> None:
        # Hot path (every control tick): counts straight from precomputed per-motor terms, and
        # nothing sent when no count changed (the chip holds its registers).
        lo_k, span_k, dis_c = self._lo_k, self._span_k, self._dis_c
        out = []
        for i in range(len(lo_k)):
            u = control[i] if armed and i < len(control) else math.nan
            if u != u:  # NaN: this motor disarmed
                out.append(dis_c[i])
                continue
            u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
            c = int(lo_k[i] + u * span_k[i] + 0.5)
            out.append(4095 if c > 4095 else c)
        if out == self._last_out:
            return
        if self._block_reg >= 0:  # channels ascending and consecutive in motor order: one block
            data: list[int] = []
            for c in out:
                data += (0, 0, c & 0xFF, c >> 8) if c > 0 else (0, 0, 0, FULL)
            try:
                self.dev.call(self.dev.bus.write_i2c_block_data, self.dev.address, self._block_reg, data)
            except OSError:
                self._last_out = None
                self._counts.clear()  # unknown now: re-sent next time
                return
            self.writes += 1
            self._counts.update(zip(self.channels, out))
            self._last_out = out
            return
        self._send(dict(zip(self.channels, out)))
        self._last_out = out if all(self._counts.get(c) == v for c, v in zip(self.channels, out)) else None

    def disarm_all(self) -> None:
        """Every motor channel to its disarmed pulse, re-sent even if the chip should hold it."""
        self._last_out = None
        self._send({ch: self._dis_c[i] for i, ch in enumerate(self.channels)}, force=True)

    def health(self) -> DeviceHealth:
        return health(self.name, self.dev, self.CHIP)
