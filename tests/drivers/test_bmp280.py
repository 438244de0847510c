"""BMP280 driver against its register-level emulator and the datasheet's worked example."""

import pytest

from mavfc.clock import LockstepClock
from mavfc.drivers.base import DriverError
from mavfc.drivers.bmp280 import (
    REG_CONFIG,
    REG_CTRL_MEAS,
    REG_RESET,
    Bmp280,
    Trim,
    compensate_double,
    compensate_int,
    encode_trim,
    parse_trim,
)
from sim.chips.bmp280 import DATASHEET_TRIM, Bmp280Chip, raw_pressure, raw_temperature
from sim.chips.i2c import EmulatedI2CBus

NO_SLEEP = {"sleep": lambda s: None}


def setup(feed=lambda: (100000.0, 20.0), **kw):
    clock = LockstepClock()
    bus = EmulatedI2CBus()
    chip = Bmp280Chip(feed, clock.now_us)
    bus.attach(0x76, chip)
    return clock, bus, chip, Bmp280(bus, clock=clock, **NO_SLEEP, **kw)


def run(clock, drv, seconds, step_us=10_000):
    out = []
    for _ in range(int(seconds * 1e6 / step_us)):
        clock.advance_us(step_us)
        s = drv.read()
        if s is not None:
            out.append(s)
    return out


def test_datasheet_worked_example():
    """BST-BMP280-DS001 section 3.12: adc_T 519888, adc_P 415148 -> t_fine 128422, T 25.08 degC,
    p 100653.27 Pa (double); the integer code's Q24.8 result 25767236 "may deviate slightly"."""
    t = Trim(27504, 26435, -1000, 36477, -10685, 3024, 2855, 140, -7, 15500, -14600, 6000)
    temp, p_q24_8, t_fine = compensate_int(t, 519888, 415148)
    assert t_fine == 128422 and temp == 2508
    assert abs(p_q24_8 - 25767236) <= 8  # within 8/256 Pa
    temp_d, p_d = compensate_double(t, 519888, 415148)
    assert round(temp_d, 2) == 25.08 and round(p_d, 2) == 100653.27


def test_trim_is_little_endian_with_the_datasheet_signs():
    raw = encode_trim(DATASHEET_TRIM)
    assert raw[0:2] == (27504).to_bytes(2, "little")  # dig_T1 unsigned
    assert raw[4:6] == (-1000 & 0xFFFF).to_bytes(2, "little")  # dig_T3 signed
    assert parse_trim(raw) == DATASHEET_TRIM
    big_p1 = Trim(40000, 1, 1, 65000, *([0] * 8))  # unsigned words above 0x7FFF stay positive
    assert parse_trim(encode_trim(big_p1)).P1 == 65000 and parse_trim(encode_trim(big_p1)).T1 == 40000


def test_configuration_sequence_reset_then_config_before_normal_mode():
    _, _, chip, drv = setup(pressure_oversampling=16, temperature_oversampling=2, iir_coefficient=4)
    writes = chip.writes
    assert writes[0] == (REG_RESET, 0xB6)
    # config is written while asleep, then ctrl_meas: osrs_t x2 (010), osrs_p x16 (101), normal (11)
    assert writes[1:] == [(REG_CTRL_MEAS, 0x00), (REG_CONFIG, (0 << 5) | (2 << 2)), (REG_CTRL_MEAS, 0b010_101_11)]
    assert drv.trim == DATASHEET_TRIM
    assert 40_000 < drv.period_us < 46_000  # 1.25 + 2.3*2 + 2.3*16 + 0.575 ms + 0.5 ms standby


def test_emulator_inverts_the_compensation():
    for p_pa, t_c in ((101325.0, 15.0), (95461.3, -5.2), (80000.0, 41.7)):
        adc_t = int(round(raw_temperature(DATASHEET_TRIM, t_c)))
        adc_p = raw_pressure(DATASHEET_TRIM, adc_t, p_pa)
        temp, p, _ = compensate_int(DATASHEET_TRIM, adc_t, int(round(adc_p)))
        assert abs(temp / 100 - t_c) <= 0.01 and abs(p / 256 - p_pa) < 0.3


def test_reads_back_what_the_simulator_feeds_at_the_conversion_rate():
    clock, _, chip, drv = setup(lambda: (97123.4, 12.34), iir_coefficient=0)
    samples = run(clock, drv, 1.0)
    # the chip converts at ~22.9 Hz (osrs x16/x2, 0.5 ms standby); polled every 10 ms, never faster
    assert 18 <= len(samples) <= 23
    assert chip.conversions >= len(samples)
    for s in samples:
        assert abs(s.pressure_pa - 97123.4) < 0.2  # 20-bit resolution at x16: ~0.16 Pa per count
        assert abs(s.temperature_c - 12.34) <= 0.011


