"""Every telemetry field MAVSDK 4.1 (native) reads from ``mavfc sil`` is filled and right: raw_gps /
gps_info (GPS_RAW_INT), position, home, altitude, battery, odometry, and ground_truth
(HIL_STATE_QUATERNION on request), on the ground and while flying north."""

from __future__ import annotations

import math
from typing import Any

import pytest

from mavfc.frames import local_ned_to_global
from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.info import Info  # noqa: E402
from mavsdk.plugins.telemetry import FixType  # noqa: E402


def _got(x: float) -> bool:
    """MAVSDK's cached value before the first message is NaN (or 0)."""
    return math.isfinite(x) and x != 0.0


def _truth_global(v: Vehicle) -> tuple[float, float, float]:
    sim = v.server.sil.sim
    c = sim.config
    return local_ned_to_global(sim.state.position_ned, c.home_lat_deg, c.home_lon_deg, c.home_alt_m)


def test_gps_position_home_altitude_battery_and_ground_truth(vehicle: Vehicle, native: NativeSession) -> None:
    tel = native.tel
    cfg = vehicle.server.sil.sim.config
    gps_p = vehicle.server.sil.sim.params.gps

    # GPS_RAW_INT: the fix and everything the receiver reports about it
    raw = wait_for(lambda: _got((r := tel.raw_gps()).latitude_deg) and r, 5, "raw_gps")
    info = tel.gps_info()
    assert info.fix_type == FixType.FIX_3D and info.num_satellites == gps_p.satellites
    assert raw.latitude_deg == pytest.approx(cfg.home_lat_deg, abs=2e-6)
    assert raw.longitude_deg == pytest.approx(cfg.home_lon_deg, abs=3e-6)
    assert raw.absolute_altitude_m == pytest.approx(cfg.home_alt_m, abs=0.5)
    assert raw.altitude_ellipsoid_m - raw.absolute_altitude_m == pytest.approx(cfg.geoid_separation_m, abs=0.002)
    assert raw.hdop == pytest.approx(gps_p.eph_m / 2.5, abs=0.01) and raw.vdop == pytest.approx(gps_p.epv_m / 2.5,
                                                                                                  abs=0.01)
    assert raw.horizontal_uncertainty_m == pytest.approx(gps_p.eph_m, abs=1e-3)
    assert raw.vertical_uncertainty_m == pytest.approx(gps_p.epv_m, abs=1e-3)
    s_acc = math.sqrt(2 * gps_p.vel_noise_xy_m_s ** 2 + gps_p.vel_noise_z_m_s ** 2)
    assert raw.velocity_uncertainty_m_s == pytest.approx(s_acc, abs=1e-3)
    assert raw.heading_uncertainty_deg > 20.0  # at rest the course is noise (180 deg: undefined)
    assert raw.timestamp_us > 0

    # home: set once the estimate had its origin, before any arming; position and altitude agree
    home = wait_for(lambda: _got((h := tel.home()).latitude_deg) and h, 5, "home")
    assert home.latitude_deg == pytest.approx(cfg.home_lat_deg, abs=1e-5)
    assert home.longitude_deg == pytest.approx(cfg.home_lon_deg, abs=1e-5)
    assert home.absolute_altitude_m == pytest.approx(cfg.home_alt_m, abs=0.5)
    assert tel.health().is_home_position_ok
    pos = tel.position()
    assert all(math.isfinite(x) for x in (pos.latitude_deg, pos.longitude_deg, pos.absolute_altitude_m))
    assert pos.latitude_deg == pytest.approx(cfg.home_lat_deg, abs=1e-5)
    assert abs(pos.relative_altitude_m) < 0.3
    alt = tel.altitude()
    assert alt.altitude_amsl_m == pytest.approx(cfg.home_alt_m, abs=0.5) and abs(alt.altitude_relative_m) < 0.3
    # BATTERY_STATUS (0.5 Hz; SYS_STATUS stands in, without current, until the first one)
    bat = wait_for(lambda: math.isfinite((b := tel.battery()).current_battery_a) and b, 5, "BATTERY_STATUS")
    assert 14.0 < bat.voltage_v < 17.5 and 90.0 < bat.remaining_percent <= 100.0
    assert math.isfinite(bat.capacity_consumed_ah) and bat.current_battery_a >= 0.0

    # ground truth: nothing until asked (MAVSDK's set_rate_ground_truth = SET_MESSAGE_INTERVAL 115)
    assert not _got(tel.ground_truth().latitude_deg)
    tel.set_rate_ground_truth(10.0)
    gt = wait_for(lambda: _got((g := tel.ground_truth()).latitude_deg) and g, 5, "ground truth")
    lat, lon, alt_t = _truth_global(vehicle)
    assert gt.latitude_deg == pytest.approx(lat, abs=1e-6) and gt.longitude_deg == pytest.approx(lon, abs=1e-6)
    assert gt.absolute_altitude_m == pytest.approx(alt_t, abs=0.01)

    # FLIGHT_INFORMATION (MAVSDK's info.subscribe_flight_information): the flight number counted up
    # at arming, the time since arming and since takeoff
    flights: list[Any] = []
    info = native.plugin(Info)
    info.subscribe_flight_information(lambda fi, _ud: flights.append(fi))
    wait_for(lambda: flights, 5, "FLIGHT_INFORMATION")
    assert flights[-1].flight_uid == 0 and flights[-1].duration_since_arming_ms == 0  # never armed

    # flying north: speed, course and its accuracy, and truth against the estimate
    act = native.plugin(Action)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 2.0, 20, "takeoff")
    fi = wait_for(lambda: flights[-1].duration_since_takeoff_ms > 0 and flights[-1], 5, "in the air")
    assert fi.flight_uid == 1 and fi.duration_since_arming_ms >= fi.duration_since_takeoff_ms
    act.goto_location(home.latitude_deg + 30.0 / 111_195.0, home.longitude_deg, home.absolute_altitude_m + 2.5,
                      math.nan)
    raw = wait_for(lambda: (r := tel.raw_gps()).velocity_m_s > 0.7 and r, 20, "moving north")
    assert min(raw.cog_deg, 360.0 - raw.cog_deg) < 10.0
    assert raw.heading_uncertainty_deg < 5.0
    gt, pos = tel.ground_truth(), tel.position()
    dn = (gt.latitude_deg - pos.latitude_deg) * 111_195.0
    assert abs(dn) < 3.0 and abs(gt.absolute_altitude_m - pos.absolute_altitude_m) < 1.0
    odo = tel.odometry()
    assert math.isfinite(odo.position_body.x_m) and odo.q.w != 0.0


