"""MAVSDK 4.1 (native) flying mavfc in SIL exactly as it would fly PX4 SITL."""

from __future__ import annotations

import math

import pytest

from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action import Action  # noqa: E402


def test_takeoff_goto_rtl_land_disarm(vehicle: Vehicle, native: NativeSession) -> None:
    tel = native.tel
    act = native.plugin(Action)
    alt = act.get_takeoff_altitude()
    assert alt == pytest.approx(vehicle.server.sil.ap.params.get("MIS_TAKEOFF_ALT"))
    act.arm()
    wait_for(tel.armed, 3, "armed")
    act.takeoff()
    wait_for(lambda: abs(tel.position().relative_altitude_m - alt) < 0.2, 15, "takeoff altitude")
    assert -vehicle.sim_state.position_ned[2] == pytest.approx(alt, abs=0.3)  # truth agrees
    home = tel.home()
    lat = home.latitude_deg + 10.0 / 111_195.0  # 10 m north
    act.goto_location(lat, home.longitude_deg, home.absolute_altitude_m + 4.0, math.nan)
    wait_for(lambda: abs(vehicle.sim_state.position_ned[0] - 10.0) < 0.5
             and abs(-vehicle.sim_state.position_ned[2] - 4.0) < 0.3, 20, "goto target")
    act.return_to_launch()
    wait_for(lambda: not tel.armed(), 60, "landed and auto-disarmed after RTL")
    x, y, z = vehicle.sim_state.position_ned
    assert math.hypot(x, y) < 1.0 and abs(z) < 0.05
    # the return leg faced south (towards home); it landed facing the heading it armed with, as PX4
    home_yaw = vehicle.server.sil.ap.bus.latest("home_position").yaw_rad
    assert abs(math.degrees(math.remainder(vehicle.yaw_rad - home_yaw, math.tau))) < 5.0


def test_offboard_position_then_velocity(vehicle: Vehicle, native: NativeSession) -> None:
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw, VelocityNedYaw

    tel = native.tel
    act, off = native.plugin(Action), native.plugin(Offboard)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 2.0, 15, "takeoff")
    off.set_position_ned(PositionNedYaw(3.0, -2.0, -3.0, 0.0))
    off.start()
    wait_for(lambda: tel.flight_mode() == mavsdk.plugins.telemetry.FlightMode.OFFBOARD
             if hasattr(mavsdk.plugins.telemetry, "FlightMode") else off.is_active(), 5, "offboard mode")

    def near(target, tol=0.3):  # type: ignore[no-untyped-def]
        p = vehicle.sim_state.position_ned
        return all(abs(a - b) < tol for a, b in zip(p, target))

    def keep_streaming(pred):  # type: ignore[no-untyped-def]
        def f():  # type: ignore[no-untyped-def]
            off.set_position_ned(PositionNedYaw(3.0, -2.0, -3.0, 0.0))
            return pred()
        return f

    wait_for(keep_streaming(lambda: near((3.0, -2.0, -3.0))), 20, "offboard position")
    for _ in range(40):  # 1 m/s east for a while
        off.set_velocity_ned(VelocityNedYaw(0.0, 1.0, 0.0, 0.0))
        import time

        time.sleep(0.05)
    v = vehicle.sim_state.velocity_ned
    assert v[1] == pytest.approx(1.0, abs=0.3) and abs(v[0]) < 0.3
    off.stop()
    act.land()
    wait_for(lambda: not tel.armed(), 40, "landed and disarmed")


def test_offboard_attitude_and_body_rates_the_papers_angle_and_rate_commands(vehicle: Vehicle,
                                                                             native: NativeSession) -> None:
    import time

    from mavsdk.plugins.offboard import Attitude, AttitudeRate, Offboard

    from mavfc.frames import euler_from_q

    tel = native.tel
    act, off = native.plugin(Action), native.plugin(Offboard)
    act.arm()
    act.takeoff()
    wait_for(lambda: tel.position().relative_altitude_m > 2.3, 15, "takeoff")
    hover = vehicle.server.sil.ap.params.get("MPC_THR_HOVER")

    def stream(send, seconds):  # type: ignore[no-untyped-def]
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            send()
            time.sleep(0.05)

    # the paper's ANGLE command: roll 5 deg, level pitch, thrust (normalised)
    off.set_attitude(Attitude(5.0, 0.0, 0.0, hover * 1.004))
    off.start()
    stream(lambda: off.set_attitude(Attitude(5.0, 0.0, 0.0, hover * 1.004)), 1.5)
    roll = math.degrees(euler_from_q(vehicle.sim_state.q_wxyz)[0])
    assert roll == pytest.approx(5.0, abs=0.5)
    # the paper's RATE command: a yaw rate of 30 deg/s with hover thrust
    stream(lambda: off.set_attitude_rate(AttitudeRate(0.0, 0.0, 30.0, hover)), 1.5)
    assert math.degrees(vehicle.sim_state.rates_frd[2]) == pytest.approx(30.0, abs=5.0)
    off.stop()  # back to Hold
    act.land()
    wait_for(lambda: not tel.armed(), 40, "landed and disarmed")
