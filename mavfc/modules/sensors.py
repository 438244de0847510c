"""Slow sensors: magnetometer, barometer, GPS, rangefinder and battery, polled from the HAL at ``SENS_RATE_HZ``;
and the GPS's corrections (``gps_inject_data``, RTCM from GPS_RTCM_DATA) written to it, since this
module owns the receiver.

Kept apart from the IMU module so the gyro-rate path does not pay for devices that update at
5-100 Hz.

The magnetometer arrives in its chip frame and leaves in the body frame, corrected as PX4 does
(:mod:`mavfc.lib.calibration`): hard iron ``CAL_MAG0_XOFF..``, soft iron ``CAL_MAG0_XSCALE..``
(chip frame), then the mounting. ``CAL_MAG0_ROT`` = -1 (PX4's "internal") means the mag sits on the
board and follows ``SENS_BOARD_ROT`` and the level trim; 0..40 is an external mag's own rotation.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from mavfc.lib.board_rotation import rotation_matrix
from mavfc.lib.calibration import Correction, board_matrix
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.imu import BOARD_ROT, LEVEL_PARAMS, Affine, affine, apply_affine, param_vec
from mavfc.msgs import BatteryStatus, DistanceSensor, SensorBaro, SensorGps, SensorMag
from mavfc.params import Param

MAG_ROT = Param("CAL_MAG0_ROT", -1, -1, 40, type="int",
                description="external magnetometer rotation (PX4 enum); -1 = on the board (SENS_BOARD_ROT)")
MAG_CAL_PARAMS = tuple(Param(f"CAL_MAG0_{a}OFF", 0.0, -5.0, 5.0, unit="gauss",
                             description=f"magnetometer {a} hard-iron offset, chip frame, from calibration")
                       for a in "XYZ") + \
    tuple(Param(f"CAL_MAG0_{a}SCALE", 1.0, 0.2, 5.0, description=f"magnetometer {a} soft-iron scale, chip frame")
          for a in "XYZ")


def mag_correction(get: Callable[[str], float]) -> Correction:
    """The magnetometer correction from the parameters (``get`` is ``Module.p``)."""
    rot = int(get("CAL_MAG0_ROT"))
    m = board_matrix(int(get("SENS_BOARD_ROT")), param_vec(get, "SENS_BOARD_{}_OFF")) if rot < 0 \
        else rotation_matrix(rot)
    return Correction(m, param_vec(get, "CAL_MAG0_{}OFF"), param_vec(get, "CAL_MAG0_{}SCALE"))


_P0 = 101325.0


def pressure_altitude_m(pressure_pa: float) -> float:
    """ISA altitude from static pressure (troposphere formula); NaN for a pressure that cannot be
    (zero, negative or not finite: a corrupted reading), where the power would be complex."""
    if not pressure_pa > 0.0 or pressure_pa == math.inf:
        return math.nan
    return 44330.77 * (1.0 - (pressure_pa / _P0) ** 0.190263)


class SensorsModule(Module):
    NAME = "sensors"
    TRIGGER = None
    RATE_PARAM = "SENS_RATE_HZ"
    SUBSCRIBES = ("gps_inject_data",)
    PUBLISHES = ("sensor_mag", "sensor_baro", "sensor_gps", "distance_sensor", "battery_status")
    PARAMS = (
        Param("SENS_RATE_HZ", 100, 10, 500, "int", "Hz", "Polling rate of magnetometer, barometer, GPS, battery"),
        Param("BAT1_CAPACITY", 5000, 100, 100000, "int", "mAh", "Battery capacity (remaining from discharged mAh)"),
        Param("BAT1_N_CELLS", 4, 1, 14, "int", "", "Number of cells in series"),
        Param("BAT1_V_EMPTY", 3.5, 2.5, 4.0, unit="V", description="Cell voltage at empty"),
        Param("BAT1_V_CHARGED", 4.05, 3.5, 4.4, unit="V", description="Cell voltage when full"),
        BOARD_ROT, *LEVEL_PARAMS, MAG_ROT, *MAG_CAL_PARAMS,
    )

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._mag_pub = self.pub("sensor_mag")
        self._baro_pub = self.pub("sensor_baro")
        self._gps_pub = self.pub("sensor_gps")
        self._rng_pub = self.pub("distance_sensor")
        self._bat_pub = self.pub("battery_status")
        self._inject_sub = self.sub("gps_inject_data")
        self.injected_bytes = 0  # RTCM corrections written to the GPS since boot
        self.mag_correction = Correction()
        self._mag: Affine | None = None  # None: identity

    def on_params(self) -> None:
        self.mag_correction = mag_correction(self.p)
        self._mag = None if self.mag_correction.identity else affine(self.mag_correction)
        p = self.p  # the battery's, copied here and not read from the registry at every sample
        self._bat = (p("BAT1_CAPACITY"), int(p("BAT1_N_CELLS")), p("BAT1_V_EMPTY"), p("BAT1_V_CHARGED"))

    def run(self) -> None:
        now = self.clock.now_us()
        hal = self.hal
        if hal.mag is not None and (m := hal.mag.read()) is not None:
            field = m.field_frd_gauss if self._mag is None else apply_affine(self._mag, m.field_frd_gauss)
            self._mag_pub.publish(SensorMag(now, m.timestamp_sample_us, field))
        if hal.baro is not None and (b := hal.baro.read()) is not None:
            self._baro_pub.publish(SensorBaro(now, b.timestamp_sample_us, b.pressure_pa, b.temperature_c,
                                              pressure_altitude_m(b.pressure_pa)))
        for rec in self._inject_sub.drain():  # corrections to the receiver, in order (none taken: dropped)
            if hal.gps_inject is not None:
                self.injected_bytes += hal.gps_inject(rec.data)
        if hal.gps is not None and (g := hal.gps.read()) is not None:
            self._gps_pub.publish(SensorGps(now, g.timestamp_sample_us, g.lat_deg, g.lon_deg, g.alt_amsl_m,
                                            g.vel_ned_m_s, g.fix_type, g.satellites, g.eph_m, g.epv_m,
                                            g.alt_ellipsoid_m, g.speed_acc_m_s, g.heading_acc_rad, g.hdop, g.vdop))
        if hal.rangefinder is not None and (r := hal.rangefinder.read()) is not None:
            self._rng_pub.publish(DistanceSensor(now, r.timestamp_sample_us, r.distance_m, r.min_distance_m,
                                                 r.max_distance_m, r.variance_m2, r.signal_quality))
        if hal.battery is not None and (s := hal.battery.read()) is not None:
            cap, cells, v_empty, v_full = self._bat
            by_charge = 1.0 - s.discharged_mah / cap
            by_voltage = (s.voltage_v / cells - v_empty) / (v_full - v_empty)
            remaining = max(0.0, min(1.0, min(by_charge, by_voltage + 0.15)))
            self._bat_pub.publish(BatteryStatus(now, s.timestamp_sample_us, s.voltage_v, s.current_a, remaining,
                                                s.discharged_mah, cells))
