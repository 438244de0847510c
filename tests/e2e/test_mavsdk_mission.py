"""A 5-waypoint mission uploaded and flown with MAVSDK (both packages), with progress reported."""

from __future__ import annotations

import asyncio
import math

import pytest

from tests.e2e.conftest import Vehicle, free_tcp_port, wait_for
from tests.native_mavsdk import NativeSession

M_PER_DEG_LAT = 111_195.0


def _square(home_lat: float, home_lon: float) -> list[tuple[float, float]]:
    m_lon = M_PER_DEG_LAT * math.cos(math.radians(home_lat))
    pts = [(4, 0), (4, 4), (0, 4), (-2, 2), (0, 0)]  # metres north, east
    return [(home_lat + n / M_PER_DEG_LAT, home_lon + e / m_lon) for n, e in pts]


def test_native_mission_upload_fly_progress_rtl(vehicle: Vehicle, native: NativeSession) -> None:
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan

    assert mavsdk
    tel, act, mis = native.tel, native.plugin(Action), native.plugin(Mission)  # tel: health all ok
    home = tel.home()
    items = [MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=3.0, speed_m_s=2.0,
                         is_fly_through=False, gimbal_pitch_deg=math.nan, gimbal_yaw_deg=math.nan,
                         camera_action=MissionItem.CameraAction.NONE, loiter_time_s=math.nan,
                         camera_photo_interval_s=math.nan, acceptance_radius_m=0.5, yaw_deg=math.nan,
                         camera_photo_distance_m=math.nan, vehicle_action=MissionItem.VehicleAction.NONE)
             for lat, lon in _square(home.latitude_deg, home.longitude_deg)]
    mis.set_return_to_launch_after_mission(True)
    mis.upload_mission(MissionPlan(items))
    downloaded = mis.download_mission()
    assert len(downloaded.mission_items) == 5
    assert downloaded.mission_items[1].latitude_deg == pytest.approx(items[1].latitude_deg, abs=1e-7)
    act.arm()
    mis.start_mission()
    seen: list[int] = []

    def progressed() -> bool:
        p = mis.mission_progress()
        if not seen or p.current != seen[-1]:
            seen.append(p.current)
        return mis.is_mission_finished()

    wait_for(progressed, 60, "mission finished", poll=0.1)
    assert seen == sorted(seen) and max(seen) >= 4  # progress went forward through the items
    wait_for(lambda: not tel.armed(), 60, "return, land and disarm after the mission")
    x, y, _ = vehicle.sim_state.position_ned
    assert math.hypot(x, y) < 1.0


def test_grpc_mission_upload_and_start(vehicle: Vehicle) -> None:
    mavsdk_grpc = pytest.importorskip("mavsdk_grpc")
    from mavsdk_grpc.mission import MissionItem, MissionPlan

    port = free_tcp_port()

    async def main() -> None:
        drone = mavsdk_grpc.System(port=port)
        try:
            await drone.connect(system_address=f"udpin://127.0.0.1:{vehicle.client_port}")
            async for ok in drone.telemetry.health_all_ok():
                if ok:
                    break
            async for h in drone.telemetry.home():
                home = h
                break
            items = [MissionItem(lat, lon, 3.0, 2.0, False, math.nan, math.nan, MissionItem.CameraAction.NONE,
                                 math.nan, math.nan, 0.5, math.nan, math.nan, MissionItem.VehicleAction.NONE)
                     for lat, lon in _square(home.latitude_deg, home.longitude_deg)]
            await drone.mission.upload_mission(MissionPlan(items))
            await drone.action.arm()
            await drone.mission.start_mission()
            async for p in drone.mission.mission_progress():
                if p.current == p.total and p.total == 5:
                    break
            assert await drone.mission.is_mission_finished()
        finally:
            drone._stop_mavsdk_server()

    asyncio.run(asyncio.wait_for(main(), 90))


@pytest.mark.parametrize("fly_through", [True, False])
def test_native_mission_is_fly_through(vehicle: Vehicle, native: NativeSession, fly_through: bool) -> None:
    """MAVSDK's ``is_fly_through``: True sends hold time 0, and the vehicle passes the middle one of
    three waypoints in a line at the mission's speed, as PX4 does; False sends a 0.5 s hold, and it
    stops there."""
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan

    tel = native.tel
    act, mis = native.plugin(Action), native.plugin(Mission)
    home = tel.home()
    items = [MissionItem(latitude_deg=home.latitude_deg + n / M_PER_DEG_LAT, longitude_deg=home.longitude_deg,
                         relative_altitude_m=3.0, speed_m_s=4.0, is_fly_through=fly_through,
                         gimbal_pitch_deg=math.nan, gimbal_yaw_deg=math.nan,
                         camera_action=MissionItem.CameraAction.NONE, loiter_time_s=math.nan,
                         camera_photo_interval_s=math.nan, acceptance_radius_m=math.nan, yaw_deg=math.nan,
                         camera_photo_distance_m=math.nan, vehicle_action=MissionItem.VehicleAction.NONE)
             for n in (0.0, 15.0, 30.0)]
    mis.upload_mission(MissionPlan(items))
    act.arm()
    mis.start_mission()
    near_middle: list[float] = []

    def done() -> bool:
        n, e, _ = vehicle.sim_state.position_ned
        if abs(n - 15.0) < 1.0 and abs(e) < 1.0:
            near_middle.append(math.hypot(*vehicle.sim_state.velocity_ned[:2]))
        return mis.is_mission_finished()

    wait_for(done, 60, "mission finished", poll=0.01)
    assert near_middle
    print(f"is_fly_through {fly_through}: {min(near_middle):.2f}-{max(near_middle):.2f} m/s within 1 m of the middle")
    if fly_through:
        assert min(near_middle) > 3.0  # passed at about its 4 m/s
    else:
        assert min(near_middle) < 1.5  # braked for it (accepted 1 m out, at 0.3-0.4 m/s), then held 0.5 s


