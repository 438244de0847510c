"""Flying like PX4, as a PX4 user's script sees it: SIL (estimator feedback, the ``mavfc sil``
default, fixed seed, lockstep) driven over MAVLink with pymavlink, checked against what the
simulated vehicle really did.

* a 100 m mission leg at PX4's cruise speed (MPC_XY_CRUISE 5 m/s, MPC_ACC_HOR 3 m/s^2);
* a mission with a 90 deg corner that faces each leg (MPC_YAW_MODE 0, and 4: turn first), and a
  waypoint's own yaw (param4) that the mission waits for (MIS_YAW_ERR);
* a mission whose waypoints are flown through, not stopped at (MPC_XY_TRAJ_P);
* a 180 deg yaw step in offboard and in Hold with the position held;
* offboard velocity setpoints (LOCAL_NED and BODY_NED) up to 5 m/s while the yaw turns;
* PX4's Goto (DO_REPOSITION) and Orbit (DO_ORBIT) with their MAVLink faces.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
from mavlink_sil import MASK_POS_YAW, MASK_VEL_YAW, MASK_VEL_YAW_RATE, LinkedSil, upload_mission, yaw_err

from mavfc import frames
from mavfc.lib.jerk_profile import plan
from mavfc.mavlink_dialect import mavlink as M

pytestmark = pytest.mark.slow


@pytest.fixture
def v() -> Iterator[LinkedSil]:
    vehicle = LinkedSil()
    yield vehicle
    vehicle.close()


def _overshoot(rows: list[dict[str, float]], goal: float) -> tuple[int, float]:
    """(first row within 5 deg of ``goal``, how far the heading then went past it): the signed
    error keeps the side it approached from until it crosses the goal."""
    signed = [frames.wrap_pi(x["yaw"] - goal) for x in rows]
    k = next(i for i, e in enumerate(signed) if abs(e) < math.radians(5.0))
    side = 1.0 if signed[k] > 0.0 else -1.0
    return k, max(0.0, max(-side * e for e in signed[k:]))


def _since(v: LinkedSil, i0: int) -> list[dict[str, float]]:
    return v.rows[i0:]


def _fly_mission(v: LinkedSil, items: list[tuple], last_seq: int, seconds: float = 60.0,
                 current: dict[int, float] | None = None) -> tuple[dict[int, float], list[dict[str, float]]]:
    """Upload ``items``, arm, start; fly until MISSION_ITEM_REACHED for ``last_seq`` (or ``seconds``).
    Returns when each seq was reached and the rows flown; ``current`` collects when each seq became
    MISSION_CURRENT."""
    upload_mission(v, items)
    assert v.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == M.MAV_RESULT_ACCEPTED
    assert v.command_long(M.MAV_CMD_MISSION_START, 0.0, 0.0).result == M.MAV_RESULT_ACCEPTED
    reached: dict[int, float] = {}
    i0 = len(v.rows)
    for _ in range(int(seconds * 4)):
        for m in v.step(v.sil.cfg.rate_hz // 4):
            if m.get_type() == "MISSION_ITEM_REACHED":
                reached.setdefault(m.seq, v.sil.t_s)
            elif current is not None and m.get_type() == "MISSION_CURRENT":
                current.setdefault(m.seq, v.sil.t_s)
        if last_seq in reached:
            break
    return reached, _since(v, i0)


def _fly_points(points: tuple[tuple[float, float], ...], params: dict[str, float]
                ) -> tuple[dict[int, float], list[dict[str, float]]]:
    """A fresh vehicle with ``params`` flies a takeoff at the first of ``points`` (north, east m),
    then a plain waypoint at each of the others, all at 5 m: :func:`_fly_mission`'s result."""
    v = LinkedSil(params=params)
    try:
        v.run(1.0)
        items = []
        for k, (n, e) in enumerate(points):
            lat, lon, _ = v.global_of(n, e, 5.0)
            cmd = M.MAV_CMD_NAV_TAKEOFF if k == 0 else M.MAV_CMD_NAV_WAYPOINT
            items.append((6, cmd, 0.0, 0.0, 0.0, math.nan, lat, lon, 5.0))
        return _fly_mission(v, items, len(points) - 1)
    finally:
        v.close()


