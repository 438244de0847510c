"""Unit tests for mavfc.lib.trajectory.LineTrajectory (the paper's algorithm, end-point bug fixed)."""

from __future__ import annotations

import math

import pytest

from mavfc.frames import Vec3
from mavfc.lib.trajectory import LineTrajectory

NAN = math.nan
DT = 0.02  # 50 Hz
FOLLOWER_TAU = 0.3  # s: ideal first-order position follower
RADIUS = 0.1


def _follow(traj: LineTrajectory, start: Vec3, seconds: float, tau: float = FOLLOWER_TAU,
            use_ff: bool = False, t0: float = 0.0):
    """Ideal first-order follower x' = (target - x) / tau (+ target velocity if use_ff).
    Returns (final position, list of (t, pos, target))."""
    x = list(start)
    log = []
    t = t0
    for _ in range(int(seconds / DT)):
        target = traj.update(tuple(x), t)
        ff = traj.target_velocity if use_ff else (0.0, 0.0, 0.0)
        for i in range(3):
            x[i] += ((target[i] - x[i]) / tau + ff[i]) * DT
        log.append((t, tuple(x), target))
        t += DT
    return tuple(x), log


def test_zero_case_no_waypoints_holds_first_position():
    # GIVEN no waypoints / WHEN updated at the origin and then elsewhere
    traj = LineTrajectory()
    assert traj.finished
    assert traj.current_index == -1
    assert traj.update((0.0, 0.0, 0.0), 0.0) == (0.0, 0.0, 0.0)
    # THEN the first position is held (not chased), velocity hint zero, nothing reached
    assert traj.update((1.0, 2.0, 3.0), 1.0) == (0.0, 0.0, 0.0)
    assert traj.target_velocity == (0.0, 0.0, 0.0)
    assert traj.reached == ()
    assert traj.reached_index == -1


def test_zero_length_leg_is_reached_immediately():
    # GIVEN a waypoint at the current position / WHEN updated / THEN reached at once, target it
    traj = LineTrajectory()
    traj.set_waypoints([((0.0, 0.0, 0.0), NAN, 0.0)])
    assert traj.update((0.0, 0.0, 0.0), 0.0) == (0.0, 0.0, 0.0)
    assert traj.reached == (0,)
    assert traj.finished


def test_line_points_are_evenly_spaced_and_end_exactly_at_the_waypoint():
    # GIVEN a 1 m leg with 0.25 m spacing and a vehicle that teleports onto each target
    traj = LineTrajectory(sample_spacing_m=0.25, acceptance_radius_m=RADIUS)
    end = (1.0, 0.0, 0.0)
    traj.set_waypoints([(end, NAN, 0.0)])
    targets = []
    pos = (0.0, 0.0, 0.0)
    for k in range(10):
        target = traj.update(pos, k * DT)
        if not targets or targets[-1] != target:
            targets.append(target)
        pos = target
    # THEN the targets are start + i/N (end - start) for i = 1..N, the last one IS end
    assert targets == [pytest.approx((0.25 * i, 0.0, 0.0), abs=1e-12) for i in range(1, 5)]
    assert targets[-1] == end  # bit-exact: the paper's bug left this point out


def test_paper_bug_regression_leg_ends_at_the_waypoint_not_one_step_short():
    # GIVEN a leg whose length is not a multiple of the spacing and a lagging follower
    traj = LineTrajectory(sample_spacing_m=0.3, acceptance_radius_m=RADIUS)
    end = (2.0, -1.3, -0.7)
    traj.set_waypoints([(end, NAN, 0.0)])
    # WHEN flown to completion
    final, log = _follow(traj, (0.0, 0.0, 0.0), 20.0)
    # THEN the last target is exactly the waypoint and the vehicle converges onto it
    assert log[-1][2] == end
    assert math.dist(final, end) < 1e-6
    assert traj.finished


