"""Follow Me (PX4's AUTO.FOLLOW_TARGET): where to fly, given a target's position reports.

Pure maths for :mod:`mavfc.modules.nav_follow` (no bus, no clock): the mode feeds it the target
reports (FOLLOW_TARGET, already in local NED) and its own step times.

* :class:`TargetFilter`: the target's position and velocity. MAVSDK sends a report once a second
  (wall clock) and only its position bit set, so the velocity is learnt from successive positions
  by an alpha-beta filter, and the position is predicted between reports (the follow point moves
  smoothly instead of jumping once a second). A report that says it carries a velocity (MAVLink's
  ``est_capabilities`` bit 1) is filtered with the same gain. The gain is PX4's responsiveness
  ``FLW_TGT_RS``: 0 takes each report as it comes, towards 1 reports are trusted less (smoother,
  later).
* :class:`FollowGeometry`: the follow point, ``FLW_TGT_DST`` from the target at ``FLW_TGT_FA``
  relative to the target's course (0 in front, 90 right, 180 behind, -90 left, PX4's convention).
  The course is the target's direction of travel while it moves faster than
  :data:`MIN_COURSE_SPEED_M_S`, else the last one; at the start it is chosen so that the vehicle is
  already at its angle (it closes the distance without circling the target first). When the
  course or the angle changes, the point swings round the target at no more than
  ``FLW_TGT_MAX_VEL`` along the circle (PX4's limit on the orbital speed), so a target that turns
  back does not pull the vehicle straight across it.
* :class:`Pursuit`: the setpoint that flies to the follow point: the point's velocity plus a
  closing speed that is never more than can be braked within the remaining distance at the
  acceleration limit, both limited in speed and acceleration (PX4 smooths its follow position
  the same way), so entering the mode 20 m away neither jumps the setpoint nor overshoots.
"""

from __future__ import annotations

import math

from mavfc.frames import Vec3

MIN_COURSE_SPEED_M_S = 0.5  # below this the target's course is kept (a walking person's noise)
PREDICT_MAX_S = 3.0  # a silent target is extrapolated no further than this (the mode's timeout)
CLOSING_GAIN = 1.0  # 1/s: closing speed per metre of distance, before the braking limit
_MIN_DIST_M = 1.0  # the orbital-speed limit's radius never below this


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class TargetFilter:
    """Alpha-beta filter on the target's NED position, one update per report."""

    def __init__(self, responsiveness: float = 0.1) -> None:
        self.configure(responsiveness)
        self.reset()

    def configure(self, responsiveness: float) -> None:
        """``FLW_TGT_RS`` in [0, 1]: the position gain is ``1 - RS`` (at least 0.05), the velocity
        gain the critically damped ``alpha^2 / (2 - alpha)``."""
        rs = min(max(float(responsiveness), 0.0), 1.0) if responsiveness == responsiveness else 0.1
        self.alpha = max(1.0 - rs, 0.05)
        self.beta = self.alpha * self.alpha / (2.0 - self.alpha)

    def reset(self) -> None:
        self.initialised = False
        self.t_s = math.nan
        self.pos: Vec3 = (math.nan, math.nan, math.nan)
        self.vel: Vec3 = (0.0, 0.0, 0.0)

    def update(self, t_s: float, pos: Vec3, vel: Vec3 | None = None) -> None:
        """A report at ``t_s`` (s): position (NED m; a NaN down is "no altitude") and, when the
        report carries one, velocity (NED m/s)."""
        if not self.initialised:
            self.initialised = True
            self.t_s, self.pos = t_s, pos
            self.vel = vel if vel is not None else (0.0, 0.0, 0.0)
            return
        dt = t_s - self.t_s
        if not dt > 0.0:  # a report stamped with the same time: the newer position, no velocity from it
            self.pos = pos
            return
        a, b = self.alpha, self.beta
        pred = [p + v * dt for p, v in zip(self.pos, self.vel)]
        new_p, new_v = [], []
        for i in range(3):
            m = pos[i]
            if m != m:  # no measurement on this axis (the down axis without an altitude)
                new_p.append(m)
                new_v.append(0.0)
                continue
            r = m - pred[i] if pred[i] == pred[i] else 0.0
            p = pred[i] + a * r if pred[i] == pred[i] else m
            v = self.vel[i]
            given = vel[i] if vel is not None else math.nan
            v = v + a * (given - v) if given == given else v + b * r / dt
            new_p.append(p)
            new_v.append(v)
        self.pos = (new_p[0], new_p[1], new_p[2])
        self.vel = (new_v[0], new_v[1], new_v[2])
        self.t_s = t_s

    def age_s(self, t_s: float) -> float:
        return t_s - self.t_s if self.initialised else math.inf

    def predict(self, t_s: float) -> tuple[Vec3, Vec3]:
        """(position, velocity) at ``t_s``, extrapolated at most :data:`PREDICT_MAX_S`."""
        dt = min(max(t_s - self.t_s, 0.0), PREDICT_MAX_S)
        p = self.pos
        v = self.vel
        return (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt), v