def test_100m_mission_leg_at_cruise_speed(v: LinkedSil) -> None:
    v.run(1.0)
    lat0, lon0, alt0 = v.global_of(0.0, 0.0, 5.0)
    lat1, lon1, _ = v.global_of(100.0, 0.0, 5.0)
    reached, rows = _fly_mission(v, [(6, M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 0.0, math.nan, lat0, lon0, 5.0),
                                     (6, M.MAV_CMD_NAV_WAYPOINT, 0.0, 0.5, 0.0, math.nan, lat1, lon1, 5.0)], 1)
    leg_s = reached[1] - reached[0]  # from the takeoff point (reached) to the waypoint (0.5 m radius)
    t_leave = reached[0]
    speed = max(math.hypot(r["vn"], r["ve"]) for r in rows)
    xtrack = max(abs(r["e"]) for r in rows if r["t"] >= t_leave)
    # the carrot's own time to within the 0.5 m radius: 99.5 m at 5 m/s on the S-curve of MPC_ACC_HOR
    # 3 m/s^2 and MPC_JERK_AUTO 4 m/s^3 (22.3 s to the point itself; its slow tail is cut by the radius)
    carrot = plan(99.5, 0.0, 5.0, 3.0, 4.0)
    ideal = next(k * 0.01 for k in range(5000) if carrot.at(k * 0.01)[0] >= 99.0)
    print(f"100 m leg: {leg_s:.2f} s (the carrot: {ideal:.2f} s), peak speed {speed:.2f} m/s, "
          f"cross-track {xtrack:.3f} m")
    assert ideal - 1.0 < leg_s < ideal + 2.0
    assert 4.8 < speed < 5.5
    assert xtrack < 0.5
    end = rows[-1]
    assert abs(end["n"] - 100.0) < 0.6 and abs(end["d"] + 5.0) < 0.5


CORNER = ((0.0, 0.0), (0.0, 25.0), (-25.0, 25.0))  # take off facing north; fly east, then south


