"""Telemetry encoders, stream rates and budget, STATUSTEXT, PING/TIMESYNC, send_from (SIM_STATE)."""

from __future__ import annotations

import math

import pytest
from flight_state import REF
from flight_state import publish_flight_state as _all
from mavlink_harness import GCS_COMPID, GCS_SYSID, Gcs, Vehicle, of_type

from mavfc import frames
from mavfc.hal.base import Hal, TruthState
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import UdpLinkSpec
from mavfc.msgs import (
    ActuatorMotors,
    BatteryStatus,
    HomePosition,
    Mission,
    MissionItem,
    MissionProgress,
    NavState,
    SensorGps,
    StatusText,
    VehicleLandDetected,
    VehicleLocalPosition,
)


def _last(msgs, t):
    got = of_type(msgs, t)
    assert got, t
    return got[-1]


def test_relative_altitude_without_a_geodetic_home(vehicle: Vehicle, gcs: Gcs) -> None:
    """A home set (at arming) before the estimate had its GPS origin has no AMSL altitude: the
    relative altitude then comes from the local frame, never INT32_MIN (seen by a user: -2147483 m)."""
    _all(vehicle)
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, math.nan, math.nan, math.nan, (0.0, 0.0, -1.0), True))
    gp = _last(gcs.collect(vehicle, 250), "GLOBAL_POSITION_INT")
    assert gp.relative_alt == 9000  # 10 m up, home 1 m up


def test_telemetry_content(vehicle: Vehicle, gcs: Gcs) -> None:
    _all(vehicle)
    msgs = gcs.collect(vehicle, 250)
    att = _last(msgs, "ATTITUDE")
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((0.1, -0.05, 0.5), abs=1e-6)
    assert (att.rollspeed, att.yawspeed) == pytest.approx((0.1, 0.3))
    aq = _last(msgs, "ATTITUDE_QUATERNION")
    assert (aq.q1, aq.q2, aq.q3, aq.q4) == pytest.approx(frames.q_from_euler(0.1, -0.05, 0.5), abs=1e-6)
    gp = _last(msgs, "GLOBAL_POSITION_INT")
    lat, lon, alt = frames.local_ned_to_global((100.0, 50.0, -10.0), *REF)
    assert gp.lat == round(lat * 1e7) and gp.lon == round(lon * 1e7)
    assert gp.alt == 498000 and gp.relative_alt == 10000
    assert (gp.vx, gp.vy, gp.vz) == (100, 200, -50) and gp.hdg == round(math.degrees(0.5) * 100)
    lp = _last(msgs, "LOCAL_POSITION_NED")
    assert (lp.x, lp.y, lp.z, lp.vz) == pytest.approx((100.0, 50.0, -10.0, -0.5))
    gps = _last(msgs, "GPS_RAW_INT")
    assert gps.fix_type == 3 and gps.satellites_visible == 10 and gps.vel == 141 and gps.cog == 4500
    assert (gps.eph, gps.epv) == (70, 110)  # DOPs x100, what MAVSDK reads as hdop / vdop
    assert (gps.alt, gps.alt_ellipsoid) == (498000, 545400)
    assert (gps.h_acc, gps.v_acc, gps.vel_acc, gps.hdg_acc) == (900, 1500, 35, 150000)
    hp = _last(msgs, "HOME_POSITION")
    assert hp.altitude == 488000 and list(hp.q) == [1.0, 0.0, 0.0, 0.0]
    es = _last(msgs, "EXTENDED_SYS_STATE")
    assert es.landed_state == M.MAV_LANDED_STATE_IN_AIR and es.vtol_state == 0
    hud = _last(msgs, "VFR_HUD")
    assert hud.groundspeed == pytest.approx(math.hypot(1, 2)) and hud.climb == pytest.approx(0.5)
    assert hud.heading == 29 and hud.throttle == 65 and hud.alt == pytest.approx(498.0)
    bat = _last(msgs, "BATTERY_STATUS")
    assert bat.voltages[0] == 15600 and bat.voltages[1] == 65535 and bat.current_battery == 1230
    assert bat.battery_remaining == 55 and bat.current_consumed == 800
    alt_m = _last(msgs, "ALTITUDE")
    assert alt_m.altitude_monotonic == pytest.approx(498.5) and alt_m.altitude_relative == pytest.approx(10.0)
    imu = _last(msgs, "HIGHRES_IMU")
    assert (imu.zacc, imu.abs_pressure, imu.xmag) == pytest.approx((-9.8, 950.0, 0.2), rel=1e-6)
    so = _last(msgs, "SERVO_OUTPUT_RAW")
    assert (so.servo1_raw, so.servo4_raw, so.servo5_raw) == (1500, 1800, 0)
    at = _last(msgs, "ATTITUDE_TARGET")
    assert at.thrust == pytest.approx(0.6) and at.type_mask & 0x07  # no rate setpoint published
    pt = _last(msgs, "POSITION_TARGET_LOCAL_NED")
    assert pt.x == 100.0 and pt.type_mask & 0x38 == 0x38 and not pt.type_mask & 0x400
    st = _last(msgs, "SYS_STATUS")
    need = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_3D_MAG
            | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_AHRS
            | M.MAV_SYS_STATUS_PREARM_CHECK)
    assert st.onboard_control_sensors_present & need == need
    assert st.onboard_control_sensors_enabled & need == need
    assert st.voltage_battery == 15600 and st.battery_remaining == 55
    assert _last(msgs, "SYSTEM_TIME").time_boot_ms > 0


