"""Jerk-limited speed profiles along a line (PX4's ``MPC_JERK_AUTO``): pure maths, no bus or clock.

Why: a trapezoidal profile switches the acceleration on and off at once, so at the end of a leg
the carrot goes from braking at ``MPC_ACC_HOR`` to standing still in one step. A multicopter turns
acceleration into tilt, and tilting takes time, so it runs past the carrot: at PX4's 3 m/s² the
paper's square (1 m/s, 4 m legs) was flown 0.2 m outside its corners, against 0.1 m at 1 m/s².
Limiting the jerk ramps the acceleration in and out instead, as PX4's auto modes do.

:func:`trapezoid_at` is the profile without the jerk limit (``MPC_JERK_AUTO`` 0). A jerk-limited
profile is a list of phases of constant jerk, integrated exactly (cubic in time): speed-up
ramp, cruise, slow-down ramp to rest at the leg's end. Each ramp is the classic three-phase one
(jerk +j, 0, -j) whose middle phase vanishes when the speed change is too small to reach the
acceleration limit. :func:`plan` also starts from a moving carrot (a speed change in the middle
of a leg) and lowers the peak speed, by bisection, when the leg is too short to reach cruise; it
ends at rest, or at a given speed for a waypoint flown through (PX4's missions do not stop at a
waypoint with no hold time: :func:`corner_speed` is how fast the turn there may be flown).
"""

from __future__ import annotations

import math

__all__ = ["JerkProfile", "corner_speed", "max_speed_from_distance", "plan", "trapezoid_at"]


class JerkProfile:
    """Distance, speed and acceleration against time for phases of constant jerk, starting at
    distance 0 with speed ``v0`` and zero acceleration, ending with speed ``end_speed``."""

    __slots__ = ("_t", "_s", "_v", "_a", "_j", "duration", "distance", "end_speed")

    def __init__(self, phases: list[tuple[float, float]], v0: float, end_speed: float = 0.0) -> None:
        """``phases``: (duration s, jerk m/s³) in order; zero durations are skipped. ``end_speed`` is
        the speed the phases end with, given rather than integrated so that a leg that ends at rest
        ends at exactly 0."""
        t = s = a = 0.0
        v = float(v0)
        self._t: list[float] = []
        self._s: list[float] = []
        self._v: list[float] = []
        self._a: list[float] = []
        self._j: list[float] = []
        for dur, j in phases:
            if dur <= 0.0:
                continue
            self._t.append(t)
            self._s.append(s)
            self._v.append(v)
            self._a.append(a)
            self._j.append(j)
            s += v * dur + 0.5 * a * dur * dur + j * dur * dur * dur / 6.0
            v += a * dur + 0.5 * j * dur * dur
            a += j * dur
            t += dur
        self.duration = t
        self.distance = s
        self.end_speed = float(end_speed)

    def at(self, t: float) -> tuple[float, float, float]:
        """(distance m, speed m/s, acceleration m/s²) ``t`` s after the start; after the end, the
        end (at rest, or at ``end_speed``)."""
        if t >= self.duration:
            return self.distance, self.end_speed, 0.0
        ts = self._t
        if not ts or t <= 0.0:
            return 0.0, (self._v[0] if ts else 0.0), 0.0
        k = len(ts) - 1
        while ts[k] > t:
            k -= 1
        u = t - ts[k]
        v, a, j = self._v[k], self._a[k], self._j[k]
        return (self._s[k] + v * u + 0.5 * a * u * u + j * u * u * u / 6.0, v + a * u + 0.5 * j * u * u,
                a + j * u)


def _ramp(v0: float, v1: float, a: float, j: float) -> tuple[list[tuple[float, float]], float]:
    """Phases from speed ``v0`` to ``v1`` (zero acceleration at both ends) with |acceleration| <=
    ``a`` and |jerk| = ``j``, and the distance they cover (the ramp is point-symmetric: its mean speed is the mean of
    the two ends)."""
    dv = v1 - v0
    if dv == 0.0:
        return [], 0.0
    sg = 1.0 if dv > 0.0 else -1.0
    m = abs(dv)
    ap = min(a, math.sqrt(m * j))
    tj = ap / j
    ta = max(0.0, m / ap - tj)
    return [(tj, sg * j), (ta, 0.0), (tj, -sg * j)], 0.5 * (v0 + v1) * (2.0 * tj + ta)


