"""Calibration from QGroundControl, end to end on a bus: the imu, sensors and calibration modules
with the simulator's IMU and magnetometer models on a vehicle held by hand (the test drives its
attitude through the six sides), with KNOWN planted errors in the chip readings.

Tolerances (stated, and why): gyro offsets 1e-3 rad/s (0.06 deg/s; the model's noise over the 3 s
average is ~1e-4); accelerometer offsets 0.03 m/s^2 and scales 0.3 % (sides held within 3 deg,
1 s averages); level trim 0.15 deg (the model's own accelerometer bias, up to 0.016 m/s^2, is
0.09 deg); magnetometer offsets 5 mG and relative soft-iron scales 1.5 % (2 mG noise per sample).
"""

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal, ImuSample, MagSample
from mavfc.lib.board_rotation import body_to_sensor
from mavfc.lib.calibration import G
from mavfc.loop import Autopilot
from mavfc.modules.calibration import CalibrationModule
from mavfc.modules.imu import ImuModule
from mavfc.modules.sensors import SensorsModule
from mavfc.msgs import CommandId, VehicleCommand, VehicleCommandAccepted
from sim.sensors import ImuModel, MagModel
from sim.vehicle import load_vehicle

NAN = math.nan


def q_from_euler(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll / 2), math.sin(roll / 2), math.cos(pitch / 2), math.sin(pitch / 2),
                              math.cos(yaw / 2), math.sin(yaw / 2))
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


SIDE_EULER = {"down": (0, 0), "up": (math.pi, 0), "left": (-math.pi / 2, 0), "right": (math.pi / 2, 0),
              "back": (0, math.pi / 2 - 1e-3), "front": (0, -math.pi / 2 + 1e-3)}


class HeldVehicle:
    """The simulator's sensor models on a vehicle held still (or turned) by hand: no physics, the
    attitude is whatever the test sets. Chip readings carry the planted errors and the mounting."""

    def __init__(self, clock, rotation=0, gyro_bias=(0, 0, 0), accel_bias=(0, 0, 0), accel_gain=(1, 1, 1),
                 mag_offset=(0, 0, 0), mag_gain=(1, 1, 1)):
        p = load_vehicle("ardrone")
        self.clock, self.rotation = clock, rotation
        self.imu = ImuModel(p.imu, 250, 250, seed=7, noise=True)
        self.magm = MagModel(p.mag, seed=7, noise=True)
        self.q, self.yaw_rate = (1.0, 0.0, 0.0, 0.0), 0.0
        self.gyro_bias, self.accel_bias, self.accel_gain = gyro_bias, accel_bias, accel_gain
        self.mag_offset, self.mag_gain = mag_offset, mag_gain
        self._mag_next = 0
        outer = self

        class Imu:
            def read(self):
                return outer._imu()

        class Mag:
            def read(self):
                return outer._mag()

        self.hal = Hal(imu=Imu(), mag=Mag())

    def _imu(self):
        rates = (0.0, 0.0, self.yaw_rate)
        self.imu.update((0.0, 0.0, -G), self.q, rates)
        s = self.imu.sample(self.clock.now_us())
        gyro = body_to_sensor(self.rotation, s.gyro_frd_rad_s)
        acc = body_to_sensor(self.rotation, s.accel_frd_m_s2)
        return ImuSample(s.timestamp_sample_us, tuple(g + b for g, b in zip(gyro, self.gyro_bias)),
                         tuple(k * a + b for k, a, b in zip(self.accel_gain, acc, self.accel_bias)))

    def _mag(self):
        now = self.clock.now_us()
        if now < self._mag_next:
            return None
        self._mag_next = now + 20_000
        f = body_to_sensor(self.rotation, self.magm.sample(now, self.q).field_frd_gauss)
        return MagSample(now, tuple(k * v + o for k, v, o in zip(self.mag_gain, f, self.mag_offset)))