def test_health_follows_data_age_and_prearm(vehicle: Vehicle, gcs: Gcs) -> None:
    _all(vehicle)
    vehicle.status(False, NavState.POSCTL, prearm_ok=False)
    st = _last(gcs.collect(vehicle, 110), "SYS_STATUS")
    assert not st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert not st.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_3D_GYRO  # IMU stale after 1 s
    assert st.onboard_control_sensors_present & M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    _all(vehicle, armed=False)
    st = _last(gcs.collect(vehicle, 110), "SYS_STATUS")
    assert st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK


def test_landed_state_changes_go_out_at_once(vehicle: Vehicle, gcs: Gcs) -> None:
    _all(vehicle)
    gcs.wait(vehicle, "EXTENDED_SYS_STATE", lambda m: m.landed_state == M.MAV_LANDED_STATE_IN_AIR)
    gcs.collect(vehicle, 2)
    vehicle.status(True, NavState.AUTO_LAND)
    assert _last(gcs.collect(vehicle, 1), "EXTENDED_SYS_STATE").landed_state == M.MAV_LANDED_STATE_LANDING
    t = vehicle.now()
    vehicle.publish("vehicle_land_detected", VehicleLandDetected(t, t, True))
    assert _last(gcs.collect(vehicle, 1), "EXTENDED_SYS_STATE").landed_state == M.MAV_LANDED_STATE_ON_GROUND


def test_nan_estimates_do_not_break_streams(vehicle: Vehicle, gcs: Gcs) -> None:
    nan = float("nan")
    t = vehicle.now()
    vehicle.publish("vehicle_local_position", VehicleLocalPosition(
        t, t, (nan, 1e30, -1e30), (nan, nan, nan), ref_lat_deg=REF[0], ref_lon_deg=REF[1], ref_alt_amsl_m=REF[2]))
    vehicle.publish("sensor_gps", SensorGps(t, t, nan, 1e9, nan, (nan, nan, nan), 99, -4, nan, -1.0))
    vehicle.publish("battery_status", BatteryStatus(t, t, nan, 1e9, nan, -5.0))
    vehicle.publish("actuator_motors", ActuatorMotors(t, t, (nan, 5.0, -1.0, 0.5), True))
    msgs = gcs.collect(vehicle, 200)
    assert vehicle.mod.encode_errors == 0 and vehicle.mod.links[0].stats.tx_errors == 0
    assert of_type(msgs, "GPS_RAW_INT")[-1].eph == 65535
    assert of_type(msgs, "SERVO_OUTPUT_RAW")[-1].servo2_raw == 2000
    assert "GLOBAL_POSITION_INT" not in {m.get_type() for m in msgs}  # no valid position, no message


@pytest.fixture(params=["default", "fallback"])
def mission_vehicle(request) -> Vehicle:
    """The module with the mission protocol it finds (mission_proto.py when present) and with the
    tiny built-in fallback, which must give the same MISSION_CURRENT / ITEM_REACHED behaviour."""
    from mavfc.modules.mavlink.mission_fallback import EmptyMissionProtocol

    kw = {"mission_factory": EmptyMissionProtocol} if request.param == "fallback" else {}
    v = Vehicle(**kw)
    yield v
    v.close()


