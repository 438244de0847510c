"""Heading in the AUTO modes: PX4's ``MPC_YAW_MODE`` (pure maths, plain floats).

PX4 (``FlightTaskAuto``) decides the heading of every autonomous leg (mission, Goto, the return
leg of RTL) the same way, and a PX4 user expects it:

* an explicit yaw (a mission item's param4, DO_REPOSITION's param4) wins;
* otherwise ``MPC_YAW_MODE``: 0 towards the waypoint the vehicle flies to, 1 towards home,
  2 away from home, 3 along the trajectory (the direction of the velocity setpoint),
  4 towards the waypoint but turn first, then fly (the navigator holds the leg until the yaw
  setpoint is within ``MIS_YAW_ERR`` of the heading);
* close to the point the heading is taken from, the bearing is noise (a few centimetres of
  position error swing it by tens of degrees), so PX4 stops updating it: modes 0, 1, 2 while the
  vector is shorter than the waypoint's acceptance radius, mode 3 while the velocity setpoint is
  under 0.1 m/s or the waypoint is within 2 m. PX4's acceptance radius is ``NAV_ACC_RAD`` = 10 m;
  ours is 0.3 m (the paper's precise waypoints), so the distance here is at least
  :data:`MIN_DISTANCE_M` (PX4's own 2 m of mode 3), not the radius alone.

While no new heading is computed, :class:`AutoHeading` keeps the last one it computed, so a turn
that has begun is finished at ``MPC_YAWRAUTO_MAX`` rather than frozen half-way (PX4 freezes the
rate-limited setpoint instead: on a short leg its vehicle can stop turning at an arbitrary
heading). Takeoff and landing keep the heading they start with: the navigator does not ask here.
"""

from __future__ import annotations

import math

from mavfc.frames import wrap_pi

__all__ = ["MIN_DISTANCE_M", "MIN_SPEED_M_S", "AWAY_FROM_HOME", "ALONG_TRAJECTORY", "TOWARDS_HOME",
           "TOWARDS_WAYPOINT", "YAW_FIRST", "AutoHeading", "heading_from_mode", "yaw_aligned"]

TOWARDS_WAYPOINT, TOWARDS_HOME, AWAY_FROM_HOME, ALONG_TRAJECTORY, YAW_FIRST = 0, 1, 2, 3, 4
MIN_DISTANCE_M = 2.0  # nearer than this (or the acceptance radius, if larger) the heading is kept
MIN_SPEED_M_S = 0.1  # mode 3: a slower velocity setpoint has no useful direction

Vec2 = tuple[float, float]


def _heading_of(dn: float, de: float, min_len: float) -> float:
    if not (math.isfinite(dn) and math.isfinite(de)) or math.hypot(dn, de) <= min_len:
        return math.nan
    return math.atan2(de, dn)


def heading_from_mode(mode: int, pos_ne: Vec2, waypoint_ne: Vec2, home_ne: Vec2 | None,
                      velocity_sp_ne: Vec2, acceptance_radius_m: float) -> float:
    """The heading (rad, 0 = north, +pi/2 = east) ``MPC_YAW_MODE`` asks for now, or NaN = keep the
    present one (too close, no home, no velocity setpoint, an unknown mode).

    ``waypoint_ne`` is the point the vehicle flies to on this leg, ``home_ne`` None when there is
    no home, ``velocity_sp_ne`` the trajectory's velocity setpoint (mode 3)."""
    near = max(acceptance_radius_m if math.isfinite(acceptance_radius_m) else 0.0, MIN_DISTANCE_M)
    if mode in (TOWARDS_WAYPOINT, YAW_FIRST):
        return _heading_of(waypoint_ne[0] - pos_ne[0], waypoint_ne[1] - pos_ne[1], near)
    if mode in (TOWARDS_HOME, AWAY_FROM_HOME):
        if home_ne is None:
            return math.nan
        sign = 1.0 if mode == TOWARDS_HOME else -1.0
        return _heading_of(sign * (home_ne[0] - pos_ne[0]), sign * (home_ne[1] - pos_ne[1]), near)
    if mode == ALONG_TRAJECTORY:
        to_wp = math.hypot(waypoint_ne[0] - pos_ne[0], waypoint_ne[1] - pos_ne[1])
        if not to_wp > MIN_DISTANCE_M:
            return math.nan
        return _heading_of(velocity_sp_ne[0], velocity_sp_ne[1], MIN_SPEED_M_S)
    return math.nan


def yaw_aligned(target_rad: float, setpoint_rad: float, tolerance_rad: float) -> bool:
    """Mode 4's "turned first": the (rate-limited) yaw setpoint is within ``tolerance_rad`` of the
    heading asked for. No heading asked for, or no setpoint (yaw unknown), counts as aligned: there
    is nothing to wait for, and waiting for ever would strand the vehicle."""
    if not (math.isfinite(target_rad) and math.isfinite(setpoint_rad)):
        return True
    return abs(wrap_pi(target_rad - setpoint_rad)) < tolerance_rad


class AutoHeading:
    """The heading target of the active AUTO mode, kept between the steps that compute none."""

    __slots__ = ("target",)

    def __init__(self) -> None:
        self.target = math.nan

    def reset(self) -> None:
        """A new mode: nothing asked for yet (the navigator then holds the heading it starts with)."""
        self.target = math.nan

    def update(self, mode: int, pos_ne: Vec2, waypoint_ne: Vec2, home_ne: Vec2 | None,
               velocity_sp_ne: Vec2, acceptance_radius_m: float, explicit_rad: float = math.nan) -> float:
        """This step's heading target: ``explicit_rad`` when finite, else :func:`heading_from_mode`,
        else the last target (NaN until there is one)."""
        h = explicit_rad if math.isfinite(explicit_rad) else heading_from_mode(
            mode, pos_ne, waypoint_ne, home_ne, velocity_sp_ne, acceptance_radius_m)
        if math.isfinite(h):
            self.target = wrap_pi(h)
        return self.target