def make(held, overrides=None):
    clock = held.clock
    ap = Autopilot(held.hal, clock, [ImuModule, SensorsModule, CalibrationModule], param_overrides=overrides)
    texts = TextLog(ap.bus.subscription("statustext"))
    ap.text_log = texts
    cal = next(m for m in ap.modules if isinstance(m, CalibrationModule))
    return ap, texts, cal


class TextLog:
    """Every STATUSTEXT, drained each tick as the MAVLink module does (the bus queue is short)."""

    def __init__(self, sub):
        self.sub, self.lines = sub, []

    def poll(self):
        self.lines += [t.text for t in self.sub.drain()]

    def drain(self):
        self.poll()
        out, self.lines = self.lines, []
        return out


def fly(ap, seconds, each=None):
    clock = ap.clock
    for _ in range(int(seconds * 250)):
        clock.advance_us(4000)
        if each is not None:
            each(clock.now_us() * 1e-6)
        ap.tick()
        ap.text_log.poll()


def command(ap, **params):
    p = {f"param{i}": params.get(f"param{i}", 0.0) for i in range(1, 8)}
    now = ap.clock.now_us()
    ap.bus.publication("vehicle_command_accepted").publish(
        VehicleCommandAccepted(now, now, CommandId.PREFLIGHT_CALIBRATION, **p))


def words(texts):
    return texts.drain()


@pytest.mark.parametrize("rotation", [0, 2])
def test_gyro_calibration_recovers_planted_offsets(rotation):
    held = HeldVehicle(LockstepClock(), rotation=rotation, gyro_bias=(0.021, -0.013, 0.008))
    ap, texts, cal = make(held, {"SENS_BOARD_ROT": rotation})
    fly(ap, 0.5)
    command(ap, param1=1)
    fly(ap, 4.0)
    out = words(texts)
    assert out[0] == "[cal] calibration started: 2 gyro"
    assert "[cal] progress <50>" in out and out[-2:] == ["[cal] progress <100>", "[cal] calibration done: gyro"]
    want = [p + m for p, m in zip(held.gyro_bias, body_to_sensor(rotation, held.imu.gyro_bias))]
    got = [ap.params.get(f"CAL_GYRO0_{a}OFF") for a in "XYZ"]
    assert got == pytest.approx(want, abs=1e-3)
    # and the published rates are now the model's noise only
    sub = ap.bus.subscription("sensor_imu")
    fly(ap, 0.2)
    assert all(abs(w) < 0.01 for w in sub.latest().gyro_frd_rad_s)


def test_gyro_calibration_fails_on_motion_and_changes_nothing():
    held = HeldVehicle(LockstepClock(), gyro_bias=(0.02, 0.0, 0.0))
    ap, texts, cal = make(held)
    command(ap, param1=1)
    fly(ap, 8.0, lambda t: setattr(held, "q", q_from_euler(0.3 * math.sin(6 * t), 0.0, 0.0)))
    out = words(texts)
    assert out[-1].startswith("[cal] calibration failed: motion")
    assert all(ap.params.get(f"CAL_GYRO0_{a}OFF") == 0.0 for a in "XYZ")


def test_raw_vehicle_command_does_not_start_a_calibration():
    held = HeldVehicle(LockstepClock())
    ap, texts, cal = make(held)
    now = ap.clock.now_us()
    cmd = VehicleCommand(now, now, CommandId.PREFLIGHT_CALIBRATION, 1.0, 0, 0, 0, 0, 0, 0)
    ap.bus.publication("vehicle_command").publish(cmd)
    fly(ap, 1.0)
    assert cal.kind is None and words(texts) == []


def six_sides(held, ap, order=("down", "up", "left", "right", "back", "front"), hold_s=2.5):
    for side in order:
        roll, pitch = SIDE_EULER[side]
        held.q = q_from_euler(roll + math.radians(1.5), pitch, 0.3)  # held roughly, not exactly
        fly(ap, hold_s)
        held.q = q_from_euler(0.7, 0.6, 0.0)  # carried to the next side
        fly(ap, 0.5)


