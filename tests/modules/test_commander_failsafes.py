"""Commander failsafes on a bare bus: GCS link loss, offboard setpoint loss, low battery."""

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.commander import CommanderModule
from mavfc.msgs import (
    BatteryStatus,
    CommandId,
    NavState,
    OffboardLevel,
    OffboardSetpoint,
    TelemetryStatus,
    VehicleAttitude,
    VehicleCommand,
    VehicleLandDetected,
    VehicleLocalPosition,
)


def _flying(params=None):  # type: ignore[no-untyped-def]
    peer = LockstepClock()
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule], param_overrides=params or {}, peer_clock=peer)
    bus = ap.bus
    bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
        0, 0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0), ref_lat_deg=47.0, ref_lon_deg=8.0, ref_alt_amsl_m=400.0))
    bus.publication("vehicle_land_detected").publish(VehicleLandDetected(0, 0, False))
    bus.publication("vehicle_command").publish(VehicleCommand(0, 0, CommandId.ARM_DISARM, 1.0))
    ap.tick()
    assert bus.latest("vehicle_status").armed
    texts = bus.subscription("statustext")
    return ap, peer, texts


def _step(ap, peer, seconds=0.02):  # type: ignore[no-untyped-def]
    ap.clock.advance_us(int(seconds * 1e6))
    peer.advance_us(int(seconds * 1e6))
    ap.tick()


