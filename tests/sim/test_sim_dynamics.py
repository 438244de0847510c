"""The plant: trim, motor lag, sign conventions (FRD), integrator accuracy, ground contact, wind."""

from __future__ import annotations

import math

import pytest

from sim.dynamics import Dynamics, QuadState, Wind
from sim.plant_bench import fly, integration_errors
from sim.sitl import Simulator, SimulatorConfig, run_open_loop
from sim.vehicle import load_vehicle

P = load_vehicle()
UH = P.hover_thrust_norm
INTEGRATORS = ("semi_implicit", "rk4")

HOVER_DRIFT_TOL_M = 0.01
LAG_TOL = 0.01  # fraction of the step


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_hover_trim_holds_altitude(integrator: str) -> None:
    # GIVEN exact trim 5 m up; WHEN the hover command is held for 2 s
    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    sim.reset((1.0, 2.0, -5.0), yaw_rad=0.3, rotor_speed_rad_s=P.hover_omega_rad_s)
    traj = run_open_loop(sim, (UH, UH, UH, UH), 2.0)
    # THEN it stays put within 1 cm, level, and never touches the ground model
    for t in traj:
        assert math.dist(t.position_ned_m, (1.0, 2.0, -5.0)) < HOVER_DRIFT_TOL_M
    assert max(abs(v) for v in traj[-1].rates_frd_rad_s) < 1e-9
    assert not sim.on_ground


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_motor_lag_time_constants(integrator: str) -> None:
    dyn = Dynamics(P, integrator)
    st = QuadState((0.0, 0.0, -100.0))
    dt = 1e-4
    steps_up = round(P.time_constant_up_s / dt)
    for _ in range(steps_up):
        dyn.step(st, (1.0, 1.0, 1.0, 1.0), dt)
    # 63.2 % of the way after one (up) time constant
    assert st.omega[0] / P.omega_max_rad_s == pytest.approx(1 - math.exp(-1), abs=LAG_TOL)
    st.omega = (P.omega_max_rad_s,) * 4
    for _ in range(round(P.time_constant_down_s / dt)):
        dyn.step(st, (0.0, 0.0, 0.0, 0.0), dt)
    assert st.omega[0] / P.omega_max_rad_s == pytest.approx(math.exp(-1), abs=LAG_TOL)


def test_command_is_normalised_thrust_and_clamped() -> None:
    dyn = Dynamics(P, "rk4")
    st = QuadState((0.0, 0.0, -1e4))
    for _ in range(500):  # 0.5 s = 40 up-time-constants
        dyn.step(st, (0.25, 0.5, 2.0, float("nan")), 0.001)
    thrust = [P.motor_constant * w * w for w in st.omega]
    assert thrust[0] == pytest.approx(0.25 * P.t_max_n, rel=1e-9)
    assert thrust[1] == pytest.approx(0.5 * P.t_max_n, rel=1e-9)
    assert st.omega[2] == pytest.approx(P.omega_max_rad_s, rel=1e-12)  # u > 1 clamps
    assert st.omega[3] == 0.0  # NaN -> 0


def _rates_after_kick(delta: tuple[float, float, float, float], integrator: str) -> tuple[float, ...]:
    dyn = Dynamics(P, integrator)
    st = dyn.hover_state((0.0, 0.0, -10.0))
    cmd = tuple(UH + d for d in delta)
    for _ in range(100):  # 0.1 s
        dyn.step(st, cmd, 0.001)  # type: ignore[arg-type]
    return st.rates_frd


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_sign_left_motors_roll_right(integrator: str) -> None:
    d = 0.05
    p, q, r = _rates_after_kick((d, 0.0, 0.0, d), integrator)  # motors 0 and 3 are on the left
    assert p > 0.1 and abs(q) < 1e-9 and abs(r) < 1e-3


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_sign_front_motors_pitch_nose_up(integrator: str) -> None:
    d = 0.05
    p, q, r = _rates_after_kick((d, d, 0.0, 0.0), integrator)  # motors 0 and 1 are in front
    assert q > 0.1 and abs(p) < 1e-9 and abs(r) < 1e-3


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_sign_ccw_motors_yaw_right(integrator: str) -> None:
    d = 0.05
    p, q, r = _rates_after_kick((-d, d, -d, d), integrator)  # motors 1 and 3 spin CCW
    assert r > 0.01 and abs(p) < 1e-9 and abs(q) < 1e-9


def test_positive_roll_tilts_thrust_to_the_right() -> None:
    # a vehicle banked right (positive roll) accelerates east (+y NED) at yaw 0
    dyn = Dynamics(P, "rk4")
    roll = math.radians(10)
    st = QuadState((0.0, 0.0, -10.0), q_wxyz=(math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0),
                   omega=(P.hover_omega_rad_s,) * 4)
    dyn.step(st, (UH,) * 4, 0.001)
    assert dyn.last_accel_ned[1] > 1.0