def plan(length: float, v0: float, cruise: float, accel: float, jerk: float, v_end: float = 0.0) -> JerkProfile:
    """From speed ``v0`` (zero acceleration) to speed ``v_end`` (default: rest) after ``length``
    m, cruising at ``cruise`` in between, with acceleration <= ``accel`` and jerk <= ``jerk`` (all
    > 0). ``v_end`` is cut to ``cruise``, and to what the leg can speed up to from ``v0``. A leg too
    short for the cruise speed peaks lower; a carrot too fast to slow to ``v_end`` within
    ``length`` brakes at once (and ends past it: the caller clamps)."""
    v0 = max(0.0, v0)
    v_end = min(max(0.0, v_end), cruise) if cruise > 0.0 else 0.0
    direct, d_direct = _ramp(v0, v_end, accel, jerk)
    if d_direct >= length or cruise <= 0.0:
        if v_end <= v0:
            return JerkProfile(direct, v0, v_end)
        # too short to speed up to v_end: the highest end speed it reaches (_ramp(v0, lo) <= length)
        lo, hi = v0, v_end
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if _ramp(v0, mid, accel, jerk)[1] > length:
                hi = mid
            else:
                lo = mid
        up, d_up = _ramp(v0, lo, accel, jerk)
        return JerkProfile([*up, (max(0.0, length - d_up) / lo if lo > 0.0 else 0.0, 0.0)], v0, lo)

    def covered(vp: float) -> float:
        return _ramp(v0, vp, accel, jerk)[1] + _ramp(vp, v_end, accel, jerk)[1]

    vp = cruise
    if covered(cruise) > length:
        # covered(max(v0, v_end)) = d_direct <= length < covered(cruise): the peak lies between
        # them (below v0 too, when slowing down); keep covered(lo) <= length < covered(hi)
        lo, hi = max(v0, v_end), cruise
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if covered(mid) > length:
                hi = mid
            else:
                lo = mid
        vp = lo
    up, d_up = _ramp(v0, vp, accel, jerk)
    down, d_down = _ramp(vp, v_end, accel, jerk)
    cruise_s = max(0.0, (length - d_up - d_down) / vp) if vp > 0.0 else 0.0
    return JerkProfile([*up, (cruise_s, 0.0), *down], v0, v_end)


def max_speed_from_distance(jerk: float, accel: float, distance: float, v_final: float = 0.0) -> float:
    """The highest speed from which a vehicle slows to ``v_final`` within ``distance`` m (PX4's
    ``computeMaxSpeedFromDistance``: braking at ``accel`` after the ramp time ``2 accel / jerk``,
    a conservative bound; ``jerk`` 0 = no ramp)."""
    b = 4.0 * accel * accel / jerk if jerk > 0.0 else 0.0
    c = -2.0 * accel * max(0.0, distance) - v_final * v_final
    return max(0.5 * (-b + math.sqrt(b * b - 4.0 * c)), v_final)


def corner_speed(d_in: tuple[float, float, float], d_out: tuple[float, float, float], radius_m: float,
                 accel: float) -> float:
    """How fast a waypoint may be flown through from unit direction ``d_in`` into unit direction
    ``d_out`` (PX4's ``computeMaxSpeedInWaypoint``): on the circle tangent to both legs
    ``radius_m`` from the corner, at centripetal acceleration ``accel``: sqrt(accel r tan(alpha/2)),
    alpha the opening angle between the legs (pi: straight on, no limit; 0: back, a stop)."""
    c = -(d_in[0] * d_out[0] + d_in[1] * d_out[1] + d_in[2] * d_out[2])  # cos(alpha)
    alpha = math.acos(max(-1.0, min(1.0, c)))
    if alpha >= math.pi - 1e-9:
        return math.inf
    return math.sqrt(max(0.0, accel * radius_m * math.tan(0.5 * alpha)))


def trapezoid_at(t: float, length: float, v: float, a: float) -> tuple[float, float, float]:
    """(distance, speed, acceleration) ``t`` s into a rest-to-rest leg of ``length`` m at cruise
    ``v`` with acceleration steps of ``a`` (triangular on a short leg; ``a`` 0 = constant speed,
    no end): what ``MPC_JERK_AUTO`` 0 gives, the profile before the jerk limit."""
    if a <= 0.0:
        return t * v, v, 0.0
    s_a = v * v / (2.0 * a)
    if 2.0 * s_a > length:  # triangular: never reaches cruise speed
        s_a = 0.5 * length
        v = math.sqrt(a * length)
    t_a = v / a
    t_c = (length - 2.0 * s_a) / v if v > 0.0 else 0.0
    if t <= t_a:
        return 0.5 * a * t * t, a * t, a
    if t <= t_a + t_c:
        return s_a + v * (t - t_a), v, 0.0
    t_end = 2.0 * t_a + t_c
    if t >= t_end:
        return length, 0.0, 0.0
    r = t_end - t
    return length - 0.5 * a * r * r, a * r, -a
