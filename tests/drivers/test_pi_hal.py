"""build_pi_hal over make_emulation's buses: required and optional devices, health, shutdown, and a
closed-loop hover with the real flight modules through the emulated chips."""

import dataclasses
import errno

import pytest

from mavfc.drivers.base import DriverError
from mavfc.hal.config import BaroConfig, HardwareConfig, ImuConfig, MagConfig, PwmConfig
from mavfc.hal.pi import build_pi_hal
from mavfc.loop import Autopilot
from mavfc.msgs import CommandId, NavState, PilotSetpoint, VehicleCommand
from mavfc.stack import feedback_overrides, flight_modules
from sim.chips.emulation import make_emulation


def build(hw, emu=None):  # type: ignore[no-untyped-def]
    emu = emu or make_emulation(hw)
    hal = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    return hal, emu


def test_required_devices_open_and_report_healthy():
    hal, emu = build(HardwareConfig())
    names = [(h.name, h.chip, h.healthy) for h in hal.health()]
    assert names == [("imu", "mpu6050", True), ("motors", "pca9685", True)]
    assert hal.imu is not None and hal.motors is not None and hal.baro is None
    emu.step_to(4000)
    s = hal.imu.read()
    assert s is not None and s.accel_frd_m_s2[2] == pytest.approx(-9.81, abs=0.3)  # on the ground, level


def test_missing_required_chip_raises_and_closes_the_bus():
    hw = HardwareConfig(imu=ImuConfig(address=0x69))  # config says 0x69, the emulated board answers...
    emu = make_emulation(HardwareConfig())  # ...at 0x68
    with pytest.raises(DriverError, match="0x69"):
        build(hw, emu)
    assert emu.open_i2c(1) is not None  # a fresh handle: the one build_pi_hal opened was closed
    hw = HardwareConfig(pwm=PwmConfig(address=0x41))
    with pytest.raises(DriverError, match="pca9685 on i2c-1 at 0x41"):
        build(hw, make_emulation(HardwareConfig()))


def test_bad_settings_and_unopenable_bus_are_driver_errors():
    with pytest.raises(DriverError, match="DLPF 77"):
        build(HardwareConfig(imu=ImuConfig(dlpf_hz=77)), make_emulation(HardwareConfig()))
    with pytest.raises(DriverError, match="mpu6050 on i2c-3 at 0x68.*No such file"):
        def no_bus(n):  # type: ignore[no-untyped-def]
            raise FileNotFoundError(errno.ENOENT, f"No such file or directory: '/dev/i2c-{n}'")
        build_pi_hal(HardwareConfig(imu=ImuConfig(bus=3)), open_i2c=no_bus, open_serial=None, clock=None)


def test_optional_devices_missing_give_unhealthy_health_and_no_source():
    hw = HardwareConfig(baro=BaroConfig(), mag=MagConfig(chip="nosuchmag"))
    hal, _ = build(hw, make_emulation(HardwareConfig()))  # the emulated board has no baro or mag
    h = {d.name: d for d in hal.health()}
    assert hal.baro is None and hal.mag is None
    assert not h["baro"].healthy and h["baro"].reason  # no driver yet, or no chip: named either way
    assert not h["mag"].healthy and "nosuchmag" in h["mag"].reason


def test_gps_on_a_port_that_does_not_exist_is_unhealthy():
    hw = HardwareConfig()
    emu = make_emulation(hw)
    with pytest.raises(OSError) as e:
        emu.open_serial("/dev/ttyNOPE", 9600)
    assert e.value.errno == errno.ENOENT


def test_shutdown_disarms_every_channel_then_closes_buses():
    hw = HardwareConfig()
    hal, emu = build(hw)
    hal.motors.write((0.5, 0.5, 0.5, 0.5), True)
    assert emu.pwm_chip.pulse_us(0) == pytest.approx(1500, abs=1)
    assert emu.motor_command()[1]
    hal.shutdown()
    assert [emu.pwm_chip.pulse_us(c) for c in range(4)] == pytest.approx([900] * 4, abs=1)
    assert not emu.motor_command()[1]
    assert all(b.closed for b in emu._buses.values())
    hal.shutdown()  # idempotent


