"""The navigator after an estimator reset (PX4's flight-task reset handling), alone on a bus: the
setpoint moves with the jump so the vehicle does not fly it back; a point the mode latched from
the estimate (Hold, Land) stays moved, where the vehicle physically is; a commanded point (a
Goto, the mission's waypoints) is then flown to at no more than the cruise speed."""

from __future__ import annotations

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.navigator import NavigatorModule
from mavfc.msgs import Mission, MissionItem, NavState, VehicleLocalPosition, VehicleStatus

JUMP = (3.0, -1.0, -0.5)


class Rig:
    def __init__(self, nav: NavState, params: dict[str, float] | None = None) -> None:
        self.ap = Autopilot(Hal(), LockstepClock(), [NavigatorModule], param_overrides=params or {})
        self.bus = self.ap.bus
        self.bus.publication("vehicle_status").publish(VehicleStatus(0, 0, True, nav, False))
        self.t = 0
        self.resets = (0, 0)
        self.pos = (0.0, 0.0, -2.0)

    def step(self, jump: tuple[float, float, float] | None = None, follow: bool = True):  # type: ignore[no-untyped-def]
        """One 10 ms step of an ideal vehicle on the setpoint; ``jump``: the estimate jumps by it."""
        self.t += 10_000
        self.ap.clock.set_us(self.t)
        xy, z = self.resets
        if jump is not None:
            xy, z = xy + 1, z + 1
            self.resets = (xy, z)
            self.pos = tuple(p + j for p, j in zip(self.pos, jump))
        self.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
            self.t, self.t, self.pos, (0.0, 0.0, 0.0), ref_lat_deg=47.0, ref_lon_deg=8.0, ref_alt_amsl_m=400.0,
            xy_reset_counter=xy, delta_xy_m=(jump or JUMP)[:2], z_reset_counter=z, delta_z_m=(jump or JUMP)[2]))
        sp = self.bus.latest("trajectory_setpoint")
        if follow:
            self.pos = tuple(p if p == p else q for p, q in zip(sp.position_ned_m, self.pos))
        return sp


def test_hold_stays_where_it_physically_is() -> None:
    rig = Rig(NavState.AUTO_LOITER)
    for _ in range(10):
        before = rig.step().position_ned_m
    sp = rig.step(JUMP)
    assert sp.position_ned_m == pytest.approx(tuple(b + j for b, j in zip(before, JUMP)))
    for _ in range(300):
        sp = rig.step()
    assert sp.position_ned_m == pytest.approx(tuple(b + j for b, j in zip(before, JUMP)))  # kept


def test_a_mission_setpoint_moves_with_the_jump_then_returns_to_its_carrot_at_cruise_speed() -> None:
    rig = Rig(NavState.AUTO_MISSION, params={"MPC_XY_CRUISE": 2.0})
    items = (MissionItem((20.0, 0.0, -2.0), 0.2), MissionItem((20.0, 5.0, -2.0), 0.2))
    rig.bus.publication("mission").publish(Mission(0, 0, items, mission_id=3))
    for _ in range(300):  # 3 s into the leg north
        before = rig.step()
    sp = rig.step(JUMP)
    p0, p1 = before.position_ned_m, sp.position_ned_m
    # the setpoint jumped with the estimate (give or take one carrot step): no dart back
    assert math.dist(p1, tuple(a + j for a, j in zip(p0, JUMP))) < 0.1
    track = [sp.position_ned_m]
    for _ in range(600):
        sp = rig.step()
        track.append(sp.position_ned_m)
        if abs(sp.position_ned_m[1]) < 1e-9 and abs(sp.position_ned_m[2] + 2.0) < 1e-9:
            break
    # back on the leg (east 0, 2 m up) within a few seconds, moving no faster than the leg plus the cruise speed
    assert abs(track[-1][1]) < 1e-9 and track[-1][2] == pytest.approx(-2.0)
    steps = [math.dist(a, b) / 0.01 for a, b in zip(track, track[1:])]
    assert max(steps) < 2.0 + 2.0 + 1.5 + 0.1  # leg, offset's horizontal and vertical speeds
    rig.step()
    for _ in range(3000):
        rig.step()
    assert rig.bus.latest("mission_progress").finished  # the mission goes on to its end

