"""QMC5883L and HMC5883L drivers against their register-level emulators."""

import pytest

from mavfc.clock import LockstepClock
from mavfc.drivers.base import DriverError
from mavfc.drivers.hmc5883l import Hmc5883l
from mavfc.drivers.qmc5883l import Qmc5883l
from mavfc.lib.board_rotation import sensor_to_body
from sim.chips.hmc5883l import Hmc5883lChip
from sim.chips.i2c import EmulatedI2CBus
from sim.chips.qmc5883l import Qmc5883lChip

FIELD = (0.213, -0.048, 0.429)  # gauss, body frame (Zurich-like)


def make(kind, feed=lambda: FIELD, rotation=0, **kw):
    clock, bus = LockstepClock(), EmulatedI2CBus()
    if kind == "qmc":
        chip = Qmc5883lChip(feed, clock.now_us, rotation)
        bus.attach(0x0D, chip)
        drv = Qmc5883l(bus, clock=clock, sleep=lambda s: None, **kw)
    else:
        chip = Hmc5883lChip(feed, clock.now_us, rotation)
        bus.attach(0x1E, chip)
        drv = Hmc5883l(bus, clock=clock, **kw)
    return clock, bus, chip, drv


def run(clock, drv, seconds, step_us=10_000):
    out = []
    for _ in range(int(seconds * 1e6 / step_us)):
        clock.advance_us(step_us)
        s = drv.read()
        if s is not None:
            out.append(s)
    return out


def test_qmc_configuration_sequence():
    _, _, chip, drv = make("qmc")
    # soft reset, SET/RESET period, then CNTL1: OSR 512 (00), 2 G (00), 50 Hz (01), continuous (01)
    assert chip.writes == [(0x0A, 0x80), (0x0B, 0x01), (0x09, 0b00_00_01_01)]
    assert drv.lsb_per_gauss == 12000.0


def test_hmc_configuration_sequence():
    _, _, chip, drv = make("hmc", gain=5)
    # CRA: 8 samples averaged (11), 75 Hz (110); CRB gain 5 (390 LSB/Ga); MODE continuous
    assert chip.writes == [(0x00, 0b0_11_110_00), (0x01, 5 << 5), (0x02, 0x00)]
    assert drv.lsb_per_gauss == 390.0


@pytest.mark.parametrize("kind", ["qmc", "hmc"])
def test_field_scaled_to_gauss_at_the_data_rate(kind):
    clock, _, chip, drv = make(kind)
    samples = run(clock, drv, 1.0)
    expected_rate = 50 if kind == "qmc" else 75  # the configured output data rate, polled at 100 Hz
    assert expected_rate - 2 <= len(samples) <= expected_rate
    lsb = 12000.0 if kind == "qmc" else 1090.0
    for s in samples:
        for got, want in zip(s.field_frd_gauss, FIELD):
            assert abs(got - want) <= 0.5 / lsb + 1e-12


def test_qmc_8_gauss_range_scale():
    clock, _, chip, drv = make("qmc", feed=lambda: (3.5, -6.0, 0.5), range_gauss=8)
    s = run(clock, drv, 0.1)[-1]
    assert drv.lsb_per_gauss == 3000.0 and chip.regs[0x09] & 0x30 == 0x10
    assert s.field_frd_gauss == pytest.approx((3.5, -6.0, 0.5), abs=1 / 3000)


def test_byte_order_qmc_little_endian_xyz_and_hmc_big_endian_xzy():
    clock, _, qchip, qdrv = make("qmc", feed=lambda: (0.1, 0.2, 0.3))
    run(clock, qdrv, 0.1)
    want = b"".join(round(v * 12000).to_bytes(2, "little", signed=True) for v in (0.1, 0.2, 0.3))
    assert bytes(qchip.regs[0:6]) == want
    clock, _, hchip, hdrv = make("hmc", feed=lambda: (0.1, 0.2, -0.3))
    run(clock, hdrv, 0.1)
    assert bytes(hchip.regs[3:9]) == b"".join(round(v * 1090).to_bytes(2, "big", signed=True) for v in (0.1, -0.3, 0.2))
    hchip.regs[3:9] = bytes([0x00, 0x6D, 0xFE, 0xB7, 0x00, 0xDA])  # X=109, Z=-329, Y=218 counts
    hchip.regs[9] |= 1
    hchip._advance = lambda: None  # type: ignore[method-assign]
    s = hdrv.read()
    assert s is not None and s.field_frd_gauss == pytest.approx((109 / 1090, 218 / 1090, -329 / 1090))