def test_gcs_link_loss_triggers_return_with_statustext():
    ap, peer, texts = _flying({"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 5.0})
    tel = ap.bus.publication("telemetry_status")
    tel.publish(TelemetryStatus(0, 0, True, 1.0))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.POSCTL
    # GIVEN the heartbeat age passes the timeout WHEN the commander runs THEN it returns home
    tel.publish(TelemetryStatus(0, 0, True, 6.0))
    _step(ap, peer)
    st = ap.bus.latest("vehicle_status")
    assert st.nav_state == NavState.AUTO_RTL and st.failsafe
    assert any("GCS link lost" in t.text for t in texts.drain())


def test_gcs_loss_disabled_by_default_only_warns():
    ap, peer, texts = _flying()
    ap.bus.publication("telemetry_status").publish(TelemetryStatus(0, 0, True, 60.0))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.POSCTL
    assert any("no action" in t.text for t in texts.drain())


def test_offboard_loss_holds_position():
    ap, peer, texts = _flying()
    ob = ap.bus.publication("offboard_setpoint")
    ob.publish(OffboardSetpoint(0, 0, OffboardLevel.POSITION, (1.0, 0.0, -5.0)))
    ap.bus.publication("vehicle_command").publish(VehicleCommand(0, 0, CommandId.SET_MODE, nav_state=NavState.OFFBOARD))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.OFFBOARD
    for _ in range(60):  # 1.2 s of wall time without a new setpoint (COM_OF_LOSS_T = 1 s)
        _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.AUTO_LOITER
    assert any("offboard setpoints lost" in t.text for t in texts.drain())


def test_battery_levels_warn_then_return_then_land():
    ap, peer, texts = _flying({"COM_LOW_BAT_ACT": 3})
    bat = ap.bus.publication("battery_status")

    def level(frac):  # type: ignore[no-untyped-def]
        bat.publish(BatteryStatus(0, 0, 14.0, 10.0, frac, 4000.0))
        _step(ap, peer)
        return ap.bus.latest("vehicle_status").nav_state

    assert level(0.5) == NavState.POSCTL
    assert level(0.12) == NavState.POSCTL  # low: warning only
    assert any("Battery low" in t.text for t in texts.drain())
    assert level(0.06) == NavState.AUTO_RTL  # critical: return
    assert level(0.04) == NavState.AUTO_LAND  # emergency: land


def _lpos(xy_valid=True, pos=(0.0, 0.0, -5.0)):  # type: ignore[no-untyped-def]
    return VehicleLocalPosition(0, 0, pos, (0.0, 0.0, 0.0), xy_valid=xy_valid, ref_lat_deg=47.0, ref_lon_deg=8.0,
                                ref_alt_amsl_m=400.0)


def _mode(ap, nav):  # type: ignore[no-untyped-def]
    ap.bus.publication("vehicle_command").publish(VehicleCommand(0, 0, CommandId.SET_MODE, nav_state=nav))


@pytest.mark.parametrize("nav", [NavState.AUTO_LOITER, NavState.ORBIT, NavState.AUTO_FOLLOW_TARGET])
def test_position_loss_in_an_auto_mode_falls_back_to_descend_without_position_control(nav):  # type: ignore[no-untyped-def]
    ap, peer, texts = _flying()
    _mode(ap, nav)
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == nav
    ap.bus.publication("vehicle_local_position").publish(_lpos(xy_valid=False))
    _step(ap, peer)
    st, cm = ap.bus.latest("vehicle_status"), ap.bus.latest("vehicle_control_mode")
    assert st.nav_state == NavState.AUTO_DESCEND and st.failsafe
    assert cm.attitude_enabled and cm.altitude_enabled and not cm.position_enabled
    assert [t.text for t in texts.drain() if "Failsafe" in t.text] == ["Failsafe: position estimate lost, descend"]
    _step(ap, peer)
    assert not [t for t in texts.drain() if "Failsafe" in t.text]  # once
    _mode(ap, NavState.AUTO_LAND)  # Land needs a position: refused, Descend goes on
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.AUTO_DESCEND
    ap.bus.publication("vehicle_local_position").publish(_lpos())
    _step(ap, peer)
    assert any("Position estimate regained" in t.text for t in texts.drain())
    _mode(ap, NavState.AUTO_LAND)  # with a position again the pilot may choose Land
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.AUTO_LAND


def test_a_failsafe_whose_mode_cannot_run_falls_back_to_land_then_descend():
    from mavfc.msgs import ManualControlSetpoint

    ap, peer, texts = _flying({"NAV_RCL_ACT": 2})
    _mode(ap, NavState.ALTCTL)
    rc = ap.bus.publication("manual_control_setpoint")
    rc.publish(ManualControlSetpoint(0, 0, 0.0, 0.0, 0.0, 0.5))
    _step(ap, peer)
    ap.bus.publication("vehicle_local_position").publish(_lpos(xy_valid=False))
    _step(ap, peer, 1.0)  # RC lost: Return, which cannot fly without a position, nor can Land
    assert ap.bus.latest("vehicle_status").nav_state == NavState.AUTO_DESCEND
    assert any(t.text == "Failsafe: RC lost, descend" for t in texts.drain())


def test_stored_fence_areas_trip_gf_action_once_and_rearm_inside():
    from mavfc import frames
    from mavfc.msgs import FenceShape, Geofence

    ap, peer, texts = _flying()  # GF_ACTION = 2: Hold
    lat, lon, _ = frames.local_ned_to_global((0.0, 0.0, 0.0), 47.0, 8.0, 400.0)
    ap.bus.publication("geofence").publish(Geofence(0, 0, (FenceShape(True, ((lat, lon),), 10.0),), 1))
    _step(ap, peer)
    st = ap.bus.latest("vehicle_status")
    assert st.geofence_enabled and not st.geofence_breached and st.nav_state == NavState.POSCTL
    ap.bus.publication("vehicle_local_position").publish(_lpos(pos=(8.0, 7.0, -5.0)))  # 10.6 m out
    _step(ap, peer)
    _step(ap, peer)
    st = ap.bus.latest("vehicle_status")
    assert st.geofence_breached and st.nav_state == NavState.AUTO_LOITER
    said = [t.text for t in texts.drain()]
    assert said.count("Failsafe: geofence: outside the inclusion fence, loiter") == 1
    ap.bus.publication("vehicle_local_position").publish(_lpos(pos=(5.0, 0.0, -5.0)))
    _step(ap, peer)
    assert not ap.bus.latest("vehicle_status").geofence_breached
    assert "Geofence: back inside" in [t.text for t in texts.drain()]


def test_position_accuracy_worse_than_com_pos_fs_eph_counts_as_lost():
    """PX4's COM_POS_FS_EPH: a position the estimator still flags valid but whose accuracy has grown
    past the threshold (dead reckoning after GPS loss) is lost; 0 turns the check off."""
    def lpos(eph):  # type: ignore[no-untyped-def]
        return _lpos()._replace(eph_m=eph)

    ap, peer, texts = _flying({"COM_POS_FS_EPH": 3.0})
    _mode(ap, NavState.POSCTL)
    ap.bus.publication("vehicle_local_position").publish(lpos(2.9))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.POSCTL
    ap.bus.publication("vehicle_local_position").publish(lpos(3.1))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.ALTCTL
    assert any("position estimate lost" in t.text for t in texts.drain())
    _mode(ap, NavState.POSCTL)  # refused while the accuracy is too poor: nothing changes
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.ALTCTL

    ap, peer, texts = _flying({"COM_POS_FS_EPH": 0.0})
    _mode(ap, NavState.POSCTL)
    ap.bus.publication("vehicle_local_position").publish(lpos(50.0))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.POSCTL


def test_eskf_reports_its_position_accuracy_from_its_covariance():
    import math

    from mavfc.lib.eskf import Eskf

    est = Eskf()
    assert est.align((0.0, 0.0, -9.80665))
    for i in range(1, 2501):  # 10 s of IMU at rest, nothing fused: dead reckoning
        est.predict(i * 4000, (0.0, 0.0, 0.0), (0.0, 0.0, -9.80665))
    var = est.variances()
    assert est.eph_m == math.sqrt(max(var[0], var[1])) and est.epv_m == math.sqrt(var[2])
    assert est.eph_m > 0.0 and est.epv_m > 0.0


def test_a_modes_own_request_overtaken_by_a_newer_mode_change_is_ignored():
    """The navigator's "takeoff done -> Hold" was published while the takeoff finished, and a client
    switched to Follow Me in the same instant: the commander must not undo the client's choice (PX4
    leaves takeoff for Hold only from takeoff). Still in takeoff, the same request is applied."""
    ap, peer, texts = _flying()
    _mode(ap, NavState.AUTO_TAKEOFF)
    _step(ap, peer)
    cmds = ap.bus.publication("vehicle_command")
    cmds.publish(VehicleCommand(0, 0, CommandId.SET_MODE, nav_state=NavState.AUTO_FOLLOW_TARGET))  # the client
    cmds.publish(VehicleCommand(0, 0, CommandId.SET_MODE, nav_state=NavState.AUTO_LOITER,
                                from_nav_state=NavState.AUTO_TAKEOFF))  # the navigator, a moment too late
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.AUTO_FOLLOW_TARGET
    assert not [t for t in texts.drain() if t.severity <= 4]  # refused without a word
    _mode(ap, NavState.AUTO_TAKEOFF)
    _step(ap, peer)
    cmds.publish(VehicleCommand(0, 0, CommandId.SET_MODE, nav_state=NavState.AUTO_LOITER,
                                from_nav_state=NavState.AUTO_TAKEOFF))
    _step(ap, peer)
    assert ap.bus.latest("vehicle_status").nav_state == NavState.AUTO_LOITER


@pytest.mark.parametrize(("nav", "name"), [(NavState.ORBIT, "Orbit"), (NavState.AUTO_FOLLOW_TARGET, "Follow Me")])
def test_arming_is_refused_in_the_modes_entered_only_in_flight(nav, name):  # type: ignore[no-untyped-def]
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule])
    bus = ap.bus
    bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
        0, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ref_lat_deg=47.0, ref_lon_deg=8.0, ref_alt_amsl_m=400.0))
    bus.publication("vehicle_land_detected").publish(VehicleLandDetected(0, 0, True))
    ap.tick()
    commander = ap.module("commander")
    assert commander.prearm_failure() == ""
    commander.nav = nav
    assert commander.prearm_failure() == f"Arming denied: not in {name}"