def test_holds_the_last_waypoint_not_the_current_position():
    # GIVEN a mission whose last waypoint has a large acceptance radius (accepted 0.9 m short)
    traj = LineTrajectory(sample_spacing_m=0.25)
    end = (5.0, 0.0, 0.0)
    traj.set_waypoints([(end, 1.0, 0.0)])
    pos = (0.0, 0.0, 0.0)
    for k in range(100):
        target = traj.update(pos, k * DT)
        if math.dist(pos, target) > 0.05:
            pos = tuple(p + 0.1 * (t - p) / max(1e-9, math.dist(pos, target)) for p, t in zip(pos, target))
        if traj.finished:
            break
    assert traj.finished
    assert math.dist(pos, end) > 0.5  # finished while still well short of the waypoint
    # WHEN the vehicle then drifts away / THEN the target stays exactly on the last waypoint
    for k in range(10):
        assert traj.update((4.0 + 0.1 * k, 0.3, 0.0), 10.0 + k) == end
    assert traj.target_velocity == (0.0, 0.0, 0.0)
    assert traj.current_index == 0


def test_hold_time_respected():
    # GIVEN two waypoints, the first with a 2 s hold
    traj = LineTrajectory(sample_spacing_m=0.5)
    a = (1.0, 0.0, 0.0)
    b = (1.0, 1.0, 0.0)
    traj.set_waypoints([(a, NAN, 2.0), (b, NAN, 0.0)])
    # WHEN the vehicle sits exactly on each target in turn
    pos = (0.0, 0.0, 0.0)
    t_reached = None
    t_left = None
    t = 0.0
    while t < 10.0:
        target = traj.update(pos, t)
        if t_reached is None and traj.reached == (0,):
            t_reached = t
        if t_reached is not None and t_left is None and target != a:
            t_left = t
        if t_reached is not None and t_left is None:
            assert target == a and traj.holding
        pos = target
        t += DT
    # THEN it left waypoint 0 exactly one hold time after reaching it
    assert t_reached is not None and t_left is not None
    assert t_left - t_reached == pytest.approx(2.0, abs=DT + 1e-9)
    assert traj.reached == (0, 1)
    assert traj.finished


def test_square_of_five_points_visited_in_order_by_first_order_follower():
    # GIVEN the paper's trajectory experiment: (2,2), (-2,2), (-2,-2), (2,-2), (2,2) at 1 m altitude
    corners = [(2.0, 2.0, -1.0), (-2.0, 2.0, -1.0), (-2.0, -2.0, -1.0), (2.0, -2.0, -1.0), (2.0, 2.0, -1.0)]
    traj = LineTrajectory(sample_spacing_m=0.25, acceptance_radius_m=RADIUS)
    traj.set_waypoints([(c, NAN, 0.0) for c in corners])
    # WHEN flown by an ideal first-order follower
    final, log = _follow(traj, (0.0, 0.0, -1.0), 120.0)
    # THEN every waypoint was reached, in order, each passed within its acceptance radius
    assert traj.reached == (0, 1, 2, 3, 4)
    assert traj.finished
    for c in corners[:4]:
        assert min(math.dist(p, c) for _, p, _ in log) <= RADIUS
    # AND the vehicle ends exactly on the last corner, targets never left the legs' segments
    assert math.dist(final, corners[-1]) < 1e-6
    for _, _, target in log:
        assert max(abs(target[0]), abs(target[1])) <= 2.0 + 1e-12


def test_per_waypoint_acceptance_radius():
    # GIVEN waypoint 0 with a 0.5 m radius (fly-by), waypoint 1 with the default
    traj = LineTrajectory(sample_spacing_m=0.25, acceptance_radius_m=0.05)
    traj.set_waypoints([((2.0, 0.0, 0.0), 0.5, 0.0), ((2.0, 2.0, 0.0), NAN, 0.0)])
    traj.update((0.0, 0.0, 0.0), 0.0)
    # WHEN the vehicle is 0.4 m from waypoint 0 (after walking the line) / THEN reached
    for k in range(1, 8):
        traj.update((0.25 * k, 0.0, 0.0), k * DT)
    traj.update((1.6, 0.0, 0.0), 1.0)
    assert traj.reached == (0,)
    assert traj.current_index == 1
    assert traj.waypoints[1][1] == 0.05


