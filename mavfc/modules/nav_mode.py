"""The navigator's mode base, shared by the mode files (``navigator``, ``nav_goto``, ``nav_orbit``).

A mode has ``on_activation`` (latch targets) and ``on_active`` (return this step's position target,
NaN axes velocity-controlled, and velocity). A mode that wants a heading sets ``nav.yaw_target``
(and optionally ``nav.yaw_rate_ff``) in ``on_active``, or calls ``nav.face`` for a leg flown to a
waypoint (PX4's ``MPC_YAW_MODE``); the navigator slews the published yaw setpoint to it at
``MPC_YAWRAUTO_MAX``. Left NaN, the heading latched at activation is held (or the turn the last
``face`` began is finished); ``nav.yaw_free`` = True leaves yaw uncontrolled. It lives in its own
file so the mode files can import it without importing the navigator module that registers them
(they import the navigator only for type checking, so the navigator imports them at the top
without a cycle).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

from mavfc.lib.trajectory import LineTrajectory
from mavfc.msgs import Vec3

if TYPE_CHECKING:
    from mavfc.modules.navigator import NavigatorModule

NAN3: Vec3 = (math.nan, math.nan, math.nan)


def leg_follower(cfg: Mapping[str, float], cruise_m_s: float) -> LineTrajectory:
    """The carrot every autonomous mode flies its legs with: the navigator's line spacing,
    acceptance radius and lookahead, ``cruise_m_s``, and PX4's limits along the leg
    (``MPC_ACC_HOR``, ``MPC_JERK_AUTO``). Waypoints are the caller's."""
    traj = LineTrajectory(sample_spacing_m=cfg["NAV_LINE_STEP"], acceptance_radius_m=cfg["NAV_ACC_RAD"],
                          lookahead_m=cfg["NAV_LOOKAHEAD"])
    traj.set_cruise_speed(cruise_m_s)
    traj.set_acceleration(cfg["MPC_ACC_HOR"])
    traj.set_jerk(cfg["MPC_JERK_AUTO"])
    return traj


class Mode:
    """A navigator mode. ``target`` is a position (NaN axes velocity-controlled) and ``velocity``."""

    def __init__(self, nav: NavigatorModule) -> None:
        self.nav = nav

    def on_activation(self, pos: Vec3) -> None: ...

    def on_deactivation(self) -> None: ...

    def on_active(self, pos: Vec3, t_s: float) -> tuple[Vec3, Vec3]:
        raise NotImplementedError

    def on_position_reset(self, delta: Vec3) -> bool:
        """The estimator jumped its position by ``delta`` (NED m). True: the mode moved its own
        targets with it (a point it latched from the estimate, to stay where it physically is);
        False (the default): its targets are the world's (waypoints, home), and the navigator
        moves the setpoint by ``delta`` and slews it back onto them (PX4's reset handling)."""
        return False
