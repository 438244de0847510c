"""Jerk-limited leg profiles (PX4's MPC_JERK_AUTO): the limits hold, the motion is continuous, the
leg ends at rest at its length, and a speed change mid-leg re-plans from the moving carrot."""

from __future__ import annotations

import math

import pytest

from mavfc.lib.jerk_profile import plan
from mavfc.lib.trajectory import LineTrajectory

DT = 1e-3


def _sampled(length: float, v0: float, cruise: float, a: float, j: float) -> tuple[float, list[tuple[float, ...]]]:
    p = plan(length, v0, cruise, a, j)
    n = int(p.duration / DT) + 20
    return p.duration, [p.at(k * DT) for k in range(n)]


@pytest.mark.parametrize(("length", "cruise", "a", "j"), [
    (4.0, 1.0, 3.0, 4.0),  # the paper's square at 1 m/s: the jerk alone limits the braking
    (100.0, 5.0, 3.0, 4.0),  # PX4's defaults on a long leg: cruise is reached, a = 3 too
    (4.0, 5.0, 3.0, 4.0),  # too short for cruise: a lower peak with an a = 3 plateau
    (0.3, 1.0, 3.0, 4.0),  # too short even for the acceleration limit: jerk-only ramps
])
def test_rest_to_rest_within_limits_and_continuous(length: float, cruise: float, a: float, j: float) -> None:
    _, samples = _sampled(length, 0.0, cruise, a, j)
    s_end, v_end, a_end = samples[-1]
    assert s_end == pytest.approx(length, abs=1e-9) and v_end == 0.0 and a_end == 0.0
    for (s0, v0, a0), (s1, v1, a1) in zip(samples, samples[1:]):
        assert v0 <= cruise + 1e-9 and abs(a0) <= a + 1e-9
        assert abs(a1 - a0) <= j * DT + 1e-9  # the acceleration never jumps
        assert s1 - s0 == pytest.approx(0.5 * (v0 + v1) * DT, abs=1e-6)  # distance is the speed's integral
        assert v1 - v0 == pytest.approx(0.5 * (a0 + a1) * DT, abs=1e-6)
        assert s1 >= s0 - 1e-12  # never backwards


def test_short_leg_peaks_as_high_as_it_can() -> None:
    # 4 m at most 5 m/s: the two ramps (a = 3, j = 4) meet at the largest peak that fits
    p = plan(4.0, 0.0, 5.0, 3.0, 4.0)
    peak = max(p.at(k * DT)[1] for k in range(int(p.duration / DT)))
    assert 2.4 < peak < 2.6
    assert p.distance == pytest.approx(4.0, abs=1e-6)
    assert plan(4.0, 0.0, 5.0, 3.0, 4.0).duration < plan(4.0, 0.0, 2.0, 3.0, 4.0).duration


@pytest.mark.parametrize(("v0", "cruise"), [(1.0, 3.0), (3.0, 1.0)])
def test_replan_from_a_moving_carrot_reaches_the_new_speed_then_rest(v0: float, cruise: float) -> None:
    _, samples = _sampled(30.0, v0, cruise, 3.0, 4.0)
    assert samples[0][1] == v0
    assert max(abs(x[1] - cruise) for x in samples[len(samples) // 2 - 5:len(samples) // 2 + 5]) < 1e-9
    assert samples[-1][0] == pytest.approx(30.0, abs=1e-9) and samples[-1][1] == 0.0


def test_too_fast_to_stop_brakes_at_once() -> None:
    p = plan(0.1, 3.0, 3.0, 3.0, 4.0)
    assert p.at(0.0)[1] == 3.0 and p.at(DT)[1] < 3.0  # slowing from the first instant
    assert p.distance > 0.1  # runs past the end; the trajectory clamps the carrot to it


def test_trajectory_with_jerk_brakes_gently_into_the_waypoint() -> None:
    # GIVEN the square's leg at PX4's defaults WHEN MPC_JERK_AUTO 4 THEN the carrot's acceleration
    # ramps (no step bigger than j dt) and the leg takes longer than the trapezoid's
    def fly(jerk: float) -> tuple[list[float], float]:
        traj = LineTrajectory(sample_spacing_m=0.01, acceptance_radius_m=0.01, cruise_speed_m_s=1.0, lookahead_m=2.0)
        traj.set_acceleration(3.0)
        traj.set_jerk(jerk)
        traj.set_waypoints([((4.0, 0.0, 0.0), math.nan, 0.0)])
        acc, t, pos = [], 0.0, (0.0, 0.0, 0.0)
        while pos != (4.0, 0.0, 0.0) and t < 10.0:  # until the carrot sits on the end point
            pos = traj.update(pos, t)  # an ideal follower on the carrot
            acc.append(traj.target_acceleration[0])
            t += 0.01
        return acc[:-1], t

    smooth, t_smooth = fly(4.0)
    steps, t_steps = fly(0.0)
    assert max(abs(b - a) for a, b in zip(smooth, smooth[1:])) <= 4.0 * 0.01 + 1e-9
    assert max(abs(b - a) for a, b in zip(steps, steps[1:])) >= 3.0  # the trapezoid's jumps
    # the profiles take 5.0 s and 4.33 s; the carrot reaches the end point one spacing (0.01 m) early,
    # which the S-curve creeps over and the trapezoid brakes through
    assert 4.6 < t_smooth <= 5.0 and 4.2 < t_steps <= 4.0 + 1.0 / 3.0


@pytest.mark.parametrize("jerk", [4.0, 0.0])
def test_trajectory_speed_change_mid_leg_is_continuous(jerk: float) -> None:
    # the trapezoid (jerk 0) used to put its carrot where the new speed would have been from the
    # start of the leg: 5 s x 4 m/s ahead, or far behind on a slow-down, and the vehicle waited
    traj = LineTrajectory(sample_spacing_m=0.01, acceptance_radius_m=0.01, cruise_speed_m_s=1.0, lookahead_m=5.0)
    traj.set_acceleration(3.0)
    traj.set_jerk(jerk)
    traj.set_waypoints([((40.0, 0.0, 0.0), math.nan, 0.0)])
    k, pos, speeds = 0, (0.0, 0.0, 0.0), []
    while pos != (40.0, 0.0, 0.0) and k < 6000:  # until the carrot sits on the end point
        if k == 500:
            traj.set_cruise_speed(4.0)  # DO_CHANGE_SPEED in the middle of the leg, at 1 m/s
        pos = traj.update(pos, k * 0.01)
        speeds.append(traj.target_velocity[0])
        k += 1
    speeds = speeds[:-1]
    assert speeds[499] == pytest.approx(1.0) and max(speeds) == pytest.approx(4.0, abs=1e-6)
    assert max(abs(b - a) for a, b in zip(speeds, speeds[1:])) <= 3.0 * 0.01 + 1e-9  # no jump in speed
    assert k * 0.01 < 5.0 + 36.0 / 4.0 + 3.0  # the rest of the leg at 4 m/s
