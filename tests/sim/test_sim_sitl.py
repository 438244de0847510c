"""The SIL adapter: HAL conformance and semantics, lockstep rules, determinism."""

from __future__ import annotations

import math

import pytest

from mavfc.hal.base import (
    BaroSource,
    BatterySource,
    GpsSource,
    Hal,
    ImuSource,
    MagSource,
    MotorOutput,
    TruthSource,
)
from sim.sitl import Simulator, SimulatorConfig, run_open_loop
from sim.vehicle import load_vehicle

P = load_vehicle()
UH = P.hover_thrust_norm


def test_hal_sources_conform_to_the_protocols() -> None:
    sim = Simulator()
    hal = sim.hal()
    assert isinstance(hal, Hal) and sim.hal() is hal
    for src, proto in ((hal.imu, ImuSource), (hal.mag, MagSource), (hal.baro, BaroSource),
                       (hal.gps, GpsSource), (hal.truth, TruthSource), (hal.battery, BatterySource),
                       (hal.motors, MotorOutput)):
        assert isinstance(src, proto)


def test_sources_return_newest_sample_once() -> None:
    sim = Simulator()
    hal = sim.hal()
    assert hal.imu.read() is None and hal.baro.read() is None
    sim.step_to(40_000)
    for src, t in ((hal.imu, 40_000), (hal.baro, 40_000), (hal.mag, 40_000), (hal.battery, 40_000),
                   (hal.truth, 40_000)):
        s = src.read()
        assert s is not None and s.timestamp_sample_us == t
        assert src.read() is None
    truth = sim.truth()
    assert (truth.ref_lat_deg, truth.ref_lon_deg, truth.ref_alt_amsl_m) == (47.397742, 8.545594, 488.0)


def test_step_to_enforces_lockstep_grid() -> None:
    sim = Simulator(SimulatorConfig(physics_hz=500))
    sim.step_to(4000)
    assert sim.time_us == 4000
    with pytest.raises(ValueError, match="whole number of physics periods"):
        sim.step_to(5000)
    with pytest.raises(ValueError, match="before the current sim time"):
        sim.step_to(2000)
    sim.step_to(4000)  # a no-op is fine
    assert sim.time_us == 4000


@pytest.mark.parametrize("kwargs", [{"physics_hz": 3000}, {"imu_hz": 300}, {"imu_hz": 2000},
                                    {"integrator": "euler"}])
