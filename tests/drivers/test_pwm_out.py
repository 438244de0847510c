"""pwm_out on a bare bus, driving a real PCA9685 driver on the emulated chip: the PWM_MAIN_*
parameters, the output of actuator_motors, and the motor test acting only on accepted commands."""

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.drivers.pca9685 import Pca9685
from mavfc.hal.base import Hal
from mavfc.hal.config import PwmConfig
from mavfc.loop import Autopilot
from mavfc.modules.pwm_out import PwmOutModule, pwm_param_overrides
from mavfc.msgs import ActuatorMotors, CommandId, NavState, VehicleCommandAccepted, VehicleStatus
from sim.chips.i2c import EmulatedI2CBus
from sim.chips.pca9685 import Pca9685Chip

RES = 0.7


def make(overrides=None):  # type: ignore[no-untyped-def]
    clock = LockstepClock()
    bus = EmulatedI2CBus(1)
    chip = Pca9685Chip()
    bus.attach(0x40, chip)
    pwm = Pca9685(bus, clock=clock, sleep=lambda s: None)
    ap = Autopilot(Hal(motors=pwm), clock, [PwmOutModule], param_overrides={"IMU_RATE_HZ": 250, **(overrides or {})})
    ap.tick()
    return ap, chip, clock


def pulses(chip):  # type: ignore[no-untyped-def]
    return [chip.pulse_us(c) for c in range(4)]


def tick(ap, clock, seconds=0.004):  # type: ignore[no-untyped-def]
    for _ in range(int(round(seconds / 0.004))):
        clock.advance_us(4000)
        ap.tick()


def status(ap, armed):  # type: ignore[no-untyped-def]
    now = ap.clock.now_us()
    ap.bus.publication("vehicle_status").publish(VehicleStatus(now, now, armed, NavState.POSCTL))


def accept(ap, cmd, *params):  # type: ignore[no-untyped-def]
    now = ap.clock.now_us()
    ap.bus.publication("vehicle_command_accepted").publish(VehicleCommandAccepted(now, now, cmd, *params))


def test_outputs_actuator_motors_with_per_channel_limits():
    ap, chip, clock = make({"PWM_MAIN_MIN2": 1100, "PWM_MAIN_MAX2": 1900, "PWM_MAIN_DIS3": 0})
    assert pulses(chip) == pytest.approx([900, 900, 0, 900], abs=RES)  # disarmed until told otherwise
    ap.bus.publication("actuator_motors").publish(ActuatorMotors(0, 0, (0.5, 0.5, 0.5, 0.5), True))
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([1500, 1500, 1500, 1500], abs=RES)
    ap.bus.publication("actuator_motors").publish(ActuatorMotors(0, 0, (0.0, 0.0, 1.0, 1.0), True))
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([1000, 1100, 2000, 2000], abs=RES)
    ap.params.set("PWM_MAIN_MAX1", 1800)  # applied on change, no polling
    tick(ap, clock)
    ap.bus.publication("actuator_motors").publish(ActuatorMotors(0, 0, (1.0, 0.0, 1.0, 1.0), True))
    tick(ap, clock)
    assert chip.pulse_us(0) == pytest.approx(1800, abs=RES)
    ap.bus.publication("actuator_motors").publish(ActuatorMotors(0, 0, (0.0, 0.0, 0.0, 0.0), False))
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([900, 900, 0, 900], abs=RES)


def test_param_defaults_from_the_hardware_config():
    o = pwm_param_overrides(PwmConfig(min_us=1050, max_us=1950, disarmed_us=950))
    ap, chip, clock = make(o)
    assert pulses(chip) == pytest.approx([950] * 4, abs=RES)