def test_mission_current_from_progress(mission_vehicle: Vehicle) -> None:
    vehicle = mission_vehicle
    gcs = Gcs(vehicle.port)
    gcs.heartbeat()
    vehicle.step()
    mc = gcs.wait(vehicle, "MISSION_CURRENT")
    assert (mc.total, mc.mission_state) == (0, M.MISSION_STATE_NO_MISSION)
    t = vehicle.now()
    items = tuple(MissionItem((float(i), 0.0, -5.0)) for i in range(5))
    vehicle.publish("mission", Mission(t, t, items, mission_id=7))
    vehicle.status(True, NavState.AUTO_MISSION)
    vehicle.publish("mission_progress", MissionProgress(t, t, 7, 2, 1, False))
    msgs = gcs.collect(vehicle, 1)
    mc = _last(msgs, "MISSION_CURRENT")  # sent on change, not after a second
    assert (mc.seq, mc.total, mc.mission_state, mc.mission_mode) == (2, 5, M.MISSION_STATE_ACTIVE, 1)
    assert [m.seq for m in of_type(msgs, "MISSION_ITEM_REACHED")] == [1]
    vehicle.publish("mission_progress", MissionProgress(t, t, 7, 4, 4, True))
    msgs = gcs.collect(vehicle, 1)
    mc = _last(msgs, "MISSION_CURRENT")
    assert (mc.seq, mc.mission_state) == (4, M.MISSION_STATE_COMPLETE)
    assert [m.seq for m in of_type(msgs, "MISSION_ITEM_REACHED")] == [4]
    vehicle.publish("mission_progress", MissionProgress(t, t, 7, 4, 4, True))  # republished: no repeat
    assert not of_type(gcs.collect(vehicle, 150), "MISSION_ITEM_REACHED")
    gcs.close()


def test_statustext_drain_and_chunks(vehicle: Vehicle, gcs: Gcs) -> None:
    t = vehicle.now()
    vehicle.publish("statustext", StatusText(t, t, 3, "Preflight Fail: no GPS"))
    long = "x" * 60 + "END"
    vehicle.publish("statustext", StatusText(t, t, 6, long))
    msgs = of_type(gcs.collect(vehicle, 1), "STATUSTEXT")
    assert msgs[0].severity == 3 and msgs[0].text == "Preflight Fail: no GPS" and msgs[0].id == 0
    assert [m.chunk_seq for m in msgs[1:]] == [0, 1] and msgs[1].id == msgs[2].id != 0
    assert msgs[1].text + msgs[2].text == long
    assert not of_type(gcs.collect(vehicle, 5), "STATUSTEXT")  # drained once


def test_ping_and_timesync(vehicle: Vehicle, gcs: Gcs) -> None:
    gcs.send(M.MAVLink_ping_message(123456789, 42, 0, 0))
    gcs.send(M.MAVLink_ping_message(1, 1, 1, 1))  # a reply to a ping of ours: ignored
    gcs.send(M.MAVLink_timesync_message(0, 5555))
    gcs.send(M.MAVLink_timesync_message(7, 5555))  # someone's answer: ignored
    msgs = gcs.collect(vehicle, 1)
    pings = of_type(msgs, "PING")
    assert len(pings) == 1
    p = pings[0]
    assert (p.time_usec, p.seq, p.target_system, p.target_component) == (123456789, 42, GCS_SYSID, GCS_COMPID)
    ts = of_type(msgs, "TIMESYNC")
    assert len(ts) == 1 and ts[0].ts1 == 5555 and ts[0].tc1 == vehicle.now() * 1000


def test_send_from_simulator_component(vehicle: Vehicle, gcs: Gcs) -> None:
    sim = M.MAVLink_sim_state_message(1, 0, 0, 0, 0, 0, 0, 0, 0, -9.8, 0, 0, 0, 47.39, 8.54, 488, 0, 0, 0, 0, 0,
                                      473977420, 85455940)
    assert vehicle.mod.send_from(M.MAV_COMP_ID_USER1 + 100, sim) == 1
    got = of_type(gcs.poll(), "SIM_STATE")
    assert got and got[0].get_srcComponent() == 125 and got[0].get_srcSystem() == 1
    assert got[0].lat_int == 473977420