def test_six_position_accel_calibration_recovers_planted_offset_and_scale():
    bias, gain = (0.42, -0.31, 0.25), (1.025, 0.985, 1.012)
    held = HeldVehicle(LockstepClock(), accel_bias=bias, accel_gain=gain)
    ap, texts, cal = make(held)
    fly(ap, 0.5)
    command(ap, param5=1)
    six_sides(held, ap, order=("down", "up", "down", "left", "right", "back", "front"))
    out = words(texts)
    assert out[:3] == ["[cal] calibration started: 2 accel", "[cal] pending: back front left right up down",
                       "[cal] hold vehicle still on a pending side"]
    for side in SIDE_EULER:
        assert f"[cal] {side} orientation detected" in out
        assert f"[cal] {side} side done, rotate to a different side" in out
    assert "[cal] down side already completed" in out
    assert "[cal] progress <102>" in out and out[-1] == "[cal] calibration done: accel"
    want_off = [b + k * m for b, k, m in zip(bias, gain, held.imu.accel_bias)]
    assert [ap.params.get(f"CAL_ACC0_{a}OFF") for a in "XYZ"] == pytest.approx(want_off, abs=0.03)
    assert [ap.params.get(f"CAL_ACC0_{a}SCALE") * g for a, g in zip("XYZ", gain)] == pytest.approx([1, 1, 1],
                                                                                                    abs=3e-3)


def test_accel_calibration_cancelled_changes_nothing():
    held = HeldVehicle(LockstepClock(), accel_bias=(0.4, 0.0, 0.0))
    ap, texts, cal = make(held)
    command(ap, param5=1)
    six_sides(held, ap, order=("down", "up"))
    command(ap)  # all zero: cancel
    fly(ap, 0.1)
    assert words(texts)[-1] == "[cal] calibration cancelled" and cal.kind is None
    assert ap.params.get("CAL_ACC0_XOFF") == 0.0 and ap.params.get("CAL_ACC0_XSCALE") == 1.0


def test_level_horizon_calibration_trims_a_tilted_board():
    held = HeldVehicle(LockstepClock())
    held.q = q_from_euler(math.radians(2.0), math.radians(-3.0), 0.0)  # board mounted 2 deg / -3 deg off
    ap, texts, cal = make(held)
    fly(ap, 0.5)
    command(ap, param5=2)
    fly(ap, 4.0)
    out = words(texts)
    assert out[0] == "[cal] calibration started: 2 level" and out[-1] == "[cal] calibration done: level"
    x, y = ap.params.get("SENS_BOARD_X_OFF"), ap.params.get("SENS_BOARD_Y_OFF")
    assert (x, y) == pytest.approx((2.0, -3.0), abs=0.15)
    sub = ap.bus.subscription("sensor_imu")
    acc = []
    for _ in range(100):
        fly(ap, 0.004)
        acc.append(sub.latest().accel_frd_m_s2)
    fx, fy, fz = (sum(a[i] for a in acc) / len(acc) for i in range(3))
    assert abs(fx) < 0.03 and abs(fy) < 0.03 and fz == pytest.approx(-G, abs=0.03)  # now reads level


def test_mag_calibration_recovers_hard_and_soft_iron():
    offset, gain = (0.085, -0.12, 0.06), (1.08, 0.94, 1.03)
    held = HeldVehicle(LockstepClock(), mag_offset=offset, mag_gain=gain)
    ap, texts, cal = make(held)
    fly(ap, 0.5)
    command(ap, param2=1)
    for side in ("down", "up", "left", "right", "back", "front"):
        roll, pitch = SIDE_EULER[side]
        r_side = q_from_euler(roll, pitch, 0.0)
        start = ap.clock.now_us() * 1e-6

        def turn(t, r_side=r_side, t0=start):
            # turned about the world vertical at 90 deg/s while resting on this side
            a = math.radians(90.0) * (t - t0)
            qz = (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2))
            w1, x1, y1, z1 = qz
            w2, x2, y2, z2 = r_side
            held.q = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                      w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)

        fly(ap, 6.0, turn)
    out = words(texts)
    assert out[0] == "[cal] calibration started: 2 mag", out[:3]
    for side in SIDE_EULER:
        assert f"[cal] {side} orientation detected" in out
        assert f"[cal] {side} side done, rotate to a different side" in out
    assert out[-1] == "[cal] calibration done: mag", out[-3:]
    got_off = [ap.params.get(f"CAL_MAG0_{a}OFF") for a in "XYZ"]
    assert got_off == pytest.approx(offset, abs=5e-3)
    products = [ap.params.get(f"CAL_MAG0_{a}SCALE") * g for a, g in zip("XYZ", gain)]
    assert max(products) / min(products) == pytest.approx(1.0, abs=0.015)


