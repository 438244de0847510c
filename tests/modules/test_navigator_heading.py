"""The navigator alone on a bus: the heading of missions, Goto and RTL legs (PX4's MPC_YAW_MODE).

The vehicle here is ideal: it sits on the published carrot each step and its heading is the
published yaw setpoint, so what is checked is the navigator's own setpoint, not a controller's
tracking (the SIL flight in tests/sitl/test_fly_like_px4.py checks that)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from mavfc.clock import LockstepClock
from mavfc.frames import q_from_euler, wrap_pi
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.nav_mission import NAV_TAKEOFF
from mavfc.modules.navigator import NavigatorModule
from mavfc.msgs import (
    HomePosition,
    Mission,
    MissionItem,
    NavState,
    TrajectorySetpoint,
    VehicleAttitude,
    VehicleLocalPosition,
    VehicleStatus,
)

DT_US = 20_000  # 50 Hz
CORNER = ((20.0, 0.0, -5.0), (20.0, 20.0, -5.0))  # north 20 m, then east 20 m


class IdealVehicle:
    """Navigator + a vehicle on the carrot whose heading is the yaw setpoint (north at first)."""

    def __init__(self, params: dict[str, float] | None = None, pos: tuple[float, float, float] = (0.0, 0.0, -5.0),
                 yaw: float = 0.0) -> None:
        self.ap = Autopilot(Hal(), LockstepClock(), [NavigatorModule], param_overrides=params or {})
        self.bus = self.ap.bus
        self.bus.publication("home_position").publish(HomePosition(0, 0, 47.0, 8.0, 400.0, (0.0, 0.0, 0.0)))
        self.pos, self.yaw, self.t = pos, yaw, 0
        self.log: list[tuple[float, tuple[float, float, float], TrajectorySetpoint]] = []

    def mode(self, nav: NavState) -> None:
        self.bus.publication("vehicle_status").publish(VehicleStatus(0, 0, True, nav))

    def fly(self, seconds: float) -> TrajectorySetpoint:
        sp = None
        for _ in range(round(seconds * 1e6 / DT_US)):
            self.t += DT_US
            self.ap.clock.set_us(self.t)
            q = q_from_euler(0.0, 0.0, self.yaw)
            self.bus.publication("vehicle_attitude").publish(VehicleAttitude(self.t, self.t, q))
            self.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
                self.t, self.t, self.pos, (0.0, 0.0, 0.0), ref_lat_deg=47.0, ref_lon_deg=8.0, ref_alt_amsl_m=400.0))
            sp = self.bus.latest("trajectory_setpoint")
            self.log.append((self.t * 1e-6, self.pos, sp))
            p = sp.position_ned_m
            self.pos = (p[0] if math.isfinite(p[0]) else self.pos[0], p[1] if math.isfinite(p[1]) else self.pos[1],
                        p[2] if math.isfinite(p[2]) else self.pos[2])
            if math.isfinite(sp.yaw_rad):
                self.yaw = sp.yaw_rad
        assert sp is not None
        return sp

    def mission(self, items: tuple[MissionItem, ...]) -> None:
        self.bus.publication("mission").publish(Mission(0, 0, items, mission_id=1))
        self.mode(NavState.AUTO_MISSION)


def _deg(a: float) -> float:
    return math.degrees(wrap_pi(a))


def _on_leg(log, a, b):  # type: ignore[no-untyped-def]
    """Setpoints while the vehicle is on the leg a -> b, more than 2 m from both ends."""
    length = math.dist(a[:2], b[:2])
    u = ((b[0] - a[0]) / length, (b[1] - a[1]) / length)
    out = []
    for t, p, sp in log:
        s = (p[0] - a[0]) * u[0] + (p[1] - a[1]) * u[1]
        x = -(p[0] - a[0]) * u[1] + (p[1] - a[1]) * u[0]
        if abs(x) < 0.05 and 2.0 < s < length - 2.0:
            out.append((t, sp))
    return out


def test_mission_faces_each_leg_at_the_auto_yaw_rate() -> None:
    """MPC_YAW_MODE 0 (default): towards the waypoint; the 90 deg corner is turned at MPC_YAWRAUTO_MAX."""
    v = IdealVehicle()
    v.mission(tuple(MissionItem(p, 0.3) for p in CORNER))
    v.fly(40.0)
    assert v.bus.latest("mission_progress").finished
    leg1 = _on_leg(v.log, (0.0, 0.0), CORNER[0])
    leg2 = _on_leg(v.log, CORNER[0], CORNER[1])
    assert leg1 and leg2
    # the first leg goes north, the heading it already has; the second east, once the turn is done
    assert all(abs(_deg(sp.yaw_rad)) < 1e-6 for _, sp in leg1)
    t_corner = leg2[0][0]
    turned = [sp for t, sp in leg2 if t > t_corner + 2.5]
    assert turned and all(abs(_deg(sp.yaw_rad) - 90.0) < 1e-6 for sp in turned)
    # the yaw setpoint moves at most MPC_YAWRAUTO_MAX (45 deg/s), so the turn takes >= 2 s
    yaws = [sp.yaw_rad for _, _, sp in v.log]
    steps = [abs(wrap_pi(b - a)) for a, b in zip(yaws, yaws[1:], strict=False)]
    assert max(steps) <= math.radians(45.0) * DT_US * 1e-6 + 1e-9
    t_start = next(t for t, _, sp in v.log if _deg(sp.yaw_rad) > 0.5)
    t_done = next(t for t, _, sp in v.log if _deg(sp.yaw_rad) > 89.5)
    assert t_done - t_start > 2.0
    # at the end (within 2 m of the last waypoint) the heading stays the leg's: no spin on arrival
    assert _deg(v.log[-1][2].yaw_rad) == pytest.approx(90.0, abs=1e-6)


def test_explicit_item_yaw_wins_and_takeoff_keeps_its_heading() -> None:
    v = IdealVehicle(pos=(0.0, 0.0, 0.0), yaw=math.radians(30.0))
    v.mission((MissionItem((0.0, 0.0, -5.0), 0.3, kind=NAV_TAKEOFF),
               MissionItem(CORNER[0], 0.3, yaw_rad=math.radians(-90.0)),  # param4: face west, fly north
               MissionItem(CORNER[1], 0.3)))
    v.fly(2.0)  # climbing (a takeoff item without yaw): the heading it started with
    assert -5.0 < v.pos[2] < -2.0 and _deg(v.log[-1][2].yaw_rad) == pytest.approx(30.0, abs=1e-6)
    v.fly(40.0)
    leg1 = _on_leg(v.log, (0.0, 0.0), CORNER[0])
    assert leg1 and all(abs(_deg(sp.yaw_rad) + 90.0) < 1e-6 for t, sp in leg1 if t > leg1[0][0] + 4.0)
    assert _deg(v.log[-1][2].yaw_rad) == pytest.approx(90.0, abs=1e-6)  # NaN yaw: back to MPC_YAW_MODE 0


@pytest.mark.parametrize(("tmt", "waits"), [(-1.0, True), (5.0, False)])
def test_a_waypoint_with_a_yaw_is_reached_once_the_heading_is_there(tmt: float, waits: bool) -> None:
    """PX4's waypoint heading acceptance (MIS_YAW_ERR; MIS_YAW_TMT > 0 switches it off): a 3 m leg
    with param4 = 180 deg is flown in about 2 s, the half turn takes 4.75 s at 45 deg/s."""
    v = IdealVehicle(params={"MIS_YAW_TMT": tmt})
    v.mission((MissionItem((3.0, 0.0, -5.0), 0.3, yaw_rad=math.pi), MissionItem((3.0, 10.0, -5.0), 0.3)))
    v.fly(15.0)
    assert v.bus.latest("mission_progress").finished
    t_leave = next(t for t, p, _ in v.log if p[1] > 0.05)  # setting off towards the second waypoint
    yaw_then = next(sp.yaw_rad for t, _, sp in v.log if t == t_leave)
    if waits:
        assert abs(wrap_pi(yaw_then - math.pi)) < math.radians(12.0) + 0.02  # the vehicle's heading: here the setpoint
        assert t_leave > 4.0
    else:
        assert abs(wrap_pi(yaw_then - math.pi)) > math.radians(60.0) and t_leave < 3.0


@pytest.mark.parametrize(("mode", "expect"), [
    (1, lambda p: math.atan2(-p[1], -p[0])),  # towards home (the origin)
    (2, lambda p: math.atan2(p[1], p[0])),  # away from home
    (3, lambda p: math.pi / 2),  # along the trajectory (the second leg's velocity: east)
])
def test_home_and_trajectory_modes(mode: int, expect) -> None:  # type: ignore[no-untyped-def]
    v = IdealVehicle(params={"MPC_YAW_MODE": mode})
    v.mission(tuple(MissionItem(p, 0.3) for p in CORNER))
    v.fly(40.0)
    leg2 = _on_leg(v.log, CORNER[0], CORNER[1])
    late = [(t, sp) for t, sp in leg2 if t > leg2[0][0] + 3.0]
    assert late
    for t, sp in late:
        p = next(p for tt, p, _ in v.log if tt == t)
        assert abs(wrap_pi(sp.yaw_rad - expect(p))) < math.radians(3.0), (t, p, _deg(sp.yaw_rad))


def test_yaw_first_turns_before_the_leg_starts() -> None:
    """MPC_YAW_MODE 4: at the corner the carrot waits until the yaw setpoint is within MIS_YAW_ERR."""
    v = IdealVehicle(params={"MPC_YAW_MODE": 4, "MIS_YAW_ERR": 12.0})
    v.mission(tuple(MissionItem(p, 0.3) for p in CORNER))
    v.fly(40.0)
    assert v.bus.latest("mission_progress").finished
    # at the corner (reached within 0.3 m): no move east until the heading is within 12 deg of east
    moving = [(t, p, sp) for t, p, sp in v.log if p[1] > CORNER[0][1] + 0.4]
    assert moving
    assert all(abs(_deg(sp.yaw_rad) - 90.0) < 12.0 + 1.0 for _, _, sp in moving)
    t_move = moving[0][0]
    t_turn = next(t for t, p, sp in v.log if p[0] > 19.0 and _deg(sp.yaw_rad) > 0.5)
    assert t_move - t_turn > 1.5  # waited for most of the 90 deg turn (45 deg/s)


def test_goto_faces_the_point_and_rtl_faces_home_on_its_return_leg() -> None:
    from mavfc.frames import local_ned_to_global
    from mavfc.msgs import CommandId, VehicleCommandAccepted

    v = IdealVehicle()
    v.mode(NavState.AUTO_LOITER)
    v.fly(0.1)
    lat, lon, alt = local_ned_to_global((0.0, -30.0, -5.0), 47.0, 8.0, 400.0)  # 30 m west
    v.bus.publication("vehicle_command_accepted").publish(
        VehicleCommandAccepted(0, 0, CommandId.REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, alt))
    v.fly(15.0)
    assert v.pos[1] == pytest.approx(-30.0, abs=0.01)
    assert _deg(v.log[-1][2].yaw_rad) == pytest.approx(-90.0, abs=0.1)  # faced west, kept it on arrival
    v.mode(NavState.AUTO_RTL)  # climb (a step for this vehicle), then the return leg east, towards home
    n0 = len(v.log)
    v.fly(30.0)
    rtl = v.log[n0:]
    mid = [sp for _, p, sp in rtl if -8.0 < p[1] < -3.0]  # after the 180 deg turn (4.75 s)
    assert mid and all(abs(_deg(sp.yaw_rad) - 90.0) < 1.0 for sp in mid)
    # over home (descending, landing) the heading stays the return leg's: this home has no heading
    assert all(abs(_deg(sp.yaw_rad) - 90.0) < 1.0 for _, p, sp in rtl if abs(p[1]) < 0.01)


def _goto(v: IdealVehicle, ned: tuple[float, float, float], seconds: float) -> None:
    from mavfc.frames import local_ned_to_global
    from mavfc.msgs import CommandId, VehicleCommandAccepted

    lat, lon, alt = local_ned_to_global(ned, 47.0, 8.0, 400.0)
    v.bus.publication("vehicle_command_accepted").publish(
        VehicleCommandAccepted(0, 0, CommandId.REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, alt))
    v.fly(seconds)


def _return_from_west(home_yaw: float, west_m: float, goto_s: float, rtl_s: float) -> list[Any]:
    """Home at the origin recorded with ``home_yaw``; a Goto ``west_m`` west (facing west), then
    Return for ``rtl_s``: the log of the Return."""
    v = IdealVehicle()
    v.bus.publication("home_position").publish(
        HomePosition(0, 0, 47.0, 8.0, 400.0, (0.0, 0.0, 0.0), True, home_yaw))
    v.mode(NavState.AUTO_LOITER)
    v.fly(0.1)
    _goto(v, (0.0, -west_m, -5.0), goto_s)
    v.mode(NavState.AUTO_RTL)
    n0 = len(v.log)
    v.fly(rtl_s)
    return v.log[n0:]


def test_rtl_lands_facing_the_heading_home_was_recorded_with() -> None:
    """PX4 rtl_direct: over the destination (descend, loiter, land) the yaw is home's
    (home_position.yaw, the heading at arming); the return leg still faces as MPC_YAW_MODE says."""
    rtl = _return_from_west(0.5, 30.0, 15.0, 40.0)
    mid = [sp for _, p, sp in rtl if -8.0 < p[1] < -3.0]
    assert mid and all(abs(_deg(sp.yaw_rad) - 90.0) < 1.0 for sp in mid)  # the return leg: east, to home
    over = [(t, p, sp) for t, p, sp in rtl if abs(p[1]) < 0.01]
    assert over and _deg(over[-1][2].yaw_rad) == pytest.approx(math.degrees(0.5), abs=0.1)
    # turned at MPC_YAWRAUTO_MAX (45 deg/s): 61 deg takes more than a second, never a jump
    yaws = [_deg(sp.yaw_rad) for _, _, sp in over]
    assert max(abs(b - a) for a, b in zip(yaws, yaws[1:])) <= 45.0 * DT_US * 1e-6 + 1e-6


def test_rtl_started_near_home_faces_home_heading_at_once() -> None:
    """Within RTL_MIN_DIST (10 m) of home PX4 flies the short leg with home's yaw already."""
    rtl = _return_from_west(-1.0, 6.0, 10.0, 20.0)
    leg = [sp for _, p, sp in rtl if -4.0 < p[1] < -1.0]
    assert leg and all(abs(_deg(sp.yaw_rad) - 90.0) > 30.0 for sp in leg)  # never turned east
    assert _deg(rtl[-1][2].yaw_rad) == pytest.approx(math.degrees(-1.0), abs=0.1)


