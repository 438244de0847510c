"""The position estimator module alone on a bare bus: publish IMU, attitude, baro and GPS by hand,
check what it publishes on ``vehicle_local_position``."""

from __future__ import annotations

import math

from mavfc.clock import LockstepClock
from mavfc.frames import EARTH_RADIUS_M, GRAVITY_M_S2, q_from_euler
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.position_estimator import EST_POS_RATE, PositionEstimatorModule
from mavfc.modules.truth_estimator import TruthEstimatorModule
from mavfc.msgs import SensorBaro, SensorGps, SensorImu, VehicleAttitude
from mavfc.params import ParamRegistry

LAT, LON, ALT = 47.397742, 8.545594, 488.0
LEVEL = (1.0, 0.0, 0.0, 0.0)
REST = (0.0, 0.0, -GRAVITY_M_S2)  # specific force of a level vehicle at rest


class Bench:
    """One module on a bus, fed sample by sample at 250 Hz (baro 50 Hz, GPS 10 Hz when enabled)."""

    def __init__(self, params: dict[str, float] | None = None) -> None:
        self.ap = Autopilot(Hal(), LockstepClock(), [PositionEstimatorModule], param_overrides=params or {})
        self.bus = self.ap.bus
        self.mod = self.ap.module("position_estimator")
        self.out = self.bus.subscription("vehicle_local_position")
        self._imu = self.bus.publication("sensor_imu")
        self._att = self.bus.publication("vehicle_attitude")
        self._baro = self.bus.publication("sensor_baro")
        self._gps = self.bus.publication("sensor_gps")
        self.t = 0
        self.msgs: list = []

    def att(self, q: tuple[float, float, float, float]) -> None:
        self._att.publish(VehicleAttitude(self.t, self.t, q))

    def baro(self, alt: float = ALT) -> None:
        self._baro.publish(SensorBaro(self.t, self.t, 101325.0, 15.0, alt))

    def gps(self, north_m: float = 0.0, east_m: float = 0.0, alt: float = ALT, vel=(0.0, 0.0, 0.0),
            fix: int = 3, sats: int = 12, eph: float = 1.0) -> None:
        lat = LAT + math.degrees(north_m / EARTH_RADIUS_M)
        lon = LON + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(LAT))))
        self._gps.publish(SensorGps(self.t, self.t, lat, lon, alt, vel, fix, sats, eph, 1.0))

    def imu(self, accel=REST) -> None:
        self.t += 4000
        self.ap.clock.set_us(self.t)
        self._imu.publish(SensorImu(self.t, self.t, (0.0, 0.0, 0.0), accel))
        m = self.out.update()
        if m is not None:
            self.msgs.append(m)

    def fly(self, seconds: float, *, baro: bool = True, gps: bool = True, accel=REST, **fix) -> None:
        for _ in range(int(round(seconds * 250))):
            k = self.t // 4000 + 1
            if baro and k % 5 == 0:
                self.baro()
            if gps and k % 25 == 0:
                self.gps(**fix)
            self.imu(accel)


def _finite(m) -> bool:  # type: ignore[no-untyped-def]
    return all(math.isfinite(v) for v in (*m.position_ned_m, *m.velocity_ned_m_s, *m.acceleration_ned_m_s2,
                                           m.heading_rad))


def test_declarations_and_the_shared_rate_parameter():
    assert PositionEstimatorModule.TRIGGER == "sensor_imu"
    assert set(PositionEstimatorModule.SUBSCRIBES) == {"sensor_gps", "sensor_baro", "vehicle_attitude",
                                                       "vehicle_command_accepted"}  # SET_GPS_GLOBAL_ORIGIN
    assert PositionEstimatorModule.PUBLISHES == ("vehicle_local_position",)
    names = [p.name for p in PositionEstimatorModule.PARAMS]
    assert all(len(n) <= 16 and (n.startswith("EKF_") or n == "EST_POS_RATE_HZ") for n in names)
    assert EST_POS_RATE in TruthEstimatorModule.PARAMS  # the very same declaration
    reg = ParamRegistry()
    reg.declare(TruthEstimatorModule.PARAMS)
    reg.declare(PositionEstimatorModule.PARAMS)  # no conflicting duplicate
    assert reg.get("EKF_GPS_DELAY") == 0.12


def test_publishes_nothing_until_attitude_and_a_first_aid():
    b = Bench()
    b.fly(0.2, baro=False, gps=False)  # IMU only, no attitude: nothing
    b.att(LEVEL)
    b.fly(0.2, baro=False, gps=False)  # attitude, no aid: still nothing
    assert b.msgs == []
    b.fly(0.2, gps=False)  # baro: the height channel starts
    m = b.msgs[-1]
    assert m.z_valid and not m.xy_valid and _finite(m)
    assert m.position_ned_m[:2] == (0.0, 0.0) and m.velocity_ned_m_s[:2] == (0.0, 0.0)
    assert math.isnan(m.ref_lat_deg) and math.isnan(m.ref_lon_deg) and math.isnan(m.ref_alt_amsl_m)
    assert abs(m.position_ned_m[2]) < 1e-6