# --------------------------------------------------------------------------- the corrections applied downstream


class _Fixed:
    def __init__(self, sample):
        self.sample = sample

    def read(self):
        return self.sample


def _one_tick(hal, overrides=None):
    clock = LockstepClock()
    ap = Autopilot(hal, clock, [ImuModule, SensorsModule], param_overrides=overrides)
    imu, mag = ap.bus.subscription("sensor_imu"), ap.bus.subscription("sensor_mag")
    clock.advance_us(10_000)
    ap.tick()
    return ap, imu.latest(), mag.latest()


def test_identity_defaults_publish_the_hal_sample_untouched():
    s = ImuSample(1, (0.1, -0.2, 0.3), (0.5, 0.25, -9.7))
    m = MagSample(1, (0.2, -0.05, 0.43))
    _, imu, mag = _one_tick(Hal(imu=_Fixed(s), mag=_Fixed(m)))
    assert imu.gyro_frd_rad_s is s.gyro_frd_rad_s and imu.accel_frd_m_s2 is s.accel_frd_m_s2
    assert mag.field_frd_gauss is m.field_frd_gauss


def test_board_rotation_offsets_scales_and_level_trim_applied():
    from mavfc.lib.board_rotation import sensor_to_body
    from mavfc.lib.calibration import board_matrix

    s = ImuSample(1, (0.1, -0.2, 0.3), (0.5, 0.25, -9.7))
    m = MagSample(1, (0.2, -0.05, 0.43))
    over = {"SENS_BOARD_ROT": 2, "CAL_GYRO0_XOFF": 0.01, "CAL_ACC0_YOFF": 0.05, "CAL_ACC0_ZSCALE": 1.01,
            "CAL_MAG0_XOFF": 0.02, "CAL_MAG0_YSCALE": 1.1}
    ap, imu, mag = _one_tick(Hal(imu=_Fixed(s), mag=_Fixed(m)), over)
    assert imu.gyro_frd_rad_s == pytest.approx(sensor_to_body(2, (0.09, -0.2, 0.3)))
    assert imu.accel_frd_m_s2 == pytest.approx(sensor_to_body(2, (0.5, 0.2, -9.7 * 1.01)))
    assert mag.field_frd_gauss == pytest.approx(sensor_to_body(2, (0.18, -0.055, 0.43)))  # internal: board rot
    ap.params.set("CAL_MAG0_ROT", 4)  # external mag, yaw 180, whatever the board does
    ap.params.set("SENS_BOARD_X_OFF", 1.0)
    ap.clock.advance_us(10_000)
    ap.tick()
    got = ap.bus.latest("sensor_mag").field_frd_gauss
    assert got == pytest.approx(sensor_to_body(4, (0.18, -0.055, 0.43)))
    level = board_matrix(2, (1.0, 0.0, 0.0))
    want = tuple(sum(level[i][j] * v for j, v in enumerate((0.09, -0.2, 0.3))) for i in range(3))
    assert ap.bus.latest("sensor_imu").gyro_frd_rad_s == pytest.approx(want)


def test_calibration_without_the_sensor_fails_reading_sensor():
    held = HeldVehicle(LockstepClock())
    held.hal.mag = None  # no magnetometer fitted
    ap, texts, cal = make(held)
    command(ap, param2=1)
    fly(ap, 2.5)
    out = words(texts)
    assert out[0] == "[cal] calibration started: 2 mag" and out[-1] == "[cal] calibration failed: reading sensor"
    assert cal.kind is None and ap.params.get("CAL_MAG0_XOFF") == 0.0
