"""The error-state Kalman filter against synthetic truth: static convergence, planted gyro and
accelerometer biases, GPS delay compensation, a rotation with known truth, vision-only aiding,
bad inputs, and the covariance propagation against numpy."""

from __future__ import annotations

import math
import random
import time
from collections import deque

import numpy as np
import pytest

from mavfc.frames import q_from_euler, q_mul, q_rotate, q_rotate_inv
from mavfc.lib.eskf import Eskf, EskfConfig, _euler, _rot, pack, propagate_covariance, unpack

G = 9.80665
FIELD = (0.214, 0.0, 0.429)  # gauss, NED (magnetic north, inclination ~63.5 deg)


def _angle_deg(q1, q2) -> float:
    """Rotation angle between two attitudes (deg)."""
    d = q_mul((q1[0], -q1[1], -q1[2], -q1[3]), q2)
    return math.degrees(2.0 * math.acos(min(1.0, abs(d[0]))))


class World:
    """Truth integrated at 1 kHz; IMU at 250 Hz, baro and mag at 50 Hz, GPS at 10 Hz delivered
    ``delay`` s late and stamped on arrival (as the GPS driver sees it)."""

    def __init__(self, ekf: Eskf, *, gyro_bias=(0.0, 0.0, 0.0), accel_bias=(0.0, 0.0, 0.0), noise: bool = True,
                 gps: bool = True, delay: float = 0.12, q0=(1.0, 0.0, 0.0, 0.0), vel0=(0.0, 0.0, 0.0),
                 seed: int = 1, vision: bool = False, vision_vel: bool = False) -> None:
        self.f = ekf
        self.vision_vel = vision_vel
        self.bg, self.ba = gyro_bias, accel_bias
        self.noise, self.gps, self.vision = noise, gps, vision
        self.delay_us = int(delay * 1e6)
        self.rng = random.Random(seed)
        self.q = q0
        self.p = [0.0, 0.0, 0.0]
        self.v = list(vel0)
        self.t_us = 0
        self.queue: deque = deque()
        self.rates = lambda t: (0.0, 0.0, 0.0)  # body rad/s
        self.acc = lambda t: (0.0, 0.0, 0.0)  # world kinematic acceleration

    def _n(self, s: float) -> float:
        return s * self.rng.gauss(0.0, 1.0) if self.noise else 0.0

    def imu(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        t = self.t_us * 1e-6
        w = self.rates(t)
        a = self.acc(t)
        f = q_rotate_inv(self.q, (a[0], a[1], a[2] - G))
        gyro = tuple(w[i] + self.bg[i] + self._n(0.005 * math.pi / 180 * math.sqrt(250)) for i in range(3))
        accel = tuple(f[i] + self.ba[i] + self._n(0.0039 * math.sqrt(250)) for i in range(3))
        return gyro, accel

    def _step_truth(self, dt: float) -> None:
        t = self.t_us * 1e-6
        w = self.rates(t)
        a = self.acc(t)
        for i in range(3):
            self.p[i] += self.v[i] * dt + 0.5 * a[i] * dt * dt
            self.v[i] += a[i] * dt
        ang = math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2) * dt
        if ang > 0.0:
            ax = tuple(c * dt / ang for c in w)
            dq = (math.cos(ang / 2), *(math.sin(ang / 2) * c for c in ax))
            self.q = q_mul(self.q, dq)

    def start(self) -> None:
        g, a = self.imu()
        mag = q_rotate_inv(self.q, FIELD)
        assert self.f.align(a, mag)
        self.f.predict(self.t_us, g, a)

    def run(self, seconds: float) -> None:
        f = self.f
        for _ in range(int(round(seconds * 1000))):
            self._step_truth(0.001)
            self.t_us += 1000
            k = self.t_us // 1000
            if k % 4 == 0:
                g, a = self.imu()
                f.predict(self.t_us, g, a)
            if k % 20 == 0:
                f.fuse_baro(self.t_us, 488.0 - self.p[2] + self._n(0.1))
                m = q_rotate_inv(self.q, FIELD)
                f.fuse_mag_heading(tuple(c + self._n(0.002) for c in m))
                if self.vision:
                    f.fuse_vision(self.t_us, tuple(c + self._n(0.01) for c in self.p))
                if self.vision_vel:
                    f.fuse_vision_velocity(self.t_us, tuple(c + self._n(0.05) for c in self.v))
            if self.gps and k % 100 == 0:
                meas = (self.p[0] + self._n(0.01), self.p[1] + self._n(0.01), 488.0 - self.p[2] + self._n(0.02),
                        tuple(c + self._n(0.02) for c in self.v))
                self.queue.append((self.t_us + self.delay_us, meas))
            while self.queue and self.queue[0][0] <= self.t_us:
                _, (n, e, alt, vel) = self.queue.popleft()
                f.fuse_gps(self.t_us, n, e, alt, vel)

    def pos_err(self) -> float:
        return math.dist(self.f.position, self.p)

    def att_err_deg(self) -> float:
        return _angle_deg(self.f.q, self.q)


