"""MPU-6050 driver against its register-level emulator: configuration sequence, scaling, byte
order, burst reads, WHO_AM_I, bus errors mid-flight, a stuck sensor, the FIFO and its overflow."""

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.drivers.base import DriverError
from mavfc.drivers.mpu6050 import Mpu6050
from mavfc.lib.board_rotation import sensor_to_body
from sim.chips.i2c import EmulatedI2CBus
from sim.chips.mpu6050 import Mpu6050Chip

GYRO = (0.5, -1.25, 2.0)  # rad/s, body
ACCEL = (1.5, -2.0, -9.80665)  # m/s^2 specific force, body
TEMP = 31.0


class Feed:
    """Body-frame truth; ``k`` moves it a little per sample so samples are never identical."""

    def __init__(self, gyro=GYRO, accel=ACCEL):  # type: ignore[no-untyped-def]
        self.gyro, self.accel, self.k = gyro, accel, 0

    def __call__(self):  # type: ignore[no-untyped-def]
        self.k += 1
        d = 1e-3 * (self.k % 7)
        return (tuple(g + d for g in self.gyro), tuple(a + d for a in self.accel), TEMP)


def make(**kw):  # type: ignore[no-untyped-def]
    rotation = kw.pop("rotation", 0)
    who = kw.pop("who_am_i", 0x68)
    feed = kw.pop("feed", None) or Feed()
    clock = LockstepClock()
    bus = EmulatedI2CBus(1)
    chip = Mpu6050Chip(feed, clock.now_us, rotation=rotation, who_am_i=who)
    bus.attach(0x68, chip)
    imu = Mpu6050(bus, clock=clock, sleep=lambda s: None, **kw)
    return imu, chip, bus, clock


def first_sample(imu, clock, dt_us=4000):  # type: ignore[no-untyped-def]
    for _ in range(10):
        clock.advance_us(dt_us)
        s = imu.read()
        if s is not None:
            return s
    raise AssertionError("no sample")


def test_configuration_sequence_and_registers():
    imu, chip, _, _ = make(sample_rate_hz=500, dlpf_hz=42, gyro_range_dps=1000, accel_range_g=16)
    writes = chip.writes
    assert writes[0] == (0x6B, 0x80)  # reset first
    assert writes[1] == (0x6B, 0x01)  # wake, PLL with X gyro
    assert dict(writes[2:]) == {0x1A: 3, 0x19: 1, 0x1B: 2 << 3, 0x1C: 3 << 3, 0x37: 0, 0x38: 0x01, 0x23: 0}
    assert chip.resets == 1 and chip.sample_period_us == 2000
    assert imu.smplrt_div == 1 and imu.dlpf_cfg == 3


@pytest.mark.parametrize("dps,g", [(250, 2), (500, 4), (1000, 8), (2000, 16)])
def test_scaling_every_full_scale(dps, g):  # type: ignore[no-untyped-def]
    def feed():  # type: ignore[no-untyped-def]
        return (1.001, -1.999, 3.001), (4.001, -4.999, -8.999), TEMP

    imu, chip, _, clock = make(gyro_range_dps=dps, accel_range_g=g, dlpf_hz=260, sample_rate_hz=1000, feed=feed)
    s = first_sample(imu, clock)
    lsb_rad = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}[dps] * 180 / math.pi
    lsb_ms2 = {2: 16384, 4: 8192, 8: 4096, 16: 2048}[g] / 9.80665
    for got, want in zip(s.gyro_frd_rad_s, (1.001, -1.999, 3.001)):
        if abs(want) * 180 / math.pi < dps:
            assert abs(got - want) <= 0.6 / lsb_rad
    for got, want in zip(s.accel_frd_m_s2, (4.001, -4.999, -8.999)):
        if abs(want) / 9.80665 < g:
            assert abs(got - want) <= 0.6 / lsb_ms2
    assert abs(s.temperature_c - TEMP) < 1 / 340


def test_i2c_bypass_for_a_magnetometer_behind_the_mpu():
    _, chip, _, _ = make(i2c_bypass=True)
    assert (0x37, 0x02) in chip.writes and chip.regs[0x37] == 0x02