def test_onboard_profile_rates() -> None:
    v = Vehicle(links=[UdpLinkSpec(0, None, "127.0.0.1", profile="onboard")])
    g = Gcs(v.port)
    try:
        g.heartbeat()
        _all(v)
        msgs = g.collect(v, 100, dt_us=5_000)  # 0.5 s at a 200 Hz module rate
        n = {t: len(of_type(msgs, t)) for t in ("ATTITUDE", "GLOBAL_POSITION_INT", "HIGHRES_IMU", "HEARTBEAT")}
        assert 45 <= n["ATTITUDE"] <= 52 and 22 <= n["GLOBAL_POSITION_INT"] <= 27 and 22 <= n["HIGHRES_IMU"] <= 27
        assert n["HEARTBEAT"] == 1
    finally:
        g.close()
        v.close()


def test_budget_skips_low_priority_never_heartbeat() -> None:
    budget = 400.0  # bytes/s: enough for the heartbeat and a little more
    v = Vehicle(links=[UdpLinkSpec(0, None, "127.0.0.1", profile="onboard", budget_bytes_s=budget)])
    g = Gcs(v.port)
    try:
        g.heartbeat()
        v.step()
        _all(v)
        v.mod.links[0].stats.tx_bytes = 0
        g.rx_bytes = 0
        secs = 10
        msgs = g.collect(v, secs * 100)
        assert len(of_type(msgs, "HEARTBEAT")) >= secs - 1
        # bucket content at the start + earned tokens + at most one frame of debt (heartbeats may overdraw)
        assert g.rx_bytes <= budget * secs + v.mod.links[0].burst_bytes + 280
        assert g.rx_bytes >= 0.8 * budget * secs  # and the budget is actually used
        assert v.mod.links[0].stats.tx_skipped > 0
        kinds = {m.get_type() for m in msgs}
        assert "SYS_STATUS" in kinds  # high priority gets through ...
        assert "HIGHRES_IMU" not in kinds  # ... the lowest does not
    finally:
        g.close()
        v.close()


def test_link_budget_param(vehicle: Vehicle) -> None:
    link = vehicle.mod.links[0]
    default = link.budget_bytes_s
    assert vehicle.ap.params.set("MAV_0_RATE", 1200).ok
    assert link.budget_bytes_s == 1200
    assert vehicle.ap.params.set("MAV_0_RATE", 0).ok
    assert link.budget_bytes_s == default


def test_sitl_ports() -> None:
    from mavfc.modules.mavlink import sitl_links

    gcs, api = sitl_links(0)
    assert (gcs.bind_port, gcs.remote, gcs.profile) == (18570, ("127.0.0.1", 14550), "normal")
    assert (api.bind_port, api.remote, api.profile) == (14580, ("127.0.0.1", 14540), "onboard")
    gcs, api = sitl_links(3)
    assert (gcs.bind_port, gcs.remote[1], api.bind_port, api.remote[1]) == (18573, 14550, 14583, 14543)
    assert sitl_links(12)[1].remote[1] == 14549


def test_gcs_heartbeat_tracking(vehicle: Vehicle, gcs: Gcs) -> None:
    m = vehicle.mod
    assert m.gcs_sysid == 255 and m.gcs_heartbeat_age_s() < 0.1
    vehicle.step(350)
    assert 3.4 < m.gcs_heartbeat_age_s() < 3.6


def test_gps_fields_the_receiver_does_not_report_are_unknown_not_garbage(vehicle: Vehicle, gcs: Gcs) -> None:
    """An HIL_GPS or NMEA fix carries no ellipsoid height or speed accuracy: those go out as the
    field's "unknown" (DOP UINT16_MAX, accuracies 0), never as a NaN turned into INT32_MIN."""
    t = vehicle.now()
    vehicle.publish("sensor_gps", SensorGps(t, t, REF[0], REF[1], 498.0, (0.0, 0.0, 0.0), 3, 10, 0.9, 1.5))
    gps = _last(gcs.collect(vehicle, 250), "GPS_RAW_INT")
    assert (gps.eph, gps.epv, gps.cog) == (65535, 65535, 65535)
    assert (gps.alt_ellipsoid, gps.vel_acc, gps.hdg_acc, gps.yaw) == (0, 0, 0, 0)
    assert (gps.h_acc, gps.v_acc) == (900, 1500)


