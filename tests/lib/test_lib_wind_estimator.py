"""The drag wind filter alone: the measurement model's signs and frames, convergence to a known wind
from noisy drag at varied attitudes, refusals that change nothing, the covariance's growth."""

from __future__ import annotations

import math
import random

import pytest

from mavfc.frames import q_from_euler, q_rotate, q_rotate_inv
from mavfc.lib.wind_estimator import DragWindEstimator, body_terms

C = 0.2  # 1/s
G = 9.80665


def _measurement(wind: tuple[float, float], q, vel, c: float = C, noise: float = 0.0,  # type: ignore[no-untyped-def]
                 rng: random.Random | None = None):
    """What a hovering/flying multicopter's accelerometer reads: thrust along body z only, so body
    x/y is the drag of the air-relative velocity; as body_terms returns it from the estimator's
    kinematic acceleration (the thrust balancing the rest is irrelevant to x/y)."""
    rel = (vel[0] - wind[0], vel[1] - wind[1], vel[2])
    rb = q_rotate_inv(q, rel)
    f_body = (-c * rb[0], -c * rb[1], -G)  # z: whatever the thrust is
    a_ned = q_rotate(q, f_body)
    a_ned = (a_ned[0], a_ned[1], a_ned[2] + G)
    fx, fy, vx, vy, cne = body_terms(q, a_ned, vel, G)
    if rng is not None:
        fx += rng.gauss(0.0, noise)
        fy += rng.gauss(0.0, noise)
    return (fx, fy), (vx, vy), cne


def test_signs_a_north_wind_on_a_level_vehicle_pushes_it_forward() -> None:
    """Yaw 0, still, the air moving north at 3 m/s: the drag pushes the vehicle north, body +x. At
    yaw 90 deg (nose east, body +y pointing south) the same push north is body -y."""
    est = DragWindEstimator(C, 0.05, 0.01)
    est.wind_ne = (3.0, 0.0)
    assert est.predicted_drag((0.0, 0.0), (1.0, 0.0, 0.0, 1.0)) == pytest.approx((3.0 * C, 0.0))
    (fx, fy), vb, cne = _measurement((3.0, 0.0), q_from_euler(0.0, 0.0, math.pi / 2), (0.0, 0.0, 0.0))
    assert (fx, fy) == pytest.approx((0.0, -3.0 * C), abs=1e-12)
    assert est.predicted_drag(vb, cne) == pytest.approx((fx, fy), abs=1e-12)


def test_body_terms_match_the_frames_rotation() -> None:
    rng = random.Random(3)
    for _ in range(20):
        q = q_from_euler(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-3, 3))
        a = tuple(rng.uniform(-2, 2) for _ in range(3))
        v = tuple(rng.uniform(-5, 5) for _ in range(3))
        fx, fy, vx, vy, (c00, c01, c10, c11) = body_terms(q, a, v, G)  # type: ignore[arg-type]
        f = q_rotate_inv(q, (a[0], a[1], a[2] - G))
        vb = q_rotate_inv(q, v)  # type: ignore[arg-type]
        assert (fx, fy, vx, vy) == pytest.approx((f[0], f[1], vb[0], vb[1]))
        # C (w_n, w_e) is the body x/y of the horizontal wind vector
        wb = q_rotate_inv(q, (1.5, -0.7, 0.0))
        assert (c00 * 1.5 + c01 * -0.7, c10 * 1.5 + c11 * -0.7) == pytest.approx((wb[0], wb[1]))


@pytest.mark.parametrize("wind", [(3.0, 0.0), (-2.0, 1.5), (0.0, 0.0)])
def test_converges_from_noisy_drag_while_the_vehicle_turns_and_moves(wind: tuple[float, float]) -> None:
    rng = random.Random(11)
    est = DragWindEstimator(C, 0.05, 0.01)
    errs = []
    for k in range(600):  # one minute at 10 Hz
        yaw = 0.02 * k
        q = q_from_euler(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), yaw)
        vel = (2.0 * math.cos(0.01 * k), 1.0 * math.sin(0.013 * k), 0.0)
        est.predict(0.1)
        assert est.fuse(*_measurement(wind, q, vel, noise=0.1, rng=rng))
        if k >= 300:
            errs.append(math.hypot(est.wind_ne[0] - wind[0], est.wind_ne[1] - wind[1]))
    assert max(errs) < 0.3
    sn, se = (math.sqrt(v) for v in est.variance_ne)
    assert 0.02 < sn < 0.3 and 0.02 < se < 0.3  # the filter's own sigma, in the range of its error
    assert est.fused == 600 and est.rejected == 0


