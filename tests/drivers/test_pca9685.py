"""PCA9685 driver against its register-level emulator: boot sequence, prescaler, pulse widths,
block writes, limits, bus errors, disarm."""

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.drivers.base import DriverError
from mavfc.drivers.pca9685 import Pca9685, prescale_for
from sim.chips.i2c import EmulatedI2CBus
from sim.chips.pca9685 import Pca9685Chip

RES_US = 2458 / 4096  # one count at ~407 Hz


def make(**kw):  # type: ignore[no-untyped-def]
    bus = EmulatedI2CBus(1)
    chip = Pca9685Chip()
    bus.attach(0x40, chip)
    pwm = Pca9685(bus, clock=LockstepClock(), sleep=lambda s: None, **kw)
    return pwm, chip, bus


def test_boot_sequence_sleep_prescale_wake_restart():
    pwm, chip, _ = make()
    assert chip.writes[:6] == [(0xFD, 0x10), (0x00, 0x10), (0xFE, 14), (0x00, 0x20), (0x00, 0xA0), (0x01, 0x04)]
    assert chip.ignored_prescale_writes == 0 and not chip.asleep
    assert chip.frequency_hz == pytest.approx(406.901, abs=1e-3) == pwm.frequency_hz


@pytest.mark.parametrize("f,pre,max_us", [(400, 14, 2000), (50, 121, 2000), (490, 11, 1900), (1526, 3, 250)])
def test_prescaler(f, pre, max_us):  # type: ignore[no-untyped-def]
    assert prescale_for(f) == pre
    pwm, chip, _ = make(frequency_hz=f, min_us=125, max_us=max_us, disarmed_us=0)
    assert chip.regs[0xFE] == pre
    assert chip.frequency_hz == pytest.approx(25e6 / (4096 * (pre + 1)))


def test_pulse_longer_than_the_period_refused():
    with pytest.raises(ValueError, match="period"):  # 490 Hz really runs at 508.6 Hz: 1966 us
        make(frequency_hz=490)


def test_prescaler_out_of_range_refused():
    with pytest.raises(ValueError, match="cannot make"):
        prescale_for(2000)
    with pytest.raises(ValueError):
        prescale_for(10)


def test_disarmed_at_boot_then_pulse_widths_from_normalised_thrust():
    pwm, chip, bus = make()
    assert [chip.pulse_us(c) for c in range(4)] == pytest.approx([900.0] * 4, abs=RES_US)
    assert chip.pulse_us(4) == 0.0  # unconfigured channel stays full-off
    pwm.write((0.0, 0.25, 1.0, 0.5), True)
    assert [chip.pulse_us(c) for c in range(4)] == pytest.approx([1000, 1250, 2000, 1500], abs=RES_US)
    assert chip.counts(2)[1] == round(2000 * 4096 / pwm.period_us) == 3333
    pwm.write((1.0, 1.0, 1.0, 1.0), False)  # disarmed: every motor at the disarmed pulse
    assert [chip.pulse_us(c) for c in range(4)] == pytest.approx([900.0] * 4, abs=RES_US)
    pwm.write((math.nan, 2.0, -1.0, 0.5), True)  # NaN = that motor disarmed; out of range clamped
    assert [chip.pulse_us(c) for c in range(4)] == pytest.approx([900, 2000, 1000, 1500], abs=RES_US)


def test_four_motors_in_one_block_and_unchanged_output_not_resent():
    pwm, chip, bus = make()
    t0, b0 = bus.transactions, chip.block_writes
    pwm.write((0.1, 0.2, 0.3, 0.4), True)
    assert bus.transactions - t0 == 1 and chip.block_writes - b0 == 1
    pwm.write((0.1, 0.2, 0.3, 0.4), True)
    assert bus.transactions - t0 == 1


def test_channel_map_and_split_runs():
    pwm, chip, bus = make(channels=(8, 9, 3, 4))
    pwm.write((0.0, 1.0, 0.5, 0.25), True)
    assert chip.pulse_us(8) == pytest.approx(1000, abs=RES_US) and chip.pulse_us(9) == pytest.approx(2000, abs=RES_US)
    assert chip.pulse_us(3) == pytest.approx(1500, abs=RES_US) and chip.pulse_us(4) == pytest.approx(1250, abs=RES_US)
    assert chip.pulse_us(0) == 0.0


def test_without_auto_increment_the_block_would_be_wrong():
    # the emulator honours MODE1.AI: a driver that forgot it would write every byte to LED0_ON_L
    pwm, chip, bus = make()
    bus.write_byte_data(0x40, 0x00, 0x00)  # AI off
    pwm.write((0.5, 0.5, 0.5, 0.5), True)
    assert chip.pulse_us(1) != pytest.approx(1500, abs=RES_US)


def test_pulse_limits_per_channel_and_refusal_changes_nothing():
    pwm, chip, _ = make()
    pwm.set_pulse_limits((1100, 1000, 1000, 1000), (1900, 2000, 2000, 2000), (0, 900, 900, 900))
    pwm.write((0.0, 0.0, 0.0, 0.0), True)
    assert chip.pulse_us(0) == pytest.approx(1100, abs=RES_US)
    pwm.disarm_all()
    assert chip.pulse_us(0) == 0.0 and chip.counts(0)[3]  # 0 us disarmed = full-off
    before = pwm.limits_us
    with pytest.raises(ValueError):
        pwm.set_pulse_limits(1500, 1400, 900)
    with pytest.raises(ValueError):
        pwm.set_pulse_limits(1000, 3000, 900)  # longer than the 2458 us period
    assert pwm.limits_us == before


def test_set_pulse_us_and_unknown_channel():
    pwm, chip, _ = make()
    pwm.set_pulse_us(2, 1234)
    assert chip.pulse_us(2) == pytest.approx(1234, abs=RES_US) and pwm.pulse_us(2) == pytest.approx(1234, abs=RES_US)
    with pytest.raises(ValueError):
        pwm.set_pulse_us(7, 1500)


def test_bus_error_counted_and_retried_then_failed_reported():
    pwm, chip, bus = make(max_errors=3)
    bus.inject_errors(0x40, 1)
    pwm.write((0.5, 0.5, 0.5, 0.5), True)
    assert chip.pulse_us(0) == pytest.approx(1500, abs=RES_US)  # retried: delivered
    assert pwm.health().healthy and pwm.health().errors == 1
    bus.inject_errors(0x40, 100)
    pwm.write((0.6, 0.6, 0.6, 0.6), True)  # never reaches the chip
    h = pwm.health()
    assert not h.healthy and h.errors == 4 and "failed" in h.reason
    bus._errors_left[0x40] = 0
    pwm.write((0.6, 0.6, 0.6, 0.6), True)  # the failed write is re-sent, not assumed held
    assert chip.pulse_us(0) == pytest.approx(1600, abs=RES_US)


def test_absent_chip_and_ignored_prescaler_are_driver_errors():
    with pytest.raises(DriverError, match="no answer") as e:
        Pca9685(EmulatedI2CBus(1), clock=LockstepClock(), sleep=lambda s: None)
    assert "0x40" in str(e.value)

    class StuckAwake(Pca9685Chip):
        def on_write(self, reg: int, value: int) -> None:
            if reg == 0x00:
                value &= ~0x10  # SLEEP never sets: PRE_SCALE writes are ignored
            super().on_write(reg, value)

    bus = EmulatedI2CBus(1)
    bus.attach(0x40, StuckAwake())
    with pytest.raises(DriverError, match="PRE_SCALE"):
        Pca9685(bus, clock=LockstepClock(), sleep=lambda s: None)