def test_big_endian_signed_and_saturation():
    # 2000 dps = 34.9 rad/s; feed beyond it saturates at int16 limits in each direction
    def feed():  # type: ignore[no-untyped-def]
        return (40.0, -40.0, 0.001), (0.0, 0.0, -9.80665), TEMP

    imu, chip, bus, clock = make(gyro_range_dps=2000, feed=feed, dlpf_hz=260, sample_rate_hz=1000)
    s = first_sample(imu, clock)
    raw = bus.read_i2c_block_data(0x68, 0x43, 6)
    assert raw[0:2] == [0x7F, 0xFF] and raw[2:4] == [0x80, 0x00]
    assert s.gyro_frd_rad_s[0] == pytest.approx(32767 / 16.4 * math.pi / 180)
    assert s.gyro_frd_rad_s[1] == pytest.approx(-32768 / 16.4 * math.pi / 180)
    az = bus.read_i2c_block_data(0x68, 0x3F, 2)
    assert (az[0] << 8 | az[1]) - 0x10000 == round(-1.0 * 4096)  # -1 g, big-endian two's complement


def test_one_burst_transaction_per_polled_sample():
    imu, chip, bus, clock = make()
    first_sample(imu, clock)
    t0 = bus.transactions
    n = 0
    for _ in range(100):
        clock.advance_us(4000)
        n += imu.read() is not None
    assert n == 100 and bus.transactions - t0 == 100  # INT_STATUS + 14 data bytes in one read
    clock.advance_us(0)
    assert imu.read() is None  # DATA_RDY was cleared by the burst: no repeat


def test_rotated_mount_reads_chip_frame_and_rotates_back():
    imu, _, _, clock = make(rotation=8)  # ROLL_180
    s = first_sample(imu, clock)
    assert s.accel_frd_m_s2[2] > 9.0  # the chip is upside down: it reads +1 g on its own z
    back = sensor_to_body(8, s.accel_frd_m_s2)
    assert back[2] == pytest.approx(ACCEL[2], abs=0.01)


def test_who_am_i_mismatch_names_the_value_and_clone_is_accepted():
    with pytest.raises(DriverError) as e:
        make(who_am_i=0x12)
    assert "0x12" in str(e.value) and "0x68" in str(e.value) and "i2c-1" in str(e.value)
    imu, *_ = make(who_am_i=0x70)
    assert "MPU-6500" in imu.warning


def test_absent_chip_is_a_driver_error():
    clock = LockstepClock()
    with pytest.raises(DriverError, match="no answer"):
        Mpu6050(EmulatedI2CBus(1), clock=clock, sleep=lambda s: None)


def test_bus_errors_counted_retried_then_failed_and_recovered():
    imu, chip, bus, clock = make(max_errors=6)
    first_sample(imu, clock)
    # one glitch: retried within the same read, the sample is not lost
    bus.inject_errors(0x68, 1)
    clock.advance_us(4000)
    assert imu.read() is not None
    h = imu.health()
    assert h.healthy and h.errors == 1
    # a dead bus: 3 attempts per read (1 + 2 retries); failed after 6 consecutive errors
    bus.inject_errors(0x68, 1000)
    for _ in range(2):
        clock.advance_us(4000)
        assert imu.read() is None
    h = imu.health()
    assert not h.healthy and h.errors == 7 and "failed after 6" in h.reason
    # the bus comes back: the driver re-identifies and re-configures the chip before trusting it
    bus._errors_left[0x68] = 0
    clock.advance_us(600_000)
    resets = chip.resets
    assert imu.read() is None  # this call re-configured the chip
    assert chip.resets == resets + 1 and not imu.dev.failed
    assert first_sample(imu, clock) is not None and imu.health().healthy


def test_stuck_sensor_reported():
    imu, chip, _, clock = make(stuck_samples=20)
    first_sample(imu, clock)
    chip.freeze()
    for _ in range(25):
        clock.advance_us(4000)
        assert imu.read() is not None  # data-ready still fires, the values do not move
    h = imu.health()
    assert not h.healthy and "stuck" in h.reason
    chip.freeze(False)
    first_sample(imu, clock)
    assert imu.health().healthy