class FollowGeometry:
    """The follow point about the target, its angle slewed at the orbital-speed limit."""

    def __init__(self) -> None:
        self.course = math.nan  # the target's direction of travel (rad from north)
        self.angle = math.nan  # the bearing from the target to the follow point now

    def start(self, target_ne: tuple[float, float], vehicle_ne: tuple[float, float], follow_angle_rad: float) -> None:
        """Begin where the vehicle is: its bearing from the target is taken as course + angle."""
        dn, de = vehicle_ne[0] - target_ne[0], vehicle_ne[1] - target_ne[1]
        here = math.atan2(de, dn) if dn * dn + de * de > 1e-6 else _wrap(math.pi + follow_angle_rad)
        self.angle = here
        self.course = _wrap(here - follow_angle_rad)

    def step(self, dt: float, target_ne: tuple[float, float], target_vel_ne: tuple[float, float],
             follow_angle_rad: float, distance_m: float, max_orbital_m_s: float) -> tuple[float, float]:
        """The follow point (NE m) after ``dt`` s."""
        vn, ve = target_vel_ne
        if vn * vn + ve * ve > MIN_COURSE_SPEED_M_S * MIN_COURSE_SPEED_M_S:
            self.course = math.atan2(ve, vn)
        want = _wrap(self.course + follow_angle_rad)
        if self.angle != self.angle:
            self.angle = want
        step = max(max_orbital_m_s, 0.0) / max(distance_m, _MIN_DIST_M) * max(dt, 0.0)
        err = _wrap(want - self.angle)
        self.angle = _wrap(self.angle + (err if abs(err) <= step else math.copysign(step, err)))
        return (target_ne[0] + distance_m * math.cos(self.angle), target_ne[1] + distance_m * math.sin(self.angle))


class Pursuit:
    """A horizontal setpoint (position, velocity) flown to a moving goal within speed and
    acceleration limits, braking in time."""

    def __init__(self) -> None:
        self.pos = (math.nan, math.nan)
        self.vel = (0.0, 0.0)
        self.acc = (0.0, 0.0)

    def reset(self, pos_ne: tuple[float, float], vel_ne: tuple[float, float]) -> None:
        self.pos = pos_ne
        self.vel = vel_ne if all(map(math.isfinite, vel_ne)) else (0.0, 0.0)
        self.acc = (0.0, 0.0)

    def step(self, dt: float, goal_ne: tuple[float, float], goal_vel_ne: tuple[float, float], max_speed_m_s: float,
             max_acc_m_s2: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """(position, velocity) of the setpoint after ``dt`` s; :attr:`acc` is its acceleration."""
        if not dt > 0.0:
            return self.pos, self.vel
        en, ee = goal_ne[0] - self.pos[0], goal_ne[1] - self.pos[1]
        d = math.hypot(en, ee)
        a_max = max(max_acc_m_s2, 0.1)
        closing = min(CLOSING_GAIN * d, math.sqrt(2.0 * a_max * d))
        wn, we = goal_vel_ne
        if d > 1e-9:
            wn += closing * en / d
            we += closing * ee / d
        w = math.hypot(wn, we)
        if w > max_speed_m_s > 0.0:
            wn, we = wn * max_speed_m_s / w, we * max_speed_m_s / w
        dn, de = wn - self.vel[0], we - self.vel[1]
        dv = math.hypot(dn, de)
        if dv > a_max * dt:
            dn, de = dn * a_max * dt / dv, de * a_max * dt / dv
        self.vel = (self.vel[0] + dn, self.vel[1] + de)
        self.acc = (dn / dt, de / dt)
        self.pos = (self.pos[0] + self.vel[0] * dt, self.pos[1] + self.vel[1] * dt)
        return self.pos, self.vel
