"""The health monitor publishes the HAL's device health as ``sensor_health``."""

from __future__ import annotations

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.health import HealthModule
from mavfc.msgs import DeviceHealth
from sim.sil import Sil, SilConfig


def test_publishes_what_the_hal_reports_at_10_hz() -> None:
    report = [(DeviceHealth("imu", "mpu6050", True, True, True),
               DeviceHealth("baro", "bmp280", False, True, False, 3, "no answer at 0x76"))]
    clock = LockstepClock()
    ap = Autopilot(Hal(health=lambda: report[0]), clock, [HealthModule])
    sub = ap.bus.subscription("sensor_health")
    seen = 0
    for k in range(100):  # 1 s at 100 Hz ticks
        clock.set_us(k * 10_000)
        ap.tick()
        if (msg := sub.update()) is not None:
            seen += 1
            assert msg.devices == report[0] and msg.timestamp_us == clock.now_us()
    assert seen == 10
    report[0] = (DeviceHealth("imu", "mpu6050", True, True, False, 12, "stuck"),)
    clock.set_us(1_000_000)
    ap.tick()
    assert ap.bus.latest("sensor_health").devices[0].reason == "stuck"


def test_no_health_callable_publishes_nothing() -> None:
    clock = LockstepClock()
    ap = Autopilot(Hal(), clock, [HealthModule])
    for k in range(20):
        clock.set_us(k * 100_000)
        ap.tick()
    assert ap.bus.generation("sensor_health") == 0


def test_simulated_devices_present_and_healthy() -> None:
    sil = Sil(SilConfig(feedback="estimator"))
    sil.run_for(0.2)
    h = sil.bus.latest("sensor_health")
    assert h is not None
    assert {d.name for d in h.devices} == {"imu", "mag", "baro", "gps", "motors"}
    assert all(d.present and d.enabled and d.healthy and d.chip == "sim" for d in h.devices)