def test_no_data_is_reported_as_stale():
    imu, chip, bus, clock = make()
    first_sample(imu, clock)
    chip.regs[0x6B] = 0x40  # the chip fell asleep (brown-out): no more samples
    for _ in range(40):
        clock.advance_us(4000)
        imu.read()
    h = imu.health()
    assert not h.healthy and "no data" in h.reason


def test_fifo_delivers_every_sample_evenly_spaced():
    imu, chip, bus, clock = make(use_fifo=True, sample_rate_hz=1000)
    assert (0x23, 0x78) in chip.writes and (0x6A, 0x40) in chip.writes
    clock.advance_us(1000)
    imu.read_all()
    total = 0
    for _ in range(50):
        clock.advance_us(4000)
        batch = imu.read_all()
        assert len(batch) == 4
        assert [b.timestamp_sample_us for b in batch] == [clock.now_us() - 3000 + 1000 * i for i in range(4)]
        total += len(batch)
    assert total == 200 and chip.overflows == 0
    assert imu.read_all()[-1:] == []
    clock.advance_us(4000)
    s = imu.read()  # the newest of the batch
    assert s is not None and s.timestamp_sample_us == clock.now_us()
    assert s.gyro_frd_rad_s[2] == pytest.approx(2.0, abs=0.01)


def test_fifo_overflow_detected_counted_and_reset():
    imu, chip, bus, clock = make(use_fifo=True, sample_rate_hz=1000)
    clock.advance_us(4000)
    imu.read_all()
    clock.advance_us(150_000)  # 150 samples x 12 bytes > 1024: the chip overwrote its oldest data
    assert imu.read_all() == []
    assert imu.fifo_overflows == 1 and chip.overflows >= 1 and len(chip.fifo) == 0
    clock.advance_us(4000)
    assert len(imu.read_all()) == 4  # aligned again after the reset


def test_fifo_bus_error_mid_read_is_counted_and_next_read_recovers():
    imu, chip, bus, clock = make(use_fifo=True, sample_rate_hz=1000)
    clock.advance_us(4000)
    imu.read_all()
    bus.inject_errors(0x68, 3)  # INT_STATUS read fails on every attempt
    clock.advance_us(4000)
    assert imu.read_all() == []
    clock.advance_us(4000)
    assert len(imu.read_all()) == 8  # nothing was lost: it waited in the FIFO
    assert imu.health().errors == 3 and imu.health().healthy


def test_bad_configuration_is_refused_before_touching_the_bus():
    with pytest.raises(ValueError, match="DLPF"):
        make(dlpf_hz=77)
    with pytest.raises(ValueError, match="sample rate"):
        make(sample_rate_hz=300)


def test_emulated_chip_honours_divider_and_dlpf():
    # divider: 1 kHz / (1 + 3) = 250 Hz of samples whatever the read rate
    imu, chip, _, clock = make(sample_rate_hz=250, use_fifo=True)
    clock.advance_us(8000)
    imu.read_all()
    clock.advance_us(40_000)
    assert len(imu.read_all()) == 10
    # DLPF: a 1 rad/s step in the feed reaches 63 % after about 1 / (2 pi fc)
    for dlpf, lo, hi in ((5, 0.2, 0.4), (98, 0.95, 1.01)):
        step = {"on": False}

        def feed(step=step):  # type: ignore[no-untyped-def]
            return ((1.0 if step["on"] else 0.0, 0.0, 0.0), (0.0, 0.0, -9.80665), TEMP)

        imu, chip, _, clock = make(dlpf_hz=dlpf, sample_rate_hz=1000, feed=feed)
        first_sample(imu, clock)
        step["on"] = True
        clock.advance_us(10_000)  # 10 ms after the step
        s = imu.read()
        assert lo < s.gyro_frd_rad_s[0] < hi, (dlpf, s.gyro_frd_rad_s[0])