def test_iir_filter_lags_a_step_as_the_chip_does():
    p = [100000.0]
    clock, _, _, drv = setup(lambda: (p[0], 20.0), iir_coefficient=4)
    run(clock, drv, 0.5)
    p[0] = 100100.0
    first = run(clock, drv, 0.05)[0]
    assert 100002.0 < first.pressure_pa < 100060.0  # a fraction of the step: the filter lags
    assert abs(run(clock, drv, 2.0)[-1].pressure_pa - 100100.0) < 0.5


def test_low_oversampling_quantises_to_16_bits():
    clock, _, _, drv = setup(lambda: (100000.0, 20.0), pressure_oversampling=1, temperature_oversampling=1,
                             iir_coefficient=0)
    s = run(clock, drv, 0.2)[-1]
    assert abs(s.pressure_pa - 100000.0) < 3.0  # 16-bit counts: ~2.6 Pa per LSB


def test_id_mismatch_and_absent_chip_raise_driver_error():
    clock, bus = LockstepClock(), EmulatedI2CBus()
    bus.attach(0x76, Bmp280Chip(lambda: (1e5, 20.0), clock.now_us, chip_id=0x60))
    with pytest.raises(DriverError, match=r"BME280.*seen 0x60, expected 0x58"):
        Bmp280(bus, clock=clock, **NO_SLEEP)
    with pytest.raises(DriverError, match="does not answer"):
        Bmp280(bus, 0x77, clock=clock, **NO_SLEEP)
    with pytest.raises(ValueError):
        Bmp280(bus, clock=clock, iir_coefficient=3)


def test_bus_errors_counted_failed_after_n_then_recovered_with_reconfiguration():
    clock, bus, chip, drv = setup(lambda: (99000.0, 20.0))
    run(clock, drv, 0.3)
    bus.inject_errors(0x76, 2)
    run(clock, drv, 0.2)
    h = drv.health()
    assert h.errors == 2 and h.healthy  # a glitch is counted, not fatal
    bus.inject_errors(0x76, 5)
    run(clock, drv, 0.25)
    h = drv.health()
    assert h.errors == 7 and not h.healthy and "5 bus errors in a row" in h.reason
    chip.on_write(REG_RESET, 0xB6)  # the chip browned out meanwhile: registers lost
    samples = run(clock, drv, 0.5)
    h = drv.health()
    assert h.healthy and h.errors == 7 and drv.dev.failures == 1
    assert chip.regs[REG_CTRL_MEAS] == drv.ctrl_meas  # re-configured before being trusted
    assert samples and abs(samples[-1].pressure_pa - 99000.0) < 0.5


def test_stuck_sensor_is_declared_unhealthy():
    clock, bus, chip, drv = setup(lambda: (99000.0, 20.0), stuck_after=20)
    chip._convert = lambda *a: None  # the chip stops converting: registers frozen  # type: ignore[method-assign]
    run(clock, drv, 0.2)
    chip.regs[0xF7:0xFD] = bytes([0x65, 0x5A, 0xC0, 0x7E, 0xED, 0x00])
    run(clock, drv, 1.5)
    h = drv.health()
    assert not h.healthy and "stuck" in h.reason


@pytest.mark.parametrize("iir", [0, 4, 16])
def test_samples_are_stamped_when_the_pressure_was_true(iir):
    """On a pressure ramp (a climb at about 4 m/s), the reading matches the ramp at its stamp, not
    at the read: conversion time, read phase and the IIR's group delay are accounted for."""
    clock, bus = LockstepClock(), EmulatedI2CBus()

    def ramp(t_us):
        return 100000.0 - 50.0 * t_us * 1e-6

    bus.attach(0x76, Bmp280Chip(lambda: (ramp(clock.now_us()), 20.0), clock.now_us))
    drv = Bmp280(bus, clock=clock, iir_coefficient=iir, **NO_SLEEP)
    samples = run(clock, drv, 4.0)[-20:]
    at_stamp = [s.pressure_pa - ramp(s.timestamp_sample_us) for s in samples]
    # Pa: 20 ms of this ramp, 8 cm (stamping at the read would be off by 2 Pa without IIR, 35 with x16)
    assert abs(sum(at_stamp) / len(at_stamp)) < 1.0


def test_in_flight_reconfiguration_never_sleeps():
    sleeps = []
    clock, bus = LockstepClock(), EmulatedI2CBus()
    chip = Bmp280Chip(lambda: (99000.0, 20.0), clock.now_us)
    bus.attach(0x76, chip)
    drv = Bmp280(bus, clock=clock, sleep=sleeps.append)
    at_boot = len(sleeps)
    assert at_boot >= 1  # the reset's NVM copy is waited for at boot
    bus.inject_errors(0x76, 5)
    run(clock, drv, 0.3)
    chip.on_write(REG_RESET, 0xB6)
    run(clock, drv, 0.5)
    assert drv.dev.failures == 1 and drv.health().healthy and len(sleeps) == at_boot