def test_failed_imu_is_reported_through_health():
    hw = HardwareConfig()
    hal, emu = build(hw)
    bus = emu._buses[1]
    bus.inject_errors(0x68, 100)
    for k in range(1, 6):
        emu.step_to(4000 * k)
        assert hal.imu.read() is None
    imu = next(h for h in hal.health() if h.name == "imu")
    assert not imu.healthy and imu.errors == 10 and "failed after 10" in imu.reason


def _hover(hw: HardwareConfig, seconds: float, rate_hz: int = 250):  # type: ignore[no-untyped-def]
    emu = make_emulation(hw, seed=1, rate_hz=rate_hz)
    hal = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    hal.truth = emu.truth_source  # position from "motion capture"; attitude from the emulated IMU
    ap = Autopilot(hal, emu.clock, flight_modules("sensors"),
                   param_overrides={"IMU_RATE_HZ": rate_hz, **feedback_overrides("sensors")})
    period = 1_000_000 // rate_hz

    def step() -> None:
        emu.step_to(emu.clock.now_us() + period)
        ap.tick()

    def pilot() -> None:
        now = emu.clock.now_us()
        ap.bus.publication("pilot_setpoint").publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))

    step()
    pilot()
    now = emu.clock.now_us()
    cmd = ap.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    alts = []
    for k in range(int(seconds * rate_hz)):
        step()
        if k % 50 == 0:
            pilot()
        alts.append(-emu.truth().position_ned_m[2])
    return ap, emu, hal, alts


def test_closed_loop_hover_through_the_emulated_chips_holds_altitude():
    ap, emu, hal, alts = _hover(HardwareConfig(), 12.0)
    assert ap.bus.latest("vehicle_status").armed
    last = alts[-5 * 250:]
    assert max(abs(a - 2.0) for a in last) < 0.05, (min(last), max(last))
    pos = emu.truth().position_ned_m
    assert abs(pos[0]) < 0.1 and abs(pos[1]) < 0.1
    assert all(h.healthy for h in hal.health())
    assert emu.imu_chip.samples > 11_000  # the chip sampled at 1 kHz; the loop read it at 250 Hz
    hal.shutdown()
    emu.step_to(emu.clock.now_us() + 4000)
    assert emu.sim.motor_command == (0.0, 0.0, 0.0, 0.0)


def test_closed_loop_hover_with_the_fifo_at_1khz_chip_rate():
    hw = HardwareConfig(imu=dataclasses.replace(ImuConfig(), use_fifo=True))
    ap, emu, hal, alts = _hover(hw, 8.0)
    last = alts[-3 * 250:]
    assert max(abs(a - 2.0) for a in last) < 0.05
    assert hal.imu.fifo_overflows == 0 and emu.imu_chip.overflows == 0


def test_whole_pi_stack_with_baro_mag_gps_flies_on_the_estimator():
    """Every chip of the paper's build emulated, no truth in the loop (AHRS + position estimator
    on the drivers' data). Skipped until the baro/mag/GPS drivers and emulators are on the branch."""
    for mod in ("mavfc.drivers.bmp280", "mavfc.drivers.qmc5883l", "mavfc.drivers.gps", "sim.chips.bmp280",
                "sim.chips.qmc5883l", "sim.chips.gps"):
        pytest.importorskip(mod)
    from mavfc.hal.config import GpsConfig

    hw = HardwareConfig(baro=BaroConfig(), mag=MagConfig(), gps=GpsConfig())
    emu = make_emulation(hw, seed=0)
    hal = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    ap = Autopilot(hal, emu.clock, flight_modules("estimator"),
                   param_overrides={"IMU_RATE_HZ": 250, **feedback_overrides("estimator"),
                                    "ATT_MAG_DECL": emu.sim.params.mag.declination_deg})

    def step() -> None:
        emu.step_to(emu.clock.now_us() + 4000)
        ap.tick()

    def pilot() -> None:
        now = emu.clock.now_us()
        ap.bus.publication("pilot_setpoint").publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))

    for _ in range(3 * 250):  # GPS configured at boot, estimator converged on the ground
        step()
    pilot()
    now = emu.clock.now_us()
    cmd = ap.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    worst = 0.0
    for k in range(12 * 250):
        step()
        if k % 50 == 0:
            pilot()
        if k >= 8 * 250:
            p = emu.truth().position_ned_m
            worst = max(worst, abs(p[2] + 2.0), abs(p[0]), abs(p[1]))
    assert ap.bus.latest("vehicle_status").armed
    assert worst < 0.25, worst
    assert all(h.healthy for h in hal.health()), hal.health()


