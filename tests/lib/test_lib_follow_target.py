"""Follow Me's maths (mavfc.lib.follow_target): the target filter, the follow point and the pursuit."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.follow_target import PREDICT_MAX_S, FollowGeometry, Pursuit, TargetFilter

NAN = math.nan


def _walk(f: TargetFilter, v: tuple[float, float], n: int, dt: float = 1.0, noise: float = 0.0) -> None:
    import random

    rnd = random.Random(3)
    for k in range(n):
        t = k * dt
        f.update(t, (v[0] * t + rnd.gauss(0, noise), v[1] * t + rnd.gauss(0, noise), NAN))


def test_filter_learns_the_velocity_from_positions_and_predicts_between_reports() -> None:
    f = TargetFilter(0.1)
    _walk(f, (0.0, 2.0), 10)
    assert f.vel[1] == pytest.approx(2.0, abs=0.01) and abs(f.vel[0]) < 0.01
    (n, e, d), v = f.predict(9.5)
    assert e == pytest.approx(19.0, abs=0.02) and n == pytest.approx(0.0, abs=0.02)
    assert d != d and v[2] == 0.0  # no altitude: the down axis stays unknown


def test_filter_responsiveness_zero_takes_each_report_and_one_smooths() -> None:
    raw = TargetFilter(0.0)
    smooth = TargetFilter(0.9)
    for f in (raw, smooth):
        f.update(0.0, (0.0, 0.0, 0.0))
        f.update(1.0, (1.0, 0.0, 0.0))
    assert raw.pos[0] == 1.0
    assert 0.0 < smooth.pos[0] < 0.2


def test_filter_noise_is_smoothed_more_at_a_higher_responsiveness_setting() -> None:
    def err(rs: float) -> float:
        f = TargetFilter(rs)
        _walk(f, (1.0, 0.0), 60, noise=0.5)
        return abs(f.vel[0] - 1.0)

    assert err(0.6) < err(0.0)


def test_filter_uses_a_reported_velocity() -> None:
    f = TargetFilter(0.0)
    f.update(0.0, (0.0, 0.0, 0.0), (3.0, 0.0, 0.0))
    f.update(1.0, (0.0, 0.0, 0.0), (3.0, 0.0, NAN))  # the report says 3 m/s; its vz is unknown
    assert f.vel[0] == 3.0 and f.vel[2] == 0.0


def test_filter_prediction_is_bounded_for_a_silent_target() -> None:
    f = TargetFilter(0.0)
    f.update(0.0, (0.0, 0.0, 0.0))
    f.update(1.0, (1.0, 0.0, 0.0))
    assert f.predict(100.0)[0][0] == pytest.approx(1.0 + PREDICT_MAX_S)
    assert f.age_s(5.0) == 4.0 and TargetFilter().age_s(0.0) == math.inf


def test_geometry_starts_where_the_vehicle_is_then_goes_behind_the_course() -> None:
    g = FollowGeometry()
    g.start((10.0, 0.0), (0.0, 0.0), math.radians(180))  # the vehicle is south of the target
    p = g.step(0.02, (10.0, 0.0), (0.0, 0.0), math.radians(180), 5.0, 5.0)
    assert p == pytest.approx((5.0, 0.0), abs=1e-9)  # no circling at the start: straight in
    # the target walks east: the point swings round to its west, at 5 m/s along the 5 m circle
    t = 0.0
    while t < 1.0:
        p = g.step(0.02, (10.0, 0.0), (0.0, 2.0), math.radians(180), 5.0, 5.0)
        t += 0.02
    swept = math.degrees(math.remainder(g.angle - math.pi, 2 * math.pi))  # from south towards west
    assert swept == pytest.approx(57.3, abs=2.0)  # 1 rad/s for 1 s
    for _ in range(100):
        p = g.step(0.02, (10.0, 0.0), (0.0, 2.0), math.radians(180), 5.0, 5.0)
    assert p == pytest.approx((10.0, -5.0), abs=1e-6)  # behind: west of an east-walking target


@pytest.mark.parametrize(("angle", "where"), [(0.0, (15.0, 0.0)), (90.0, (10.0, 5.0)), (-90.0, (10.0, -5.0))])
def test_geometry_follow_angle_is_relative_to_the_course(angle: float, where: tuple[float, float]) -> None:
    g = FollowGeometry()
    g.start((10.0, 0.0), where, math.radians(angle))
    p = (0.0, 0.0)
    for _ in range(10):
        p = g.step(0.1, (10.0, 0.0), (1.0, 0.0), math.radians(angle), 5.0, 5.0)  # walking north
    assert p == pytest.approx(where, abs=1e-6)


def test_geometry_keeps_the_course_of_a_target_that_stops() -> None:
    g = FollowGeometry()
    g.start((0.0, 0.0), (0.0, -5.0), math.pi)
    g.step(0.1, (0.0, 0.0), (0.0, 2.0), math.pi, 5.0, 50.0)
    p = g.step(0.1, (0.0, 0.0), (0.1, 0.0), math.pi, 5.0, 50.0)  # slower than MIN_COURSE_SPEED: noise
    assert p == pytest.approx((0.0, -5.0), abs=1e-6)


def test_pursuit_flies_to_a_far_point_within_its_limits_and_does_not_overshoot() -> None:
    p = Pursuit()
    p.reset((0.0, 0.0), (0.0, 0.0))
    dt, v_max, a_max = 0.02, 5.0, 3.0
    prev = (0.0, 0.0)
    peak_v = peak_a = 0.0
    for _ in range(1000):
        pos, vel = p.step(dt, (20.0, 0.0), (0.0, 0.0), v_max, a_max)
        peak_v = max(peak_v, math.hypot(*vel))
        peak_a = max(peak_a, math.hypot((vel[0] - prev[0]) / dt, (vel[1] - prev[1]) / dt))
        prev = vel
        assert pos[0] <= 20.0 + 1e-6
    assert peak_v == pytest.approx(v_max, abs=1e-9) and peak_a <= a_max + 1e-9
    assert pos == pytest.approx((20.0, 0.0), abs=1e-3) and math.hypot(*vel) < 1e-3


def test_pursuit_tracks_a_moving_goal_with_no_lag() -> None:
    p = Pursuit()
    p.reset((0.0, -5.0), (0.0, 0.0))
    dt = 0.02
    for k in range(1500):
        t = k * dt
        pos, vel = p.step(dt, (0.0, 2.0 * t), (0.0, 2.0), 7.0, 3.0)
    assert pos[1] == pytest.approx(2.0 * (1499 * dt), abs=0.05) and vel[1] == pytest.approx(2.0, abs=1e-3)
    assert p.acc == pytest.approx((0.0, 0.0), abs=1e-6)


def test_pursuit_does_nothing_without_time() -> None:
    p = Pursuit()
    p.reset((1.0, 2.0), (NAN, 0.0))  # a NaN velocity estimate starts from rest
    assert p.step(0.0, (5.0, 5.0), (0.0, 0.0), 5.0, 3.0) == ((1.0, 2.0), (0.0, 0.0))
