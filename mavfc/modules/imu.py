"""IMU driver shell: polls the HAL IMU source at ``IMU_RATE_HZ`` and publishes ``sensor_imu``.

The source is the MPU-6050 driver on the Pi or the simulator's IMU model in SIL; both return SI
units in the FRD body frame, so nothing downstream knows which one it is flying.
"""

from __future__ import annotations

from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import SensorImu
from mavfc.params import Param

IMU_RATE = Param("IMU_RATE_HZ", 250, 50, 1000, "int", "Hz",
                 "Rate of the inner loop: IMU sampling, AHRS, attitude and rate control, mixer. "
                 "100 reproduces the paper; 250 is the default; up to 1000.")


class ImuModule(Module):
    NAME = "imu"
    TRIGGER = None
    RATE_PARAM = "IMU_RATE_HZ"
    PUBLISHES = ("sensor_imu",)
    PARAMS = (IMU_RATE,)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._imu_pub = self.pub("sensor_imu")
        self._source = self.hal.imu

    def run(self) -> None:
        if self._source is None:
            return
        s = self._source.read()
        if s is None:
            return
        self._imu_pub.publish(SensorImu(self.clock.now_us(), s.timestamp_sample_us, s.gyro_frd_rad_s,
                                        s.accel_frd_m_s2, s.temperature_c))
