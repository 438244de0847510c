"""MAVSDK 4.1 (native) using PX4's Goto (``action.goto_location``: DO_REPOSITION with the yaw in
radians) and Orbit (``action.do_orbit``: DO_ORBIT) against ``mavfc sil``, with the simulated
vehicle's truth as the judge."""

from __future__ import annotations

import math

import pytest

from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action import Action, OrbitYawBehavior  # noqa: E402

pytestmark = pytest.mark.e2e


def test_goto_location_flies_to_the_point_at_cruise_speed_and_turns_to_yaw_deg(vehicle: Vehicle,
                                                                               native: NativeSession) -> None:
    tel = native.tel
    act = native.plugin(Action)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 2.2, 15, "takeoff")
    home = tel.home()
    east = 20.0 / (111_195.0 * math.cos(math.radians(home.latitude_deg)))
    act.goto_location(home.latitude_deg, home.longitude_deg + east, home.absolute_altitude_m + 4.0, 90.0)
    peak = [0.0]

    def there() -> bool:
        vn, ve, _ = vehicle.sim_state.velocity_ned
        peak[0] = max(peak[0], math.hypot(vn, ve))
        n, e, d = vehicle.sim_state.position_ned
        return math.hypot(n, e - 20.0) < 0.5 and abs(-d - 4.0) < 0.3

    wait_for(there, 20, "the Goto point", poll=0.02)
    assert 4.0 < peak[0] < 5.6  # MPC_XY_CRUISE (5 m/s), not MPC_XY_VEL_MAX
    wait_for(lambda: abs(math.remainder(vehicle.yaw_rad - math.pi / 2, 2 * math.pi)) < math.radians(5), 10,
             "heading 90 deg (yaw_deg, sent in radians)")
    assert tel.flight_mode() == mavsdk.plugins.telemetry.FlightMode.HOLD


def test_do_orbit_circles_the_centre(vehicle: Vehicle, native: NativeSession) -> None:
    tel = native.tel
    act = native.plugin(Action)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 2.2, 15, "takeoff")
    home = tel.home()
    north = 8.0 / 111_195.0
    act.do_orbit(5.0, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, home.latitude_deg + north,
                 home.longitude_deg, home.absolute_altitude_m + 4.0)
    wait_for(lambda: abs(math.hypot(vehicle.sim_state.position_ned[0] - 8.0, vehicle.sim_state.position_ned[1])
                         - 5.0) < 0.3, 20, "on the circle")
    angles = []

    def turned_enough() -> bool:
        n, e, _ = vehicle.sim_state.position_ned
        assert abs(math.hypot(n - 8.0, e) - 5.0) < 0.6  # stays on the circle
        angles.append(math.atan2(e, n - 8.0))
        return sum(math.remainder(b - a, 2 * math.pi) for a, b in zip(angles, angles[1:], strict=False)) > 2.0

    wait_for(turned_enough, 30, "clockwise progress round the circle", poll=0.02)
    n, e, _ = vehicle.sim_state.position_ned
    to_centre = math.atan2(-e, 8.0 - n)
    assert abs(math.remainder(vehicle.yaw_rad - to_centre, 2 * math.pi)) < math.radians(10)  # facing the centre
    assert vehicle.server.sil.bus.latest("vehicle_status").nav_state.name == "ORBIT"
