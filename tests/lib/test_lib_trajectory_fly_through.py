"""Waypoints flown through (PX4's missions): the leg ends at the speed the turn allows, the carrot
goes straight on into the next leg without a jump in its speed, every waypoint is still reported
reached and in order, and the waypoints that must be stopped at are."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.corner import CornerArc, PassedCorner, plan_turn
from mavfc.lib.jerk_profile import _ramp, corner_speed, max_speed_from_distance, plan
from mavfc.lib.trajectory import LineTrajectory

DT = 0.004
NAN = math.nan


def _traj(turn_acc: float = 1.5, cruise: float = 5.0, max_climb: float = 0.8) -> LineTrajectory:
    """PX4's defaults: 5 m/s, MPC_ACC_HOR 3, MPC_JERK_AUTO 4, MPC_XY_TRAJ_P 0.5; 0.3 m radius."""
    traj = LineTrajectory(sample_spacing_m=0.05, acceptance_radius_m=0.3, cruise_speed_m_s=cruise, lookahead_m=0.5)
    traj.set_acceleration(3.0)
    traj.set_jerk(4.0)
    traj.set_fly_through(turn_acc, max_climb)
    return traj


def _fly(traj: LineTrajectory, gain: float = 2.0, ff: bool = True, seconds: float = 60.0) -> list[tuple]:
    """A first-order follower: velocity = feed-forward + gain x position error. Rows of (t, vehicle
    position, carrot speed, carrot velocity, reached so far)."""
    pos, t, rows = (0.0, 0.0, 0.0), 0.0, []
    while not traj.finished and t < seconds:
        tgt = traj.update(pos, t)
        v = traj.target_velocity if ff else (0.0, 0.0, 0.0)
        pos = tuple(p + (vf + gain * (g - p)) * DT for p, g, vf in zip(pos, tgt, v))
        rows.append((t, pos, math.sqrt(sum(c * c for c in traj.target_velocity)), traj.target_velocity,
                     traj.reached))
        t += DT
    return rows


def _speed_near(rows: list[tuple], point: tuple[float, float, float], r: float = 0.5) -> float:
    return min(s for _, p, s, _, _ in rows if math.dist(p, point) < r)


# -- the maths ----------------------------------------------------------------------------------

def test_corner_speed_is_px4s_turn_on_the_radius() -> None:
    east, north, west = (0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0)
    assert corner_speed(north, east, 0.3, 1.5) == pytest.approx(math.sqrt(1.5 * 0.3))  # 90 deg: tan 45 = 1
    assert corner_speed(north, north, 0.3, 1.5) == math.inf  # straight on: no limit from the turn
    assert corner_speed(east, west, 0.3, 1.5) == 0.0  # back the way it came: a stop
    d45 = (math.sqrt(0.5), math.sqrt(0.5), 0.0)
    assert corner_speed(north, d45, 0.3, 1.5) > corner_speed(north, east, 0.3, 1.5)  # gentler turn, faster


def test_max_speed_from_distance_can_always_brake_in_time() -> None:
    for d in (0.1, 1.0, 4.0, 25.0):
        v = max_speed_from_distance(4.0, 3.0, d)
        assert _ramp(v, 0.0, 3.0, 4.0)[1] <= d  # the jerk-limited stop from it fits (PX4's bound is safe)
    assert max_speed_from_distance(0.0, 3.0, 6.0) == pytest.approx(6.0)  # no jerk limit: sqrt(2 a d)


@pytest.mark.parametrize(("length", "v0", "v_end"), [(20.0, 0.0, 0.67), (20.0, 0.67, 5.0), (4.0, 2.0, 0.5)])
def test_plan_ends_at_its_end_speed_within_limits(length: float, v0: float, v_end: float) -> None:
    p = plan(length, v0, 5.0, 3.0, 4.0, v_end)
    samples = [p.at(k * 1e-3) for k in range(int(p.duration / 1e-3) + 5)]
    assert samples[0][1] == v0 and p.end_speed == v_end
    assert samples[-1][0] == pytest.approx(length, abs=1e-9) and samples[-1][1] == v_end
    for (_, _, a0), (_, vb, a1) in zip(samples, samples[1:]):
        assert abs(a1 - a0) <= 4.0 * 1e-3 + 1e-9 and abs(a1) <= 3.0 + 1e-9 and vb <= 5.0 + 1e-9


def test_plan_too_short_to_speed_up_to_the_end_speed_ends_as_fast_as_it_can() -> None:
    p = plan(0.5, 0.0, 5.0, 3.0, 4.0, 4.0)
    assert 0.0 < p.end_speed < 4.0
    assert p.distance == pytest.approx(0.5, abs=1e-6)


