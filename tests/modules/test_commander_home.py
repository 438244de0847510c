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


def _origin(ap, lat: float = 47.4, lon: float = 8.5, alt: float = 500.0):  # type: ignore[no-untyped-def]
    """SET_GPS_GLOBAL_ORIGIN as the MAVLink module hands it on; the commander's answer."""
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(
        VehicleCommand(t, t, CommandId.SET_GLOBAL_ORIGIN, param5=lat, param6=lon, param7=alt))
    _tick(ap)
    return ap.bus.subscription("vehicle_command_ack").latest()


def test_a_global_origin_is_accepted_without_gps_and_refused_while_gps_is_in_use() -> None:
    from mavfc.msgs import SensorGps

    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    accepted = ap.bus.subscription("vehicle_command_accepted")
    _lpos(ap, (0.0, 0.0, 0.0))
    _tick(ap)
    ack = _origin(ap)
    assert ack.command == CommandId.SET_GLOBAL_ORIGIN and ack.result == CommandResult.ACCEPTED
    got = accepted.drain()[-1]
    assert (got.param5, got.param6, got.param7) == (47.4, 8.5, 500.0)
    t = ap.clock.now_us()
    ap.bus.publication("sensor_gps").publish(SensorGps(t, t, *REF, (0.0, 0.0, 0.0), 3, 10, 0.5, 0.8))
    ack = _origin(ap)
    assert ack.result == CommandResult.DENIED and ack.reason == "Global origin: GPS in use"
    assert not accepted.drain()  # refused: nothing for the estimator
    _tick(ap, 60)  # the fix is more than a second old: GPS no longer in use
    assert _origin(ap).result == CommandResult.ACCEPTED
    for bad in ((math.nan, 8.5, 500.0), (91.0, 8.5, 500.0), (47.4, 8.5, math.nan), (47.4, 8.5, 20_000.0)):
        assert _origin(ap, *bad).result == CommandResult.DENIED, bad


def test_in_flight_an_origin_may_be_given_but_not_moved() -> None:
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    _lpos(ap, (0.0, 0.0, 0.0))
    _tick(ap)
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(t, t, CommandId.ARM_DISARM, 1.0))
    _tick(ap)
    assert ap.bus.latest("vehicle_status").armed
    assert _origin(ap).result == CommandResult.ACCEPTED  # none yet: given
    _lpos(ap, (0.0, 0.0, 0.0), REF)  # the estimator took it
    _tick(ap)
    ack = _origin(ap, 47.5)
    assert ack.result == CommandResult.DENIED and ack.reason == "Global origin: cannot move it in flight"


def test_the_flight_number_counts_up_at_arming_and_the_takeoff_time_is_kept() -> None:
    """COM_FLIGHT_UUID + 1 at every arming (saved with the parameters, as PX4), and the times
    FLIGHT_INFORMATION reports: arming, and the first liftoff of the flight (0 until then)."""
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule], param_overrides={"COM_DISARM_PRFLT": -1})
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    _lpos(ap, (0.0, 0.0, 0.0), REF)
    land = ap.bus.publication("vehicle_land_detected")

    def arm(on: bool) -> None:
        t = ap.clock.now_us()
        ap.bus.publication("vehicle_command").publish(VehicleCommand(t, t, CommandId.ARM_DISARM, 1.0 if on else 0.0))
        _tick(ap)

    _tick(ap)
    assert ap.bus.latest("vehicle_status").flight_uuid == 0
    for flight in (1, 2):
        land.publish(VehicleLandDetected(ap.clock.now_us(), 0, True))
        arm(True)
        st = ap.bus.latest("vehicle_status")
        assert st.armed and st.flight_uuid == flight and ap.params.get("COM_FLIGHT_UUID") == flight
        assert st.takeoff_time_us == 0
        _tick(ap, 5)
        t_off = ap.clock.now_us()
        land.publish(VehicleLandDetected(t_off, t_off, False))
        _tick(ap, 5)
        assert ap.bus.latest("vehicle_status").takeoff_time_us == t_off + 20_000  # the commander's next step
        land.publish(VehicleLandDetected(ap.clock.now_us(), 0, True))
        _tick(ap, 2)
        arm(False)
        assert ap.bus.latest("vehicle_status").takeoff_time_us == 0


def test_arming_does_not_fail_when_the_flight_number_cannot_be_saved(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A read-only or missing parameter store: the flight number is not saved, the vehicle arms."""
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    (tmp_path / "blocker").write_text("")  # a file where the store's directory should be
    ap.params.autosave_path = tmp_path / "blocker" / "params.txt"
    ap.bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    _lpos(ap, (0.0, 0.0, 0.0), REF)
    texts = ap.bus.subscription("statustext")
    _tick(ap)
    t = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(t, t, CommandId.ARM_DISARM, 1.0))
    _tick(ap)
    assert ap.bus.latest("vehicle_status").armed and ap.bus.latest("vehicle_command_ack").result == 0
    assert any(m.text.startswith("Flight number not saved") for m in texts.drain())