@pytest.mark.parametrize("kind", ["qmc", "hmc"])
def test_mounting_rotation_is_in_the_chip_frame(kind):
    clock, _, _, drv = make(kind, rotation=10)  # roll 180, yaw 90
    s = run(clock, drv, 0.2)[-1]
    body = sensor_to_body(10, s.field_frd_gauss)
    assert body == pytest.approx(FIELD, abs=2e-3)
    assert s.field_frd_gauss != pytest.approx(FIELD, abs=2e-3)


def test_qmc_overflow_dropped_and_counted():
    clock, _, _, drv = make("qmc", feed=lambda: (2.5, 0.0, 0.4))  # beyond +-2 G
    assert run(clock, drv, 0.5) == []
    assert drv.overflows >= 20


def test_hmc_overflow_minus_4096_dropped_and_counted():
    clock, _, chip, drv = make("hmc", feed=lambda: (2.0, 0.0, 0.4), gain=1)  # 2 G * 1090 > 2047 counts
    assert run(clock, drv, 0.5) == []
    assert drv.overflows >= 30
    assert chip.regs[3:5] == (-4096 & 0xFFFF).to_bytes(2, "big")


def test_qmc_no_new_data_returns_none_and_dor_is_counted():
    clock, _, _, drv = make("qmc")
    assert drv.read() is None  # nothing converted yet
    clock.advance_us(100_000)  # two samples: the first is overwritten unread
    drv.read()
    clock.advance_us(50_000)
    assert drv.read() is not None
    assert drv.read() is None  # DRDY cleared by the read
    assert drv.data_overruns >= 1


def test_hmc_pointer_rolls_from_data_back_to_x_so_status_needs_its_own_read():
    clock, bus, chip, _ = make("hmc")
    run(clock, _, 0.1)
    seven = bus.read_i2c_block_data(0x1E, 0x03, 7)
    assert seven[6] == seven[0]  # X MSB again, not the status register


def test_identity_mismatch():
    clock, bus = LockstepClock(), EmulatedI2CBus()
    bus.attach(0x0D, Qmc5883lChip(lambda: FIELD, clock.now_us, chip_id=0x00))
    bus.attach(0x1E, Hmc5883lChip(lambda: FIELD, clock.now_us, ident=b"H44"))
    with pytest.raises(DriverError, match=r"chip id \(seen 0x00, expected 0xff\)"):
        Qmc5883l(bus, clock=clock, sleep=lambda s: None)
    with pytest.raises(DriverError, match="identification"):
        Hmc5883l(bus, clock=clock)
    with pytest.raises(DriverError, match="does not answer"):
        Hmc5883l(bus, 0x1F, clock=clock)


@pytest.mark.parametrize("kind", ["qmc", "hmc"])
def test_bus_errors_counted_failed_and_recovered(kind):
    clock, bus, chip, drv = make(kind)
    addr = 0x0D if kind == "qmc" else 0x1E
    run(clock, drv, 0.2)
    bus.inject_errors(addr, 3)
    run(clock, drv, 0.05)
    assert drv.health().errors == 3 and drv.health().healthy
    bus.inject_errors(addr, 10)
    run(clock, drv, 0.1)
    h = drv.health()
    assert not h.healthy and h.errors >= 8 and "bus errors in a row" in h.reason
    after = run(clock, drv, 0.3)
    assert drv.health().healthy and after


def test_stuck_mag_declared():
    clock, _, chip, drv = make("qmc", stuck_after=25)
    run(clock, drv, 1.0)
    h = drv.health()
    assert not h.healthy and "stuck" in h.reason  # a noise-free field repeats exactly: a real chip never does
    chip.feed = lambda: (0.3, 0.0, 0.4)
    run(clock, drv, 0.1)
    assert drv.health().healthy


@pytest.mark.parametrize("kind", ["qmc", "hmc"])
def test_chip_that_stops_converting_is_declared_silent_then_reconfigured(kind):
    clock, bus, chip, drv = make(kind)
    run(clock, drv, 0.3)
    assert drv.health().healthy
    chip.regs[0x09 if kind == "qmc" else 0x02] = 0x00 if kind == "qmc" else 0x03  # standby / idle (a brown-out)
    reasons = []
    for _ in range(80):
        run(clock, drv, 0.01)
        reasons.append(drv.health().reason)
    assert any("no data for 0.5 s" in r for r in reasons)  # silent: no bus error shows it, the clock does
    assert drv.health().healthy and drv.dev.reinits == 1 and drv.health().errors == 0  # configured again
