"""Unit tests for mavfc.lib.madgwick (NED/FRD Madgwick AHRS)."""

from __future__ import annotations

import math
import random
import struct

import pytest

import mavfc.lib.madgwick as madgwick_module
from mavfc.frames import GRAVITY_M_S2 as G
from mavfc.frames import (
    Quat,
    Vec3,
    euler_from_q,
    q_from_euler,
    q_mul,
    q_normalize,
    q_rotate,
    q_rotate_inv,
    wrap_pi,
)
from mavfc.kernels import is_compiled
from mavfc.lib.madgwick import AHRS_FILTERS, Ahrs, Madgwick

EXACT = 1e-12
DT = 0.002  # 500 Hz
CONVERGED_DEG = 0.05  # steady tilt error, noise-free
TEN_DEG = math.radians(10.0)
MAG_NED: Vec3 = (0.21, 0.0, 0.42)  # gauss, a mid-latitude field: north and down
ACCEL_NOISE = 0.06  # m/s^2 per sample: MPU-6050 400 ug/rtHz over a ~250 Hz band
BIAS = 0.02  # rad/s


def _specific_force(q: Quat, a_lin_ned: Vec3 = (0.0, 0.0, 0.0)) -> Vec3:
    """What an ideal accelerometer reads: R^T (a - g), g = (0, 0, +G) in NED."""
    return q_rotate_inv(q, (a_lin_ned[0], a_lin_ned[1], a_lin_ned[2] - G))


def _integrate(q: Quat, w: Vec3, dt: float) -> Quat:
    wx, wy, wz = w
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    if n == 0.0:
        return q
    s = math.sin(0.5 * n * dt) / n
    return q_normalize(q_mul(q, (math.cos(0.5 * n * dt), wx * s, wy * s, wz * s)))


def _run_static(f: Madgwick, q_true: Quat, seconds: float, gyro: Vec3 = (0.0, 0.0, 0.0),
                noise: float = 0.0, seed: int = 1, marg: bool = False) -> list[Vec3]:
    """Feed a vehicle at rest at q_true; return the Euler estimate of every step."""
    rng = random.Random(seed)
    fx, fy, fz = _specific_force(q_true)
    mag = q_rotate_inv(q_true, MAG_NED)
    out = []
    for _ in range(int(seconds / DT)):
        a = (fx + rng.gauss(0.0, noise), fy + rng.gauss(0.0, noise), fz + rng.gauss(0.0, noise)) if noise \
            else (fx, fy, fz)
        if marg:
            f.update_marg(gyro, a, mag, DT)
        else:
            f.update_imu(gyro, a, DT)
        out.append(euler_from_q(f.q))
    return out


def test_registry_and_protocol():
    assert AHRS_FILTERS == {"madgwick": Madgwick}
    assert isinstance(Madgwick(), Ahrs)