def test_home_without_a_geodetic_position_is_not_sent(vehicle: Vehicle, gcs: Gcs) -> None:
    """A home known only locally (no GPS origin yet) must not reach the wire as NaN / INT32_MIN;
    REQUEST_MESSAGE(HOME_POSITION) is answered "not yet" until it has one."""
    _all(vehicle)
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, math.nan, math.nan, math.nan, (0.0, 0.0, -1.0), True))
    gcs.collect(vehicle, 10)
    assert not of_type(gcs.collect(vehicle, 250), "HOME_POSITION")
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
    ack = _last(gcs.collect(vehicle, 20), "COMMAND_ACK")
    assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, *REF, (0.0, 0.0, -1.0), True))
    hp = _last(gcs.collect(vehicle, 20), "HOME_POSITION")  # sent at once: home changed
    assert (hp.latitude, hp.longitude, hp.altitude) == (round(REF[0] * 1e7), round(REF[1] * 1e7), 488000)
    assert list(hp.q) == [1.0, 0.0, 0.0, 0.0]  # no heading recorded: identity


def test_home_position_carries_the_home_heading_in_q(vehicle: Vehicle, gcs: Gcs) -> None:
    """As PX4 does: q is the yaw-only rotation of home_position.yaw (QGC draws the home arrow)."""
    _all(vehicle)
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, *REF, (0.0, 0.0, -1.0), True, 2.0))
    hp = _last(gcs.collect(vehicle, 20), "HOME_POSITION")
    assert list(hp.q) == pytest.approx([math.cos(1.0), 0.0, 0.0, math.sin(1.0)], abs=1e-6)
    assert frames.euler_from_q(tuple(hp.q))[2] == pytest.approx(2.0, abs=1e-6)


def test_odometry_and_estimator_status(vehicle: Vehicle, gcs: Gcs) -> None:
    _all(vehicle)
    vehicle.mod.stream_set_interval(vehicle.mod.links[0], M.MAVLINK_MSG_ID_ODOMETRY, 20_000)
    msgs = gcs.collect(vehicle, 250)
    od = _last(msgs, "ODOMETRY")
    assert (od.frame_id, od.child_frame_id) == (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD)
    assert (od.x, od.y, od.z) == pytest.approx((100.0, 50.0, -10.0))
    q = frames.q_from_euler(0.1, -0.05, 0.5)
    assert list(od.q) == pytest.approx(q, abs=1e-6)
    assert (od.vx, od.vy, od.vz) == pytest.approx(frames.q_rotate_inv(q, (1.0, 2.0, -0.5)), abs=1e-5)
    assert math.isnan(od.pose_covariance[0]) and od.estimator_type == M.MAV_ESTIMATOR_TYPE_AUTOPILOT
    assert od.quality == 0 and od.reset_counter == 0  # valid, quality unknown (-1 would say "failed")
    es = _last(msgs, "ESTIMATOR_STATUS")
    want = (M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_VELOCITY_VERT | M.ESTIMATOR_POS_HORIZ_REL
            | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_POS_VERT_ABS | M.ESTIMATOR_PRED_POS_HORIZ_REL
            | M.ESTIMATOR_PRED_POS_HORIZ_ABS)
    assert es.flags == want and math.isnan(es.pos_horiz_ratio)


def test_no_ground_truth_without_a_simulator(vehicle: Vehicle, gcs: Gcs) -> None:
    """A HAL without ``groundtruth`` (every real vehicle) has no HIL_STATE_QUATERNION at all."""
    for cmd, p2 in ((M.MAV_CMD_SET_MESSAGE_INTERVAL, 20_000), (M.MAV_CMD_REQUEST_MESSAGE, 0)):
        gcs.command_long(cmd, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, p2)
        ack = _last(gcs.collect(vehicle, 20), "COMMAND_ACK")
        assert ack.result == M.MAV_RESULT_UNSUPPORTED