def test_do_change_speed_mid_leg_slows_the_leg_smoothly(v: LinkedSil) -> None:
    """DO_CHANGE_SPEED in the middle of a leg (QGroundControl's "Change speed"): the rest of the leg
    is re-planned from the carrot's speed, jerk-limited, so the vehicle slows to the new speed
    without a jump in the velocity it is told to fly."""
    v.run(1.0)
    lat0, lon0, _ = v.global_of(0.0, 0.0, 5.0)
    lat1, lon1, _ = v.global_of(100.0, 0.0, 5.0)
    upload_mission(v, [(6, M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 0.0, math.nan, lat0, lon0, 5.0),
                       (6, M.MAV_CMD_NAV_WAYPOINT, 0.0, 0.5, 0.0, math.nan, lat1, lon1, 5.0)])
    assert v.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0).result == M.MAV_RESULT_ACCEPTED
    assert v.command_long(M.MAV_CMD_MISSION_START, 0.0, 0.0).result == M.MAV_RESULT_ACCEPTED
    while v.rows[-1]["n"] < 30.0:  # cruising north at MPC_XY_CRUISE
        v.run(0.25)
    assert math.hypot(v.rows[-1]["vn"], v.rows[-1]["ve"]) > 4.5
    i0 = len(v.rows)
    assert v.command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1.0, 2.0, -1.0).result == M.MAV_RESULT_ACCEPTED
    sp: list[float] = []
    for _ in range(8 * 4):
        for m in v.step(v.sil.cfg.rate_hz // 4):
            if m.get_type() == "POSITION_TARGET_LOCAL_NED":
                sp.append(math.hypot(m.vx, m.vy))
    rows = _since(v, i0)
    late = [math.hypot(x["vn"], x["ve"]) for x in rows[-v.sil.cfg.rate_hz:]]
    print(f"DO_CHANGE_SPEED 5 -> 2 m/s mid-leg: speed {min(late):.2f}-{max(late):.2f} m/s after 7 s, "
          f"largest step of the velocity setpoint {max(abs(b - a) for a, b in zip(sp, sp[1:])):.2f} m/s")
    assert all(1.8 < s < 2.3 for s in late)
    assert len(sp) > 20 and max(abs(b - a) for a, b in zip(sp, sp[1:])) < 0.6  # no jump from 5 to 2
    assert rows[-1]["n"] < 99.0  # still on the leg


@pytest.mark.parametrize("yaw_mode", [0, 4])
def test_mission_faces_each_leg_round_a_90_deg_corner(yaw_mode: int) -> None:
    """PX4's MPC_YAW_MODE: 0 turns towards the next waypoint while flying the leg, 4 turns first and
    then flies; both at MPC_YAWRAUTO_MAX / ACC (45 deg/s, 60 deg/s^2: 2.25 s for 90 deg)."""
    reached, rows = _fly_points(CORNER, {"MPC_YAW_MODE": yaw_mode})
    for k, (a, b) in enumerate(zip(CORNER, CORNER[1:], strict=False), start=1):
        length = math.dist(a, b)
        u = ((b[0] - a[0]) / length, (b[1] - a[1]) / length)
        heading = math.atan2(u[1], u[0])
        leg = [r for r in rows if reached[k - 1] <= r["t"] <= reached[k]]
        along = [(r["n"] - a[0]) * u[0] + (r["e"] - a[1]) * u[1] for r in leg]
        xtrack = max(abs(-(r["n"] - a[0]) * u[1] + (r["e"] - a[1]) * u[0]) for r in leg)
        t0 = leg[0]["t"]
        t_turned = next(r["t"] for r in leg if yaw_err(r["yaw"], heading) < math.radians(5.0)) - t0
        # after the turn (3.5 s into the leg) until 2 m before its end: facing the leg
        settled = [yaw_err(r["yaw"], heading) for r, s in zip(leg, along, strict=True)
                   if r["t"] > t0 + 3.5 and s < length - 2.0]
        # how far along the leg the vehicle got while still facing more than 30 deg away from it
        early = max(s for r, s in zip(leg, along, strict=True) if yaw_err(r["yaw"], heading) > math.radians(30.0))
        print(f"MPC_YAW_MODE {yaw_mode} leg {k}: {reached[k] - t0:.2f} s, within 5 deg after {t_turned:.2f} s, "
              f"then off by {math.degrees(max(settled)):.1f} deg at most; {early:.2f} m flown while > 30 deg "
              f"off; cross-track {xtrack:.3f} m")
        assert 1.5 < t_turned < 3.5  # rate-limited (a step would take < 1 s), and not lagging behind
        assert max(settled) < math.radians(6.0)
        assert xtrack < 0.5
        if yaw_mode == 4:
            assert early < 0.8  # turned on the spot (the Hold yaw-step bound is 0.25 m), then flew
        else:
            assert early > 2.0  # turned while flying the leg
    assert reached[2] - reached[0] < 2 * (25.0 / 5.0 + 5.0 / 3.0) + (2 * 2.5 if yaw_mode == 4 else 1.0)


THROUGH = ((0.0, 0.0), (30.0, 0.0), (60.0, 0.0), (60.0, 30.0))  # north 60 m past a waypoint, then east


@pytest.mark.parametrize("traj_p", [0.5, 0.0])
def test_mission_flies_through_its_waypoints(traj_p: float) -> None:
    """PX4's missions do not stop at a waypoint with no hold time: a waypoint straight on is passed
    at cruise speed, a 90 deg corner at the speed of a turn within the acceptance radius (0.3 m:
    sqrt(MPC_XY_TRAJ_P MPC_ACC_HOR r) = 0.67 m/s), and every waypoint is still reported reached,
    in order. MPC_XY_TRAJ_P 0 stops at each (the paper's follower, which the experiments fly)."""
    reached, rows = _fly_points(THROUGH, {"MPC_XY_TRAJ_P": traj_p})
    assert sorted(reached, key=reached.__getitem__) == [0, 1, 2, 3]

    def speed_near(n: float, e: float) -> float:
        return min(math.hypot(r["vn"], r["ve"]) for r in rows if math.hypot(r["n"] - n, r["e"] - e) < 0.5)

    straight, corner = speed_near(*THROUGH[1]), speed_near(*THROUGH[2])
    cut = min(math.hypot(r["n"] - 60.0, r["e"]) for r in rows)  # how close it came to the corner
    wide = max(r["n"] - 60.0 for r in rows)  # how far past the corner's line it ran
    flight = reached[3] - reached[0]
    print(f"MPC_XY_TRAJ_P {traj_p}: {flight:.2f} s from takeoff to the last waypoint; {straight:.2f} m/s at the "
          f"waypoint straight on, {corner:.2f} m/s at the corner, passing it {cut:.3f} m off and running "
          f"{max(0.0, wide):.3f} m past it")
    if traj_p > 0.0:
        assert straight > 4.5  # not slowed down
        assert 0.3 < corner < 1.2  # about 0.67 m/s
        assert cut < 0.3 and wide < 0.1  # rounded within the acceptance radius, not run past
        assert flight < 22.5  # stopping at each: 22.8 s
    else:
        assert straight < 1.5 and corner < 0.5  # stopped at each (accepted within the radius, slowing)


def test_mission_item_yaw_param4_wins_and_is_awaited_at_the_waypoint(v: LinkedSil) -> None:
    """A waypoint's param4 (degrees) is its heading on the leg to it instead of MPC_YAW_MODE, and
    (PX4's MIS_YAW_ERR acceptance) the mission goes on only once the heading is there."""
    v.run(1.0)
    cmds = [(M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, math.nan),
            # a short leg north, flown facing south-west: the turn (3.75 s) outlasts the leg (2.7 s)
            (M.MAV_CMD_NAV_WAYPOINT, 4.0, 0.0, -135.0),
            (M.MAV_CMD_NAV_WAYPOINT, 4.0, 10.0, math.nan)]
    current: dict[int, float] = {}  # MISSION_CURRENT seq -> when it became current
    items = [(6, c, 0.0, 0.0, 0.0, yaw_deg, *v.global_of(n, e, 5.0)[:2], 5.0) for c, n, e, yaw_deg in cmds]
    reached, rows = _fly_mission(v, items, 2, 40.0, current)
    goal = math.radians(-135.0)
    at_wp = next(r["t"] for r in rows if r["t"] > reached[0] and math.hypot(r["n"] - 4.0, r["e"]) < 0.3)
    go_on = next(r for r in rows if r["t"] >= current[2])  # the mission moved on to the last waypoint
    print(f"param4 -135 deg on a 4 m leg: at the waypoint after {at_wp - reached[0]:.2f} s, went on after "
          f"{go_on['t'] - reached[0]:.2f} s facing {math.degrees(go_on['yaw']):.1f} deg")
    assert go_on["t"] - at_wp > 0.5  # waited at the waypoint for the heading
    assert yaw_err(go_on["yaw"], goal) < math.radians(12.0 + 3.0)  # MIS_YAW_ERR 12 deg, on the estimate
    assert yaw_err(v.rows[-1]["yaw"], math.pi / 2) < math.radians(6.0)  # the last leg: MPC_YAW_MODE 0, east


def test_yaw_step_180_in_offboard_holds_position(v: LinkedSil) -> None:
    v.take_off()
    r = v.rows[-1]
    n, e, d, goal = r["n"], r["e"], r["d"], r["yaw"] + math.pi
    v.offboard(lambda: v.position_target(M.MAV_FRAME_LOCAL_NED, MASK_POS_YAW, (n, e, d), yaw=goal))
    i0 = len(v.rows)
    v.run(10.0)
    rows = _since(v, i0)
    dev = max(math.hypot(x["n"] - n, x["e"] - e) for x in rows)
    dz = max(abs(x["d"] - d) for x in rows)
    errs = [yaw_err(x["yaw"], goal) for x in rows]
    k, over = _overshoot(rows, goal)
    print(f"offboard 180 deg yaw step: horizontal deviation {dev:.3f} m, vertical {dz:.3f} m, "
          f"{rows[k]['t'] - rows[0]['t']:.2f} s to 5 deg, overshoot {math.degrees(over):.1f} deg, "
          f"final yaw error {math.degrees(errs[-1]):.2f} deg")
    assert dev < 0.25 and dz < 0.1  # the stated bound (README): 0.25 m horizontally, 0.1 m vertically
    # MC_YAW_ACC_MAX brakes the turn (without it: 88 deg); MC_YAWRATE_P 1.2 tracks the braking
    # (at 0.6 the heading ran on by 7 deg)
    assert over < math.radians(3.0)
    assert all(yaw_err(x["yaw"], goal) < math.radians(3.0) for x in rows[-v.sil.cfg.rate_hz:])


def test_yaw_step_180_in_hold_is_rate_limited_and_holds_position(v: LinkedSil) -> None:
    v.take_off()
    r = v.rows[-1]
    n, e, d, goal = r["n"], r["e"], r["d"], r["yaw"] + math.pi
    lat, lon, alt = v.global_of(n, e, -d)
    ack = v.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, (-1.0, 1.0, 0.0, goal), lat, lon, alt)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    i0 = len(v.rows)
    v.run(10.0)
    rows = _since(v, i0)
    dev = max(math.hypot(x["n"] - n, x["e"] - e) for x in rows)
    t5 = next(x["t"] for x in rows if yaw_err(x["yaw"], goal) < math.radians(5.0)) - rows[0]["t"]
    peak = max(abs(x["r"]) for x in rows)
    _, over = _overshoot(rows, goal)
    print(f"Hold 180 deg yaw step: {t5:.2f} s to within 5 deg, peak yaw rate {math.degrees(peak):.1f} deg/s, "
          f"overshoot {math.degrees(over):.1f} deg, horizontal deviation {dev:.3f} m")
    assert dev < 0.25
    assert over < math.radians(6.0)  # MC_YAWRATE_P 0.6 ran on by 8 deg
    assert t5 > math.pi / math.radians(45.0)  # MPC_YAWRAUTO_MAX: at least 4 s for half a turn
    assert t5 < 6.0
    assert all(yaw_err(x["yaw"], goal) < math.radians(3.0) for x in rows[-v.sil.cfg.rate_hz:])
    assert v.nav_state.name == "AUTO_LOITER"


