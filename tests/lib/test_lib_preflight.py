"""PX4's preflight wording for device health."""

from mavfc.lib.preflight import device_failure, preflight_failure, split_name
from mavfc.msgs import DeviceHealth


def test_px4_wording_names_the_sensor_and_its_instance():
    assert split_name("imu1") == ("imu", 1) and split_name("baro") == ("baro", 0)
    assert device_failure(DeviceHealth("imu", "mpu6050", False, True, False)) == \
        "Preflight Fail: Accel Sensor 0 missing"
    assert device_failure(DeviceHealth("baro1", "bmp280", True, True, False)) == \
        "Preflight Fail: no valid data from Baro 1"
    assert device_failure(DeviceHealth("mag", "qmc5883l", True, True, False, 3, "I2C NACK")) == \
        "Preflight Fail: Compass #0 fault (I2C NACK)"
    assert device_failure(DeviceHealth("gps", "ublox", False, True, False)) == "Preflight Fail: GPS Sensor 0 missing"


def test_disabled_devices_are_not_required_and_the_first_failure_is_reported():
    assert device_failure(DeviceHealth("mag", "hmc5883l", False, False, False)) == ""
    devices = (DeviceHealth("imu", "sim", True, True, True), DeviceHealth("baro", "sim", True, True, False),
               DeviceHealth("gps", "sim", False, True, False))
    assert preflight_failure(devices) == "Preflight Fail: no valid data from Baro 0"
    assert preflight_failure(devices[:1]) == ""
