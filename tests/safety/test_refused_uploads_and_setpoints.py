"""A refused mission, fence or rally upload leaves the stored plan as it was, and a refused offboard
setpoint reaches no controller: in every mode, the whole snapshot is unchanged."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from safety_world import MISSION, NAN, STATES, World, changed_keys, latlon_e7, wp
from safety_world import changed_keys as _same

from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import NavState

BAD_LAT = 910_000_000  # 91 degrees
UPLOADS = [
    ("mission latitude 91", 0, [MISSION[0], (6, 16, 0.0, 1.0, 0.0, NAN, BAD_LAT, 0, 5.0)]),
    ("mission NaN altitude", 0, [MISSION[0], wp(5, 5, NAN)]),
    ("mission unknown command", 0, [MISSION[0], (2, 31000, 0.0, 0.0, 1.0, NAN, 0, 0, NAN)]),
    ("mission terrain frame", 0, [MISSION[0], (10, 16, 0.0, 1.0, 0.0, NAN, *latlon_e7(5, 5), 5.0)]),
    ("fence latitude 91", 1, [(5, 5003, 80.0, 0.0, 0.0, 0.0, BAD_LAT, 0, 0.0)]),
    ("fence unknown command", 1, [(5, 2000, 80.0, 0.0, 0.0, 0.0, *latlon_e7(0, 0), 0.0)]),
    ("rally latitude 91", 2, [(6, 5100, 0.0, 0.0, 0.0, 0.0, BAD_LAT, 0, 15.0)]),
    ("rally NaN altitude", 2, [(6, 5100, 0.0, 0.0, 0.0, 0.0, *latlon_e7(20, 0), NAN)]),
]

INF = float("inf")
SETPOINTS = [
    ("local NaN position", M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, 0x9F8, NAN, 0, -5, 0, 0, 0, 0, 0, 0, 0, 0)),
    ("local inf velocity", M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, 0x9C7, 0, 0, 0, INF, 0, 0, 0, 0, 0, 0, 0)),
    ("local unknown frame", M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 77, 0x9F8, 1, 0, -5, 0, 0, 0, 0, 0, 0, 0, 0)),
    ("global latitude 100", M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, 6, 0x9F8, 10**9, 0, 10, 0, 0, 0, 0, 0, 0, 0, 0)),
    ("attitude inf quaternion", M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [INF, 0, 0, 0], 0, 0, 0, 0.5)),
    ("attitude thrust 3", M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 3.0)),
    ("rates NaN", M.MAVLink_set_attitude_target_message(0, 1, 1, 128, [0, 0, 0, 0], NAN, 0, 0, 0.5)),
]

_worlds: dict[tuple[NavState, bool], World] = {}


@pytest.fixture(scope="module", autouse=True)
def _close_worlds() -> Iterator[None]:
    yield
    for w in _worlds.values():
        w.close()
    _worlds.clear()


def world(nav: NavState, armed: bool) -> World:
    w = _worlds.get((nav, armed))
    if w is None:
        w = _worlds[(nav, armed)] = World()
        w.enter(nav, armed)
    return w


_IDS = [f"{n.name}-{'armed' if a else 'disarmed'}" for n, a in STATES]


@pytest.mark.parametrize(("nav", "armed"), STATES, ids=_IDS)
@pytest.mark.parametrize(("what", "mtype", "items"), UPLOADS, ids=[u[0] for u in UPLOADS])
def test_refused_upload_keeps_the_stored_plan(nav: NavState, armed: bool, what: str, mtype: int,
                                              items: list[tuple[float, ...]]) -> None:
    w = world(nav, armed)
    try:
        before = w.snapshot()
        ack = w.upload(items, mtype)
        assert ack.type != M.MAV_MISSION_ACCEPTED, what
        w.step(3)
        changed = _same(before, w.snapshot(), nav)
        assert not changed, f"{what} (MISSION_ACK {ack.type}) changed {changed}"
    except BaseException:
        _worlds.pop((nav, armed)).close()
        raise


@pytest.mark.parametrize(("nav", "armed"), STATES, ids=_IDS)
@pytest.mark.parametrize(("what", "msg"), SETPOINTS, ids=[s[0] for s in SETPOINTS])
def test_refused_setpoint_reaches_nothing(nav: NavState, armed: bool, what: str, msg: object) -> None:
    w = world(nav, armed)
    sps = w.v.bus.subscription("offboard_setpoint")
    w.offboard = False  # only the link's setpoints now
    try:
        w.step(1)
        sps.drain()
        before = w.snapshot()
        w.g.send(msg)
        w.step(3)
        assert sps.drain() == [], f"{what}: published"
        changed = _same(before, w.snapshot(), nav)
        assert not changed, f"{what} changed {changed}"
    except BaseException:
        _worlds.pop((nav, armed)).close()
        raise
    finally:
        w.offboard = True
        w.step(1)


def test_mission_with_a_far_first_waypoint_is_refused_and_the_old_plan_kept() -> None:
    """PX4's MIS_DIST_1WP feasibility check, at upload (900 m by default)."""
    w = World()
    try:
        w.enter(NavState.POSCTL, False)
        before = w.snapshot()
        texts = w.v.bus.subscription("statustext")
        far = [wp(2000, 0, 5), wp(2010, 0, 5)]
        ack = w.upload(far)
        assert ack.type == M.MAV_MISSION_DENIED
        said = [t.text for t in texts.drain()]
        assert any("first waypoint too far away: 1999 m (MIS_DIST_1WP 900)" in t for t in said), said  # home (1, 2)
        w.step(3)
        assert changed_keys(before, w.snapshot(), NavState.POSCTL) == []
        w.v.ap.params.set("MIS_DIST_1WP", 0)  # the check off: the same plan is accepted
        assert w.upload(far).type == M.MAV_MISSION_ACCEPTED
    finally:
        w.close()


def test_mis_dist_1wp_skips_a_takeoff_at_zero_zero_as_the_conversion_does() -> None:
    """A takeoff with latitude and longitude 0 (MAVSDK MissionRaw and QGroundControl's "where it
    is") has no position: the check judges the first item that has one (it judged 0/0 as a place
    5335 km away and refused the plan)."""
    from mavfc.lib.mission_items import RawItem
    from mavfc.modules.mavlink.mission_upload import first_waypoint_too_far
    from mavfc.msgs import HomePosition

    home = HomePosition(0, 0, 47.3977, 8.5456, 488.0)
    takeoff = RawItem(22, 6, 0, 0, 0, NAN, 0.0, 0.0, 3.0)  # GLOBAL_RELATIVE_ALT_INT, x = y = 0
    near = RawItem(16, 6, 0, 0, 0, NAN, 47.3981, 8.5456, 3.0)
    far = RawItem(16, 6, 0, 0, 0, NAN, 47.42, 8.5456, 3.0)
    assert first_waypoint_too_far([takeoff, near], home, 900.0) == ""
    assert "first waypoint too far away: 2480 m" in first_waypoint_too_far([takeoff, far], home, 900.0)