def test_bad_rates_are_rejected_clearly(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        Simulator(SimulatorConfig(**kwargs))


def test_motor_output_feeds_the_plant_and_disarm_spins_down() -> None:
    sim = Simulator(SimulatorConfig(sensor_noise=False))
    hal = sim.hal()
    hal.motors.write((UH, UH, UH, UH), True)
    sim.step_to(500_000)
    assert sim.state.omega[0] == pytest.approx(P.hover_omega_rad_s, rel=1e-6)
    hal.motors.write((UH, UH, UH, UH), False)  # disarmed: commands are ignored
    assert sim.motor_command == (0.0, 0.0, 0.0, 0.0)
    sim.step_to(500_000 + round(P.time_constant_down_s * 1e6))
    assert sim.state.omega[0] == pytest.approx(P.hover_omega_rad_s * math.exp(-1), rel=1e-6)
    with pytest.raises((ValueError, TypeError)):  # (TypeError: the compiled sink's own argument check)
        hal.motors.write((0.1, 0.2), True)  # type: ignore[arg-type]


def _run(seed: int) -> list:
    """A noisy, gusty, closed-ish run that touches every source; returns everything it read."""
    sim = Simulator(SimulatorConfig(seed=seed, wind_ned_m_s=(1.0, -0.5, 0.0), wind_gust_sigma_m_s=0.5))
    sim.reset((0.0, 0.0, -5.0), rotor_speed_rad_s=P.hover_omega_rad_s)
    hal = sim.hal()
    out: list = []
    for k in range(1, 301):  # 250 Hz "autopilot" for 1.2 s
        sim.step_to(k * 4000)
        for src in (hal.imu, hal.mag, hal.baro, hal.gps, hal.battery, hal.truth):
            out.append(src.read())
        imu = out[-6]
        # a crude damping "controller" on the noisy gyro, so the run depends on the noise
        r = 0.02 * imu.gyro_frd_rad_s[0]
        hal.motors.write((UH + r, UH - r, UH - r, UH + r), True)
    out.append(sim.state.as_tuple())
    return out


def test_same_seed_is_bit_identical_and_different_seed_differs() -> None:
    a, b, c = _run(5), _run(5), _run(6)
    assert a == b
    assert a != c
    assert a[-1] != c[-1]  # the plant state itself diverges, not only the samples


def test_run_open_loop_records_at_the_requested_rate() -> None:
    sim = Simulator(SimulatorConfig(sensor_noise=False))
    traj = run_open_loop(sim, lambda t: (1.0, 1.0, 1.0, 1.0) if t < 0.5 else (0.0,) * 4, 1.0,
                         record_every_us=10_000)
    assert [s.timestamp_sample_us for s in traj] == list(range(0, 1_000_001, 10_000))
    assert min(s.position_ned_m[2] for s in traj) < -0.5


def _fly_for_bit_compare(fused: bool, vehicle: str, imu_hz: int, gust: float, gps_latency_s: float) -> list[object]:
    """A seeded flight through every branch of the plant loop: on the ground, take-off, climbing
    turns with a changing command, gusts, a drop back onto the ground; stepped in runs that start
    and end on and off the IMU/slow-sensor grid (and a GPS latency off that grid). Returns every
    HAL sample and the plant outputs."""
    import dataclasses
    import random

    p = load_vehicle(vehicle)
    p = dataclasses.replace(p, gps=dataclasses.replace(p.gps, latency_s=gps_latency_s))
    sim = Simulator(SimulatorConfig(seed=4, integrator="semi_implicit", imu_hz=imu_hz,
                                    wind_ned_m_s=(1.0, -0.5, 0.2), wind_gust_sigma_m_s=gust), params=p)
    sim.fused_loop = fused
    hal, rng, out = sim.hal(), random.Random(9), []
    sources = (hal.imu, hal.mag, hal.baro, hal.gps, hal.battery, hal.rangefinder, hal.truth)
    for k in range(450):
        if k == 200:
            sim.set_motors((0.0,) * 4, False)  # disarmed in the air: it falls back to the ground
        elif k < 200 or k >= 300:
            thrust = UH * (0.5 if k < 20 else 1.3 if k < 120 or k >= 300 else 1.0)
            sim.set_motors(tuple(thrust * (1.0 + 0.05 * rng.uniform(-1.0, 1.0)) for _ in range(4)), True)
        # runs of every length, then 150 single steps (a tick at the physics rate; GPS arrivals too)
        sim.step(rng.choice((1, 2, 3, 4, 4, 4, 7, 20, 45)) if k < 300 else 1)
        out.append([src.read() if src is not None else None for src in sources])
        d = sim.dynamics
        out.append((sim.time_us, sim.state.as_tuple(), d.last_accel_ned, d.on_ground, d.last_thrust_n,
                    sim.imu._f, sim.imu._w))
    assert any(row[3] for row in out[1::2]) and not all(row[3] for row in out[1::2])  # ground and air
    return out


@pytest.mark.parametrize(("vehicle", "imu_hz", "gust", "gps_latency_s"),
                         [("ardrone", 250, 0.0, 0.1013), ("ardrone_rng", 1000, 0.6, 0.12)])
def test_fused_semi_implicit_loop_is_bit_identical_to_the_one_step_loop(
        vehicle: str, imu_hz: int, gust: float, gps_latency_s: float) -> None:
    # GIVEN the same seeded flight stepped by the fused loop (whole runs of physics steps per
    # plant-kernel call, the IMU DLPF inside) and by the one-step reference loop
    fused = _fly_for_bit_compare(True, vehicle, imu_hz, gust, gps_latency_s)
    reference = _fly_for_bit_compare(False, vehicle, imu_hz, gust, gps_latency_s)
    # THEN every sample, the plant state and its outputs agree bit for bit, step by step
    assert fused == reference


def test_records_built_with_the_c_tuple_constructor_have_every_field() -> None:
    # The simulator builds its per-tick records (truth, IMU) with tuple.__new__, which fills in
    # no defaults: a field added to the HAL record must be added there too, or this fails.
    from mavfc.hal.base import ImuSample, TruthState

    sim = Simulator(SimulatorConfig(imu_hz=250))
    sim.step_to(8000)
    truth, imu = sim.truth(), sim.hal().imu.read()
    assert type(truth) is TruthState and len(truth) == len(TruthState._fields)
    assert truth == TruthState(*truth)
    assert type(imu) is ImuSample and len(imu) == len(ImuSample._fields)
    assert imu == ImuSample(*imu)