def test_an_accepted_global_origin_is_the_frame_s_and_a_later_gps_fix_is_referred_to_it():
    """SET_GPS_GLOBAL_ORIGIN (accepted by the commander) with no GPS: the published origin is the
    one given, the local position does not move; GPS appearing later does not replace it, it is
    placed in that frame (a fix 5 m north of the origin reads 5 m north)."""
    from mavfc.msgs import CommandId, VehicleCommandAccepted

    b = Bench()
    b.att(LEVEL)
    b.fly(0.5, gps=False)
    assert math.isnan(b.msgs[-1].ref_lat_deg)
    b.bus.publication("vehicle_command_accepted").publish(
        VehicleCommandAccepted(b.t, b.t, CommandId.SET_GLOBAL_ORIGIN, param5=LAT, param6=LON, param7=ALT))
    b.fly(0.2, gps=False)
    m = b.msgs[-1]
    assert (m.ref_lat_deg, m.ref_lon_deg, m.ref_alt_amsl_m) == (LAT, LON, ALT)
    assert abs(m.position_ned_m[2]) < 1e-3
    b.fly(10.0, north_m=5.0)
    m = b.msgs[-1]
    assert (m.ref_lat_deg, m.ref_lon_deg) == (LAT, LON) and m.xy_valid
    assert abs(m.position_ned_m[0] - 5.0) < 0.05 and abs(m.position_ned_m[1]) < 0.05


def test_first_good_fix_is_the_origin_and_poor_fixes_are_not_used():
    b = Bench()
    b.att(LEVEL)
    b.fly(0.5, fix=2)  # 2-D fix: not good enough
    b.fly(0.5, sats=4)
    b.fly(0.5, eph=8.0)
    assert not b.msgs[-1].xy_valid and b.mod.gps_poor == 15
    b.fly(0.5, north_m=3.0, east_m=-1.0)  # the first good fix: the origin
    m = b.msgs[-1]
    assert m.xy_valid and m.z_valid
    assert m.ref_lat_deg == LAT + math.degrees(3.0 / EARTH_RADIUS_M)
    assert abs(m.ref_alt_amsl_m - ALT) < 1e-6 and max(map(abs, m.position_ned_m)) < 1e-6
    b.fly(10.0, north_m=4.0, east_m=-1.0)  # then 1 m north of the origin
    n, e, d = b.msgs[-1].position_ned_m
    assert abs(n - 1.0) < 0.01 and abs(e) < 0.01 and abs(d) < 0.01


def test_rotates_the_accelerometer_removes_gravity_and_reports_heading():
    b = Bench()
    yaw = math.radians(90.0)
    b.att(q_from_euler(0.0, 0.0, yaw))  # nose east
    b.fly(2.0)
    assert abs(b.msgs[-1].heading_rad - yaw) < 1e-9
    assert max(map(abs, b.msgs[-1].acceleration_ned_m_s2)) < 1e-9  # at rest: gravity removed exactly
    b.imu((1.0, 0.0, -GRAVITY_M_S2))  # 1 m/s^2 forward in the body = east
    b.imu((1.0, 0.0, -GRAVITY_M_S2))
    ax, ay, az = b.mod.est.acceleration
    assert abs(ax) < 1e-6 and abs(ay - 1.0) < 0.01 and abs(az) < 1e-6
    b.fly(0.05, accel=(1.0, 0.0, -GRAVITY_M_S2))
    assert b.msgs[-1].acceleration_ned_m_s2 == b.mod.est.acceleration_ahrs  # what the AHRS compensates with


def test_publication_rate_follows_est_pos_rate_hz():
    for rate in (100, 50):
        b = Bench({"EST_POS_RATE_HZ": rate})
        b.att(LEVEL)
        b.fly(1.0)
        b.msgs.clear()
        b.fly(2.0)
        assert abs(len(b.msgs) - 2 * rate) <= 1, rate
        dts = [m2.timestamp_sample_us - m1.timestamp_sample_us for m1, m2 in zip(b.msgs, b.msgs[1:])]
        assert max(dts) <= 1e6 / rate + 4000


def test_non_finite_sensors_never_crash_and_never_publish_nan():
    b = Bench()
    nan = math.nan
    b.att(LEVEL)
    b.fly(1.0)
    b.att((nan, 0.0, 0.0, 0.0))  # a broken attitude: the last good one is used
    b.fly(0.2)
    b.fly(0.2, accel=(nan, 0.0, -GRAVITY_M_S2))
    b.fly(0.2, accel=(math.inf, -math.inf, nan))
    for _ in range(10):
        b.baro(nan)
        b._gps.publish(SensorGps(b.t, b.t, nan, LON, ALT, (0.0, 0.0, 0.0), 3, 12, 1.0, 1.0))
        b.gps(vel=(nan, 0.0, 0.0))
        b.imu()
    b.att(LEVEL)
    b.fly(2.0)
    assert b.mod.errors == 0 and b.ap.module("position_estimator").est.divergences == 0
    assert all(_finite(m) for m in b.msgs)
    m = b.msgs[-1]
    assert m.xy_valid and m.z_valid and max(map(abs, m.position_ned_m)) < 0.05


def test_position_flags_drop_when_the_aids_stop():
    b = Bench({"EKF_NOAID_TOUT": 1.0})
    b.att(LEVEL)
    b.fly(1.0)
    assert b.msgs[-1].xy_valid
    b.fly(1.5, gps=False)
    m = b.msgs[-1]
    assert not m.xy_valid and m.z_valid  # dead reckoning too long: honest about it
    assert math.isfinite(m.ref_lat_deg)  # the origin itself stays known
    b.fly(0.5)
    assert b.msgs[-1].xy_valid
