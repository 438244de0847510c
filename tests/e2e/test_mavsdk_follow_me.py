"""MAVSDK 4.1 (native) ``follow_me`` against ``mavfc sil``: PX4's Follow Me, as a phone app drives it
(set_config writes the FLW_TGT_* parameters, start switches to AUTO.FOLLOW_TARGET, set_target_location
sends FOLLOW_TARGET), with the simulated vehicle's truth as the judge."""

from __future__ import annotations

import math
import time

import pytest

from mavfc.frames import local_ned_to_global
from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.follow_me import Config, FollowMe, TargetLocation  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

pytestmark = pytest.mark.e2e

HEIGHT, DIST = 8.0, 5.0
WALK = (10.0, 0.0)  # the target starts 10 m north of home
SPEED = 2.0  # and walks east at this (simulated) speed


def test_follow_me_follows_behind_a_walking_target_facing_it_and_stops_behind_it(vehicle: Vehicle,
                                                                                  native: NativeSession) -> None:
    tel = native.tel
    act, fm, par = native.plugin(Action), native.plugin(FollowMe), native.plugin(Param)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 2.2, 15, "takeoff")
    fm.set_config(Config(follow_height_m=HEIGHT, follow_distance_m=DIST, responsiveness=0.1,
                         altitude_mode=Config.FollowAltitudeMode.CONSTANT, max_tangential_vel_m_s=5.0,
                         follow_angle_deg=180.0))
    assert par.get_param_float("FLW_TGT_DST") == DIST and par.get_param_float("FLW_TGT_HT") == HEIGHT
    # FollowMe sends the last location from a timer: the native fixture destroys it before the
    # Mavsdk instance, also when an assertion in here fails (see tests/native_mavsdk.py)
    _follow(vehicle, tel, fm, _Walk(vehicle, fm))


class _Walk:
    """The target: 10 m north of home, walking east at SPEED in simulated time from ``start()``."""

    def __init__(self, vehicle: Vehicle, fm: FollowMe) -> None:
        self.sim, self.fm = vehicle.server.sil.sim, fm
        c = self.sim.config
        self.home = (c.home_lat_deg, c.home_lon_deg, c.home_alt_m)
        self.t0_us = 0
        self.sent = (math.nan, math.nan)

    def start(self) -> None:
        self.t0_us = self.sim.time_us

    def now(self) -> tuple[float, float]:
        return WALK[0], WALK[1] + SPEED * (self.sim.time_us - self.t0_us) * 1e-6

    def send(self) -> None:
        """MAVSDK sends the last location once a second (wall clock); a new one goes out at once."""
        n, e = self.sent = self.now()
        lat, lon, alt = local_ned_to_global((n, e, 0.0), *self.home)
        self.fm.set_target_location(TargetLocation(lat, lon, alt, 0.0, 0.0, 0.0))


def _follow(vehicle: Vehicle, tel, fm: FollowMe, walk: _Walk) -> None:  # type: ignore[no-untyped-def]
    fm.start()
    wait_for(fm.is_active, 10, "follow_me active (the vehicle in AUTO.FOLLOW_TARGET)")
    assert tel.flight_mode() == FlightMode.FOLLOW_ME
    walk.start()

    def behind(err_m: float):  # type: ignore[no-untyped-def]
        def check() -> bool:
            walk.send()
            n, e, d = vehicle.sim_state.position_ned
            tn, te = walk.now()
            return math.hypot(n - tn, e - (te - DIST)) < err_m and abs(-d - HEIGHT) < 0.3
        return check

    wait_for(behind(1.0), 20, "5 m behind the target, 8 m up", poll=0.25)  # ~1 report per simulated second
    # settled: it keeps up with the walk, 5 m behind it, facing it
    worst = 0.0
    for _ in range(12):
        walk.send()
        time.sleep(0.25)
        n, e, _ = vehicle.sim_state.position_ned
        tn, te = walk.now()
        worst = max(worst, math.hypot(n - tn, e - (te - DIST)))
    vn, ve, _ = vehicle.sim_state.velocity_ned
    yaw_err = math.degrees(abs(math.remainder(vehicle.yaw_rad - math.pi / 2, 2 * math.pi)))
    print(f"follow me: {worst:.2f} m from the point 5 m behind, {ve:.2f} m/s east, {yaw_err:.1f} deg off the target")
    assert worst < 0.8  # 0.2-0.4 m measured; the rest is the reports' delivery time on a loaded machine
    assert ve == pytest.approx(SPEED, abs=0.3) and abs(vn) < 0.3
    assert yaw_err < 8.0  # facing east, towards the target
    assert vehicle.server.sil.bus.latest("vehicle_status").nav_state.name == "AUTO_FOLLOW_TARGET"

    # the target stops: MAVSDK repeats its last location (once a wall-clock second, 4 simulated ones
    # here), and the vehicle comes to rest 5 m behind it
    tn, te = walk.sent
    stopped = time.monotonic()
    wait_for(lambda: math.hypot(*vehicle.sim_state.velocity_ned[:2]) < 0.1
             and math.hypot(vehicle.sim_state.position_ned[0] - tn, vehicle.sim_state.position_ned[1] - (te - DIST))
             < 0.5, 15, "at rest behind the stopped target")
    print(f"follow me: at rest 5 m behind the stopped target after {4 * (time.monotonic() - stopped):.0f} simulated s")
    fm.stop()
    wait_for(lambda: tel.flight_mode() == FlightMode.HOLD, 5, "Hold after stop()")
