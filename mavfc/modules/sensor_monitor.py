"""Sensor monitor: declares a gyro, accelerometer, magnetometer or barometer failed from its data.

TRIGGER: none (50 Hz). SUBSCRIBES: sensor_imu, sensor_mag, sensor_baro. PUBLISHES: sensors_status,
statustext. PARAMS: EKF2_MAG_CHECK, EKF2_MAG_CHK_STR (PX4's names and meanings).

The one owner of the verdict (:mod:`mavfc.lib.sensor_checks` holds the logic): the estimator stops
fusing a failed baro or magnetometer, SYS_STATUS clears the sensor's health bit, the commander
refuses to arm and acts in flight (:mod:`mavfc.modules.commander_sensor_failsafes`). Each failure
is said once (PX4's voter text, "Gyro #0 fail: TIMEOUT!", severity emergency) and so is the
recovery.

Why a scheduled 50 Hz module and not one on ``sensor_imu``: the inner loop pays nothing, and every
check here (a 0.2 s IMU timeout, 10 identical samples, 5 implausible ones) needs no more than the
latest sample 50 times a second. The HAL's own device health (``sensor_health``: a chip missing or
failing on its bus) stays the health module's; this one judges what the data says.
"""

from __future__ import annotations

from mavfc.lib.sensor_checks import (
    ACCEL,
    BARO,
    GYRO,
    INCONSISTENT,
    LABELS,
    MAG,
    MagStrengthCheck,
    SensorCheck,
    fail_text,
)
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import SensorsStatus
from mavfc.params import Param

NAMES = ("gyro", "accel", "mag", "baro")


class SensorMonitorModule(Module):
    NAME = "sensor_monitor"
    TRIGGER = None
    RATE_HZ = 50.0
    SUBSCRIBES = ("sensor_imu", "sensor_mag", "sensor_baro")
    PUBLISHES = ("sensors_status", "statustext")
    PARAMS = (
        Param("EKF2_MAG_CHECK", 1, 0, 1, "int", "", "Magnetometer field-strength check (bit 0): the field "
              "away from the one at boot by more than EKF2_MAG_CHK_STR declares the compass inconsistent"),
        Param("EKF2_MAG_CHK_STR", 0.2, 0.0, 1.0, unit="gauss", description="Magnetometer field-strength "
              "check tolerance"),
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._imu_sub = self.sub("sensor_imu")
        self._mag_sub = self.sub("sensor_mag")
        self._baro_sub = self.sub("sensor_baro")
        self._pub = self.pub("sensors_status")
        self.checks = {"gyro": SensorCheck(GYRO), "accel": SensorCheck(ACCEL), "mag": SensorCheck(MAG),
                       "baro": SensorCheck(BARO)}
        self._strength: MagStrengthCheck | None = None

    def on_params(self) -> None:
        tol = self.p("EKF2_MAG_CHK_STR")
        if not int(self.p("EKF2_MAG_CHECK")) & 1:
            self._strength = None
        elif self._strength is None:
            self._strength = MagStrengthCheck(tol)
        else:
            self._strength.tolerance = tol  # keep the reference learned at boot

    def run(self) -> None:
        c = self.checks
        gyro, accel, magc, baroc = c["gyro"], c["accel"], c["mag"], c["baro"]
        imu = self._imu_sub.latest()
        if imu is not None:
            gyro.sample(imu.timestamp_sample_us, imu.gyro_frd_rad_s)
            accel.sample(imu.timestamp_sample_us, imu.accel_frd_m_s2)
        mag = self._mag_sub.latest()
        if mag is not None and mag.timestamp_sample_us != magc.last_sample_us:
            magc.sample(mag.timestamp_sample_us, mag.field_frd_gauss)
            if self._strength is not None:
                why = self._strength.check(mag.field_frd_gauss)
                magc.set_raw(INCONSISTENT if why else "", why)
        baro = self._baro_sub.latest()
        if baro is not None:
            baroc.sample(baro.timestamp_sample_us, (baro.altitude_amsl_m,))
        now = self.clock.now_us()
        # evaluate() is True only on a change of verdict, which is said once (in NAMES order)
        changed = (gyro.evaluate(now), accel.evaluate(now), magc.evaluate(now), baroc.evaluate(now))
        if True in changed:
            for name, chk, said in zip(NAMES, (gyro, accel, magc, baroc), changed):
                if said:
                    if chk.fault:
                        self.say(0, fail_text(name, chk.fault) + (f" ({chk.detail})" if chk.detail else ""))
                    else:
                        self.say(6, f"{LABELS[name]} #0 recovered")
        # SensorCheck.healthy spelt out (present and no fault), twelve fields without a generator
        self._pub.publish(SensorsStatus(
            now, now, gyro.present, gyro.present and not gyro.fault, gyro.fault,
            accel.present, accel.present and not accel.fault, accel.fault,
            magc.present, magc.present and not magc.fault, magc.fault,
            baroc.present, baroc.present and not baroc.fault, baroc.fault))
