"""Example MAVSDK script: take off, fly a 5-waypoint mission, return and land.

It is written exactly as it would be for PX4 SITL. Start the vehicle first, then run:

    mavfc sil                                   # terminal 1 (add --speed 5 to go faster)
    python -m gcs_tools.mavsdk_mission          # terminal 2

Uses the native ``mavsdk`` 4.1 package (``pip install mavsdk``).
"""

from __future__ import annotations

import argparse
import math
import time

M_PER_DEG_LAT = 111_195.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="udpin://0.0.0.0:14540", help="MAVSDK connection URL")
    ap.add_argument("--side", type=float, default=10.0, help="square side in metres")
    ap.add_argument("--alt", type=float, default=5.0, help="mission altitude above home (m)")
    args = ap.parse_args(argv)

    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
    from mavsdk.plugins.telemetry import Telemetry

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    mavsdk.add_any_connection(args.url)
    print(f"waiting for a vehicle on {args.url} ...")
    system = mavsdk.first_autopilot(30.0)
    if system is None:
        print("no vehicle found")
        return 1
    tel, action, mission = Telemetry(system), Action(system), Mission(system)
    while not tel.health_all_ok():
        print("waiting for health (estimates, home) ...")
        time.sleep(1.0)
    home = tel.home()
    m_lon = M_PER_DEG_LAT * math.cos(math.radians(home.latitude_deg))
    s = args.side
    corners = [(s, 0.0), (s, s), (0.0, s), (-s / 2, s / 2), (0.0, 0.0)]  # metres north, east
    items = [MissionItem(latitude_deg=home.latitude_deg + n / M_PER_DEG_LAT,
                         longitude_deg=home.longitude_deg + e / m_lon, relative_altitude_m=args.alt,
                         speed_m_s=2.0, is_fly_through=False, gimbal_pitch_deg=math.nan, gimbal_yaw_deg=math.nan,
                         camera_action=MissionItem.CameraAction.NONE, loiter_time_s=math.nan,
                         camera_photo_interval_s=math.nan, acceptance_radius_m=0.5, yaw_deg=math.nan,
                         camera_photo_distance_m=math.nan, vehicle_action=MissionItem.VehicleAction.NONE)
             for n, e in corners]
    mission.set_return_to_launch_after_mission(True)
    mission.upload_mission(MissionPlan(items))
    print(f"uploaded {len(items)} waypoints; arming")
    action.arm()
    mission.start_mission()
    last = -1
    while not mission.is_mission_finished():
        p = mission.mission_progress()
        if p.current != last:
            pos = tel.position()
            print(f"mission item {p.current}/{p.total}  alt {pos.relative_altitude_m:.1f} m")
            last = p.current
        time.sleep(0.2)
    print("mission finished; returning to launch")
    while tel.armed():
        time.sleep(0.5)
    print(f"landed and disarmed at {tel.position().relative_altitude_m:.2f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
