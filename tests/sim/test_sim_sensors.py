"""Sensor models: noise levels, sample schedule, GPS latency, baro/GPS/mag consistency, battery."""

from __future__ import annotations

import math

import pytest

from mavfc.frames import global_to_local_ned
from sim.sensors import isa_altitude_m, isa_pressure_pa
from sim.sitl import Simulator, SimulatorConfig, run_open_loop
from sim.vehicle import load_vehicle

P = load_vehicle()
UH = P.hover_thrust_norm
NOISE_STD_REL_TOL = 0.10


def _std(xs: list[float]) -> float:
    m = sum(xs) / len(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


@pytest.mark.parametrize("imu_hz", [1000, 250])
def test_imu_noise_std_is_density_times_sqrt_rate(imu_hz: int) -> None:
    # GIVEN a vehicle resting on the ground (constant truth), noise on
    sim = Simulator(SimulatorConfig(seed=7, imu_hz=imu_hz))
    imu = sim.hal().imu
    gyro: list[tuple[float, float, float]] = []
    accel: list[tuple[float, float, float]] = []
    period = sim.imu_period_us
    for k in range(1, 4001):
        sim.step_to(k * period)
        s = imu.read()
        assert s is not None
        gyro.append(s.gyro_frd_rad_s)
        accel.append(s.accel_frd_m_s2)
    sg = P.imu.gyro_noise_density_rad_s_rthz * math.sqrt(imu_hz)
    sa = P.imu.accel_noise_density_m_s2_rthz * math.sqrt(imu_hz)
    for axis in range(3):
        assert _std([g[axis] for g in gyro]) == pytest.approx(sg, rel=NOISE_STD_REL_TOL)
        assert _std([a[axis] for a in accel]) == pytest.approx(sa, rel=NOISE_STD_REL_TOL)
    # the mean is truth + the seeded turn-on bias: -g on z, as a resting accelerometer reads
    mean_az = sum(a[2] for a in accel) / len(accel)
    assert mean_az == pytest.approx(-P.gravity_m_s2 + sim.imu.accel_bias[2], abs=4 * sa / math.sqrt(4000))
    assert all(abs(b) <= P.imu.gyro_bias_max_rad_s for b in sim.imu.gyro_bias)
    assert any(b != 0.0 for b in sim.imu.gyro_bias)


def test_imu_samples_only_at_multiples_of_its_period() -> None:
    sim = Simulator(SimulatorConfig(imu_hz=250))
    imu = sim.hal().imu
    for t in (1000, 2000, 3000):
        sim.step_to(t)
        assert imu.read() is None
    sim.step_to(4000)
    s = imu.read()
    assert s is not None and s.timestamp_sample_us == 4000
    assert imu.read() is None  # each sample is handed out once
    sim.step_to(13000)
    s = imu.read()
    assert s is not None and s.timestamp_sample_us == 12000  # the newest one


def test_imu_dlpf_lags_a_rate_step_like_a_42hz_first_order_filter() -> None:
    sim = Simulator(SimulatorConfig(sensor_noise=False))
    sim.reset((0.0, 0.0, -10.0), rotor_speed_rad_s=P.hover_omega_rad_s)
    sim.set_motors((UH,) * 4, True)
    sim.step(10)
    sim.state.rates_frd = (1.0, 0.0, 0.0)  # kick the truth: a step in roll rate
    tau_s = 1.0 / (2 * math.pi * P.imu.dlpf_cutoff_hz)
    sim.step(round(tau_s * 1000))
    s = sim.hal().imu.read()
    assert s is not None
    assert s.gyro_frd_rad_s[0] == pytest.approx(1 - math.exp(-round(tau_s * 1000) * 1e-3 / tau_s), abs=0.03)


def _gps_local(sim: Simulator, lat: float, lon: float, alt: float) -> tuple[float, float, float]:
    c = sim.config
    return global_to_local_ned(lat, lon, alt, c.home_lat_deg, c.home_lon_deg, c.home_alt_m)


@pytest.mark.parametrize("stamp_measurement", [False, True])
def test_gps_latency(stamp_measurement: bool) -> None:
    # GIVEN a truth-grade GPS and a vehicle gliding north at hover thrust
    sim = Simulator(SimulatorConfig(sensor_noise=False, gps_stamp_measurement_time=stamp_measurement))
    sim.reset((0.0, 0.0, -20.0), velocity_ned=(3.0, 0.0, 0.0), rotor_speed_rad_s=P.hover_omega_rad_s)
    sim.set_motors((UH,) * 4, True)
    gps = sim.hal().gps
    truth_x = {0: 0.0}
    arrivals = []
    for k in range(1, 1001):
        sim.step_to(k * 1000)
        truth_x[sim.time_us] = sim.state.position_ned[0]
        s = gps.read()
        if s is not None:
            arrivals.append((sim.time_us, s))
    latency_us = round(P.gps.latency_s * 1e6)
    period_us = round(1e6 / P.gps.rate_hz)
    # THEN samples arrive at the GPS rate, each one latency after its epoch ...
    assert [t for t, _ in arrivals] == list(range(period_us + latency_us, 1_000_001, period_us))
    for t_arrive, s in arrivals:
        t_meas = t_arrive - latency_us
        assert s.timestamp_sample_us == (t_meas if stamp_measurement else t_arrive)
        # ... and it reports where the vehicle was at the epoch, not where it is now
        n, e, d = _gps_local(sim, s.lat_deg, s.lon_deg, s.alt_amsl_m)
        assert n == pytest.approx(truth_x[t_meas], abs=1e-6)
        assert abs(n - truth_x[t_arrive]) > 0.2
        assert s.fix_type == 3 and s.satellites > 5


def test_baro_and_gps_agree_on_position_and_altitude() -> None:
    for noise, tol in ((False, 1e-3), (True, 0.6)):
        sim = Simulator(SimulatorConfig(sensor_noise=noise, seed=11))
        sim.reset((100.0, -50.0, -25.0), rotor_speed_rad_s=P.hover_omega_rad_s)
        sim.set_motors((UH,) * 4, True)
        sim.step_to(500_000)
        gps, baro = sim.hal().gps.read(), sim.hal().baro.read()
        assert gps is not None and baro is not None
        n, e, d = _gps_local(sim, gps.lat_deg, gps.lon_deg, gps.alt_amsl_m)
        truth = sim.state.position_ned
        assert (n, e, d) == pytest.approx(truth, abs=tol)
        baro_alt = isa_altitude_m(baro.pressure_pa)
        assert baro_alt == pytest.approx(sim.config.home_alt_m + 25.0, abs=tol)
        assert gps.alt_amsl_m == pytest.approx(baro_alt, abs=2 * tol)


def test_gps_reports_ellipsoid_height_accuracies_and_dops_from_its_error_model() -> None:
    """What MAVSDK's raw_gps shows: the ellipsoid height is AMSL plus the site's geoid separation,
    the speed accuracy comes from the velocity noise sigmas, the course accuracy grows as the
    vehicle slows (undefined, 180 deg, at rest), DOPs are the reported accuracies over the UERE."""
    for v_north, slow in ((3.0, False), (0.0, True)):
        sim = Simulator(SimulatorConfig(seed=3))
        sim.reset((0.0, 0.0, -20.0), velocity_ned=(v_north, 0.0, 0.0), rotor_speed_rad_s=P.hover_omega_rad_s)
        sim.set_motors((UH,) * 4, True)
        sim.step_to(300_000)
        g = sim.hal().gps.read()
        assert g is not None
        assert g.alt_ellipsoid_m - g.alt_amsl_m == pytest.approx(sim.config.geoid_separation_m)
        assert 40.0 < sim.config.geoid_separation_m < 55.0  # EGM96 at PX4's default site (Zurich)
        s_acc = math.sqrt(2 * P.gps.vel_noise_xy_m_s ** 2 + P.gps.vel_noise_z_m_s ** 2)
        assert g.speed_acc_m_s == pytest.approx(s_acc)
        if slow:
            assert g.heading_acc_rad == pytest.approx(math.pi)
        else:
            assert g.heading_acc_rad == pytest.approx(math.atan2(s_acc, math.hypot(*g.vel_ned_m_s[:2])))
            assert math.degrees(g.heading_acc_rad) < 2.0
        assert (g.hdop, g.vdop) == pytest.approx((P.gps.eph_m / 2.5, P.gps.epv_m / 2.5))


def test_the_sil_sites_geoid_separation_reaches_the_gps() -> None:
    from sim.sil import SilConfig, make_simulator

    sim = make_simulator(SilConfig(home=(-33.86, 151.21, 20.0), geoid_separation_m=22.5))
    sim.step_to(300_000)
    g = sim.hal().gps.read()
    assert g is not None and g.alt_ellipsoid_m - g.alt_amsl_m == pytest.approx(22.5)


def test_isa_round_trip_and_sea_level() -> None:
    assert isa_pressure_pa(0.0) == 101325.0
    assert isa_pressure_pa(488.0) == pytest.approx(95598, abs=5)
    for h in (-100.0, 0.0, 488.0, 3000.0):
        assert isa_altitude_m(isa_pressure_pa(h)) == pytest.approx(h, abs=1e-6)


def test_baro_noise_is_about_a_decimetre() -> None:
    sim = Simulator(SimulatorConfig(seed=2))
    baro = sim.hal().baro
    alts = []
    for k in range(1, 1001):
        sim.step_to(k * sim.baro_period_us)
        s = baro.read()
        assert s is not None
        alts.append(isa_altitude_m(s.pressure_pa))
    assert 0.07 < _std(alts) < 0.14


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, -135.0])
def test_magnetometer_heading(yaw_deg: float) -> None:
    sim = Simulator(SimulatorConfig(sensor_noise=False))
    sim.reset(yaw_rad=math.radians(yaw_deg))
    sim.step_to(sim.mag_period_us)
    m = sim.hal().mag.read()
    assert m is not None
    mx, my, mz = m.field_frd_gauss
    heading = math.degrees(math.atan2(-my, mx)) + P.mag.declination_deg  # level: true heading
    assert (heading - yaw_deg + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-9)
    assert mz == pytest.approx(P.mag.field_intensity_gauss * math.sin(math.radians(P.mag.inclination_deg)))


