"""Arming consumes the HAL's sensor_health: refused with the failing sensor named (PX4 wording,
critical severity so QGroundControl pops it up); no report ever = simulated sensors, healthy; a
report that stopped coming refuses arming."""

from __future__ import annotations

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.commander import CommanderModule
from mavfc.msgs import (
    CommandId,
    CommandResult,
    DeviceHealth,
    SensorHealth,
    VehicleAttitude,
    VehicleCommand,
    VehicleLocalPosition,
)

OK = (DeviceHealth("imu", "mpu6050", True, True, True), DeviceHealth("baro", "bmp280", True, True, True))


def _ap():  # type: ignore[no-untyped-def]
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    ap.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(0, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    return ap, ap.bus.subscription("vehicle_command_ack"), ap.bus.subscription("statustext")


def _arm(ap, devices=None, age_us: int = 0):  # type: ignore[no-untyped-def]
    now = ap.clock.now_us()
    if devices is not None:
        ap.bus.publication("sensor_health").publish(SensorHealth(now - age_us, now - age_us, devices))
    ap.bus.publication("vehicle_command").publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    ap.clock.advance_us(20_000)
    ap.tick()


def test_no_sensor_health_ever_arms_as_in_sil():
    ap, acks, _ = _ap()
    _arm(ap)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED and ap.bus.latest("vehicle_status").armed


def test_a_missing_accel_refuses_arming_with_px4s_text():
    ap, acks, texts = _ap()
    _arm(ap, (DeviceHealth("imu", "mpu6050", False, True, False), *OK[1:]))
    ack = acks.drain()[-1]
    assert ack.result == CommandResult.DENIED and ack.reason == "Preflight Fail: Accel Sensor 0 missing"
    said = [t for t in texts.drain() if t.text.startswith("Preflight Fail")]
    assert said and said[-1].severity == 2
    assert not ap.bus.latest("vehicle_status").armed and not ap.bus.latest("vehicle_status").prearm_ok


def test_unhealthy_baro_then_healthy_again():
    ap, acks, _ = _ap()
    _arm(ap, (OK[0], DeviceHealth("baro", "bmp280", True, True, False, 4, "no data for 0.5 s")))
    assert acks.drain()[-1].reason == "Preflight Fail: no valid data from Baro 0 (no data for 0.5 s)"
    _arm(ap, OK)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED


def test_disabled_device_is_not_required_and_stale_report_refuses():
    ap, acks, _ = _ap()
    _arm(ap, (*OK, DeviceHealth("mag", "hmc5883l", False, False, False)))
    assert acks.drain()[-1].result == CommandResult.ACCEPTED
    ap2, acks2, _ = _ap()
    ap2.clock.advance_us(5_000_000)
    _arm(ap2, OK, age_us=3_000_000)
    assert acks2.drain()[-1].reason == "Preflight Fail: sensor health not reported"


def test_the_verdict_follows_every_change_of_the_devices_and_equal_reports_keep_it():
    """The commander works the device verdict out again only when the report differs from the last
    one: an equal report republished (new tuple, new records) keeps it, and any change shows at once
    (here only the reason differs, then only one flag)."""
    ap, acks, _ = _ap()
    bad = (OK[0], DeviceHealth("baro", "bmp280", True, True, False, 4, "no data for 0.5 s"))
    _arm(ap, bad)
    assert acks.drain()[-1].reason == "Preflight Fail: no valid data from Baro 0 (no data for 0.5 s)"
    _arm(ap, tuple(DeviceHealth(*d) for d in bad))  # equal, not the same objects
    assert acks.drain()[-1].reason == "Preflight Fail: no valid data from Baro 0 (no data for 0.5 s)"
    _arm(ap, (OK[0], bad[1]._replace(reason="stuck")))
    assert acks.drain()[-1].reason == "Preflight Fail: no valid data from Baro 0 (stuck)"
    _arm(ap, (OK[0], bad[1]._replace(present=False)))
    assert acks.drain()[-1].reason == "Preflight Fail: Baro Sensor 0 missing"
    assert not ap.bus.latest("vehicle_status").prearm_ok
    _arm(ap, OK)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED
