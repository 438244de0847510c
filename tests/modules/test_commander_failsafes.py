"""Commander failsafes on a bare bus: GCS link loss, offboard setpoint loss, low battery."""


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