def test_scaled_imu_pressure_and_actuator_outputs(vehicle: Vehicle, native: NativeSession) -> None:
    """MAVSDK's scaled_imu and actuator_output_status once their rates are set (PX4 accepts both),
    and scaled_pressure, which has no rate setter and is streamed on the API link."""
    tel = native.tel
    p = wait_for(lambda: (s := tel.scaled_pressure()).absolute_pressure_hpa > 0.0 and s, 5, "SCALED_PRESSURE")
    assert 900.0 < p.absolute_pressure_hpa < 1050.0 and p.differential_pressure_hpa == 0.0
    tel.set_rate_scaled_imu(20.0)
    tel.set_rate_actuator_output_status(10.0)
    imu = wait_for(lambda: math.isfinite((i := tel.scaled_imu()).acceleration_frd.down_m_s2) and i, 5, "SCALED_IMU")
    assert imu.acceleration_frd.down_m_s2 == pytest.approx(-9.81, abs=0.3)  # at rest, specific force up
    assert abs(imu.angular_velocity_frd.down_rad_s) < 0.05 and math.isfinite(imu.magnetic_field_frd.forward_gauss)
    out = wait_for(lambda: (o := tel.actuator_output_status()).actuator and o, 5, "ACTUATOR_OUTPUT_STATUS")
    assert out.active == 0b1111 and out.actuator[:4] == [1000.0] * 4  # disarmed: the minimum pulse