def test_all_zero_input_keeps_identity_no_nan():
    # GIVEN a fresh filter / WHEN gyro and accel are all zero (accel missing) / THEN identity, no NaN
    f = Madgwick(beta=0.1, zeta=0.05)
    for _ in range(100):
        f.update_imu((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
        f.update_marg((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    assert f.q == (1.0, 0.0, 0.0, 0.0)
    assert f.rates == (0.0, 0.0, 0.0)
    assert f.gyro_bias == (0.0, 0.0, 0.0)


def test_level_at_rest_stays_identity():
    # GIVEN level at rest: the accelerometer reads (0, 0, -g) in FRD
    f = Madgwick(beta=0.1, zeta=0.02)
    # WHEN 2 s of updates / THEN q stays identity (the NED objective is zero there)
    for _ in range(1000):
        f.update_imu((0.0, 0.0, 0.0), (0.0, 0.0, -G), DT)
    assert f.q == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=EXACT)


@pytest.mark.parametrize(("roll", "pitch"), [(TEN_DEG, 0.0), (0.0, TEN_DEG), (-TEN_DEG, 0.0),
                                             (0.0, -TEN_DEG), (0.3, -0.2)])
def test_imu_converges_to_true_tilt_with_correct_signs(roll, pitch):
    # GIVEN a vehicle at rest at (roll, pitch): +roll = right side down, +pitch = nose up
    f = Madgwick(beta=0.1)
    q_true = q_from_euler(roll, pitch, 0.0)
    # WHEN the filter starts level and runs 5 s
    est = _run_static(f, q_true, 5.0)
    r, p, _ = est[-1]
    # THEN it converges to the same signed angles
    assert math.degrees(r - roll) == pytest.approx(0.0, abs=CONVERGED_DEG)
    assert math.degrees(p - pitch) == pytest.approx(0.0, abs=CONVERGED_DEG)


def test_right_side_down_accelerometer_reading_is_as_assumed():
    # GIVEN roll +10 deg (right side down) / THEN gravity pulls towards +y body: accel_y = -g sin(roll)
    ax, ay, az = _specific_force(q_from_euler(TEN_DEG, 0.0, 0.0))
    assert (ax, ay, az) == pytest.approx((0.0, -G * math.sin(TEN_DEG), -G * math.cos(TEN_DEG)), abs=1e-9)


def test_gyro_integration_sign_frd():
    # GIVEN no usable accelerometer (zero) / WHEN the body rolls at +1 rad/s for 0.5 s
    f = Madgwick(beta=0.1)
    for _ in range(250):
        f.update_imu((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), DT)
    # THEN the estimated roll is +0.5 rad (gyro-only integration, FRD body rates)
    r, p, y = euler_from_q(f.q)
    euler_integration_tol = 1e-6  # first-order quaternion integration + renormalisation
    assert r == pytest.approx(0.5, abs=euler_integration_tol)
    assert p == pytest.approx(0.0, abs=1e-12)
    assert y == pytest.approx(0.0, abs=1e-12)
    assert f.rates == (1.0, 0.0, 0.0)
    assert not f.accel_used


def test_tracks_a_rotating_vehicle():
    # GIVEN a vehicle rotating at constant body rates with a perfect IMU
    f = Madgwick(beta=0.1)
    q_true = q_from_euler(0.2, -0.1, 0.5)
    f.reset(q_true)
    w = (0.3, -0.2, 0.1)
    worst = 0.0
    # WHEN tracked for 10 s / THEN the tilt error stays tiny (gyro and accel agree)
    for _ in range(5000):
        q_true = _integrate(q_true, w, DT)
        f.update_imu(w, _specific_force(q_true), DT)
        rt, pt, _ = euler_from_q(q_true)
        re, pe, _ = euler_from_q(f.q)
        worst = max(worst, abs(wrap_pi(re - rt)), abs(pe - pt))
    tracking_deg = 0.1
    assert math.degrees(worst) < tracking_deg


def test_marg_converges_heading():
    # GIVEN a vehicle at rest yawed 30 deg (nose towards north-east), tilted a little
    q_true = q_from_euler(0.1, -0.05, math.radians(30.0))
    f = Madgwick(beta=0.2)
    # WHEN MARG updates run for 10 s from identity
    est = _run_static(f, q_true, 10.0, marg=True)
    r, p, y = est[-1]
    # THEN roll, pitch and yaw converge (yaw relative to magnetic north, NED)
    marg_tol_deg = 0.1
    assert math.degrees(y) == pytest.approx(30.0, abs=marg_tol_deg)
    assert math.degrees(r) == pytest.approx(math.degrees(0.1), abs=marg_tol_deg)
    assert math.degrees(p) == pytest.approx(math.degrees(-0.05), abs=marg_tol_deg)


def _ned_objective(q: Quat, accel: Vec3, mag: Vec3 | None) -> float:
    """The objective written directly in NED terms (not via the negated-accelerometer shortcut):
    |R^T (0, 0, -1) - a_hat|^2 (+ |R^T b - m_hat|^2 with b = (|h_xy|, 0, h_z), h = R m_hat at the
    linearisation point, held constant as in the paper's derivation)."""
    w, x, y, z = q
    an = math.sqrt(sum(v * v for v in accel))
    a = [v / an for v in accel]
    rt_down = (-2.0 * (x * z - w * y), -2.0 * (w * x + y * z), -(1.0 - 2.0 * (x * x + y * y)))
    total = sum((rt_down[i] - a[i]) ** 2 for i in range(3))
    if mag is not None:
        total += _mag_term(q, mag)
    return total


_B_REF: list[Vec3] = []


def _mag_term(q: Quat, mag: Vec3) -> float:
    mn = math.sqrt(sum(v * v for v in mag))
    m = [v / mn for v in mag]
    bx, _, bz = _B_REF[0]
    rtb = q_rotate_inv(q, (bx, 0.0, bz))
    return sum((rtb[i] - m[i]) ** 2 for i in range(3))


def _tangent_unit(v, q) -> list[float]:
    d = sum(a * b for a, b in zip(v, q))
    t = [a - d * b for a, b in zip(v, q)]
    n = math.sqrt(sum(c * c for c in t))
    return [c / n for c in t]


@pytest.mark.parametrize("marg", [False, True])
def test_gradient_step_is_the_gradient_of_the_ned_objective(marg):
    # GIVEN an estimate away from the truth and one IMU (MARG) sample
    q_est = q_normalize((0.99, 0.1, 0.05, -0.1))
    q_true = q_from_euler(0.3, 0.1, -0.5)
    accel = _specific_force(q_true)
    mag = q_rotate_inv(q_true, MAG_NED)
    mn = math.sqrt(sum(v * v for v in mag))
    h = q_rotate(q_est, tuple(v / mn for v in mag))
    _B_REF[:] = [(math.hypot(h[0], h[1]), 0.0, h[2])]
    # WHEN the filter takes one tiny step (its direction is -beta * s_hat, projected on |q| = 1)
    f = Madgwick(beta=1.0)
    f.reset(q_est)
    step = 1e-7
    if marg:
        f.update_marg((0.0, 0.0, 0.0), accel, mag, step)
    else:
        f.update_imu((0.0, 0.0, 0.0), accel, step)
    moved = [-(a - b) / step for a, b in zip(f.q, q_est)]
    # THEN it points along the numerical gradient of the NED objective (tangent to the sphere)
    eps = 1e-7
    grad = []
    for i in range(4):
        hi = list(q_est)
        lo = list(q_est)
        hi[i] += eps
        lo[i] -= eps
        grad.append((_ned_objective(tuple(hi), accel, mag if marg else None)
                     - _ned_objective(tuple(lo), accel, mag if marg else None)) / (2 * eps))
    direction_tol = 1e-5
    assert _tangent_unit(moved, q_est) == pytest.approx(_tangent_unit(grad, q_est), abs=direction_tol)


def test_marg_large_heading_error_converges_quickly():
    # GIVEN tilt aligned from the accelerometer but the heading 115 deg off (no magnetometer at init)
    att = (0.3, 0.2, -2.0)
    q_true = q_from_euler(*att)
    f = Madgwick(beta=0.1)
    f.init_from_accel(_specific_force(q_true))
    # WHEN MARG runs for 20 s
    est = _run_static(f, q_true, 20.0, marg=True)
    # THEN the heading is within 1 deg after 15 s and the attitude converges exactly. (The
    # reference C code's half-magnitude earth field left a residual at the optimum; the
    # normalised step was then mostly along q, and this case was still 3 deg off after 40 s.)
    t_1deg = next(k * DT for k, e in enumerate(est) if abs(wrap_pi(e[2] - att[2])) < math.radians(1.0))
    assert t_1deg < 15.0
    r, p, y = est[-1]
    assert math.degrees(abs(r - att[0])) < CONVERGED_DEG
    assert math.degrees(abs(p - att[1])) < CONVERGED_DEG
    assert math.degrees(abs(wrap_pi(y - att[2]))) < CONVERGED_DEG


def test_marg_zero_magnetometer_falls_back_to_imu():
    # GIVEN two filters / WHEN one gets MARG with a zero mag, the other IMU / THEN identical
    a = Madgwick()
    b = Madgwick()
    acc = _specific_force(q_from_euler(0.2, 0.1, 0.0))
    for _ in range(100):
        a.update_marg((0.01, 0.0, 0.0), acc, (0.0, 0.0, 0.0), DT)
        b.update_imu((0.01, 0.0, 0.0), acc, DT)
    assert a.q == b.q


def test_init_from_accel_aligns_immediately():
    # GIVEN one sample at roll 10 deg, pitch -20 deg, yaw 40 deg
    q_true = q_from_euler(TEN_DEG, -2 * TEN_DEG, 4 * TEN_DEG)
    f = Madgwick()
    # WHEN aligned from accel only / THEN roll and pitch exact, yaw kept (0)
    f.init_from_accel(_specific_force(q_true))
    r, p, y = euler_from_q(f.q)
    assert (r, p, y) == pytest.approx((TEN_DEG, -2 * TEN_DEG, 0.0), abs=1e-9)
    # WHEN aligned with the magnetometer too / THEN the heading as well
    f.init_from_accel(_specific_force(q_true), q_rotate_inv(q_true, MAG_NED))
    assert euler_from_q(f.q) == pytest.approx((TEN_DEG, -2 * TEN_DEG, 4 * TEN_DEG), abs=1e-9)
    # AND an unusable sample changes nothing
    before = f.q
    f.init_from_accel((0.0, 0.0, 0.0))
    assert f.q == before


def test_q_setter_hands_over_attitude():
    # GIVEN a filter / WHEN an attitude is handed over (strategy swap) / THEN it is used, normalised
    f = Madgwick()
    f.q = (2.0, 0.0, 0.0, 0.0)
    assert f.q == (1.0, 0.0, 0.0, 0.0)
    q = q_from_euler(0.1, 0.2, 0.3)
    f.q = q
    assert f.q == pytest.approx(q, abs=EXACT)


def _mean_tilt_error_deg(zeta: float, beta: float) -> tuple[float, float, Vec3]:
    """Level vehicle at rest, gyro bias (BIAS, -BIAS, BIAS), seeded accelerometer noise.
    Returns (mean roll error, mean pitch error) over the last 10 s of 40 s, and the bias estimate."""
    f = Madgwick(beta=beta, zeta=zeta)
    est = _run_static(f, (1.0, 0.0, 0.0, 0.0), 40.0, gyro=(BIAS, -BIAS, BIAS), noise=ACCEL_NOISE, seed=7)
    tail = est[-int(10.0 / DT):]
    mr = math.degrees(sum(e[0] for e in tail) / len(tail))
    mp = math.degrees(sum(e[1] for e in tail) / len(tail))
    return mr, mp, f.gyro_bias


def test_gyro_bias_estimation_removes_steady_tilt_error():
    # GIVEN a 0.02 rad/s gyro bias on every axis and MPU-6050-like accelerometer noise
    beta = 0.033
    # WHEN the filter runs without bias estimation
    r0, p0, _ = _mean_tilt_error_deg(0.0, beta)
    # THEN there is a steady tilt offset (the noisy gradient acts like a proportional correction)
    offset_deg = 0.1
    assert abs(r0) > offset_deg and abs(p0) > offset_deg
    # WHEN bias estimation is on (zeta > 0)
    r1, p1, bias = _mean_tilt_error_deg(0.02, beta)
    # THEN the steady roll/pitch error is ~0 and the observable bias (x, y when level) is learned
    assert abs(r1) < CONVERGED_DEG and abs(p1) < CONVERGED_DEG
    bias_tol = 0.002  # rad/s
    assert bias[0] == pytest.approx(BIAS, abs=bias_tol)
    assert bias[1] == pytest.approx(-BIAS, abs=bias_tol)
    # AND the reported rates are the bias-corrected gyro
    f = Madgwick(zeta=0.02)
    f.set_gyro_bias((0.01, 0.0, -0.01))
    f.update_imu((0.01, 0.0, 0.0), (0.0, 0.0, -G), DT)
    assert f.rates == pytest.approx((0.0, 0.0, 0.01), abs=1e-4)


def test_bias_estimation_in_marg_learns_all_three_axes():
    # GIVEN MARG (heading observable) and a bias on every axis, noise-free
    f = Madgwick(beta=0.1, zeta=0.05)
    q_true = q_from_euler(0.05, 0.02, 0.3)
    f.reset(q_true)
    _run_static(f, q_true, 30.0, gyro=(BIAS, -BIAS, BIAS), marg=True)
    # WHEN / THEN the yaw-axis bias is learned too
    assert f.gyro_bias == pytest.approx((BIAS, -BIAS, BIAS), abs=0.002)


def _accelerating_run(compensate: bool) -> float:
    """Vehicle rolled 5 deg and accelerating east at g tan(5 deg) (coordinated: the accelerometer
    sees only thrust, straight down the body z axis). Returns the estimated roll (deg)."""
    tilt = math.radians(5.0)
    q_true = q_from_euler(tilt, 0.0, 0.0)
    a_lin = (0.0, G * math.tan(tilt), 0.0)
    acc = _specific_force(q_true, a_lin)
    f = Madgwick(beta=0.1)
    f.reset(q_true)
    for _ in range(int(5.0 / DT)):
        f.update_imu((0.0, 0.0, 0.0), acc, DT, accel_comp_ned=a_lin if compensate else (0.0, 0.0, 0.0))
    return math.degrees(euler_from_q(f.q)[0])


def test_linear_acceleration_compensation():
    # GIVEN the accelerometer in a 5 deg banked acceleration reads pure -z body
    ax, ay, az = _specific_force(q_from_euler(math.radians(5.0), 0.0, 0.0),
                                 (0.0, G * math.tan(math.radians(5.0)), 0.0))
    assert (ax, ay) == pytest.approx((0.0, 0.0), abs=1e-9)
    # WHEN uncompensated / THEN the estimate is pulled to level (~0 deg)
    assert _accelerating_run(False) == pytest.approx(0.0, abs=0.1)
    # WHEN the known NED acceleration is passed / THEN the true 5 deg is kept
    assert _accelerating_run(True) == pytest.approx(5.0, abs=CONVERGED_DEG)


def test_compensation_subtracts_the_linear_acceleration_rotated_into_the_body():
    # GIVEN an estimate, a raw accelerometer sample and a known NED linear acceleration
    q_est = q_from_euler(0.3, -0.4, 1.1)
    a_lin = (1.0, -2.0, 0.5)
    raw = _specific_force(q_from_euler(0.35, -0.45, 1.0), a_lin)
    comp = Madgwick(beta=0.5)
    comp.reset(q_est)
    manual = Madgwick(beta=0.5)
    manual.reset(q_est)
    # WHEN one filter compensates and the other is fed raw - R_est^T a_lin (frames helper)
    comp.update_imu((0.0, 0.0, 0.0), raw, DT, accel_comp_ned=a_lin)
    manual.update_imu((0.0, 0.0, 0.0), tuple(r - c for r, c in zip(raw, q_rotate_inv(q_est, a_lin))), DT)
    # THEN they take the same step
    assert comp.q == pytest.approx(manual.q, abs=1e-12)
    # AND at the exact attitude the compensated sample leaves q where it is
    exact = Madgwick(beta=0.5)
    exact.reset(q_est)
    exact.update_imu((0.0, 0.0, 0.0), _specific_force(q_est, a_lin), DT, accel_comp_ned=a_lin)
    assert exact.q == pytest.approx(q_est, abs=1e-9)


def test_accel_norm_gate_rejects_high_g():
    # GIVEN a level filter and a 1.5 g reading pointing 30 deg off (a climb transient)
    f = Madgwick(beta=0.5, accel_reject_frac=0.25)
    bogus = q_rotate(q_from_euler(0.5, 0.0, 0.0), (0.0, 0.0, -1.5 * G))
    for _ in range(500):
        f.update_imu((0.0, 0.0, 0.0), bogus, DT)
    # WHEN / THEN the accelerometer is ignored: still level
    assert f.q == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=EXACT)
    assert not f.accel_used
    # AND with the gate off the same reading tilts the estimate
    f.set_accel_reject(0.0)
    for _ in range(500):
        f.update_imu((0.0, 0.0, 0.0), bogus, DT)
    assert abs(euler_from_q(f.q)[0]) > 0.1
    assert f.accel_used


@pytest.mark.parametrize("dt", [0.0, -DT, math.nan, math.inf])
def test_invalid_dt_ignored(dt):
    f = Madgwick()
    f.reset(q_from_euler(0.1, 0.2, 0.3))
    before = f.q
    f.update_imu((1.0, 1.0, 1.0), (0.0, 0.0, -G), dt)
    f.update_marg((1.0, 1.0, 1.0), (0.0, 0.0, -G), MAG_NED, dt)
    assert f.q == before


def test_non_finite_gyro_or_accel_never_poison_q():
    f = Madgwick(zeta=0.01)
    f.update_imu((math.nan, 0.0, 0.0), (0.0, 0.0, -G), DT)
    assert f.q == (1.0, 0.0, 0.0, 0.0)
    f.update_imu((0.1, 0.0, 0.0), (math.nan, 0.0, -G), DT)  # gyro-only step
    assert all(math.isfinite(v) for v in f.q)
    assert euler_from_q(f.q)[0] == pytest.approx(0.1 * DT, abs=1e-12)
    f.update_marg((0.0, 0.0, 0.0), (0.0, 0.0, -G), (math.inf, 0.0, 0.0), DT)
    assert all(math.isfinite(v) for v in f.q)


def test_invalid_gains_rejected():
    with pytest.raises(ValueError):
        Madgwick(beta=-0.1)
    with pytest.raises(ValueError):
        Madgwick(zeta=math.nan)


def _fresh(v: tuple[float, ...]) -> tuple[float, ...]:
    """An equal tuple of new float objects, same bits (-0.0 stays -0.0)."""
    return tuple(struct.unpack("d", struct.pack("d", x))[0] for x in v)


def test_updates_return_the_attitude():
    # (==, not is: the compiled kernel keeps the attitude unboxed and hands out equal copies)
    f = Madgwick(beta=0.1, zeta=0.01)
    assert f.update_imu((0.01, 0.0, 0.0), (0.0, 0.0, -G), DT) == f.q
    assert f.update_marg((0.0, 0.02, 0.0), (0.0, 0.0, -G), MAG_NED, DT) == f.q
    assert f.update_marg((0.0, 0.0, 0.0), (0.0, 0.0, -G), (0.0, 0.0, 0.0), DT) == f.q  # IMU fallback
    q = f.q
    assert f.update_imu((0.0, 0.0, 0.0), (0.0, 0.0, -G), -1.0) == f.q == q  # ignored step


def test_marg_reusing_a_magnetometer_sample_is_exactly_a_fresh_copy():
    # GIVEN two filters fed the same noisy samples, one the very same magnetometer tuple for five
    # steps (the magnetometer is slower than the gyro), the other an equal new tuple every step
    # and its kept magnetometer forgotten before each step (white box: it always normalises
    # afresh), with the field changing between samples (and once to zero: the IMU fallback)
    rng = random.Random(4)
    a, b = Madgwick(beta=0.1, zeta=0.02), Madgwick(beta=0.1, zeta=0.02)
    q_true = q_from_euler(0.2, -0.1, 1.0)
    for k in range(200):
        if k % 5 == 0:
            mag = (0.0, 0.0, 0.0) if k == 100 else tuple(m + rng.gauss(0.0, 0.01)
                                                        for m in q_rotate_inv(q_true, MAG_NED))
        gyro = (rng.gauss(0.0, 0.01), rng.gauss(0.0, 0.01), rng.gauss(0.0, 0.01))
        acc = tuple(x + rng.gauss(0.0, ACCEL_NOISE) for x in _specific_force(q_true))
        a.update_marg(gyro, acc, mag, DT)
        b._mag_in = None
        b.update_marg(gyro, acc, _fresh(mag), DT)
        # THEN the estimates are bit-identical at every step
        assert a.q == b.q and a.gyro_bias == b.gyro_bias and a.rates == b.rates


def test_marg_magnetometer_list_changed_in_place_is_read_again():
    # GIVEN a caller that passes one list and changes it in place between updates
    a, b = Madgwick(beta=0.1), Madgwick(beta=0.1)
    mag = [0.21, 0.0, 0.42]
    if is_compiled(madgwick_module):  # the compiled kernel refuses what is not a 3-tuple outright
        with pytest.raises(TypeError):
            a.update_marg((0.0, 0.0, 0.0), (0.0, 0.0, -G), mag, DT)  # type: ignore[arg-type]
        return
    for k in range(10):
        mag[1] = 0.01 * k
        a.update_marg((0.0, 0.0, 0.0), (0.0, 0.0, -G), mag, DT)  # type: ignore[arg-type]
        b.update_marg((0.0, 0.0, 0.0), (0.0, 0.0, -G), tuple(mag), DT)
    # THEN each update used the list's current values
    assert a.q == b.q
