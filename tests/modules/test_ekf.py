"""The combined estimator module (ESKF) alone on a bare bus: publish IMU, magnetometer, baro, GPS,
vehicle status and vision records by hand, check what it publishes; and the stack selection."""

from __future__ import annotations

import math

from mavfc.clock import LockstepClock
from mavfc.frames import EARTH_RADIUS_M, GRAVITY_M_S2, euler_from_q, q_from_euler, q_rotate_inv
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.ahrs import AhrsModule
from mavfc.modules.ekf import EkfModule
from mavfc.modules.position_estimator import PositionEstimatorModule
from mavfc.msgs import (
    TOPICS,
    NavState,
    SensorBaro,
    SensorGps,
    SensorImu,
    SensorMag,
    VehicleStatus,
    VehicleVisualOdometry,
)
from mavfc.stack import ESTIMATOR, feedback_overrides, flight_modules

LAT, LON, ALT = 47.397742, 8.545594, 488.0
FIELD_NED = (0.214, 0.0, 0.429)
REST = (0.0, 0.0, -GRAVITY_M_S2)


class Bench:
    """The ekf module on a bus, fed at 250 Hz (mag and baro 50 Hz, GPS 10 Hz when enabled)."""

    def __init__(self, params: dict[str, float] | None = None, yaw_deg: float = 0.0) -> None:
        self.ap = Autopilot(Hal(), LockstepClock(), [EkfModule], param_overrides=params or {})
        self.bus = self.ap.bus
        self.mod = self.ap.module("ekf")
        self.att = self.bus.subscription("vehicle_attitude")
        self.rates = self.bus.subscription("vehicle_angular_velocity")
        self.lpos = self.bus.subscription("vehicle_local_position")
        self.pubs = {t: self.bus.publication(t) for t in ("sensor_imu", "sensor_mag", "sensor_baro", "sensor_gps",
                                                          "vehicle_status", "vehicle_visual_odometry")}
        self.q = q_from_euler(0.0, 0.0, math.radians(yaw_deg))
        self.t = 0
        self.n_att = self.n_lpos = 0

    def status(self, armed: bool) -> None:
        self.pubs["vehicle_status"].publish(VehicleStatus(self.t, self.t, armed, NavState.POSCTL))

    def gps(self, north_m: float = 0.0, east_m: float = 0.0, fix: int = 3, vel=(0.0, 0.0, 0.0)) -> None:
        lat = LAT + math.degrees(north_m / EARTH_RADIUS_M)
        lon = LON + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(LAT))))
        self.pubs["sensor_gps"].publish(SensorGps(self.t, self.t, lat, lon, ALT, vel, fix, 12, 1.0, 1.0))

    def step(self, *, mag: bool = True, baro: bool = True, gps: bool = True, gyro=(0.0, 0.0, 0.0),
             accel=REST, vision=None, fix: int = 3) -> None:
        self.t += 4000
        self.ap.clock.set_us(self.t)
        k = self.t // 4000
        if mag and k % 5 == 0:
            self.pubs["sensor_mag"].publish(SensorMag(self.t, self.t, q_rotate_inv(self.q, FIELD_NED)))
        if baro and k % 5 == 0:
            self.pubs["sensor_baro"].publish(SensorBaro(self.t, self.t, 101325.0, 15.0, ALT))
        if gps and k % 25 == 0:
            self.gps(fix=fix)
        if vision is not None and k % 5 == 0:
            self.pubs["vehicle_visual_odometry"].publish(VehicleVisualOdometry(self.t, self.t, *vision))
        self.pubs["sensor_imu"].publish(SensorImu(self.t, self.t, gyro, q_rotate_inv(self.q, accel)))
        if self.att.update() is not None:
            self.n_att += 1
        if self.lpos.update() is not None:
            self.n_lpos += 1

    def fly(self, seconds: float, **kw) -> None:
        for _ in range(int(round(seconds * 250))):
            self.step(**kw)


def test_publishes_the_same_topics_as_the_ahrs_and_position_estimator():
    assert set(AhrsModule.PUBLISHES) | set(PositionEstimatorModule.PUBLISHES) == set(EkfModule.PUBLISHES)
    for t in (EkfModule.TRIGGER, *EkfModule.SUBSCRIBES, *EkfModule.PUBLISHES):
        assert t in TOPICS