def test_static_convergence_and_gyro_bias():
    bg = (0.002, -0.0015, 0.001)
    w = World(Eskf(), gyro_bias=bg, accel_bias=(0.0, 0.0, 0.05))
    w.start()
    w.run(60.0)
    f = w.f
    assert f.xy_valid and f.z_valid
    for i in range(3):
        assert abs(f.gyro_bias[i] - bg[i]) < 2e-4, (i, f.gyro_bias, bg)
    assert abs(f.accel_bias[2] - 0.05) < 0.01
    assert w.att_err_deg() < 0.1
    assert w.pos_err() < 0.1
    assert math.dist(f.velocity, w.v) < 0.02
    # the rates published to the controllers have the bias removed
    assert max(abs(r) for r in f.rates) < 0.003


def test_planted_bias_without_estimation_would_tilt():
    """The reference for the test above: the same gyro bias with the bias states frozen (zero
    process noise, zero prior) leaves a clear attitude error, so the test above can fail."""
    cfg = EskfConfig(gyro_bias_noise=0.0)
    f = Eskf(cfg)
    for i in (9, 10, 11):
        f.set_variance(i, 1e-14)
    w = World(f, gyro_bias=(0.002, -0.0015, 0.001))
    w.start()
    w.run(30.0)
    assert max(abs(b) for b in f.gyro_bias) < 1e-5
    assert w.att_err_deg() > 0.05


def test_yaw_rotation_makes_horizontal_accel_bias_observable():
    """A hover that turns (yaw 30 deg/s) separates the horizontal accelerometer bias from tilt;
    the attitude then matches truth better than the bias-induced tilt b/g."""
    ba = (0.03, -0.02, 0.02)
    w = World(Eskf(EskfConfig(accel_bias_init=0.05)), accel_bias=ba, gyro_bias=(0.001, 0.001, -0.001))
    w.start()
    w.run(10.0)
    tilt_before = w.att_err_deg()
    assert tilt_before > 0.1  # levelled on a biased accelerometer: ~ |b_xy| / g = 0.2 deg
    w.rates = lambda t: (0.0, 0.0, math.radians(30.0))
    w.run(40.0)
    w.rates = lambda t: (0.0, 0.0, 0.0)
    w.run(10.0)
    f = w.f
    for i in range(3):
        assert abs(f.accel_bias[i] - ba[i]) < 0.006, (f.accel_bias, ba)
    assert w.att_err_deg() < 0.06
    assert abs(math.degrees(_euler(f.q)[2]) - math.degrees(_euler(w.q)[2])) < 0.5