def test_native_mission_with_camera_and_gimbal_actions_is_accepted_and_flown(vehicle: Vehicle,
                                                                             native: NativeSession) -> None:
    """MAVSDK's camera_action and gimbal angles become camera and gimbal commands in the upload. PX4
    with no camera accepts them and flies the plan; so do we, and the upload says they do nothing."""
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan

    tel = native.tel
    act, mis = native.plugin(Action), native.plugin(Mission)
    home = tel.home()
    texts = vehicle.server.sil.bus.subscription("statustext")
    actions = (MissionItem.CameraAction.TAKE_PHOTO, MissionItem.CameraAction.START_VIDEO,
               MissionItem.CameraAction.STOP_VIDEO)
    items = [MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=3.0, speed_m_s=3.0,
                         is_fly_through=False, gimbal_pitch_deg=-45.0 if i == 0 else math.nan,
                         gimbal_yaw_deg=0.0 if i == 0 else math.nan, camera_action=action, loiter_time_s=math.nan,
                         camera_photo_interval_s=math.nan, acceptance_radius_m=0.5, yaw_deg=math.nan,
                         camera_photo_distance_m=math.nan, vehicle_action=MissionItem.VehicleAction.NONE)
             for i, ((lat, lon), action) in enumerate(zip(_square(home.latitude_deg, home.longitude_deg)[:3], actions))]
    mis.upload_mission(MissionPlan(items))
    said = [t.text for t in texts.drain()]
    assert any("camera/gimbal items ignored" in t for t in said), said
    downloaded = mis.download_mission()
    assert [i.camera_action for i in downloaded.mission_items] == list(actions)  # stored as sent
    act.arm()
    mis.start_mission()
    wait_for(mis.is_mission_finished, 60, "mission finished", poll=0.1)
    n, e, _ = vehicle.sim_state.position_ned
    assert math.hypot(n, e - 4.0) < 0.6  # at the third waypoint, (0, 4) m: the plan was flown


def test_native_mission_raw_with_a_region_of_interest_faces_it(vehicle: Vehicle, native: NativeSession) -> None:
    """QGroundControl's ROI item (DO_SET_ROI_LOCATION), uploaded as it does with MAVSDK's MissionRaw:
    the vehicle takes off and flies the legs facing the ROI, as PX4 does, until DO_SET_ROI_NONE."""
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission_raw import MissionItem, MissionRaw

    tel = native.tel
    act, raw = native.plugin(Action), native.plugin(MissionRaw)
    home = tel.home()
    m_lon = M_PER_DEG_LAT * math.cos(math.radians(home.latitude_deg))

    def at(north: float, east: float) -> tuple[int, int]:
        return (round((home.latitude_deg + north / M_PER_DEG_LAT) * 1e7),
                round((home.longitude_deg + east / m_lon) * 1e7))

    rel, mission = 6, 2  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_FRAME_MISSION
    plan = [(rel, 22, 0, 0, 0, math.nan, (0, 0), 3.0),  # takeoff where it is
            (rel, 195, 0, 0, 0, 0, at(0, 30), 0.0),  # ROI 30 m east of home
            (rel, 16, 0, 0.5, 0, math.nan, at(40, 0), 3.0),  # north 40 m: facing the ROI, not north
            (mission, 197, 0, 0, 0, 0, (0, 0), 0.0),  # ROI none
            (rel, 16, 0, 0.5, 0, math.nan, at(70, 0), 3.0)]  # north again: facing the leg
    items = [MissionItem(i, f, c, 1 if i == 0 else 0, 1, p1, p2, p3, p4, x, y, z, 0)
             for i, (f, c, p1, p2, p3, p4, (x, y), z) in enumerate(plan)]
    raw.upload_mission(items)
    act.arm()
    raw.start_mission()

    headings: list[tuple[float, float, float]] = []

    def north_of(d: float) -> bool:
        n, e, _ = vehicle.sim_state.position_ned
        headings.append((n, e, vehicle.yaw_rad))
        return n > d

    wait_for(lambda: north_of(69.5), 60, "at the last waypoint", poll=0.05)
    # past the first seconds of the turn (the yaw setpoint moves at MPC_YAWRAUTO_MAX, 45 deg/s)
    to_roi = [abs(math.remainder(h - math.atan2(30.0 - e, 0.0 - n), 2 * math.pi)) for n, e, h in headings
              if 25.0 < n < 38.0]
    after = [abs(math.remainder(h, 2 * math.pi)) for n, e, h in headings if 58.0 < n < 68.0]
    print(f"ROI: heading within {math.degrees(max(to_roi)):.1f} deg of the ROI, then "
          f"{math.degrees(max(after)):.1f} deg of the leg after DO_SET_ROI_NONE")
    assert to_roi and max(to_roi) < math.radians(10)  # facing the ROI on the first leg
    assert after and max(after) < math.radians(10)  # facing north, along the leg, after ROI none