@pytest.mark.parametrize("turn_deg", [30.0, 90.0, 150.0])
def test_corner_arc_joins_the_two_legs_tangentially_at_constant_speed(turn_deg: float) -> None:
    t = math.radians(turn_deg)
    d_in, d_out = (1.0, 0.0, 0.0), (math.cos(t), math.sin(t), 0.0)
    arc = CornerArc((10.0, 0.0, 0.0), d_in, d_out, 0.3, 0.7, 2.0)
    p0, v0, _ = arc.at(2.0)
    p1, v1, _ = arc.at(arc.t_end)
    assert p0 == pytest.approx((9.7, 0.0, 0.0)) and v0 == pytest.approx((0.7, 0.0, 0.0))
    assert p1 == pytest.approx(arc.exit) and v1 == pytest.approx(tuple(0.7 * c for c in d_out), abs=1e-12)
    assert arc.exit == pytest.approx((10.0 + 0.3 * d_out[0], 0.3 * d_out[1], 0.0))
    r = 0.3 / math.tan(0.5 * t)
    for k in range(11):
        p, v, a = arc.at(2.0 + k * (arc.t_end - 2.0) / 10)
        assert math.hypot(*v) == pytest.approx(0.7) and math.hypot(*a) == pytest.approx(0.49 / r)
        assert sum(x * y for x, y in zip(v, a)) == pytest.approx(0.0, abs=1e-12)  # centripetal only


def test_plan_turn_stops_for_a_climb_and_goes_straight_on_without_an_arc() -> None:
    east = (0.0, 1.0, 0.0)
    v, r, d = plan_turn((0.0, 10.0, 0.0), 0.3, east, 10.0, (0.0, 20.0, 0.0), 1.5, 3.0, 4.0, 0.8)
    assert r == 0.0 and d == east and v == max_speed_from_distance(4.0, 3.0, 10.0)
    assert plan_turn((0.0, 10.0, 0.0), 0.3, east, 10.0, (0.0, 20.0, -1.0), 1.5, 3.0, 4.0, 0.8)[0] == 0.0
    v, r, _ = plan_turn((0.0, 10.0, 0.0), 0.3, east, 0.4, (10.0, 10.0, 0.0), 1.5, 3.0, 4.0, 0.8)
    assert r == pytest.approx(0.2)  # half of a short leg in
    assert v == pytest.approx(math.sqrt(1.5 * 0.2))