def test_roll_rotation_tracks_known_truth():
    """A 40 deg roll and back at 20 deg/s (with a yaw turn) follows the integrated truth."""
    w = World(Eskf(), gyro_bias=(0.001, -0.001, 0.0005))
    w.start()
    w.run(20.0)
    worst = 0.0
    for rate in (20.0, -20.0):
        w.rates = lambda t, r=rate: (math.radians(r), 0.0, math.radians(10.0))
        for _ in range(20):
            w.run(0.1)
            worst = max(worst, w.att_err_deg())
    w.rates = lambda t: (0.0, 0.0, 0.0)
    w.run(5.0)
    assert worst < 0.3
    assert w.att_err_deg() < 0.1
    assert w.pos_err() < 0.1


@pytest.mark.parametrize("compensate", [True, False])
def test_gps_delay_compensation(compensate):
    """A vehicle flying 2 m/s north; GPS 0.12 s late. Compensated, the estimate is on the truth;
    told the GPS has no delay, it trails by about 0.12 s * 2 m/s."""
    cfg = EskfConfig(gps_delay_s=0.12 if compensate else 0.0)
    w = World(Eskf(cfg), noise=False, vel0=(2.0, 0.0, 0.0))
    w.f.set_variance(3, 4.0)
    w.start()
    w.run(20.0)
    err_n = w.f.position[0] - w.p[0]
    if compensate:
        assert abs(err_n) < 0.02
    else:
        assert -0.35 < err_n < -0.15


def test_vision_position_only_indoor():
    """No GPS: vision positions (PX4 EKF2_EV_CTRL) aid the horizontal and vertical position."""
    w = World(Eskf(EskfConfig(ev_delay_s=0.0)), gps=False, vision=True, gyro_bias=(0.001, 0.0, 0.0))
    w.start()
    assert not w.f.xy_valid
    w.run(5.0)
    w.acc = lambda t: (0.5 * math.sin(t), 0.0, 0.0)
    w.run(20.0)
    assert w.f.xy_valid and w.f.z_valid
    assert w.pos_err() < 0.05
    assert abs(w.f.gyro_bias[0] - 0.001) < 5e-4


def test_vision_velocity_only_dead_reckons_and_stays_valid():
    """A VIO that gives velocity only (EKF2_EV_CTRL bit 2): horizontal aiding, so the local
    position stays valid and drifts only with the integrated velocity error; no fake position."""
    w = World(Eskf(EskfConfig(ev_delay_s=0.0)), gps=False, vision_vel=True, gyro_bias=(0.001, 0.0, 0.0))
    w.start()
    w.run(5.0)
    w.acc = lambda t: (0.5 * math.sin(t), 0.3 * math.cos(0.7 * t), 0.0)
    w.run(30.0)
    f = w.f
    assert f.xy_valid and f.z_valid and f._fake_pos is None
    assert math.dist(f.velocity, w.v) < 0.05
    assert w.pos_err() < 0.5  # dead reckoning on 0.05 m/s noise for 35 s (a fake position would pin it at 0)
    assert math.hypot(w.p[0], w.p[1]) > 0.5  # it did move: a held position would have failed the check above


def test_vision_velocity_bad_values_are_refused_by_the_gate():
    w = World(Eskf(EskfConfig(ev_delay_s=0.0)), gps=False, vision_vel=True)
    w.start()
    w.run(5.0)
    before = w.f.velocity
    assert not w.f.fuse_vision_velocity(w.t_us, (30.0, -30.0, 0.0))  # 30 m/s off: gated out
    assert w.f.ev_rejects >= 1 and math.dist(w.f.velocity, before) < 1e-3
    assert not w.f.fuse_vision_velocity(w.t_us, (math.nan, 0.0, math.nan))  # nothing usable: no change
    assert math.dist(w.f.velocity, before) < 1e-3


def test_no_aid_holds_position_and_flags_invalid():
    w = World(Eskf(), gps=False, accel_bias=(0.0, 0.0, 0.0))
    w.start()
    w.run(10.0)
    f = w.f
    assert not f.xy_valid and f.z_valid
    assert math.hypot(*f.position[:2]) < 0.5 and math.hypot(*f.velocity[:2]) < 0.2


