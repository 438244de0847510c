"""Position estimator maths (mavfc.lib.position_estimator) against a point vehicle with known truth.

The feed mimics the flight stack: kinematic acceleration (NED) at 250 Hz, baro at 50 Hz, GPS at
10 Hz stamped on *arrival*, 0.12 s after the measurement (as sim/sensors.py delivers it)."""

from __future__ import annotations

import math
import random
from collections.abc import Callable

import pytest

from mavfc.lib.position_estimator import POSITION_ESTIMATORS, PositionEstimator, PositionKF
from mavfc.lib.position_kf_state import PositionKfConfig

Vec3 = tuple[float, float, float]
Traj = Callable[[float], tuple[Vec3, Vec3, Vec3]]  # t -> (position, velocity, acceleration), NED
ALT0 = 488.0
IMU_US = 4000


def _still(p: Vec3 = (0.0, 0.0, 0.0)) -> Traj:
    return lambda t: (p, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def _line(v: float) -> Traj:
    return lambda t: ((v * t, 0.0, -2.0), (v, 0.0, 0.0), (0.0, 0.0, 0.0))


def _circle(r: float = 2.0, w: float = 1.0) -> Traj:
    def f(t: float) -> tuple[Vec3, Vec3, Vec3]:
        c, s = math.cos(w * t), math.sin(w * t)
        return ((r * c, r * s, -2.0 - 0.5 * s), (-r * w * s, r * w * c, -0.5 * w * c),
                (-r * w * w * c, -r * w * w * s, 0.5 * w * w * s))
    return f


class World:
    """Truth + sensors + the filter, stepped together. Hooks may alter a GPS or baro sample."""

    def __init__(self, traj: Traj, kf: PositionKF | None = None, seed: int = 0, acc_sigma: float = 0.0,
                 acc_bias: Vec3 = (0.0, 0.0, 0.0), gps_sigma: float = 0.0, baro_sigma: float = 0.0,
                 gps_delay_s: float = 0.12) -> None:
        self.traj, self.kf = traj, kf or PositionKF()
        self.rng = random.Random(seed)
        self.acc_sigma, self.acc_bias = acc_sigma, acc_bias
        self.gps_sigma, self.baro_sigma = gps_sigma, baro_sigma
        self.delay_s = gps_delay_s
        self.k = 0
        self.gps_hook: Callable[[float, list[float]], list[float] | None] = lambda t, g: g
        self.baro_hook: Callable[[float, float], float] = lambda t, b: b
        self.log: list[tuple[float, Vec3, Vec3]] = []  # (t, truth, estimate)

    def run(self, seconds: float) -> World:
        g = self.rng.gauss
        for _ in range(int(round(seconds * 1e6 / IMU_US))):
            self.k += 1
            t_us = self.k * IMU_US
            t = t_us * 1e-6
            p, _, a = self.traj(t)
            acc = tuple(a[i] + self.acc_bias[i] + self.acc_sigma * g(0.0, 1.0) for i in range(3))
            self.kf.predict(t_us, acc)  # type: ignore[arg-type]
            if self.k % 5 == 0:
                alt = ALT0 - p[2] + self.baro_sigma * g(0.0, 1.0)
                self.kf.fuse_baro(t_us, self.baro_hook(t, alt))
            if self.k % 25 == 0:
                pm, vm, _ = self.traj(t - self.delay_s)
                s = self.gps_sigma
                fix = [pm[0] + s * g(0.0, 1.0), pm[1] + s * g(0.0, 1.0), ALT0 - pm[2] + 2 * s * g(0.0, 1.0),
                       vm[0] + s * g(0.0, 1.0), vm[1] + s * g(0.0, 1.0), vm[2] + s * g(0.0, 1.0)]
                out = self.gps_hook(t, fix)
                if out is not None:
                    self.kf.fuse_gps(t_us, out[0], out[1], out[2], (out[3], out[4], out[5]))
            self.log.append((t, p, self.kf.position))
        return self

    def errors(self, axis: int, since_s: float = 0.0) -> list[float]:
        """Estimate minus truth. Height is compared relative to the boot height: with a baro start
        the estimator's height origin is where the vehicle booted (horizontally the feed passes
        world north/east, so there the frames coincide)."""
        z0 = self.traj(0.0)[0][2] if axis == 2 and self.kf.baro_offset_m != 0.0 else 0.0
        return [e[axis] - (tr[axis] - z0) for t, tr, e in self.log if t >= since_s]


def _rms(v: list[float]) -> float:
    return math.sqrt(sum(x * x for x in v) / len(v))


# ------------------------------------------------------------------------------------------ basics


def test_registry_and_protocol():
    assert "kf" in POSITION_ESTIMATORS
    assert isinstance(POSITION_ESTIMATORS["kf"](), PositionEstimator)


def test_zero_input_stays_exactly_at_zero():
    w = World(_still()).run(10.0)
    kf = w.kf
    assert kf.position == (0.0, 0.0, 0.0) and kf.velocity == (0.0, 0.0, 0.0)
    assert kf.acceleration == (0.0, 0.0, 0.0) and kf.accel_bias == (0.0, 0.0, 0.0)
    assert kf.xy_valid and kf.z_valid and kf.ref_alt_amsl_m == ALT0
    assert kf.gps_pos_rejects == kf.gps_vel_rejects == kf.baro_rejects == kf.xy_resets == 0


def test_nothing_before_data_then_flags_follow_the_aids():
    kf = PositionKF(PositionKfConfig(noaid_timeout_s=1.0))
    assert not kf.initialised and not kf.xy_valid and not kf.z_valid
    kf.predict(0, (0.0, 0.0, 0.0))
    kf.fuse_baro(0, ALT0)
    assert kf.initialised and kf.z_valid and not kf.xy_valid  # height from the baro, no fix yet
    assert math.isnan(kf.ref_alt_amsl_m)
    w = World(_still(), kf)
    w.run(1.0)
    assert kf.xy_valid and kf.z_valid and kf.ref_alt_amsl_m == pytest.approx(ALT0, abs=1e-9)
    w.gps_hook = lambda t, g: None  # GPS lost: dead reckoning, then honestly invalid
    w.run(0.9)
    assert kf.xy_valid
    w.run(0.3)
    assert not kf.xy_valid and kf.z_valid  # the baro still holds the height


# ------------------------------------------------------------------------------------------ convergence


def test_converges_to_a_constant_gps_position_and_learns_the_accel_bias():
    bias = (0.15, -0.1, 0.05)
    w = World(_still((3.0, -2.0, -1.0)), acc_sigma=0.06, acc_bias=bias, gps_sigma=0.01, baro_sigma=0.1)
    w.run(30.0)
    kf = w.kf
    for i in range(3):
        assert _rms(w.errors(i, 20.0)) < (0.01 if i < 2 else 0.03), i  # the height: 0.1 m of baro noise
        assert abs(kf.accel_bias[i] - bias[i]) < 0.03, i
        assert abs(kf.velocity[i]) < 0.03
    assert kf.xy_valid and kf.z_valid


def test_tracks_a_manoeuvring_vehicle_with_noisy_sensors():
    w = World(_circle(), acc_sigma=0.06, acc_bias=(0.02, -0.02, 0.02), gps_sigma=0.01, baro_sigma=0.1)
    w.run(20.0)
    assert _rms(w.errors(0, 5.0)) < 0.02 and _rms(w.errors(1, 5.0)) < 0.02
    assert _rms(w.errors(2, 5.0)) < 0.05
    assert w.kf.gps_pos_rejects == 0 and w.kf.baro_rejects == 0


# ------------------------------------------------------------------------------------------ delay


@pytest.mark.parametrize("compensate", [True, False])
def test_gps_delay_compensation_removes_the_lag(compensate: bool):
    """2 m/s with 0.12 s of GPS latency: uncompensated, the estimate trails by 0.24 m."""
    kf = PositionKF(PositionKfConfig(gps_delay_s=0.12 if compensate else 0.0))
    w = World(_line(2.0), kf, acc_sigma=0.06, gps_sigma=0.01, baro_sigma=0.1).run(10.0)
    err = w.errors(0, 5.0)
    mean = sum(err) / len(err)
    if compensate:
        assert abs(mean) < 0.01 and max(map(abs, err)) < 0.03
    else:
        assert mean == pytest.approx(-0.24, abs=0.02)


# ------------------------------------------------------------------------------------------ gating and resets


def test_gate_rejects_a_50_m_outlier():
    w = World(_still(), gps_sigma=0.01, baro_sigma=0.1).run(5.0)
    before = w.kf.position

    def outlier(t: float, g: list[float]) -> list[float]:
        return [g[0] + 50.0, *g[1:]] if abs(t - 5.5) < 1e-6 else g

    w.gps_hook = outlier
    w.run(5.0)
    kf = w.kf
    assert kf.gps_pos_rejects == 1 and kf.xy_resets == 0
    assert max(abs(e) for e in w.errors(0, 5.0)) < 0.02  # GPS noise is 1 cm
    assert abs(kf.position[0] - before[0]) < 0.02


def test_gps_jump_is_rejected_then_reset_to():
    kf = PositionKF(PositionKfConfig(reset_timeout_s=2.0))
    w = World(_still(), kf, gps_sigma=0.01, baro_sigma=0.1).run(5.0)
    w.gps_hook = lambda t, g: [g[0] + 10.0, g[1] - 5.0, *g[2:]]  # the receiver jumps and stays there
    w.run(1.9)
    assert abs(kf.position[0]) < 0.1 and kf.xy_resets == 0  # coasting on the IMU, not following yet
    w.run(1.0)
    assert kf.xy_resets == 1
    assert kf.position[0] == pytest.approx(10.0, abs=0.05) and kf.position[1] == pytest.approx(-5.0, abs=0.05)
    w.run(5.0)
    assert kf.xy_resets == 1 and kf.position[0] == pytest.approx(10.0, abs=0.03)
    assert abs(kf.position[2]) < 0.08  # the height never moved (0.1 m of baro noise)


def test_small_baro_step_is_absorbed_by_the_baro_offset():
    """+0.3 m, about 2 sigma of a baro innovation: indistinguishable from noise, so it is fused. The
    height follows the baro at first, then GPS altitude (weighted low) moves the baro offset ``c``
    at the pace EKF_BARO_B_NOISE allows: a trade-off against GPS-altitude wander."""
    w = World(_still((0.0, 0.0, -2.0)), gps_sigma=0.01, baro_sigma=0.1).run(10.0)
    c0 = w.kf.baro_offset_m
    w.baro_hook = lambda t, b: b + 0.3
    w.run(60.0)
    kf = w.kf
    ez = w.errors(2, 10.0)
    assert max(map(abs, ez)) < 0.3 + 0.1  # at worst the step plus noise: no overshoot
    assert abs(sum(ez[-2500:]) / 2500) < 0.1  # most of the step is in the offset after a minute
    assert kf.baro_offset_m - c0 == pytest.approx(-0.3, abs=0.1)
    assert kf.baro_rejects == 0 and kf.z_resets == 0


def test_large_baro_step_is_rejected_then_rereferenced_without_a_jump():
    w = World(_still((0.0, 0.0, -2.0)), gps_sigma=0.01, baro_sigma=0.1).run(10.0)
    w.baro_hook = lambda t, b: b + 5.0
    w.run(10.0)
    kf = w.kf
    assert max(map(abs, w.errors(2, 10.0))) < 0.08  # no jump: only the 0.1 m baro noise shows
    assert kf.baro_rerefs == 1 and kf.z_resets == 0
    rejected = kf.baro_rejects
    assert 90 <= rejected <= 110  # ~2 s of 50 Hz samples, then the baro is fused again
    w.run(5.0)
    assert kf.baro_rejects == rejected


def test_gps_altitude_step_never_jumps_the_height():
    w = World(_still((0.0, 0.0, -2.0)), gps_sigma=0.01, baro_sigma=0.1).run(5.0)
    w.gps_hook = lambda t, g: [g[0], g[1], g[2] + 20.0, *g[3:]]
    w.run(10.0)
    kf = w.kf
    assert max(map(abs, w.errors(2, 5.0))) < 0.08
    assert kf.gps_alt_rerefs == 1 and kf.z_resets == 0 and kf.gps_pos_rejects == 0


def test_without_baro_the_height_comes_from_gps():
    w = World(_still((1.0, 1.0, -3.0)), acc_sigma=0.06, gps_sigma=0.01)
    w.baro_hook = lambda t, b: math.nan
    w.run(10.0)
    kf = w.kf
    assert kf.z_valid and kf.ref_alt_amsl_m == pytest.approx(ALT0 + 3.0, abs=0.05)
    assert abs(kf.position[2]) < 0.05  # the origin is the first fix
    assert kf.bad_inputs == 10 * 50


# ------------------------------------------------------------------------------------------ robustness


def test_non_finite_inputs_are_ignored():
    w = World(_circle(), acc_sigma=0.06, gps_sigma=0.01, baro_sigma=0.1).run(5.0)
    kf = w.kf
    nan, inf = math.nan, math.inf
    w.gps_hook = lambda t, g: [nan, g[1], g[2], g[3], g[4], g[5]] if int(t * 10) % 3 == 0 else g
    w.baro_hook = lambda t, b: inf if int(t * 50) % 2 else b
    w.run(3.0)
    for k in range(20):  # non-finite accelerometer samples: the last good one is held
        kf.predict((w.k + 1 + k) * IMU_US, (nan, 0.0, inf))
    w.k += 20
    w.gps_hook = lambda t, g: g
    w.baro_hook = lambda t, b: b
    w.run(3.0)
    assert kf.bad_inputs > 100 and kf.divergences == 0
    assert all(math.isfinite(v) for v in (*kf.position, *kf.velocity, *kf.acceleration))
    assert _rms(w.errors(0, 10.0)) < 0.05 and _rms(w.errors(2, 10.0)) < 0.1
    # fixes before any prediction have no time base and are dropped
    fresh = PositionKF()
    fresh.fuse_gps(0, 0.0, 0.0, ALT0, (0.0, 0.0, 0.0))
    fresh.fuse_baro(0, ALT0)
    assert not fresh.initialised


def test_covariance_stays_symmetric_and_positive():
    w = World(_circle(), acc_sigma=0.06, gps_sigma=0.01, baro_sigma=0.1).run(10.0)
    for cov in (w.kf._ph, w.kf._pv):
        P = cov.P
        for i in range(cov.n):
            assert P[i][i] > 0.0
            for j in range(cov.n):
                assert P[i][j] == pytest.approx(P[j][i], rel=1e-9, abs=1e-15)
    (vx, vy, vz), _ = w.kf.variances()
    assert vx == vy and 0.0 < vx < 0.3 ** 2 and 0.0 < vz < 0.15 ** 2


def test_acceleration_for_the_ahrs_removes_a_share_of_the_horizontal_bias():
    bias = (0.2, -0.1, 0.05)
    kf = PositionKF(PositionKfConfig(acc_bias_feed=0.3))
    w = World(_still(), kf, acc_bias=bias, gps_sigma=0.01, baro_sigma=0.1).run(20.0)
    a, a_ahrs, b = kf.acceleration, kf.acceleration_ahrs, kf.accel_bias
    assert max(map(abs, a)) < 0.05  # the estimate: bias removed (b is fast, hence noisy), the vehicle is still
    for i in (0, 1):
        assert a_ahrs[i] == pytest.approx(bias[i] - 0.3 * b[i], abs=1e-9)
    assert a_ahrs[2] == a[2]  # vertical: the estimate itself
    kf.configure(PositionKfConfig(acc_bias_feed=1.0))
    assert kf.acceleration_ahrs == kf.acceleration
    assert w.kf is kf


def test_configure_keeps_the_state():
    w = World(_line(1.0), acc_sigma=0.06, gps_sigma=0.01, baro_sigma=0.1).run(5.0)
    p = w.kf.position
    w.kf.configure(PositionKfConfig(gps_pos_noise_m=1.0, gate_sigma=3.0))
    assert w.kf.position == p and w.kf.xy_valid
    w.run(5.0)
    assert _rms(w.errors(0, 6.0)) < 0.05