def test_ground_truth_on_request_from_a_simulator_hal() -> None:
    """With ``Hal.groundtruth`` (SIL), HIL_STATE_QUATERNION is streamed only once asked for."""
    truth = TruthState(123_000, (10.0, -5.0, -3.0), (1.0, 0.5, -0.2), (0.0, 0.0, 0.0),
                       frames.q_from_euler(0.0, 0.0, 1.0), (0.0, 0.0, 0.1), *REF)
    v = Vehicle(hal=Hal(groundtruth=lambda: truth))
    g = Gcs(v.port)
    try:
        g.heartbeat()
        assert not of_type(g.collect(v, 300), "HIL_STATE_QUATERNION")  # not in any default profile
        g.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 50_000)
        msgs = g.collect(v, 100)
        assert _last(msgs, "COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
        hil = of_type(msgs, "HIL_STATE_QUATERNION")
        assert 15 <= len(hil) <= 22  # 20 Hz for 1 s
        lat, lon, alt = frames.local_ned_to_global(truth.position_ned_m, *REF)
        m = hil[-1]
        assert (m.lat, m.lon, m.alt) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
        assert (m.vx, m.vy, m.vz) == (100, 50, -20) and m.time_usec == 123_000
        assert list(m.attitude_quaternion) == pytest.approx(truth.q_wxyz, abs=1e-6)
        assert m.zacc == pytest.approx(-1000, abs=1)  # 1 g up, felt in hover
        g.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, -1)  # stop
        g.collect(v, 5)
        assert not of_type(g.collect(v, 100), "HIL_STATE_QUATERNION")
        g.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION)  # one, on request
        msgs = g.collect(v, 20)
        assert _last(msgs, "COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
        assert len(of_type(msgs, "HIL_STATE_QUATERNION")) == 1
    finally:
        g.close()
        v.close()


def test_vibration_as_px4_fills_it(vehicle: Vehicle, gcs: Gcs) -> None:
    """VIBRATION (QGroundControl's vibration gauge): PX4's order (x = gyro coning, y = gyro
    vibration, z = accelerometer vibration) and the first IMU's clipping over all axes; in the
    GCS profile at PX4's 0.1 Hz, faster once asked."""
    from mavfc.msgs import VehicleImuStatus

    t = vehicle.now()
    vehicle.publish("vehicle_imu_status", VehicleImuStatus(t, t - 500, 0.75, 0.03, 0.002, (3, 0, 4), 1000))
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VIBRATION, 100_000)
    vib = _last(gcs.collect(vehicle, 60), "VIBRATION")
    assert (vib.vibration_x, vib.vibration_y, vib.vibration_z) == pytest.approx((0.002, 0.03, 0.75))
    assert (vib.clipping_0, vib.clipping_1, vib.clipping_2) == (7, 0, 0) and vib.time_usec == t - 500
    from mavfc.modules.mavlink.scheduler import PROFILES

    assert PROFILES["normal"][M.MAVLINK_MSG_ID_VIBRATION] == 0.1
    assert PROFILES["onboard"][M.MAVLINK_MSG_ID_VIBRATION] == 0.5


def test_wind_cov_from_the_wind_estimate(vehicle: Vehicle, gcs: Gcs) -> None:
    """WIND_COV (QGroundControl's wind values, MAVSDK's telemetry.wind): north/east as estimated,
    no vertical wind, horiz_accuracy the filter's 1-sigma, var_horiz the gust variability, wind_alt
    AMSL; PX4's 0.5 Hz on both links; nothing from an estimate that has stopped coming."""
    from mavfc.modules.mavlink.scheduler import PROFILES
    from mavfc.msgs import VehicleLocalPosition, VehicleWind

    assert PROFILES["normal"][M.MAVLINK_MSG_ID_WIND_COV] == 0.5
    assert PROFILES["onboard"][M.MAVLINK_MSG_ID_WIND_COV] == 0.5
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_WIND_COV, 100_000)
    assert not of_type(gcs.collect(vehicle, 30), "WIND_COV")  # no estimate yet
    t = vehicle.now()
    vehicle.publish("vehicle_local_position", VehicleLocalPosition(t, t, (0.0, 0.0, -12.0), (0.0, 0.0, 0.0),
                                                                   ref_alt_amsl_m=488.0))
    vehicle.publish("vehicle_wind", VehicleWind(t, t - 300, (3.0, -4.0), (0.09, 0.16), 0.4, 120, 1))
    w = _last(gcs.collect(vehicle, 30), "WIND_COV")
    assert (w.wind_x, w.wind_y, w.wind_z) == pytest.approx((3.0, -4.0, 0.0))
    assert (w.horiz_accuracy, w.var_horiz, w.wind_alt) == pytest.approx((0.5, 0.4, 500.0))
    assert w.time_usec == t - 300
    vehicle.publish("vehicle_local_position", VehicleLocalPosition(t, t, (0.0, 0.0, -12.0), (0.0, 0.0, 0.0)))
    assert math.isnan(_last(gcs.collect(vehicle, 30), "WIND_COV").wind_alt)  # no absolute height
    vehicle.publish("vehicle_wind", VehicleWind(t - 4_000_000, t - 4_000_000, (3.0, -4.0), (0.09, 0.16), 0.4, 120, 1))
    assert not of_type(gcs.collect(vehicle, 30), "WIND_COV")  # drag fusion switched off: stale


