"""SYS_STATUS tells the truth: device bits from the HAL's sensor_health when published, the
geofence bit never reads as a breach on a vehicle that has none (MAVProxy's fence module)."""

from __future__ import annotations

from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import DeviceHealth, NavState, SensorBaro, SensorHealth, SensorImu

GYRO_ACCEL = M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
BARO, MAG, GPS = M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE, M.MAV_SYS_STATUS_SENSOR_3D_MAG, M.MAV_SYS_STATUS_SENSOR_GPS
FENCE = M.MAV_SYS_STATUS_GEOFENCE


class MavproxyFence:
    """MAVProxy's fence module (mavproxy_fence.py): it starts healthy and says "fence breach" the
    first time SYS_STATUS's geofence health bit reads 0."""

    def __init__(self) -> None:
        self.healthy = True
        self.said: list[str] = []

    def feed(self, m: object) -> None:
        healthy = (m.onboard_control_sensors_health & FENCE) == FENCE  # type: ignore[attr-defined]
        if self.healthy and not healthy:
            self.said.append("fence breach")
        self.healthy = healthy


def _sys_status(v: Vehicle, g: Gcs, steps: int = 110) -> object:
    got = of_type(g.collect(v, steps), "SYS_STATUS")
    assert got
    return got[-1]


def test_fresh_vehicle_is_no_fence_breach_for_mavproxy(vehicle: Vehicle, gcs: Gcs) -> None:
    fence = MavproxyFence()
    vehicle.status(False, NavState.POSCTL)
    for m in of_type(gcs.collect(vehicle, 300), "SYS_STATUS"):
        fence.feed(m)
    assert fence.said == []
    st = _sys_status(vehicle, gcs)
    assert not st.onboard_control_sensors_present & FENCE  # no fence stored: not present
    assert not st.onboard_control_sensors_enabled & FENCE


def test_a_stored_fence_is_present_and_healthy(vehicle: Vehicle, gcs: Gcs) -> None:
    store = vehicle.mod.mission
    from mavfc.lib import mission_items as mi

    store._commit(mi.FENCE, (mi.RawItem(5, 5003, 50.0, 0.0, 0.0, 0.0, 47.3977, 8.5456, 0.0),), save=False)
    st = _sys_status(vehicle, gcs)
    assert st.onboard_control_sensors_present & FENCE and st.onboard_control_sensors_health & FENCE


def test_device_bits_follow_sensor_health(vehicle: Vehicle, gcs: Gcs) -> None:
    def feed() -> None:
        t = vehicle.now()
        vehicle.publish("sensor_imu", SensorImu(t, t, (0.0, 0.0, 0.0), (0.0, 0.0, -9.8)))
        vehicle.publish("sensor_baro", SensorBaro(t, t, 95000.0, 20.0, 488.0))

    vehicle.status(False, NavState.POSCTL)
    t = vehicle.now()
    vehicle.publish("sensor_health", SensorHealth(t, t, (
        DeviceHealth("imu", "mpu6050", True, True, True),
        DeviceHealth("baro", "bmp280", True, True, False, 12, "no data for 0.5 s"),
        DeviceHealth("mag", "qmc5883l", True, False, True),  # disabled by configuration
        DeviceHealth("gps", "ublox", False, True, False),  # configured, not found
        DeviceHealth("imu1", "mpu6050", True, True, True),
    )))
    got = []
    for _ in range(22):
        feed()
        got += of_type(gcs.collect(vehicle, 10), "SYS_STATUS")
    st = got[-1]
    p, e, h = st.onboard_control_sensors_present, st.onboard_control_sensors_enabled, st.onboard_control_sensors_health
    assert p & GYRO_ACCEL == GYRO_ACCEL and e & GYRO_ACCEL == GYRO_ACCEL and h & GYRO_ACCEL == GYRO_ACCEL
    assert p & BARO and e & BARO and not h & BARO  # present, enabled, unhealthy: the driver says so
    assert p & MAG and not e & MAG  # disabled
    assert not p & GPS and e & GPS and not h & GPS  # missing
    two = M.MAV_SYS_STATUS_SENSOR_3D_GYRO2 | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL2
    assert p & two == two and h & two == two
    # a healthy driver whose data stopped is not healthy on the wire
    st = _sys_status(vehicle, gcs, 110)
    assert not st.onboard_control_sensors_health & GYRO_ACCEL