def test_rk4_and_semi_implicit_agree_with_fine_rk4() -> None:
    errs = integration_errors(P)
    assert errs["rk4"]["travelled_m"] > 2.5
    assert errs["rk4"]["position_m"] < 1e-7
    assert errs["semi_implicit"]["position_m"] < 0.01 * errs["rk4"]["travelled_m"]  # < 1 % of the path
    assert errs["semi_implicit"]["attitude_rad"] < 1e-3


def test_quaternion_stays_normalised() -> None:
    st = fly(P, "semi_implicit", 1e-3)
    assert math.sqrt(sum(c * c for c in st.q_wxyz)) == pytest.approx(1.0, abs=1e-12)


# ------------------------------------------------------------------------------ ground contact


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_resting_on_the_ground_is_perfectly_still(integrator: str) -> None:
    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    traj = run_open_loop(sim, (0.0, 0.0, 0.0, 0.0), 5.0, armed=True)
    assert all(t.position_ned_m == (0.0, 0.0, 0.0) for t in traj)  # no sinking, jitter or drift
    assert all(t.velocity_ned_m_s == (0.0, 0.0, 0.0) for t in traj)
    assert sim.on_ground
    imu = sim.hal().imu.read()
    assert imu is not None
    assert imu.accel_frd_m_s2 == pytest.approx((0.0, 0.0, -P.gravity_m_s2), abs=1e-12)  # not free fall
    assert imu.gyro_frd_rad_s == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("mix", [(0.9, 0.5, 0.9, 0.5), (0.9, 0.5, 0.5, 0.9), (0.9, 0.9, 0.5, 0.5)],
                         ids=["yaw-torque", "roll-torque", "pitch-torque"])
def test_resting_with_sub_hover_thrust_stays_level_on_the_ground(
        integrator: str, mix: tuple[float, float, float, float]) -> None:
    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    sim.reset(yaw_rad=1.0)
    traj = run_open_loop(sim, tuple(m * UH for m in mix), 2.0)  # uneven, total below weight
    assert all(t.position_ned_m == (0.0, 0.0, 0.0) for t in traj)
    q = traj[-1].q_wxyz
    assert q == (math.cos(0.5), 0.0, 0.0, math.sin(0.5))  # level, heading held exactly
    assert traj[-1].rates_frd_rad_s == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_drop_from_one_metre_lands_and_stays(integrator: str) -> None:
    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    sim.reset((0.0, 0.0, -1.0), velocity_ned=(1.0, 0.0, 0.0))
    traj = run_open_loop(sim, (0.0, 0.0, 0.0, 0.0), 3.0, armed=False)
    zs = [t.position_ned_m[2] for t in traj]
    assert max(zs) <= 0.0  # never below ground
    t_land = next(i for i, z in enumerate(zs) if z == 0.0)
    assert 0.40 < t_land * 1e-3 < 0.50  # free fall from 1 m takes 0.45 s
    assert all(z == 0.0 for z in zs[t_land:])  # no bounce
    rest = traj[-1]
    assert rest.velocity_ned_m_s == (0.0, 0.0, 0.0)  # friction stopped the slide
    x_stop = rest.position_ned_m[0]
    assert 0.4 < x_stop < 0.6
    assert traj[-500].position_ned_m[0] == x_stop  # and it stays


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_touchdown_is_stopped_by_the_gear_not_in_one_step(integrator: str) -> None:
    """The drop above hits at 4.4 m/s: the gear stops it at no more than gear_decel_m_s2, so the
    deceleration lasts tens of milliseconds and the accelerometer the IMU filters sees all of it."""
    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    sim.reset((0.0, 0.0, -1.0))
    traj = run_open_loop(sim, (0.0, 0.0, 0.0, 0.0), 1.0, armed=False)
    vz = [t.velocity_ned_m_s[2] for t in traj]
    az = [t.acceleration_ned_m_s2[2] for t in traj]
    hit = next(i for i, t in enumerate(traj) if t.position_ned_m[2] == 0.0)
    stop = next(i for i in range(hit, len(vz)) if vz[i] == 0.0)
    v_hit = max(vz)
    assert 4.0 < v_hit < 4.6  # sqrt(2 g h)
    # the gear's force less the weight's: 50 - 9.8 m/s^2, about 0.11 s from 4.4 m/s
    assert (stop - hit) * 1e-3 == pytest.approx(v_hit / (P.gear_decel_m_s2 - P.gravity_m_s2), abs=0.003)
    assert min(az) >= -P.gear_decel_m_s2 - 1e-9  # never harder than the gear allows
    assert all(v == 0.0 for v in vz[stop:])  # then at rest, no bounce


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_takes_off_when_thrust_exceeds_weight(integrator: str) -> None:
    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    traj = run_open_loop(sim, (1.2 * UH,) * 4, 1.5)
    assert traj[-1].position_ned_m[2] < -0.3
    assert abs(traj[-1].position_ned_m[0]) < 1e-9 and abs(traj[-1].position_ned_m[1]) < 1e-9
    assert not sim.on_ground


# ------------------------------------------------------------------------------ wind