def test_cruise_mode_carrot_advances_at_cruise_speed_within_lookahead():
    # GIVEN cruise 1 m/s, lookahead 0.5 m and a fine spacing
    traj = LineTrajectory(sample_spacing_m=0.02, acceptance_radius_m=RADIUS, cruise_speed_m_s=1.0,
                          lookahead_m=0.5)
    end = (10.0, 0.0, 0.0)
    traj.set_waypoints([(end, NAN, 0.0)])
    # WHEN flown by a follower using the velocity hint as feed-forward
    final, log = _follow(traj, (0.0, 0.0, 0.0), 20.0, use_ff=True)
    # THEN the carrot never gets more than lookahead + one spacing ahead, never beyond the end
    for _, _, target in log:
        assert target[0] <= end[0]
    for (_, _, target), (_, prev_pos, _) in zip(log[1:], log[:-1]):
        if target != end:
            assert math.dist(target, prev_pos) <= 0.5 + 0.02 + 1e-9
    # AND mid-leg the vehicle moves at about the cruise speed (not the paper's crawl)
    t_a, x_a = next((t, p[0]) for t, p, _ in log if p[0] > 2.0)
    t_b, x_b = next((t, p[0]) for t, p, _ in log if p[0] > 6.0)
    speed_tol = 0.1
    assert (x_b - x_a) / (t_b - t_a) == pytest.approx(1.0, abs=speed_tol)
    assert traj.finished
    assert math.dist(final, end) < 0.01
    assert traj.target_velocity == (0.0, 0.0, 0.0)


def test_cruise_mode_velocity_hint_direction_and_zero_at_waypoint():
    traj = LineTrajectory(sample_spacing_m=0.1, cruise_speed_m_s=2.0, lookahead_m=1.0)
    traj.set_waypoints([((0.0, 3.0, -4.0), NAN, 0.0)])
    traj.update((0.0, 0.0, 0.0), 0.0)
    traj.update((0.0, 0.0, 0.0), 0.1)
    assert traj.target_velocity == pytest.approx((0.0, 2.0 * 0.6, -2.0 * 0.8), abs=1e-12)
    # WHEN the carrot reaches the waypoint / THEN the hint drops to zero
    traj.update((0.0, 2.7, -3.6), 10.0)
    assert traj.target == (0.0, 3.0, -4.0)
    assert traj.target_velocity == (0.0, 0.0, 0.0)


def test_paper_mode_is_slower_than_cruise_mode():
    # GIVEN the same 10 m leg, paper mode vs cruise mode at 1 m/s
    def time_to_finish(traj: LineTrajectory, use_ff: bool) -> float:
        traj.set_waypoints([((10.0, 0.0, 0.0), NAN, 0.0)])
        _, log = _follow(traj, (0.0, 0.0, 0.0), 60.0, use_ff=use_ff)
        return next(t for t, p, _ in log if abs(p[0] - 10.0) < RADIUS)

    paper = time_to_finish(LineTrajectory(sample_spacing_m=0.25), False)
    cruise = time_to_finish(
        LineTrajectory(sample_spacing_m=0.02, cruise_speed_m_s=1.0, lookahead_m=0.5), True)
    # WHEN / THEN the carrot that waits for the vehicle crawls (about spacing / tau per second)
    assert cruise < 12.0
    assert paper > cruise


def test_set_waypoints_restarts_and_validates():
    traj = LineTrajectory()
    traj.set_waypoints([((1.0, 0.0, 0.0), NAN, 0.0)])
    traj.update((1.0, 0.0, 0.0), 0.0)
    assert traj.finished
    traj.set_waypoints([((0.0, 5.0, 0.0), NAN, 0.0)])
    assert not traj.finished and traj.reached == () and traj.current_index == 0
    with pytest.raises(ValueError):
        traj.set_waypoints([((NAN, 0.0, 0.0), NAN, 0.0)])
    with pytest.raises(ValueError):
        traj.set_waypoints([((0.0, 0.0, 0.0), -1.0, 0.0)])
    with pytest.raises(ValueError):
        traj.set_waypoints([((0.0, 0.0, 0.0), NAN, -2.0)])
    with pytest.raises(ValueError):
        LineTrajectory(sample_spacing_m=0.0)


def test_nan_position_keeps_previous_target():
    traj = LineTrajectory()
    traj.set_waypoints([((3.0, 0.0, 0.0), NAN, 0.0)])
    # GIVEN no position yet / WHEN NaN / THEN NaN target (unset), nothing advanced
    assert all(math.isnan(v) for v in traj.update((NAN, 0.0, 0.0), 0.0))
    first = traj.update((0.0, 0.0, 0.0), 0.1)
    # WHEN the position goes NaN later / THEN the previous target is kept
    assert traj.update((NAN, NAN, NAN), 0.2) == first
