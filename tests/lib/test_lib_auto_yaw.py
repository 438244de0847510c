"""PX4's MPC_YAW_MODE heading in the AUTO modes (mavfc.lib.auto_yaw) and the trajectory's schedule
hold that mode 4 (yaw first) uses (mavfc.lib.trajectory.LineTrajectory.hold_schedule)."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.auto_yaw import (
    ALONG_TRAJECTORY,
    AWAY_FROM_HOME,
    MIN_DISTANCE_M,
    TOWARDS_HOME,
    TOWARDS_WAYPOINT,
    YAW_FIRST,
    AutoHeading,
    heading_from_mode,
    yaw_aligned,
)
from mavfc.lib.trajectory import LineTrajectory

HOME = (0.0, 0.0)
STILL = (0.0, 0.0)


@pytest.mark.parametrize(("mode", "expected_deg"), [
    (TOWARDS_WAYPOINT, 90.0),  # the waypoint is east of the vehicle
    (YAW_FIRST, 90.0),  # the same heading; the waiting is the navigator's
    (TOWARDS_HOME, -135.0),  # home is south-west of (10, 10)
    (AWAY_FROM_HOME, 45.0),
])
def test_each_mode_faces_its_point(mode: int, expected_deg: float) -> None:
    h = heading_from_mode(mode, (10.0, 10.0), (10.0, 30.0), HOME, STILL, 0.3)
    assert math.degrees(h) == pytest.approx(expected_deg)


def test_along_trajectory_faces_the_velocity_setpoint_not_the_waypoint() -> None:
    # flying north-east (an offset carrot) towards a waypoint due east: mode 3 follows the velocity
    h = heading_from_mode(ALONG_TRAJECTORY, (0.0, 0.0), (0.0, 20.0), HOME, (3.0, 3.0), 0.3)
    assert math.degrees(h) == pytest.approx(45.0)


def test_close_to_the_point_the_heading_is_kept() -> None:
    """PX4 stops turning near the point the heading is taken from (it is noise there): within the
    acceptance radius, and here within at least MIN_DISTANCE_M because our radius is small."""
    near = MIN_DISTANCE_M - 0.01
    assert math.isnan(heading_from_mode(TOWARDS_WAYPOINT, (0.0, 0.0), (near, 0.0), HOME, STILL, 0.3))
    assert math.isfinite(heading_from_mode(TOWARDS_WAYPOINT, (0.0, 0.0), (MIN_DISTANCE_M + 0.01, 0.0), HOME,
                                           STILL, 0.3))
    # a large fly-by radius widens the zone (PX4's own rule: the acceptance radius)
    assert math.isnan(heading_from_mode(TOWARDS_WAYPOINT, (0.0, 0.0), (9.0, 0.0), HOME, STILL, 10.0))
    # modes 1, 2: near home the vector to home is noise too
    assert math.isnan(heading_from_mode(TOWARDS_HOME, (1.0, 1.0), (30.0, 0.0), HOME, STILL, 0.3))
    assert math.isnan(heading_from_mode(AWAY_FROM_HOME, (1.0, 1.0), (30.0, 0.0), HOME, STILL, 0.3))
    # mode 3: too slow, or the waypoint within 2 m
    assert math.isnan(heading_from_mode(ALONG_TRAJECTORY, (0.0, 0.0), (20.0, 0.0), HOME, (0.05, 0.05), 0.3))
    assert math.isnan(heading_from_mode(ALONG_TRAJECTORY, (0.0, 0.0), (1.5, 0.0), HOME, (3.0, 0.0), 0.3))


def test_no_home_no_velocity_or_an_unknown_mode_keeps_the_heading() -> None:
    assert math.isnan(heading_from_mode(TOWARDS_HOME, (10.0, 10.0), (10.0, 30.0), None, STILL, 0.3))
    assert math.isnan(heading_from_mode(AWAY_FROM_HOME, (10.0, 10.0), (10.0, 30.0), None, STILL, 0.3))
    assert math.isnan(heading_from_mode(ALONG_TRAJECTORY, (0.0, 0.0), (20.0, 0.0), HOME, (math.nan,) * 2, 0.3))
    assert math.isnan(heading_from_mode(7, (0.0, 0.0), (20.0, 0.0), HOME, STILL, 0.3))
    assert math.isnan(heading_from_mode(TOWARDS_WAYPOINT, (0.0, 0.0), (math.nan, 0.0), HOME, STILL, 0.3))


def test_auto_heading_keeps_the_last_heading_and_an_explicit_yaw_wins() -> None:
    a = AutoHeading()
    assert math.isnan(a.update(TOWARDS_WAYPOINT, (0.0, 0.0), (1.0, 0.0), HOME, STILL, 0.3))  # nothing yet
    east = a.update(TOWARDS_WAYPOINT, (0.0, 0.0), (0.0, 10.0), HOME, STILL, 0.3)
    assert math.degrees(east) == pytest.approx(90.0)
    # within 2 m of the waypoint: the heading stays the one computed last (the turn is finished)
    assert a.update(TOWARDS_WAYPOINT, (0.3, 9.0), (0.0, 10.0), HOME, STILL, 0.3) == east
    # a mission item's yaw (param4) wins over the mode, wrapped to [-pi, pi)
    yaw = a.update(TOWARDS_WAYPOINT, (0.0, 0.0), (0.0, 10.0), HOME, STILL, 0.3, 3.0 * math.pi)
    assert yaw == pytest.approx(-math.pi)
    a.reset()
    assert math.isnan(a.target)


def test_yaw_aligned_within_the_tolerance_and_nothing_to_wait_for() -> None:
    tol = math.radians(12.0)
    assert yaw_aligned(math.radians(179.0), math.radians(-175.0), tol)  # 6 deg across the wrap
    assert not yaw_aligned(math.radians(90.0), 0.0, tol)
    assert yaw_aligned(math.nan, 0.0, tol)  # no heading asked for
    assert yaw_aligned(1.0, math.nan, tol)  # yaw unknown: never strand the vehicle


def _carrot_after(traj: LineTrajectory, seconds: float, hold: bool) -> float:
    """Distance the carrot moved along a 10 m north leg after ``seconds`` at 50 Hz (vehicle on the carrot)."""
    pos = (0.0, 0.0, -2.0)
    t = 0.0
    traj.update(pos, t)  # starts the leg
    while t < seconds - 1e-9:
        t += 0.02
        if hold:
            traj.hold_schedule(0.02)
        pos = traj.update(pos, t)
    return pos[0]


def test_hold_schedule_keeps_the_carrot_at_the_leg_start_then_the_leg_flies_normally() -> None:
    def make() -> LineTrajectory:
        tr = LineTrajectory(sample_spacing_m=0.05, acceptance_radius_m=0.3, cruise_speed_m_s=2.0, lookahead_m=1.0)
        tr.set_waypoints([((10.0, 0.0, -2.0), 0.3, 0.0)])
        return tr

    held = make()
    assert _carrot_after(held, 2.0, hold=True) <= 0.05 + 1e-9  # one line step at most
    free = make()
    assert _carrot_after(free, 2.0, hold=False) == pytest.approx(4.0, abs=0.1)  # 2 m/s
    # after the hold the leg's schedule starts from rest: 1 s later the carrot is 2 m along
    pos = held.target
    t = 2.0
    for _ in range(50):
        t += 0.02
        pos = held.update(pos, t)
    assert pos[0] == pytest.approx(2.0, abs=0.1)
    held.hold_schedule(math.nan)  # ignored
    held.hold_schedule(-1.0)
    assert held.update(pos, t) == pos


def test_keep_holding_holds_a_reached_waypoint_until_released() -> None:
    """The navigator's heading acceptance: a reached waypoint is held while the caller says so."""
    tr = LineTrajectory(sample_spacing_m=0.05, acceptance_radius_m=0.3, cruise_speed_m_s=2.0, lookahead_m=1.0)
    tr.set_waypoints([((1.0, 0.0, -2.0), 0.3, 0.0), ((1.0, 5.0, -2.0), 0.3, 0.0)])
    pos, t = (0.0, 0.0, -2.0), 0.0
    tr.keep_holding(True)
    for _ in range(300):  # 6 s: long enough to fly both legs
        t += 0.02
        pos = tr.update(pos, t)
    assert tr.reached == (0,) and tr.holding and pos == (1.0, 0.0, -2.0)
    tr.keep_holding(False)
    for _ in range(300):
        t += 0.02
        pos = tr.update(pos, t)
    assert tr.reached == (0, 1) and tr.finished and pos == (1.0, 5.0, -2.0)