def test_a_region_of_interest_is_faced_on_every_leg_it_covers() -> None:
    """DO_SET_ROI_LOCATION (each item's roi_ned_m): the vehicle faces it, whatever MPC_YAW_MODE says,
    and faces the legs again once it is cleared (PX4's mission heading)."""
    roi = (10.0, -30.0, 0.0)
    v = IdealVehicle()
    v.mission((MissionItem(CORNER[0], 0.5, roi_ned_m=roi), MissionItem(CORNER[1], 0.5, roi_ned_m=roi),
               MissionItem((40.0, 20.0, -5.0), 0.5)))
    v.fly(60.0)
    on_roi = [(pos, sp) for _, pos, sp in v.log if math.isfinite(sp.yaw_rad) and pos[0] < 19.0 and pos[1] < 1.0]
    assert len(on_roi) > 50
    # once the slew has caught up (45 deg/s), the setpoint points at the ROI from where the vehicle is
    late = on_roi[len(on_roi) // 2:]
    assert all(abs(_deg(sp.yaw_rad - math.atan2(roi[1] - p[1], roi[0] - p[0]))) < 3.0 for p, sp in late)
    # the last leg has no ROI: north along it, as MPC_YAW_MODE 0 faces the waypoint
    last = [sp for _, pos, sp in v.log if 22.0 < pos[0] < 38.0]
    assert last and abs(_deg(last[-1].yaw_rad)) < 3.0


def test_a_region_of_interest_replaces_the_items_yaw_so_nothing_waits_for_it() -> None:
    """An item with a yaw (param4) and a ROI in force: the ROI is faced and the item's yaw is not
    waited for (it would never be reached while facing the ROI; MIS_YAW_TMT -1 waits forever)."""
    roi = (10.0, -30.0, 0.0)
    v = IdealVehicle()
    v.mission((MissionItem(CORNER[0], 0.5, yaw_rad=math.pi / 2, roi_ned_m=roi), MissionItem(CORNER[1], 0.5)))
    v.fly(40.0)
    assert math.dist(v.pos[:2], CORNER[1][:2]) < 0.6  # went on past the first item to the second


def _roi_command(v: IdealVehicle, ned: tuple[float, float, float] | None) -> None:
    """DO_SET_ROI_LOCATION at ``ned`` (None: DO_SET_ROI_NONE), as the commander hands it on."""
    from mavfc.frames import local_ned_to_global
    from mavfc.msgs import CommandId, VehicleCommandAccepted

    if ned is None:
        cmd = VehicleCommandAccepted(0, 0, CommandId.ROI_NONE)
    else:
        lat, lon, alt = local_ned_to_global(ned, 47.0, 8.0, 400.0)
        cmd = VehicleCommandAccepted(0, 0, CommandId.ROI_LOCATION, 0.0, math.nan, math.nan, math.nan, lat, lon, alt)
    v.bus.publication("vehicle_command_accepted").publish(cmd)


def _faces(log, roi, since: int) -> list[float]:  # type: ignore[no-untyped-def]
    """Heading error to ``roi`` (deg) of each setpoint after ``since`` steps."""
    return [abs(_deg(sp.yaw_rad - math.atan2(roi[1] - p[1], roi[0] - p[0]))) for _, p, sp in log[since:]]


def test_a_roi_command_is_faced_by_the_mission_and_roi_none_gives_the_legs_back() -> None:
    """QGroundControl's 'ROI' (DO_SET_ROI_LOCATION as a command, in flight): the mission faces it on
    every leg from then on, whatever MPC_YAW_MODE says, and DO_SET_ROI_NONE gives the heading back
    to the legs (PX4's vehicle_roi in the mission's heading)."""
    roi = (10.0, -30.0, 0.0)
    v = IdealVehicle()
    v.mission((MissionItem(CORNER[0], 0.5), MissionItem(CORNER[1], 0.5), MissionItem((40.0, 20.0, -5.0), 0.5)))
    v.fly(1.0)
    assert abs(_deg(v.log[-1][2].yaw_rad)) < 1.0  # north, along the first leg
    _roi_command(v, roi)
    n0 = len(v.log)
    v.fly(8.0)
    err = _faces(v.log, roi, n0 + 150)  # after the slew (at most 180 deg at 45 deg/s)
    assert err and max(err) < 3.0
    # it holds on the next leg too (east), where the leg alone would face east
    v.fly(10.0)
    assert v.pos[1] > 1.0 and _faces(v.log, roi, len(v.log) - 1)[0] < 3.0
    _roi_command(v, None)
    v.fly(6.0)
    wp = (40.0, 20.0) if v.pos[1] > 19.0 else CORNER[1][:2]
    assert abs(_deg(v.log[-1][2].yaw_rad - math.atan2(wp[1] - v.pos[1], wp[0] - v.pos[0]))) < 3.0


def test_a_roi_set_in_hold_is_faced_by_the_mission_started_after_it_and_dropped_at_disarm() -> None:
    """The ROI is the navigator's, not a mode's: set while holding (PX4 accepts it in any mode and
    Hold does not turn to it), it is faced by the mission started later; a mission item's own ROI
    replaces it once flown; disarming drops it."""
    roi, item_roi = (10.0, -30.0, 0.0), (10.0, 50.0, 0.0)
    v = IdealVehicle()
    v.mode(NavState.AUTO_LOITER)
    v.fly(0.5)
    _roi_command(v, roi)
    v.fly(3.0)
    assert abs(_deg(v.log[-1][2].yaw_rad)) < 1.0  # Hold kept its heading
    v.mission((MissionItem(CORNER[0], 0.5), MissionItem(CORNER[1], 0.5, roi_ned_m=item_roi)))
    n0 = len(v.log)
    v.fly(8.0)
    first_leg = [e for e in v.log[n0 + 150:] if e[1][1] < 0.5]
    assert len(first_leg) > 50 and max(_faces(first_leg, roi, 0)) < 3.0  # faces the command's ROI
    v.fly(14.0)
    assert v.pos[1] > 5.0 and _faces(v.log, item_roi, len(v.log) - 1)[0] < 3.0  # the item's ROI took over
    v.bus.publication("vehicle_status").publish(VehicleStatus(0, 0, False, NavState.AUTO_LOITER))
    v.fly(0.1)
    assert v.ap.modules[0].roi_ne is None  # type: ignore[attr-defined]


def test_an_unlimited_loiter_holds_for_ever_at_its_yaw_until_a_new_current_item() -> None:
    """NAV_LOITER_UNLIM (PX4): flown to and held, facing its yaw, never reported reached and never
    left by itself; the mission goes on when a client sets the next item current."""
    from mavfc.lib.mission_items import NAV_LOITER_UNLIM
    from mavfc.msgs import CommandId, VehicleCommandAccepted

    v = IdealVehicle()
    v.mission((MissionItem((10.0, 0.0, -5.0), 0.5), MissionItem(CORNER[0], 0.5, math.inf, math.pi / 2,
                                                                 NAV_LOITER_UNLIM), MissionItem(CORNER[1], 0.5)))
    v.fly(120.0)
    assert math.dist(v.pos, CORNER[0]) < 0.01 and _deg(v.log[-1][2].yaw_rad) == pytest.approx(90.0, abs=0.1)
    prog = v.bus.latest("mission_progress")
    assert (prog.current_index, prog.reached_index, prog.finished) == (1, 0, False)
    v.bus.publication("vehicle_command_accepted").publish(
        VehicleCommandAccepted(0, 0, CommandId.SET_MISSION_CURRENT, 2.0))
    v.fly(10.0)
    assert math.dist(v.pos, CORNER[1]) < 0.6


def test_a_commanded_speed_survives_an_unrelated_parameter_change() -> None:
    """DO_CHANGE_SPEED (MAVSDK's set_current_speed) sets the cruise speed; a parameter set for
    something else (QGroundControl's editor) must not put MPC_XY_CRUISE back. Changing
    MPC_XY_CRUISE itself does."""
    from mavfc.msgs import CommandId, VehicleCommandAccepted

    v = IdealVehicle()
    nav = v.ap.modules[0]
    v.bus.publication("vehicle_command_accepted").publish(
        VehicleCommandAccepted(0, 0, CommandId.CHANGE_SPEED, 1.0, 8.0))
    v.mode(NavState.AUTO_LOITER)
    v.fly(0.1)
    assert nav.cruise_speed == 8.0  # type: ignore[attr-defined]
    v.ap.params.set("MPC_YAW_MODE", 3)
    assert nav.cruise_speed == 8.0  # type: ignore[attr-defined]
    v.ap.params.set("MPC_XY_CRUISE", 3.0)
    assert nav.cruise_speed == 3.0  # type: ignore[attr-defined]


def test_a_roi_from_an_earlier_missions_item_is_not_faced_by_the_next_mission() -> None:
    """Mission 1's ROI item set the ROI; mission 2 (uploaded while still armed) has none: it flies
    its legs as MPC_YAW_MODE says, not facing mission 1's point. A command's ROI would be kept."""
    roi = (10.0, -30.0, 0.0)
    v = IdealVehicle()
    v.mission((MissionItem(CORNER[0], 0.5, roi_ned_m=roi),))
    v.fly(12.0)
    assert v.ap.modules[0].roi_ne is not None  # type: ignore[attr-defined]
    v.bus.publication("mission").publish(Mission(0, 0, (MissionItem((20.0, 30.0, -5.0), 0.5),), mission_id=2))
    v.mode(NavState.AUTO_LOITER)
    v.fly(0.5)
    v.mode(NavState.AUTO_MISSION)
    v.fly(5.0)
    assert v.ap.modules[0].roi_ne is None  # type: ignore[attr-defined]
    assert abs(_deg(v.log[-1][2].yaw_rad) - 90.0) < 2.0  # east, along the new leg (not -103 deg, the old ROI)