def test_mean_wind_pushes_the_vehicle_downwind() -> None:
    sim = Simulator(SimulatorConfig(wind_ned_m_s=(0.0, 3.0, 0.0), sensor_noise=False))
    sim.reset((0.0, 0.0, -10.0), rotor_speed_rad_s=P.hover_omega_rad_s)
    traj = run_open_loop(sim, (UH,) * 4, 2.0)
    assert traj[-1].velocity_ned_m_s[1] > 0.3
    assert abs(traj[-1].velocity_ned_m_s[0]) < 1e-9


def test_gusts_have_the_requested_statistics_and_are_seeded() -> None:
    w1 = Wind((1.0, 0.0, 0.0), gust_sigma_m_s=0.8, gust_tau_s=0.5, seed=3)
    xs = [w1.step(0.01)[0] for _ in range(50000)]  # 500 s, 1000 correlation times
    mean = sum(xs) / len(xs)
    std = math.sqrt(sum((x - mean) ** 2 for x in xs) / len(xs))
    assert mean == pytest.approx(1.0, abs=0.15)
    assert std == pytest.approx(0.8, rel=0.15)
    w2 = Wind((1.0, 0.0, 0.0), gust_sigma_m_s=0.8, gust_tau_s=0.5, seed=3)
    assert [w2.step(0.01)[0] for _ in range(100)] == xs[:100]
    assert Wind((1.0, 2.0, 3.0)).step(0.01) == (1.0, 2.0, 3.0)  # no gusts -> the mean


def test_gusts_are_the_gauss_markov_recursion_on_random_gauss_exactly() -> None:
    """Wind.step draws its normals inline (Box-Muller pairs with gauss's cached second value): the
    numbers must be the very ones three ``random.gauss(0, 1)`` calls per step give."""
    import random

    sigma, tau, dt = (0.8, 0.5, 0.3), 0.7, 0.004
    wind = Wind((1.0, -2.0, 0.5), gust_sigma_m_s=sigma, gust_tau_s=tau, seed="x")
    ref = random.Random("mavfc-sim:x:wind")
    a = math.exp(-dt / tau)
    b = [s * math.sqrt(1.0 - a * a) for s in sigma]
    g = [0.0, 0.0, 0.0]
    for _ in range(301):  # an odd count of draws per step: both cache states, many times
        g = [a * g[i] + b[i] * ref.gauss(0.0, 1.0) for i in range(3)]
        assert wind.step(dt) == (1.0 + g[0], -2.0 + g[1], 0.5 + g[2])


# ------------------------------------------------------------------------------ dependency rules


def _imported_modules(path: str) -> set[str]:
    import ast
    from pathlib import Path

    import sim

    tree = ast.parse((Path(sim.__file__).parent / path).read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names


def test_plant_imports_nothing_from_mavfc() -> None:
    assert not any(m.split(".")[0] == "mavfc" for m in _imported_modules("dynamics.py"))


@pytest.mark.parametrize("path", ["sensors.py", "sitl.py", "vehicle.py"])
def test_sim_uses_only_the_allowed_mavfc_modules(path: str) -> None:
    allowed = {"mavfc.hal.base", "mavfc.frames", "mavfc.msgs"}
    assert {m for m in _imported_modules(path) if m.split(".")[0] == "mavfc"} <= allowed


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_tilted_touchdown_levels_with_a_rotation_the_gyro_reads(integrator: str) -> None:
    """Touching down tilted (the hover tilt in wind), the airframe rocks level within tens of
    milliseconds, and the body rates over it are the rotation: an estimator integrating the gyro
    ends level too (snapped level in one step, it kept the tilt and read the gravity as motion)."""
    from mavfc.frames import euler_from_q, q_from_euler, q_mul

    sim = Simulator(SimulatorConfig(integrator=integrator, sensor_noise=False))
    sim.reset((0.0, 0.0, -0.02), velocity_ned=(0.0, 0.0, 0.4))
    q0 = q_from_euler(math.radians(4.0), math.radians(-2.5), 1.0)
    sim.state.q_wxyz = q0
    traj = run_open_loop(sim, (0.0, 0.0, 0.0, 0.0), 0.3, armed=False)
    roll, pitch, yaw = euler_from_q(traj[-1].q_wxyz)
    assert abs(roll) < 1e-9 and abs(pitch) < 1e-9 and yaw == pytest.approx(1.0, abs=0.01)
    t_level = next(i for i, t in enumerate(traj) if t.q_wxyz[1] == 0.0 == t.q_wxyz[2]) * 1e-3
    assert t_level < 0.1
    # the truth's body rates, integrated from the tilted attitude, give the level one
    q = q0
    for t in traj[1:]:
        wx, wy, wz = t.rates_frd_rad_s
        a = math.sqrt(wx * wx + wy * wy + wz * wz) * 1e-3
        if a > 0.0:
            s = math.sin(0.5 * a) / (a / 1e-3)
            q = q_mul(q, (math.cos(0.5 * a), wx * s, wy * s, wz * s))
    r, p, _ = euler_from_q(q)
    assert abs(math.degrees(r)) < 0.05 and abs(math.degrees(p)) < 0.05