def test_velocity_ned_is_flown_north_while_the_yaw_turns_half_a_turn(v: LinkedSil) -> None:
    """The bug this guards: the tilt was computed in the current heading's frame while the attitude
    controller held the setpoint's heading, so mid-turn the vehicle accelerated the wrong way."""
    v.take_off()
    yaw0 = v.rows[-1]["yaw"]
    v.offboard(lambda: v.position_target(M.MAV_FRAME_LOCAL_NED, MASK_VEL_YAW, vel=(5.0, 0.0, 0.0),
                                         yaw=yaw0 + math.pi))
    i0 = len(v.rows)
    v.run(10.0)
    rows = _since(v, i0)
    worst_dir = max(abs(math.atan2(x["ve"], x["vn"])) for x in rows if math.hypot(x["vn"], x["ve"]) > 2.0)
    side = max(abs(x["ve"]) for x in rows)
    cruise = [math.hypot(x["vn"], x["ve"]) for x in rows if x["t"] - rows[0]["t"] > 4.0]
    print(f"NED 5 m/s north under a 180 deg yaw: worst direction above 2 m/s {math.degrees(worst_dir):.1f} deg, "
          f"worst sideways {side:.2f} m/s, min north {min(x['vn'] for x in rows):.2f} m/s, "
          f"speed {min(cruise):.2f}-{max(cruise):.2f} m/s")
    assert all(x["vn"] > -0.2 for x in rows)  # never towards the south
    assert side < 0.6  # the tilt lags a fast (MC_YAWRATE_MAX, ~150 deg/s here) turn a little
    assert worst_dir < math.radians(15.0)
    assert 4.5 < min(cruise) and max(cruise) < 5.3
    assert yaw_err(rows[-1]["yaw"], yaw0 + math.pi) < math.radians(3.0)