def test_bad_inputs_change_nothing_and_gps_jump_resets():
    w = World(Eskf(), noise=False)
    w.start()
    w.run(5.0)
    f = w.f
    p0 = f.position
    f.predict(w.t_us + 4000, (math.nan, 0.0, 0.0), (0.0, 0.0, -G))
    f.fuse_gps(w.t_us, math.inf, 0.0, 488.0, (0.0, 0.0, 0.0))
    f.fuse_baro(w.t_us, math.nan)
    assert f.bad_inputs == 3 and f.position == p0
    # GPS jumps 20 m east and stays there: rejected first, then the horizontal state resets to it
    resets0 = f.xy_reset_counter  # the first fix placed the position: that is a reset too (as PX4 counts)
    assert resets0 == 1
    for _ in range(40):
        w.t_us += 100_000
        for k in range(25):
            f.predict(w.t_us - 100_000 + 4000 * (k + 1), (0.0, 0.0, 0.0), (0.0, 0.0, -G))
        f.fuse_gps(w.t_us, 0.0, 20.0, 488.0, (0.0, 0.0, 0.0))
    assert f.gps_pos_rejects > 0 and f.xy_resets == 1
    assert abs(f.position[1] - 20.0) < 0.5
    assert f.xy_reset_counter == resets0 + 1  # reported with its size, for the held setpoints
    dn, de = f.xy_reset_delta
    assert abs(dn) < 0.5 and abs(de - 20.0) < 0.5


def test_vision_reset_jumps_to_the_new_frame_and_reports_it():
    w = World(Eskf(EskfConfig(ev_delay_s=0.0)), gps=False, vision=True)
    w.start()
    w.run(5.0)
    f = w.f
    p0, xy0, z0 = f.position, f.xy_reset_counter, f.z_reset_counter
    f.vision_reset((p0[0] + 3.0, p0[1] - 2.0, p0[2] - 1.0), True, True)  # the VIO restarted its frame
    assert math.dist(f.position, (p0[0] + 3.0, p0[1] - 2.0, p0[2] - 1.0)) < 1e-9
    assert f.xy_reset_counter == xy0 + 1 and f.z_reset_counter == z0 + 1
    assert f.xy_reset_delta == pytest.approx((3.0, -2.0)) and f.z_reset_delta == pytest.approx(-1.0)
    assert f.xy_valid and f.z_valid


def _random_spd(rng: np.random.Generator) -> np.ndarray:
    A = rng.normal(size=(16, 16))
    return A @ A.T + 16 * np.eye(16)


def _numpy_F(T: float, s, R) -> np.ndarray:
    F = np.eye(16)
    F[0:3, 3:6] = T * np.eye(3)
    sx = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
    F[3:6, 6:9] = -T * sx
    Rm = np.array(R).reshape(3, 3)
    F[3:6, 12:15] = -T * Rm
    F[6:9, 9:12] = -T * Rm
    return F


def test_covariance_propagation_matches_numpy():
    rng = np.random.default_rng(3)
    P = _random_spd(rng)
    q = q_from_euler(0.3, -0.2, 1.1)
    R = _rot(q)
    s = q_rotate(q, (0.4, -0.3, -G))
    Q = list(rng.uniform(0, 1e-3, 16))
    Pk = pack(P.tolist())
    out = np.array(unpack(propagate_covariance(Pk, 0.01, s, R, Q)))
    ref = _numpy_F(0.01, s, R) @ P @ _numpy_F(0.01, s, R).T + np.diag(Q)
    assert np.allclose(out, ref, rtol=1e-12, atol=1e-12)
    assert (out == out.T).all()  # packed: exactly symmetric
    assert np.array_equal(np.array(unpack(Pk)), P)  # the input is not modified


