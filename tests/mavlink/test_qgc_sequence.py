"""QGroundControl's initial-connect sequence (contract section 8), walked with pymavlink, plus the
streams QGC needs unasked and a mode change by SET_MODE."""

from __future__ import annotations

from mavlink_harness import GCS_COMPID, GCS_SYSID, Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import (
    BatteryStatus,
    CommandId,
    CommandResult,
    HomePosition,
    NavState,
    SensorGps,
    SensorImu,
    VehicleAttitude,
    VehicleCommandAck,
    VehicleLandDetected,
    VehicleLocalPosition,
)


def _publish_estimate(v: Vehicle) -> None:
    t = v.now()
    v.publish("sensor_imu", SensorImu(t, t, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81)))
    v.publish("vehicle_attitude", VehicleAttitude(t, t, (1.0, 0.0, 0.0, 0.0)))
    v.publish("vehicle_local_position", VehicleLocalPosition(
        t, t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), ref_lat_deg=47.397742, ref_lon_deg=8.545594, ref_alt_amsl_m=488.0))
    v.publish("sensor_gps", SensorGps(t, t, 47.397742, 8.545594, 488.0, (0.0, 0.0, 0.0), 3, 12, 0.8, 1.2))
    v.publish("battery_status", BatteryStatus(t, t, 16.2, 1.5, 0.9, 100.0))
    v.publish("home_position", HomePosition(t, t, 47.397742, 8.545594, 488.0))
    v.publish("vehicle_land_detected", VehicleLandDetected(t, t, True))


def _request(g: Gcs, v: Vehicle, mid: int, confirmation: int = 0) -> list:
    g.command_long(M.MAV_CMD_REQUEST_MESSAGE, mid, 0, confirmation=confirmation, target=(1, 1))
    return g.collect(v, 2)


def test_qgc_connect_sequence(vehicle: Vehicle) -> None:
    v = vehicle
    v.status(False, NavState.POSCTL)
    _publish_estimate(v)
    g = Gcs(v.port)
    try:
        # 0. QGC's heartbeat; our compid-1 heartbeat creates the Vehicle.
        g.heartbeat()
        hb = g.wait(v, "HEARTBEAT", lambda m: m.get_srcComponent() == 1 and m.system_status != M.MAV_STATE_BOOT)
        assert hb.autopilot == M.MAV_AUTOPILOT_PX4 and hb.get_srcSystem() == 1
        # 1. AUTOPILOT_VERSION
        msgs = _request(g, v, 148)
        assert of_type(msgs, "COMMAND_ACK")[0].result == M.MAV_RESULT_ACCEPTED
        av = of_type(msgs, "AUTOPILOT_VERSION")[0]
        assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        # 1b. PROTOCOL_VERSION (QGC 4.x) — without it QGC drops to MAVLink 1
        msgs = _request(g, v, 300)
        assert of_type(msgs, "COMMAND_ACK")[0].result == M.MAV_RESULT_ACCEPTED
        assert of_type(msgs, "PROTOCOL_VERSION")[0].max_version == 200
        # 2/3. standard modes and component metadata: UNSUPPORTED at once (retries bump confirmation)
        for mid in (435, 397, 395):
            for conf in range(2):
                ack = of_type(_request(g, v, mid, conf), "COMMAND_ACK")
                assert len(ack) == 1 and ack[0].result == M.MAV_RESULT_UNSUPPORTED
                assert (ack[0].target_system, ack[0].target_component) == (GCS_SYSID, GCS_COMPID)
        # 4. parameters: hash check (silent), then the full list with component 0
        g.send(M.MAVLink_param_request_read_message(1, 1, b"_HASH_CHECK", -1))
        g.send(M.MAVLink_param_request_list_message(1, 0))
        pv = of_type(g.collect(v, 100), "PARAM_VALUE")
        n = len(v.ap.params)
        assert {p.param_index for p in pv} == set(range(n)) and {p.param_count for p in pv} == {n}
        # 5-7. mission, fence, rally downloads: MISSION_COUNT with the same mission_type
        for mtype in (0, 1, 2):
            g.send(M.MAVLink_mission_request_list_message(1, 1, mtype))
            cnt = g.wait(v, "MISSION_COUNT")
            assert (cnt.mission_type, cnt.target_system, cnt.target_component) == (mtype, GCS_SYSID, GCS_COMPID)
            assert cnt.count == 0
            g.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mtype))
        # Streams QGC needs unasked, within 3 s of connecting.
        seen = {m.get_type() for m in g.collect(v, 300)}
        for must in ("HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "GLOBAL_POSITION_INT", "ATTITUDE",
                     "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GPS_RAW_INT", "HOME_POSITION", "VFR_HUD",
                     "BATTERY_STATUS", "ALTITUDE", "MISSION_CURRENT", "SYSTEM_TIME"):
            assert must in seen, must
    finally:
        g.close()


def test_mode_change_by_set_mode_shows_in_heartbeat(vehicle: Vehicle, gcs: Gcs) -> None:
    """QGC sends SET_MODE and polls our heartbeat for 1.3 s: the commander's new nav_state must be in
    the very next heartbeat."""
    v, g = vehicle, gcs
    v.status(False, NavState.POSCTL)
    cmds = v.bus.subscription("vehicle_command")
    hb = g.wait(v, "HEARTBEAT", lambda m: m.custom_mode == 0x00030000)
    g.send(M.MAVLink_set_mode_message(1, hb.base_mode | 1, 0x03040000))  # Hold
    v.step()
    c = cmds.drain()[0]
    assert (c.command, c.nav_state) == (CommandId.SET_MODE, NavState.AUTO_LOITER)
    t = v.now()  # the commander accepts: new status and a (silently consumed) ack
    v.status(False, NavState.AUTO_LOITER)
    v.publish("vehicle_command_ack", VehicleCommandAck(t, t, c.command, CommandResult.ACCEPTED, c.source_system,
                                                       c.source_component, c.link_id, "", c.request_id))
    msgs = g.collect(v, 2)
    assert of_type(msgs, "HEARTBEAT")[-1].custom_mode == 0x03040000
    assert not of_type(msgs, "COMMAND_ACK")


def test_fallback_mission_protocol() -> None:
    """Without mission_proto.py: every download is empty, a clear is accepted, an upload refused."""
    from mavfc.modules.mavlink.mission_fallback import EmptyMissionProtocol

    v = Vehicle(mission_factory=EmptyMissionProtocol)
    g = Gcs(v.port)
    try:
        g.heartbeat()
        v.step()
        assert v.mod.sctx.extra_capabilities == 0  # no fence / rally bits: QGC skips those downloads
        for mtype in (0, 1, 2):
            g.send(M.MAVLink_mission_request_list_message(1, 1, mtype))
            cnt = g.wait(v, "MISSION_COUNT")
            assert (cnt.count, cnt.mission_type, cnt.target_system) == (0, mtype, GCS_SYSID)
        g.send(M.MAVLink_mission_clear_all_message(1, 1, 0))
        assert g.wait(v, "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
        g.send(M.MAVLink_mission_count_message(1, 1, 3, 0))
        assert g.wait(v, "MISSION_ACK").type == M.MAV_MISSION_NO_SPACE
        g.send(M.MAVLink_mission_count_message(1, 1, 0, 1))
        ack = g.wait(v, "MISSION_ACK")
        assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, 1)
    finally:
        g.close()
        v.close()