@pytest.mark.parametrize("frame", [M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED])
def test_velocity_body_frame_follows_the_heading_while_it_turns(v: LinkedSil, frame: int) -> None:
    """PX4's body frames: the velocity is rotated by the current heading, so 5 m/s forward with a
    30 deg/s yaw rate flies a circle (r = 9.5 m) with the nose along the path."""
    v.take_off()
    v.offboard(lambda: v.position_target(frame, MASK_VEL_YAW_RATE, vel=(5.0, 0.0, 0.0),
                                         yaw_rate=math.radians(30.0)))
    i0 = len(v.rows)
    v.run(12.0)
    rows = [x for x in _since(v, i0) if x["t"] - v.rows[i0]["t"] > 3.0]
    lag = max(yaw_err(math.atan2(x["ve"], x["vn"]), x["yaw"]) for x in rows)
    speed = [math.hypot(x["vn"], x["ve"]) for x in rows]
    turned = sum(x["r"] for x in rows) / v.sil.cfg.rate_hz
    print(f"body frame {frame}: velocity within {math.degrees(lag):.1f} deg of the nose, "
          f"speed {min(speed):.2f}-{max(speed):.2f} m/s, turned {math.degrees(turned):.0f} deg")
    assert lag < math.radians(15.0)
    assert 4.5 < min(speed) and max(speed) < 5.3
    assert turned == pytest.approx(math.radians(30.0 * 9.0), rel=0.1)