def test_flight_information_on_request(vehicle: Vehicle, gcs: Gcs) -> None:
    """FLIGHT_INFORMATION as PX4 fills it (MAVSDK's info.subscribe_flight_information asks for it):
    arming and takeoff times on the boot clock (0 while disarmed), the flight number."""
    from mavfc.msgs import VehicleStatus

    assert not of_type(gcs.collect(vehicle, 100), "FLIGHT_INFORMATION")  # in no profile
    t = vehicle.now()
    vehicle.publish("vehicle_status", VehicleStatus(t, t, True, NavState.POSCTL, arming_time_us=2_000_000,
                                                    takeoff_time_us=3_500_000, flight_uuid=42))
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_FLIGHT_INFORMATION)
    fi = _last(gcs.collect(vehicle, 5), "FLIGHT_INFORMATION")
    assert (fi.arming_time_utc, fi.takeoff_time_utc, fi.flight_uuid) == (2_000_000, 3_500_000, 42)
    assert fi.time_boot_ms == pytest.approx(vehicle.now() / 1000, abs=100)
    t = vehicle.now()
    vehicle.publish("vehicle_status", VehicleStatus(t, t, False, NavState.POSCTL, arming_time_us=2_000_000,
                                                    flight_uuid=42))
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_FLIGHT_INFORMATION)
    fi = _last(gcs.collect(vehicle, 5), "FLIGHT_INFORMATION")
    assert (fi.arming_time_utc, fi.takeoff_time_utc, fi.flight_uuid) == (0, 0, 42)


def test_scaled_imu_pressure_and_actuator_outputs_on_request(vehicle: Vehicle, gcs: Gcs) -> None:
    """What MAVSDK's set_rate_scaled_imu / scaled_pressure / set_rate_actuator_output_status ask PX4
    for: off by default, sent once asked (SET_MESSAGE_INTERVAL), in MAVLink's units."""
    _all(vehicle)
    ids = (M.MAVLINK_MSG_ID_SCALED_IMU, M.MAVLINK_MSG_ID_SCALED_PRESSURE, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS)
    before = gcs.collect(vehicle, 150)
    assert not [m for m in before if m.get_msgId() in ids]  # in no profile
    for mid in ids:
        gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 50_000)
        assert _last(gcs.collect(vehicle, 5), "COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
    msgs = gcs.collect(vehicle, 100)
    imu = _last(msgs, "SCALED_IMU")  # flight_state: gyro (0.01, 0.02, 0.03) rad/s, accel (0.1, 0.2, -9.8)
    assert (imu.xgyro, imu.ygyro, imu.zgyro) == (10, 20, 30)
    assert (imu.xacc, imu.yacc, imu.zacc) == (10, 20, -999)  # mG
    assert (imu.xmag, imu.ymag, imu.zmag) == (200, 0, 400) and imu.temperature == 4000
    p = _last(msgs, "SCALED_PRESSURE")
    assert p.press_abs == pytest.approx(950.0) and p.press_diff == 0.0 and p.temperature == 2500
    out = _last(msgs, "ACTUATOR_OUTPUT_STATUS")
    assert out.active == 0b1111 and list(out.actuator[:5]) == [1500.0, 1600.0, 1700.0, 1800.0, 0.0]