def test_motor_test_percent_runs_for_its_timeout_then_stops():
    ap, chip, clock = make()
    status(ap, False)
    texts = ap.bus.subscription("statustext")
    accept(ap, CommandId.MOTOR_TEST, 2.0, 0.0, 30.0, 1.0)  # motor 2, 30 %, 1 s
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([900, 1300, 900, 900], abs=RES)
    tick(ap, clock, 0.9)
    assert chip.pulse_us(1) == pytest.approx(1300, abs=RES)
    tick(ap, clock, 0.12)
    assert pulses(chip) == pytest.approx([900] * 4, abs=RES)
    assert any("motor 2 done" in t.text for t in texts.drain())


def test_motor_test_pwm_type_and_timeout_capped_at_3_s():
    ap, chip, clock = make()
    accept(ap, CommandId.MOTOR_TEST, 4.0, 1.0, 1200.0, 60.0)  # motor 4 at 1200 us, asks 60 s
    tick(ap, clock)
    assert chip.pulse_us(3) == pytest.approx(1200, abs=RES)
    tick(ap, clock, 3.0)
    assert chip.pulse_us(3) == pytest.approx(900, abs=RES)


def test_actuator_test_and_nan_stops():
    ap, chip, clock = make()
    accept(ap, CommandId.ACTUATOR_TEST, 0.5, 2.0, math.nan, math.nan, 101.0)  # motor 1 at 50 %
    tick(ap, clock)
    assert chip.pulse_us(0) == pytest.approx(1500, abs=RES)
    accept(ap, CommandId.ACTUATOR_TEST, math.nan, 2.0, math.nan, math.nan, 101.0)  # NaN = stop
    tick(ap, clock)
    assert chip.pulse_us(0) == pytest.approx(900, abs=RES)
    accept(ap, CommandId.ACTUATOR_TEST, 0.5, 2.0, math.nan, math.nan, 201.0)  # a servo function: not ours
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([900] * 4, abs=RES)


def test_motor_test_never_while_armed_and_stops_at_once_on_arm():
    ap, chip, clock = make()
    status(ap, True)
    accept(ap, CommandId.MOTOR_TEST, 1.0, 0.0, 50.0, 2.0)
    tick(ap, clock)
    assert chip.pulse_us(0) == pytest.approx(900, abs=RES)  # armed: refused (mixer says disarmed, still none)
    status(ap, False)
    accept(ap, CommandId.MOTOR_TEST, 1.0, 0.0, 50.0, 2.0)
    tick(ap, clock)
    assert chip.pulse_us(0) == pytest.approx(1500, abs=RES)
    status(ap, True)
    tick(ap, clock)
    assert not ap.module("pwm_out").testing
    assert chip.pulse_us(0) == pytest.approx(900, abs=RES)


def test_only_accepted_commands_count():
    # a raw vehicle_command is the commander's business: pwm_out never reads it
    from mavfc.msgs import VehicleCommand

    ap, chip, clock = make()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(0, 0, CommandId.MOTOR_TEST, 1.0, 0.0, 50.0, 2.0))
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([900] * 4, abs=RES)
    accept(ap, CommandId.MOTOR_TEST, 9.0, 0.0, 50.0, 2.0)  # no motor 9
    accept(ap, CommandId.MOTOR_TEST, 1.0, 0.0, math.nan, 2.0)  # NaN throttle
    tick(ap, clock)
    assert pulses(chip) == pytest.approx([900] * 4, abs=RES)


def test_stale_motor_commands_while_armed_are_reported_once():
    ap, chip, clock = make()
    texts = ap.bus.subscription("statustext")
    ap.bus.publication("actuator_motors").publish(ActuatorMotors(clock.now_us(), 0, (0.5,) * 4, True))
    tick(ap, clock, 0.1)
    assert not [t for t in texts.drain() if "no motor commands" in t.text]
    tick(ap, clock, 0.5)
    stale = [t for t in texts.drain() if "no motor commands" in t.text]
    assert len(stale) == 1 and stale[0].severity == 2
    assert chip.pulse_us(0) == pytest.approx(1500, abs=RES)  # held, not cut
