"""Trapezoidal carrot profile and leg starts at the reached waypoint (mavfc additions to the
paper's line-sampling algorithm)."""

import math

from mavfc.lib.trajectory import LineTrajectory

DT = 0.01


def _fly(traj: LineTrajectory, seconds: float, lag: float = 0.0):
    """An ideal follower that sits exactly on the carrot (optionally lagging by a fraction)."""
    pos = (0.0, 0.0, 0.0)
    out = []
    t = 0.0
    for _ in range(int(seconds / DT)):
        tgt = traj.update(pos, t)
        pos = tuple(p + (1.0 - lag) * (g - p) for p, g in zip(pos, tgt))
        out.append((t, tgt, traj.target_velocity, traj.target_acceleration))
        t += DT
    return out


def test_trapezoid_speed_ramps_up_and_down_with_acceleration_feedforward():
    # GIVEN a 4 m leg, cruise 1 m/s, 1 m/s^2 WHEN flown THEN speed 0 -> 1 -> 0 and accel +1 / 0 / -1
    traj = LineTrajectory(sample_spacing_m=0.01, acceptance_radius_m=0.05, cruise_speed_m_s=1.0, lookahead_m=2.0)
    traj.set_acceleration(1.0)
    traj.set_waypoints([((4.0, 0.0, 0.0), math.nan, 0.0)])
    out = _fly(traj, 6.0)
    speeds = [v[0] for _, _, v, _ in out]
    accels = [a[0] for _, _, _, a in out]
    assert max(speeds) <= 1.0 + 1e-9 and abs(max(speeds) - 1.0) < 1e-6
    assert speeds[5] < 0.1  # starts from rest
    assert abs(accels[10] - 1.0) < 1e-9 and abs(accels[250]) < 1e-9
    assert any(abs(a + 1.0) < 1e-9 for a in accels[300:480])
    assert traj.finished and out[-1][1] == (4.0, 0.0, 0.0)


def test_short_leg_is_triangular():
    traj = LineTrajectory(sample_spacing_m=0.01, acceptance_radius_m=0.05, cruise_speed_m_s=2.0, lookahead_m=2.0)
    traj.set_acceleration(1.0)
    traj.set_waypoints([((1.0, 0.0, 0.0), math.nan, 0.0)])
    out = _fly(traj, 3.0)
    assert max(v[0] for _, _, v, _ in out) <= math.sqrt(1.0) + 1e-6


def test_next_leg_starts_at_the_reached_waypoint_not_the_vehicle():
    # GIVEN a wide acceptance radius WHEN the vehicle is accepted off the waypoint THEN the next leg
    # is the straight line from that waypoint (points on it have y == 0 exactly)
    traj = LineTrajectory(sample_spacing_m=0.1, acceptance_radius_m=0.3)
    traj.set_waypoints([((1.0, 0.0, 0.0), math.nan, 0.0), ((1.0, 2.0, 0.0), math.nan, 0.0)])
    traj.update((0.9, 0.2, 0.0), 0.0)  # accepted at the first waypoint, 0.2 m off in y... and x
    tgt = traj.update((0.9, 0.2, 0.0), 0.01)
    assert traj.reached_index == 0
    assert tgt[0] == 1.0  # on the line x = 1 between the two waypoints
