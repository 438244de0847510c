"""The commander's home (mavfc.lib.home on the bus): armed before the GPS origin existed, home is
kept locally and gets its geodetic position once the origin appears; it never carries NaN lat/lon
with an origin available (the bug: NaN forever, sent as INT32_MIN degrees)."""

from __future__ import annotations

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.frames import local_ned_to_global
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.commander import CommanderModule
from mavfc.msgs import (
    CommandId,
    CommandResult,
    NavState,
    VehicleAttitude,
    VehicleCommand,
    VehicleLandDetected,
    VehicleLocalPosition,
)

REF = (47.397742, 8.545594, 488.0)


def _lpos(ap, pos, ref=(math.nan, math.nan, math.nan)) -> None:  # type: ignore[no-untyped-def]
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
        t, t, pos, (0.0, 0.0, 0.0), ref_lat_deg=ref[0], ref_lon_deg=ref[1], ref_alt_amsl_m=ref[2]))


def _tick(ap, n: int = 1) -> None:  # type: ignore[no-untyped-def]
    for _ in range(n):
        ap.clock.advance_us(20_000)
        ap.tick()


def test_home_set_at_arming_before_the_origin_is_completed_when_it_appears() -> None:
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    acks = ap.bus.subscription("vehicle_command_ack")
    _lpos(ap, (0.0, 0.0, 0.0))  # a valid local position (vision, or the IMU chain) but no GPS origin yet
    _tick(ap)
    home = ap.bus.latest("home_position")
    assert home is not None and math.isnan(home.lat_deg) and home.position_ned_m == (0.0, 0.0, 0.0)
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(t, t, CommandId.ARM_DISARM, 1.0))
    _tick(ap)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED
    assert ap.bus.latest("vehicle_status").nav_state == NavState.POSCTL
    # the origin appears while the vehicle is 5 m north (it moved): home stays where it was armed
    _lpos(ap, (5.0, 0.0, -2.0), REF)
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_land_detected").publish(VehicleLandDetected(t, t, False))  # in the air
    _tick(ap)
    home = ap.bus.latest("home_position")
    assert home.position_ned_m == (0.0, 0.0, 0.0)
    assert (home.lat_deg, home.lon_deg, home.alt_amsl_m) == pytest.approx(local_ned_to_global((0.0, 0.0, 0.0), *REF))


def _set_home(ap, *params: float) -> CommandResult:  # type: ignore[no-untyped-def]
    acks = ap.bus.subscription("vehicle_command_ack")
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(t, t, CommandId.SET_HOME, *params))
    _tick(ap)
    return acks.drain()[-1].result


def test_set_home_here_without_a_position_is_refused_and_changes_nothing() -> None:
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    _tick(ap)
    assert _set_home(ap, 1.0) == CommandResult.TEMPORARILY_REJECTED
    assert ap.bus.latest("home_position") is None
    t = ap.clock.now_us()  # an invalid position (xy/z not valid) is no better than none
    ap.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
        t, t, (1.0, 2.0, 0.0), (0.0, 0.0, 0.0), xy_valid=False, z_valid=False))
    assert _set_home(ap, 1.0) == CommandResult.TEMPORARILY_REJECTED
    assert ap.bus.latest("home_position") is None


def test_set_home_to_coordinates_needs_the_origin() -> None:
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    _lpos(ap, (0.0, 0.0, 0.0))  # local position, no GPS origin
    _tick(ap)
    before = ap.bus.latest("home_position")
    assert _set_home(ap, 0.0, 0, 0, 0, REF[0], REF[1], REF[2]) == CommandResult.TEMPORARILY_REJECTED
    assert ap.bus.latest("home_position") == before
    _lpos(ap, (0.0, 0.0, 0.0), REF)
    _tick(ap)
    assert _set_home(ap, 0.0, 0, 0, 0, REF[0] + 1e-4, REF[1], REF[2]) == CommandResult.ACCEPTED
    assert ap.bus.latest("home_position").position_ned_m[0] == pytest.approx(11.1, abs=0.1)


def _lpos_heading(ap, pos, heading: float) -> None:  # type: ignore[no-untyped-def]
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
        t, t, pos, (0.0, 0.0, 0.0), heading_rad=heading, ref_lat_deg=REF[0], ref_lon_deg=REF[1],
        ref_alt_amsl_m=REF[2]))


def test_home_records_the_heading_at_arming_and_do_set_home_param4() -> None:
    """PX4's home_position.yaw: the heading where the vehicle arms (Return lands facing it);
    DO_SET_HOME takes param4 in degrees, NaN = the vehicle's own heading."""
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    _lpos_heading(ap, (0.0, 0.0, 0.0), 0.3)
    _tick(ap)
    assert ap.bus.latest("home_position").yaw_rad == pytest.approx(0.3)  # first valid position
    _lpos_heading(ap, (1.0, 0.0, 0.0), -2.0)  # turned on the ground, then armed
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(t, t, CommandId.ARM_DISARM, 1.0))
    _tick(ap)
    home = ap.bus.latest("home_position")
    assert home.position_ned_m == (1.0, 0.0, 0.0) and home.yaw_rad == pytest.approx(-2.0)
    assert _set_home(ap, 1.0, 0, 0, 90.0) == CommandResult.ACCEPTED
    assert ap.bus.latest("home_position").yaw_rad == pytest.approx(math.pi / 2)
    assert _set_home(ap, 0.0, 0, 0, 270.0, REF[0], REF[1], REF[2]) == CommandResult.ACCEPTED  # wrapped
    assert ap.bus.latest("home_position").yaw_rad == pytest.approx(-math.pi / 2)
    assert _set_home(ap, 1.0, 0, 0, math.nan) == CommandResult.ACCEPTED
    assert ap.bus.latest("home_position").yaw_rad == pytest.approx(-2.0)
