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
    with pytest.raises(ValueError):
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
