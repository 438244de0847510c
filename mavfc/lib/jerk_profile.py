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
of a leg) and lowers the peak speed, by bisection, when the leg is too short to reach cruise.
"""

from __future__ import annotations

import math

__all__ = ["JerkProfile", "plan", "trapezoid_at"]


class JerkProfile:
    """Distance, speed and acceleration against time for phases of constant jerk, starting at
    distance 0 with speed ``v0`` and zero acceleration."""

    __slots__ = ("_t", "_s", "_v", "_a", "_j", "duration", "distance")

    def __init__(self, phases: list[tuple[float, float]], v0: float) -> None:
        """``phases``: (duration s, jerk m/s³) in order; zero durations are skipped."""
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

    def at(self, t: float) -> tuple[float, float, float]:
        """(distance m, speed m/s, acceleration m/s²) ``t`` s after the start; at rest at the end."""
        if t >= self.duration:
            return self.distance, 0.0, 0.0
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


def plan(length: float, v0: float, cruise: float, accel: float, jerk: float) -> JerkProfile:
    """From speed ``v0`` (zero acceleration) to rest after ``length`` m, cruising at ``cruise`` in
    between, with acceleration <= ``accel`` and jerk <= ``jerk`` (all > 0). A leg too short for
    the cruise speed peaks lower; a carrot too fast to stop within ``length`` brakes at once
    (and ends past it: the caller clamps)."""
    v0 = max(0.0, v0)
    brake, d_brake = _ramp(v0, 0.0, accel, jerk)
    if d_brake >= length or cruise <= 0.0:
        return JerkProfile(brake, v0)

    def covered(vp: float) -> float:
        return _ramp(v0, vp, accel, jerk)[1] + _ramp(vp, 0.0, accel, jerk)[1]

    vp = cruise
    if covered(cruise) > length:
        # covered(v0) = d_brake <= length < covered(cruise): the peak lies between them (below v0
        # too, when slowing down); keep covered(lo) <= length < covered(hi)
        lo, hi = v0, cruise
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if covered(mid) > length:
                hi = mid
            else:
                lo = mid
        vp = lo
    up, d_up = _ramp(v0, vp, accel, jerk)
    down, d_down = _ramp(vp, 0.0, accel, jerk)
    cruise_s = max(0.0, (length - d_up - d_down) / vp) if vp > 0.0 else 0.0
    return JerkProfile([*up, (cruise_s, 0.0), *down], v0)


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