def test_goto_flies_at_cruise_speed_faces_the_point_and_holds_it(v: LinkedSil) -> None:
    v.take_off()
    lat, lon, alt = v.global_of(0.0, 40.0, 8.0)  # 40 m east, 3 m higher
    i0 = len(v.rows)
    ack = v.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, (-1.0, 1.0, 0.0, math.nan), lat, lon, alt)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    v.run(20.0)
    rows = _since(v, i0)
    arrive = next(x["t"] for x in rows if math.dist((x["n"], x["e"], x["d"]), (0.0, 40.0, -8.0)) < 0.5)
    t_s = arrive - rows[0]["t"]
    speed = max(math.hypot(x["vn"], x["ve"]) for x in rows)
    mid = next(x for x in rows if x["e"] > 20.0)
    late = [x for x in rows if x["t"] > arrive + 3.0]
    hold = max(math.dist((x["n"], x["e"], x["d"]), (0.0, 40.0, -8.0)) for x in late)
    print(f"Goto 40 m: within 0.5 m after {t_s:.2f} s, peak speed {speed:.2f} m/s, heading mid-way "
          f"{math.degrees(mid['yaw']):.1f} deg, hold {hold:.3f} m")
    assert 40.0 / 5.0 < t_s < 40.0 / 5.0 + 5.0 / 3.0 + 2.5
    assert 4.5 < speed < 5.5  # MPC_XY_CRUISE, not MPC_XY_VEL_MAX
    assert yaw_err(mid["yaw"], math.pi / 2) < math.radians(5.0)  # towards the point (east)
    assert hold < 0.2
    assert v.nav_state.name == "AUTO_LOITER"