def test_battery_sags_under_load_and_counts_charge() -> None:
    sim = Simulator(SimulatorConfig(sensor_noise=False))
    bat = sim.hal().battery
    sim.step_to(100_000)
    rest = bat.read()
    assert rest is not None
    assert rest.voltage_v == pytest.approx(16.8 - 0.06 * 0.5, abs=1e-3)
    sim.reset((0.0, 0.0, -10.0), rotor_speed_rad_s=P.hover_omega_rad_s)
    run_open_loop(sim, (UH,) * 4, 10.0)
    hover = bat.read()
    assert hover is not None
    assert 10.0 < hover.current_a < 25.0  # ~150 W shaft power / 0.7 at ~15.8 V
    assert hover.voltage_v < rest.voltage_v - 0.5
    expected_mah = rest.discharged_mah + hover.current_a * 10.0 / 3.6
    assert hover.discharged_mah == pytest.approx(expected_mah, rel=0.02)


def test_noise_off_means_truth_grade_samples() -> None:
    sim = Simulator(SimulatorConfig(sensor_noise=False))
    sim.reset((0.0, 0.0, -10.0), yaw_rad=0.5, rotor_speed_rad_s=P.hover_omega_rad_s)
    sim.set_motors((UH,) * 4, True)
    sim.step_to(200_000)
    imu = sim.hal().imu.read()
    assert imu is not None
    assert imu.gyro_frd_rad_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    # hovering: the accelerometer feels the thrust, -g along body z
    assert imu.accel_frd_m_s2 == pytest.approx((0.0, 0.0, -P.gravity_m_s2), abs=1e-9)