def test_the_filter_is_as_sure_as_it_is_right() -> None:
    """Over many independent runs the normalised error squared averages ~2 (two states): neither
    overconfident (the gate would then refuse good data) nor timid."""
    nees = []
    for seed in range(40):
        rng = random.Random(seed)
        wind = (rng.uniform(-4, 4), rng.uniform(-4, 4))
        est = DragWindEstimator(C, 0.05, 0.01)
        for _ in range(200):
            q = q_from_euler(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-3, 3))
            est.predict(0.1)
            est.fuse(*_measurement(wind, q, (0.0, 0.0, 0.0), noise=0.1, rng=rng))
        en, ee = est.wind_ne[0] - wind[0], est.wind_ne[1] - wind[1]
        pn, pe = est.variance_ne
        nees.append(en * en / pn + ee * ee / pe)
    assert 0.8 < sum(nees) / len(nees) < 4.0


def _state(est: DragWindEstimator):  # type: ignore[no-untyped-def]
    return est.wind_ne, est.variance_ne, est.fused


def test_an_outlier_is_refused_and_changes_nothing() -> None:
    est = DragWindEstimator(C, 0.05, 0.01)
    q = q_from_euler(0.0, 0.0, 0.3)
    for _ in range(100):
        est.predict(0.1)
        est.fuse(*_measurement((2.0, 1.0), q, (0.0, 0.0, 0.0)))
    before = _state(est)
    (fx, fy), vb, cne = _measurement((2.0, 1.0), q, (0.0, 0.0, 0.0))
    assert not est.fuse((fx + 3.0, fy), vb, cne)  # a knock: 3 m/s^2 along x
    assert _state(est) == before and est.rejected == 1


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_measurement_is_refused_and_changes_nothing(bad: float) -> None:
    est = DragWindEstimator(C, 0.05, 0.01)
    before = _state(est)
    assert not est.fuse((bad, 0.0), (0.0, 0.0), (1.0, 0.0, 0.0, 1.0))
    assert not est.fuse((0.0, 0.0), (0.0, 0.0), (1.0, 0.0, bad, 1.0))
    assert _state(est) == before and est.rejected == 2


def test_the_estimate_ages_at_the_random_walk_rate() -> None:
    est = DragWindEstimator(C, 0.05, 0.01)
    p0 = est.variance_ne
    est.predict(100.0)
    assert est.variance_ne == pytest.approx((p0[0] + 0.0025 * 100, p0[1] + 0.0025 * 100))
    est.predict(-1.0)
    est.predict(math.nan)
    assert est.variance_ne == pytest.approx((p0[0] + 0.25, p0[1] + 0.25))


@pytest.mark.parametrize("args", [(0.0, 0.05, 0.01), (C, -1.0, 0.01), (C, 0.05, math.nan), (C, 0.05, 0.01, 0.0)])
def test_bad_configuration_is_refused(args: tuple[float, ...]) -> None:
    with pytest.raises(ValueError):
        DragWindEstimator(*args)
    est = DragWindEstimator(C, 0.05, 0.01)
    with pytest.raises(ValueError):
        est.configure(*args)
    assert (est.c, est.q, est.r) == (C, pytest.approx(0.0025), 0.01)  # unchanged


def test_covariance_stays_symmetric_and_positive() -> None:
    rng = random.Random(5)
    est = DragWindEstimator(C, 0.05, 0.01)
    for _ in range(1000):
        q = q_from_euler(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-3, 3))
        est.predict(0.1)
        est.fuse(*_measurement((1.0, -1.0), q, (rng.uniform(-5, 5), rng.uniform(-5, 5), 0.0), noise=0.1, rng=rng))
        p = est._p
        assert p[1] == p[2]
        assert p[0] > 0 and p[3] > 0 and p[0] * p[3] - p[1] * p[2] > 0


def test_restore_goes_back_to_a_snapshot_and_keeps_the_counts() -> None:
    est = DragWindEstimator(C, 0.05, 0.01)
    q = q_from_euler(0.0, 0.0, 0.3)
    for _ in range(50):
        est.predict(0.1)
        est.fuse(*_measurement((2.0, 1.0), q, (0.0, 0.0, 0.0)))
    snap = est.snapshot()
    for _ in range(20):
        est.predict(0.1)
        est.fuse(*_measurement((0.0, 0.0), q, (0.0, 0.0, 0.0)))
    est.restore(snap)
    assert est.snapshot() == snap and est.fused == 70