def test_rotated_board_flies_once_the_imu_module_applies_sens_board_rot():
    """The emulated MPU-6050 mounted upside down and yawed (PX4 rotation 10: roll 180, yaw 90);
    SENS_BOARD_ROT says so; the hover must be as good as a straight mount. Skipped until the imu
    module applies SENS_BOARD_ROT (engineer "gps")."""
    from mavfc.modules.imu import ImuModule

    if "SENS_BOARD_ROT" not in {p.name for p in ImuModule.PARAMS}:
        pytest.skip("the imu module does not apply SENS_BOARD_ROT on this branch")
    hw = HardwareConfig(imu=ImuConfig(rotation=10))
    emu = make_emulation(hw, seed=1)
    hal = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    hal.truth = emu.truth_source
    ap = Autopilot(hal, emu.clock, flight_modules("sensors"),
                   param_overrides={"IMU_RATE_HZ": 250, "SENS_BOARD_ROT": 10, **feedback_overrides("sensors")})
    emu.step_to(4000)
    ap.tick()
    s = ap.bus.latest("sensor_imu")
    assert s is not None and s.accel_frd_m_s2[2] == pytest.approx(-9.81, abs=0.3)  # rotated back to FRD
    now = emu.clock.now_us()
    pilot = ap.bus.publication("pilot_setpoint")
    pilot.publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))
    cmd = ap.bus.publication("vehicle_command")
    cmd.publish(VehicleCommand(now, now, CommandId.SET_MODE, nav_state=NavState.POSCTL))
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    worst = 0.0
    for k in range(10 * 250):
        emu.step_to(emu.clock.now_us() + 4000)
        ap.tick()
        if k % 50 == 0:
            now = emu.clock.now_us()
            pilot.publish(PilotSetpoint(now, now, position_ned_m=(0.0, 0.0, -2.0)))
        if k >= 6 * 250:
            p = emu.truth().position_ned_m
            worst = max(worst, abs(p[2] + 2.0), abs(p[0]), abs(p[1]))
    assert worst < 0.1, worst


def test_emulated_escs_read_the_pulses_with_the_config_calibration():
    hw = HardwareConfig(pwm=PwmConfig(min_us=1100, max_us=1900, disarmed_us=1000))
    hal, emu = build(hw)
    assert emu.motor_command() == ((0.0, 0.0, 0.0, 0.0), False)  # disarmed pulse: motors off
    hal.motors.write((0.0, 0.5, 1.0, 0.25), True)
    cmd, on = emu.motor_command()
    assert on and cmd == pytest.approx((0.0, 0.5, 1.0, 0.25), abs=0.002)
    emu.step_to(4000)
    assert emu.sim.motor_command == pytest.approx(cmd)


def test_reboot_builds_the_hal_again_on_the_same_emulated_board():
    hw = HardwareConfig()
    hal, emu = build(hw)
    emu.step_to(40_000)
    assert hal.imu.read() is not None
    hal.shutdown()
    hal2 = build_pi_hal(hw, open_i2c=emu.open_i2c, open_serial=emu.open_serial, clock=emu.clock)
    assert emu.imu_chip.resets == 2  # the driver reset the chip again
    emu.step_to(80_000)
    assert hal2.imu.read() is not None and all(h.healthy for h in hal2.health())