def test_goto_speed_param1(v: LinkedSil) -> None:
    v.take_off()
    lat, lon, alt = v.global_of(30.0, 0.0, 5.0)
    i0 = len(v.rows)
    ack = v.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL_INT, (2.0, 1.0, 0.0, math.nan), lat, lon, alt)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    v.run(12.0)
    speed = max(math.hypot(x["vn"], x["ve"]) for x in _since(v, i0))
    print(f"Goto at param1 = 2 m/s: peak speed {speed:.2f} m/s")
    assert 1.8 < speed < 2.5  # param1, not MPC_XY_CRUISE (the carrot's lead adds some while catching up)


@pytest.mark.parametrize(("radius", "behaviour"), [(10.0, 0), (-8.0, 3)])
def test_orbit_circles_the_centre_as_px4_and_reports_it(v: LinkedSil, radius: float, behaviour: int) -> None:
    v.take_off()
    c_lat, c_lon, c_alt = v.global_of(15.0, 0.0, 6.0)
    i0 = len(v.rows)
    ack = v.command_int(M.MAV_CMD_DO_ORBIT, M.MAV_FRAME_GLOBAL_INT, (radius, 3.0, float(behaviour), 0.0),
                        c_lat, c_lon, c_alt)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    msgs = v.run(25.0)
    rows = _since(v, i0)
    hb = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert hb and hb[-1].custom_mode == (3 << 16) | (1 << 24)  # PX4: POSCTL main mode, ORBIT sub mode
    status = [m for m in msgs if m.get_type() == "ORBIT_EXECUTION_STATUS"]
    assert status, "no ORBIT_EXECUTION_STATUS"
    s = status[-1]
    assert s.radius == pytest.approx(radius) and s.frame == M.MAV_FRAME_GLOBAL
    assert (s.x, s.y) == (pytest.approx(c_lat, abs=2), pytest.approx(c_lon, abs=2))
    assert s.z == pytest.approx(c_alt, abs=0.01)
    on = [x for x in rows if x["t"] - rows[0]["t"] > 12.0]  # after the approach
    r_err = max(abs(math.hypot(x["n"] - 15.0, x["e"]) - abs(radius)) for x in on)
    speed = [math.hypot(x["vn"], x["ve"]) for x in on]
    z_err = max(abs(x["d"] + 6.0) for x in on)
    # direction: positive radius = clockwise seen from above = angular rate about "down" positive
    ang = [math.atan2(x["e"], x["n"] - 15.0) for x in on]
    turned = sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(ang, ang[1:], strict=False))
    if behaviour == 0:
        yaw_off = max(yaw_err(x["yaw"], math.atan2(-x["e"], 15.0 - x["n"])) for x in on)
    else:
        yaw_off = max(yaw_err(x["yaw"], math.atan2(x["ve"], x["vn"])) for x in on)
    print(f"orbit r={radius}: radius error {r_err:.3f} m, speed {min(speed):.2f}-{max(speed):.2f} m/s, "
          f"height error {z_err:.3f} m, yaw off {math.degrees(yaw_off):.1f} deg, turned {math.degrees(turned):.0f} deg")
    assert r_err < 0.5
    assert 2.6 < min(speed) and max(speed) < 3.4
    assert z_err < 0.3
    assert yaw_off < math.radians(10.0)
    assert turned * math.copysign(1.0, radius) > 0.5 * 13.0 * 3.0 / abs(radius)
    here = v.rows[-1]
    v.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_MODE, 0, 1.0, 4.0, 3.0, 0, 0, 0, 0))  # Hold
    later = v.run(3.0)
    assert v.nav_state.name == "AUTO_LOITER"
    # Hold stops where the orbit was (braking from 3 m/s), not at a point from before the orbit
    assert math.hypot(v.rows[-1]["n"] - here["n"], v.rows[-1]["e"] - here["e"]) < 2.5
    assert not [m for m in later[v.sil.cfg.rate_hz:] if m.get_type() == "ORBIT_EXECUTION_STATUS"]