def test_imu_noise_is_the_seeded_bias_plus_sigma_times_random_gauss() -> None:
    """The IMU's inline Box-Muller pairs are the very sequence ``Random.gauss(0, 1)`` gives on
    the model's stream (so the seeded SIL runs did not change when the IMU stopped calling
    ``gauss`` six times a sample)."""
    import random

    from sim.sensors import ImuModel

    imu = ImuModel(P.imu, 1000, 250, seed=5)
    ref = random.Random("mavfc-sim:5:imu")
    for _ in range(6):  # the six turn-on biases, one uniform draw each
        ref.random()
    rates, force = (0.1, -0.2, 0.3), (0.5, -0.25, -P.gravity_m_s2)
    imu.update(force, (1.0, 0.0, 0.0, 0.0), rates)  # the first update seeds the DLPF: output = input
    sg, sa, bg, ba = imu.gyro_sigma, imu.accel_sigma, imu.gyro_bias, imu.accel_bias
    assert sg > 0.0 and sa > 0.0
    for k in range(300):
        s = imu.sample(k)
        n = [ref.gauss(0.0, 1.0) for _ in range(6)]
        assert s.gyro_frd_rad_s == tuple(rates[i] + (bg[i] + sg * n[i]) for i in range(3))
        assert s.accel_frd_m_s2 == tuple(force[i] + (ba[i] + sa * n[3 + i]) for i in range(3))
        assert s.timestamp_sample_us == k and s.temperature_c == P.imu.temperature_c