def test_generated_propagation_is_current():
    """``mavfc/lib/eskf_prop.py`` is what ``mavfc.lib.eskf_codegen`` writes (regenerate after changing F)."""
    from pathlib import Path

    import mavfc
    from mavfc.kernels import source_path
    from mavfc.lib.eskf_codegen import source
    assert source_path(Path(mavfc.__file__).parent, "mavfc.lib.eskf_prop").read_text() == source()


def test_packed_storage_round_trip_and_rows():
    """The packed upper triangle holds every entry of a symmetric matrix once; rows gather back."""
    from mavfc.lib.eskf_math import DIAG, N_PACKED, ROW, ROW_INDEX, get_diag
    P = _random_spd(np.random.default_rng(5))
    Pk = pack(P.tolist())
    assert len(Pk) == N_PACKED == 136
    assert np.array_equal(np.array(unpack(Pk)), P)
    for i in range(16):
        assert list(ROW[i](Pk)) == P[i].tolist()
        assert [Pk[k] for k in ROW_INDEX[i]] == P[:, i].tolist()
    assert list(get_diag(Pk)) == [Pk[k] for k in DIAG] == np.diag(P).tolist()


def test_measurement_update_matches_dense_kalman():
    """One scalar update on the packed P equals the textbook ``P - K H P`` with ``K = P H^T / S``
    (numpy, dense), and the state moves by ``K y``; P stays exactly symmetric."""
    f = Eskf()
    f.align((0.0, 0.0, -G))
    f.predict(0, (0.0, 0.0, 0.0), (0.0, 0.0, -G))
    rng = np.random.default_rng(7)
    P = _random_spd(rng) * 1e-3
    f._Pk = pack(P.tolist())
    H = ((3, 1.0), (7, -0.02), (8, 0.03), (12, 0.001), (13, -0.002), (14, 0.0005))
    h = np.zeros(16)
    for i, v in H:
        h[i] = v
    r, y = 0.01, 0.05
    ph, s = f._innov(H, r)
    assert np.allclose(ph, P @ h, rtol=1e-13) and abs(s - (h @ P @ h + r)) < 1e-15
    v0 = f.velocity
    f._update(ph, s, y)
    K = P @ h / s
    ref = P - np.outer(K, h @ P)
    got = np.array(f.P)
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-15)
    assert (got == got.T).all()
    assert abs(f.velocity[0] - v0[0] - K[3] * y) < 1e-15


def test_cost(capsys):
    """Prints the per-call cost of the pure-float covariance step against numpy's ``F P F^T``
    (information for the benchmark, no timing assertion)."""
    rng = np.random.default_rng(0)
    P = _random_spd(rng)
    q = q_from_euler(0.1, 0.1, 0.5)
    R, s, Q = _rot(q), q_rotate(q, (0.0, 0.0, -G)), [1e-6] * 16
    Pl = pack(P.tolist())
    n = 300

    def best(fn) -> float:
        out = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            out.append((time.perf_counter() - t0) / n * 1e6)
        return min(out)

    t_py = best(lambda: propagate_covariance(Pl, 0.01, s, R, Q))
    Qd = np.diag(Q)

    def numpy_step():
        F = _numpy_F(0.01, s, R)
        return F @ P @ F.T + Qd

    t_np = best(numpy_step)
    f = Eskf()
    f.align((0.0, 0.0, -G))
    f.predict(0, (0.0, 0.0, 0.0), (0.0, 0.0, -G))
    k = [0]

    def imu():
        k[0] += 4000
        f._next_pred_us = 1 << 62  # nominal state only
        f.predict(k[0], (0.001, 0.0, 0.0), (0.0, 0.0, -G))

    t_nom = best(imu)
    with capsys.disabled():
        print(f"\neskf covariance step: pure floats {t_py:.1f} us, numpy F P F^T {t_np:.1f} us; "
              f"nominal IMU step {t_nom:.1f} us")
    assert t_py > 0 and t_np > 0