def test_passed_corner_by_radius_or_by_the_halving_plane() -> None:
    c = PassedCorner(3, (10.0, 0.0, 0.0), 0.3, (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    assert not c.passed(9.0, 0.0, 0.0) and not c.passed(9.5, -0.4, 0.0)
    assert c.passed(9.8, 0.1, 0.0)  # within the radius
    assert c.passed(10.0, 0.5, 0.0)  # beyond the plane (normal (1, 1)) but 0.5 m off
    assert c.index == 3


# -- the trajectory -----------------------------------------------------------------------------

def test_straight_on_waypoint_is_flown_through_at_cruise_speed() -> None:
    traj = _traj()
    traj.set_waypoints([((20.0, 0.0, 0.0), NAN, 0.0), ((40.0, 0.0, 0.0), NAN, 0.0)])
    rows = _fly(traj)
    assert _speed_near(rows, (20.0, 0.0, 0.0)) > 4.9  # no slow-down at all
    assert traj.reached == (0, 1) and traj.finished
    assert rows[-1][2] == 0.0  # at rest at the last


def test_a_corner_is_turned_at_the_corner_speed_without_a_jump_in_speed() -> None:
    traj = _traj()
    traj.set_waypoints([((20.0, 0.0, 0.0), NAN, 0.0), ((20.0, 20.0, 0.0), NAN, 0.0)])
    rows = _fly(traj)
    v_turn = math.sqrt(0.5 * 3.0 * 0.3)
    speeds = [s for _, _, s, _, _ in rows]
    k = min(range(len(rows)), key=lambda i: math.dist(rows[i][1], (20.0, 0.0, 0.0)))
    assert min(speeds[k - 200:k + 200]) == pytest.approx(v_turn, rel=0.02)  # slowed to it, no further
    # the speed never jumps (until the last waypoint's radius cuts its slow tail, as without a turn)
    turn = [s for (_, p, s, _, _) in rows if math.dist(p, (20.0, 20.0, 0.0)) > 1.0]
    assert max(abs(b - a) for a, b in zip(turn, turn[1:])) <= 3.0 * DT + 1e-9  # MPC_ACC_HOR 3
    # the carrot rounds the corner on the circle tangent to both legs 0.3 m from it (radius 0.3 m:
    # 0.124 m from the corner at its middle), so the follower stays inside the turn
    assert 0.10 < min(math.dist(p, (20.0, 0.0, 0.0)) for _, p, _, _, _ in rows) < 0.15
    assert max(p[0] for _, p, _, _, _ in rows) < 20.0 + 0.01
    assert traj.reached == (0, 1)


def test_flying_through_saves_time_against_stopping() -> None:
    # a waypoint straight on and a 27 deg bend (passed at 1.4 m/s): the right-angle corner gains
    # nothing on a 0.3 m radius, where stopping is cut short by the radius as much as the turn is
    def time(turn_acc: float) -> float:
        traj = _traj(turn_acc)
        traj.set_waypoints([((20.0, 0.0, 0.0), NAN, 0.0), ((40.0, 0.0, 0.0), NAN, 0.0),
                            ((60.0, 10.0, 0.0), NAN, 0.0)])
        return _fly(traj)[-1][0]

    assert time(1.5) < time(0.0) - 1.0


@pytest.mark.parametrize("why", ["hold", "stop", "climb", "off"])
def test_stops_where_it_must(why: str) -> None:
    """A hold time, a waypoint the caller names (a heading to reach), a next leg that climbs more
    than the limit, or fly-through off (MPC_XY_TRAJ_P 0): the carrot stops at the waypoint."""
    traj = _traj(0.0 if why == "off" else 1.5)
    nxt = (40.0, 0.0, -2.0 if why == "climb" else 0.0)
    traj.set_waypoints([((20.0, 0.0, 0.0), NAN, 1.0 if why == "hold" else 0.0), (nxt, NAN, 0.0)],
                       stops=[0] if why == "stop" else ())
    rows = _fly(traj)
    assert _speed_near(rows, (20.0, 0.0, 0.0)) == 0.0
    assert traj.reached == (0, 1)


def test_off_is_the_old_follower_exactly() -> None:
    def targets(fly_through: bool) -> list[tuple[float, ...]]:
        traj = LineTrajectory(sample_spacing_m=0.05, acceptance_radius_m=0.3, cruise_speed_m_s=5.0, lookahead_m=0.5)
        traj.set_acceleration(3.0)
        traj.set_jerk(4.0)
        if fly_through:
            traj.set_fly_through(0.0, 0.8)
        traj.set_waypoints([((20.0, 0.0, 0.0), NAN, 0.0), ((20.0, 20.0, 0.0), NAN, 0.0)])
        return [r[1] + r[3] for r in _fly(traj)]

    assert targets(True) == targets(False)


def test_a_corner_cut_wider_than_the_radius_is_still_reached_in_order() -> None:
    # GIVEN a sluggish follower (no feed-forward, low gain) that passes a 90 deg corner outside its
    # radius WHEN the carrot goes on THEN the corner is reported reached once the vehicle is past
    # it, before the next waypoint
    traj = _traj()
    traj.set_waypoints([((10.0, 0.0, 0.0), NAN, 0.0), ((10.0, 10.0, 0.0), NAN, 0.0),
                        ((0.0, 10.0, 0.0), NAN, 0.0)])
    rows = _fly(traj, gain=1.0, ff=False, seconds=120.0)
    closest = min(math.dist(p, (10.0, 0.0, 0.0)) for _, p, _, _, _ in rows)
    assert closest > 0.3  # it never came within the radius
    assert traj.reached == (0, 1, 2)
    t_reached = next(t for t, _, _, _, r in rows if 0 in r)
    t_closest = min(rows, key=lambda r: math.dist(r[1], (10.0, 0.0, 0.0)))[0]
    assert abs(t_reached - t_closest) < 1.0  # about when it passed, not at the next waypoint


def test_a_speed_change_in_the_middle_keeps_the_turn_within_the_new_speed() -> None:
    traj = _traj()
    traj.set_waypoints([((30.0, 0.0, 0.0), NAN, 0.0), ((60.0, 0.0, 0.0), NAN, 0.0)])
    pos, t, near = (0.0, 0.0, 0.0), 0.0, []
    while not traj.finished and t < 60.0:
        if t >= 3.0:
            traj.set_cruise_speed(2.0)
        tgt = traj.update(pos, t)
        pos = tuple(p + (vf + 2.0 * (g - p)) * DT for p, g, vf in zip(pos, tgt, traj.target_velocity))
        if abs(pos[0] - 30.0) < 0.5:
            near.append(math.sqrt(sum(c * c for c in traj.target_velocity)))
        t += DT
    assert min(near) > 1.95 and max(near) < 2.0 + 1e-9  # flown through, at the new cruise speed
    assert traj.reached == (0, 1)