def test_waits_for_the_magnetometer_then_heads_with_declination():
    b = Bench({"ATT_MAG_DECL": 3.0}, yaw_deg=40.0)
    b.step(mag=False)
    assert b.n_att == 0  # waiting for a heading
    b.fly(2.0)
    att = b.att.latest()
    roll, pitch, yaw = euler_from_q(att.q_wxyz)
    assert att.yaw_valid
    assert abs(math.degrees(yaw) - 43.0) < 0.5  # magnetic 40 deg + 3 deg declination east
    assert abs(roll) < 1e-3 and abs(pitch) < 1e-3
    assert b.n_att == 501 - 4  # one attitude per IMU sample from the first magnetometer sample (the 5th IMU)
    assert 190 <= b.n_lpos <= 210  # local position at EST_POS_RATE_HZ (100 Hz)
    assert max(abs(w) for w in b.rates.latest().rates_frd_rad_s) < 1e-3


def test_no_magnetometer_starts_at_once_and_flags_yaw_invalid():
    b = Bench({"ATT_MAG_EN": 0})
    b.step()
    b.step()
    assert b.n_att == 2 and not b.att.latest().yaw_valid


def test_gps_origin_at_first_good_fix_and_poor_fixes_ignored():
    b = Bench()
    b.fly(1.0, gps=True, fix=2)  # 2-D fix: never fused, no origin
    lp = b.lpos.latest()
    assert b.mod.gps_poor == 10 and not lp.xy_valid and math.isnan(lp.ref_lat_deg)
    assert lp.z_valid  # the baro started the height
    b.fly(2.0)
    lp = b.lpos.latest()
    assert lp.xy_valid and lp.z_valid
    assert lp.ref_lat_deg == LAT and abs(lp.ref_alt_amsl_m - ALT) < 0.05
    assert math.hypot(*lp.position_ned_m[:2]) < 0.05 and abs(lp.position_ned_m[2]) < 0.05


def test_vision_aids_without_gps_and_ev_ctrl_turns_it_off():
    vis = ((1.0, -2.0, -0.5), q_from_euler(0.0, 0.0, 0.0))
    b = Bench()
    b.fly(3.0, gps=False, baro=False, vision=vis)
    lp = b.lpos.latest()
    assert lp.xy_valid and lp.z_valid
    assert math.dist(lp.position_ned_m, vis[0]) < 0.05
    off = Bench({"EKF2_EV_CTRL": 0})
    off.fly(3.0, gps=False, baro=False, vision=vis)
    lp = off.lpos.latest()
    assert not lp.xy_valid and not lp.z_valid


def test_zero_velocity_update_only_while_disarmed():
    b = Bench({"ATT_MAG_EN": 0})
    b.status(armed=False)
    b.fly(1.0, gps=False)
    assert b.mod.est.P[3][3] < 0.01  # pinned by the zero-velocity updates
    b2 = Bench({"ATT_MAG_EN": 0})
    b2.status(armed=True)
    b2.fly(1.0, gps=False)
    assert b2.mod.est.P[3][3] > b.mod.est.P[3][3]


def test_bad_samples_never_publish_nan():
    b = Bench()
    b.fly(1.0)
    n = b.n_att
    for bad in ((math.nan, 0.0, 0.0), (0.0, math.inf, 0.0)):
        b.step(gyro=bad)
    b.pubs["sensor_baro"].publish(SensorBaro(b.t, b.t, math.nan, 15.0, math.nan))
    b.pubs["sensor_mag"].publish(SensorMag(b.t, b.t, (math.nan, 0.0, 0.0)))
    b.fly(0.5)
    assert b.n_att > n
    a, lp = b.att.latest(), b.lpos.latest()
    assert all(math.isfinite(v) for v in (*a.q_wxyz, *lp.position_ned_m, *lp.velocity_ned_m_s))
    assert b.mod.est.bad_inputs >= 2


def test_stack_selects_the_estimator_by_feedback():
    eskf = flight_modules("eskf")
    assert EkfModule in eskf and AhrsModule not in eskf and PositionEstimatorModule not in eskf
    legacy = flight_modules("madgwick")
    assert EkfModule not in legacy and AhrsModule in legacy and PositionEstimatorModule in legacy
    assert flight_modules("estimator") == flight_modules(ESTIMATOR)
    for fb in ("estimator", "madgwick", "eskf"):
        assert feedback_overrides(fb) == {"EST_TRUTH_ATT": 0, "EST_TRUTH_POS": 0}
    assert EkfModule not in flight_modules("sensors") and EkfModule not in flight_modules("truth")
