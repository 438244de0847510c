"""COMMAND_LONG / COMMAND_INT / SET_MODE -> vehicle_command; one COMMAND_ACK per command; the
commands the MAVLink module answers itself (511, 512, 520, 510, 519)."""

from __future__ import annotations

import math

import pytest
from mavlink_harness import GCS_COMPID, GCS_SYSID, Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.msgs import CommandId, CommandResult, HomePosition, NavState, VehicleCommandAck

NAN = float("nan")


def _ack(v: Vehicle, cmd, result: CommandResult = CommandResult.ACCEPTED, request_id: int | None = None) -> None:
    """Answer as the commander does: the request id copied from the command."""
    t = v.now()
    rid = cmd.request_id if request_id is None else request_id
    v.publish("vehicle_command_ack", VehicleCommandAck(t, t, cmd.command, result, cmd.source_system,
                                                       cmd.source_component, cmd.link_id, "", rid))


def test_command_long_to_bus_and_exactly_one_ack(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, NAN, NAN, NAN, NAN, NAN, NAN)
    vehicle.step()
    got = cmds.drain()
    assert len(got) == 1
    c = got[0]
    assert c.command == CommandId.ARM_DISARM and c.param1 == 1 and all(math.isnan(p) for p in c[4:10])
    assert c.request_id > 0
    assert (c.source_system, c.source_component, c.link_id) == (GCS_SYSID, GCS_COMPID, 0)
    assert not of_type(gcs.collect(vehicle, 3), "COMMAND_ACK")  # nothing until the commander answers
    _ack(vehicle, c)
    acks = of_type(gcs.collect(vehicle, 20), "COMMAND_ACK")
    assert len(acks) == 1
    a = acks[0]
    assert (a.command, a.result, a.target_system, a.target_component) == (400, 0, GCS_SYSID, GCS_COMPID)
    assert a.get_srcComponent() == 1


def test_mavsdk_retries_are_absorbed_while_pending(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    for _ in range(4):  # MAVSDK: 4 identical sends, 0.5 s apart
        gcs.command_long(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
        vehicle.step(50)
    got = cmds.drain()
    assert len(got) == 1
    _ack(vehicle, got[0])
    assert len(of_type(gcs.collect(vehicle, 20), "COMMAND_ACK")) == 1
    # a re-send after the ack (the ack may have been lost) is a new command and gets its own ack
    gcs.command_long(M.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
    vehicle.step()
    again = cmds.drain()
    assert len(again) == 1
    _ack(vehicle, again[0])
    assert len(of_type(gcs.collect(vehicle, 20), "COMMAND_ACK")) == 1
    assert vehicle.mod.tracker.duplicates == 3


def test_different_params_are_a_new_command(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.command_long(M.MAV_CMD_DO_SET_MODE, 1, 4, 3)
    gcs.command_long(M.MAV_CMD_DO_SET_MODE, 1, 4, 4)
    vehicle.step()
    got = cmds.drain()
    assert [c.nav_state for c in got] == [NavState.AUTO_LOITER, NavState.AUTO_MISSION]
    for c in got:
        _ack(vehicle, c)
    assert len(of_type(gcs.collect(vehicle, 5), "COMMAND_ACK")) == 2


def test_in_progress_then_final(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.command_long(M.MAV_CMD_PREFLIGHT_CALIBRATION, 1)
    vehicle.step()
    c = cmds.drain()[0]
    _ack(vehicle, c, CommandResult.IN_PROGRESS)
    vehicle.step()
    _ack(vehicle, c, CommandResult.ACCEPTED)
    acks = of_type(gcs.collect(vehicle, 5), "COMMAND_ACK")
    assert [a.result for a in acks] == [M.MAV_RESULT_IN_PROGRESS, M.MAV_RESULT_ACCEPTED]


def test_ack_is_matched_by_request_id_only(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.command_long(M.MAV_CMD_NAV_LAND)
    vehicle.step()
    c = cmds.drain()[0]
    _ack(vehicle, c, CommandResult.DENIED, request_id=0)  # an internal command's ack: not this one
    assert not of_type(gcs.collect(vehicle, 5), "COMMAND_ACK")
    _ack(vehicle, c, CommandResult.DENIED)
    acks = of_type(gcs.collect(vehicle, 5), "COMMAND_ACK")
    assert len(acks) == 1 and acks[0].result == M.MAV_RESULT_DENIED and acks[0].command == M.MAV_CMD_NAV_LAND
    assert (acks[0].target_system, acks[0].target_component) == (GCS_SYSID, GCS_COMPID)
    _ack(vehicle, c)  # a second, stray ack: nothing pending, nothing sent
    assert not of_type(gcs.collect(vehicle, 5), "COMMAND_ACK")


def test_targeting(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.command_long(400, 1, target=(2, 1))  # another vehicle
    gcs.command_long(400, 1, target=(1, 100))  # a camera on our system
    vehicle.step()
    assert cmds.drain() == []
    gcs.command_long(400, 1, target=(0, 0))  # broadcast
    gcs.command_long(400, 0, target=(1, 0))
    vehicle.step()
    assert len(cmds.drain()) == 2


def test_command_int_conversion(vehicle: Vehicle, gcs: Gcs) -> None:
    """Degrees and AMSL metres on the bus, whatever the frame; frames we cannot place are refused."""
    cmds = vehicle.bus.subscription("vehicle_command")
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, 47.39, 8.54, 400.0))
    lat, lon = 473977418, 85455939
    for frame in (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        gcs.send(M.MAVLink_command_int_message(1, 1, frame, M.MAV_CMD_DO_REPOSITION, 0, 0, NAN, 1, NAN, 0.5,
                                               lat, lon, 512.5))
    gcs.send(M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_MISSION, 300, 0, 0, 1, 2, 3, 4, 7, 8, 9))
    gcs.send(M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL_INT, 192, 0, 0, NAN, 1, NAN, NAN,
                                           2**31 - 1, 2**31 - 1, 10))
    vehicle.step()
    got = cmds.drain()
    assert len(got) == 5
    for c, alt in zip(got[:3], (512.5, 512.5, 912.5), strict=True):  # relative altitude + home's
        assert c.command == CommandId.REPOSITION
        assert math.isclose(c.param5, 47.3977418, abs_tol=1e-9) and math.isclose(c.param6, 8.5455939, abs_tol=1e-9)
        assert c.param7 == alt and c.param2 == 1 and math.isnan(c.param1) and c.param4 == 0.5
    assert got[3].command == CommandId.MISSION_START
    assert got[3].param1 == -1  # seq 1 of an empty mission: an index the commander refuses
    assert (got[3].param5, got[3].param6, got[3].param7) == (7, 8, 9)  # MISSION frame: raw
    assert math.isnan(got[4].param5) and math.isnan(got[4].param6)  # INT32_MAX = not set
    gcs.send(M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_LOCAL_NED, 192, 0, 0, NAN, 1, NAN, NAN, 1, 2, 3))
    gcs.command_long(31999)
    acks = of_type(gcs.collect(vehicle, 3), "COMMAND_ACK")
    assert [(a.command, a.result) for a in acks] == [(192, M.MAV_RESULT_UNSUPPORTED), (31999, M.MAV_RESULT_UNSUPPORTED)]
    assert cmds.drain() == []  # nothing typed to hand on


def test_orbit_altitude_is_amsl_whatever_the_frame(vehicle: Vehicle, gcs: Gcs) -> None:
    """PX4's orbit reads param7 as AMSL; MAVSDK 4.1's ``action.do_orbit`` sends its absolute altitude
    with frame 3 (GLOBAL_RELATIVE_ALT). Adding home's altitude would fly the orbit 400 m too high."""
    cmds = vehicle.bus.subscription("vehicle_command")
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, 47.39, 8.54, 400.0))
    for frame in (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        gcs.send(M.MAVLink_command_int_message(1, 1, frame, M.MAV_CMD_DO_ORBIT, 0, 0, -10.0, 2.0, 0.0, NAN,
                                               473977418, 85455939, 412.0))
    vehicle.step()
    got = cmds.drain()
    assert [c.command for c in got] == [CommandId.ORBIT] * 3
    assert all(c.param7 == 412.0 and c.param1 == -10.0 and math.isclose(c.param5, 47.3977418, abs_tol=1e-9)
               for c in got)


def test_region_of_interest_commands_old_and_new_forms(vehicle: Vehicle, gcs: Gcs) -> None:
    """QGroundControl's 'ROI' (DO_SET_ROI_LOCATION, a COMMAND_INT) and 'Cancel ROI'
    (DO_SET_ROI_NONE); the deprecated DO_SET_ROI and NAV_ROI say which by param1 (MAV_ROI), and
    only a location or none is flown: the other kinds are refused here, handing nothing on."""
    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.send(M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, NAN,
                                           NAN, NAN, 473977418, 85455939, 500.0))
    gcs.command_long(M.MAV_CMD_DO_SET_ROI_NONE)
    gcs.command_long(M.MAV_CMD_DO_SET_ROI, M.MAV_ROI_LOCATION, NAN, NAN, NAN, 47.4, 8.5, 490.0)
    gcs.command_long(M.MAV_CMD_NAV_ROI, M.MAV_ROI_NONE)
    vehicle.step()
    got = cmds.drain()
    assert [c.command for c in got] == [CommandId.ROI_LOCATION, CommandId.ROI_NONE, CommandId.ROI_LOCATION,
                                        CommandId.ROI_NONE]
    assert math.isclose(got[0].param5, 47.3977418, abs_tol=1e-9) and got[0].param7 == 500.0
    assert math.isclose(got[2].param5, 47.4, abs_tol=1e-5) and (got[2].param6, got[2].param7) == (8.5, 490.0)  # float32
    for kind in (M.MAV_ROI_WPNEXT, M.MAV_ROI_WPINDEX, M.MAV_ROI_TARGET, NAN):
        gcs.command_long(M.MAV_CMD_DO_SET_ROI, kind, NAN, NAN, NAN, 47.4, 8.5, 490.0)
        vehicle.step(3)
    acks = of_type(gcs.collect(vehicle, 3), "COMMAND_ACK")
    assert [(a.command, a.result) for a in acks] == [(M.MAV_CMD_DO_SET_ROI, M.MAV_RESULT_UNSUPPORTED)] * 4
    assert cmds.drain() == []


def test_set_mode_message_becomes_do_set_mode_without_ack(vehicle: Vehicle, gcs: Gcs) -> None:
    cmds = vehicle.bus.subscription("vehicle_command")
    # QGC echoes our base_mode (armed bit included) | 1 and sends the full custom_mode.
    gcs.send(M.MAVLink_set_mode_message(1, 1 | 128 | 28, 0x04040000))
    vehicle.step()
    c = cmds.drain()[0]
    assert (c.command, c.nav_state) == (CommandId.SET_MODE, NavState.AUTO_MISSION)
    assert (c.source_system, c.link_id) == (GCS_SYSID, 0)
    _ack(vehicle, c)
    assert not of_type(gcs.collect(vehicle, 10), "COMMAND_ACK")  # SET_MODE has no ACK
    gcs.send(M.MAVLink_set_mode_message(2, 1, 0x00060000))  # not for us
    vehicle.step()
    assert cmds.drain() == []


def test_set_gps_global_origin_becomes_a_command_without_ack_and_the_origin_goes_out(vehicle: Vehicle,
                                                                                  gcs: Gcs) -> None:
    """SET_GPS_GLOBAL_ORIGIN (MAVSDK's action.set_gps_global_origin): degE7 / mm on the wire,
    degrees / AMSL metres on the bus, no COMMAND_ACK (a message); GPS_GLOBAL_ORIGIN goes out at
    once when the estimate's origin appears, and answers REQUEST_MESSAGE."""
    from mavfc.msgs import VehicleLocalPosition

    cmds = vehicle.bus.subscription("vehicle_command")
    gcs.send(M.MAVLink_set_gps_global_origin_message(1, 473977418, 85455939, 488_250, 0))
    gcs.send(M.MAVLink_set_gps_global_origin_message(7, 1, 2, 3, 0))  # another system's
    vehicle.step()
    got = cmds.drain()
    assert [c.command for c in got] == [CommandId.SET_GLOBAL_ORIGIN]
    c = got[0]
    assert math.isclose(c.param5, 47.3977418, abs_tol=1e-9) and math.isclose(c.param6, 8.5455939, abs_tol=1e-9)
    assert c.param7 == pytest.approx(488.25) and (c.source_system, c.link_id) == (GCS_SYSID, 0)
    _ack(vehicle, c)
    msgs = gcs.collect(vehicle, 10)
    assert not of_type(msgs, "COMMAND_ACK") and not of_type(msgs, "GPS_GLOBAL_ORIGIN")  # no origin yet
    t = vehicle.now()
    vehicle.publish("vehicle_local_position", VehicleLocalPosition(t, t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                                                   ref_lat_deg=47.3977418, ref_lon_deg=8.5455939,
                                                                   ref_alt_amsl_m=488.25))
    o = of_type(gcs.collect(vehicle, 3), "GPS_GLOBAL_ORIGIN")
    assert len(o) == 1 and (o[0].latitude, o[0].longitude, o[0].altitude) == (473977418, 85455939, 488250)
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
    msgs = gcs.collect(vehicle, 5)
    assert of_type(msgs, "COMMAND_ACK")[-1].result == M.MAV_RESULT_ACCEPTED and of_type(msgs, "GPS_GLOBAL_ORIGIN")


def test_unanswered_commands_expire(vehicle: Vehicle, gcs: Gcs) -> None:
    gcs.command_long(M.MAV_CMD_NAV_LAND)
    vehicle.step(600)  # 6 s > the 5 s command timeout
    assert vehicle.mod.tracker.pending_count() == 0 and vehicle.mod.tracker.expired == 1


# --------------------------------------------------------------------------- answered here


def test_set_message_interval_changes_the_rate(vehicle: Vehicle, gcs: Gcs) -> None:
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 50_000)  # 20 Hz
    ack = gcs.wait(vehicle, "COMMAND_ACK")
    assert (ack.command, ack.result, ack.target_system) == (511, M.MAV_RESULT_ACCEPTED, GCS_SYSID)
    got = of_type(gcs.collect(vehicle, 200), "EXTENDED_SYS_STATE")  # 2 s
    assert 38 <= len(got) <= 42
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, -1)
    gcs.collect(vehicle, 2)
    assert not of_type(gcs.collect(vehicle, 200), "EXTENDED_SYS_STATE")
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 0)  # default: 1 Hz
    gcs.collect(vehicle, 2)
    assert 2 <= len(of_type(gcs.collect(vehicle, 300), "EXTENDED_SYS_STATE")) <= 4
    # a stream that is off by default can be switched on
    gcs.command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_PROTOCOL_VERSION, 100_000)
    gcs.collect(vehicle, 2)
    assert 9 <= len(of_type(gcs.collect(vehicle, 100), "PROTOCOL_VERSION")) <= 11


def test_set_message_interval_refusals(vehicle: Vehicle, gcs: Gcs) -> None:
    cases = [((397, 100_000), M.MAV_RESULT_UNSUPPORTED), ((0, -1), M.MAV_RESULT_DENIED),
             ((NAN, 1000), M.MAV_RESULT_DENIED), ((30, -5), M.MAV_RESULT_DENIED)]
    for params, result in cases:
        gcs.command_long(511, *params)
        ack = gcs.wait(vehicle, "COMMAND_ACK")
        assert ack.result == result, params


def test_get_message_interval(vehicle: Vehicle, gcs: Gcs) -> None:
    gcs.command_long(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE)
    msgs = gcs.collect(vehicle, 2)
    kinds = [m.get_type() for m in msgs if m.get_type() in ("COMMAND_ACK", "MESSAGE_INTERVAL")]
    assert kinds == ["COMMAND_ACK", "MESSAGE_INTERVAL"]
    mi = of_type(msgs, "MESSAGE_INTERVAL")[0]
    assert (mi.message_id, mi.interval_us) == (30, 66666)


def test_request_message_autopilot_version(vehicle: Vehicle, gcs: Gcs) -> None:
    for cmd in ((M.MAV_CMD_REQUEST_MESSAGE, 148), (M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)):
        gcs.command_long(*cmd)
        msgs = gcs.collect(vehicle, 1)
        order = [m.get_type() for m in msgs if m.get_type() in ("COMMAND_ACK", "AUTOPILOT_VERSION")]
        assert order == ["COMMAND_ACK", "AUTOPILOT_VERSION"], cmd  # ack first, then the message
        ack = of_type(msgs, "COMMAND_ACK")[0]
        assert (ack.command, ack.result) == (cmd[0], M.MAV_RESULT_ACCEPTED)
        av = of_type(msgs, "AUTOPILOT_VERSION")[0]
        assert av.get_srcComponent() == 1
        caps = av.capabilities
        for bit in (4, 8, 16, 64, 128, 256, 8192):
            assert caps & bit, bit
        assert not caps & 32 and not caps & 131072  # no FTP, no C-cast params
        assert av.flight_sw_version >= 0x01040100  # QGC warns below PX4 1.4.1
        assert av.uid != 0


def test_autopilot_version_carries_the_board_s_own_id() -> None:
    """A real board's unique id (mavfc.app.board_id) goes out as it is: uid its first 8 bytes, uid2
    all of it zero-padded (MAVSDK's hardware_uid). The simulator's fixed id: uid2 stays zero."""
    from mavlink_harness import Gcs as _Gcs
    from mavlink_harness import Vehicle as _Vehicle

    from mavfc.modules.mavlink.streams_base import Identity

    hw = bytes(range(1, 17))
    v = _Vehicle(identity=Identity(hardware_uid=hw))
    g = _Gcs(v.port)
    try:
        g.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        av = of_type(g.collect(v, 3), "AUTOPILOT_VERSION")[0]
        assert av.uid == int.from_bytes(hw[:8], "big") and bytes(av.uid2) == hw + b"\0\0"
    finally:
        g.close()
        v.close()


def test_request_message_other_ids(vehicle: Vehicle, gcs: Gcs) -> None:
    for mid, result in ((300, M.MAV_RESULT_ACCEPTED), (397, M.MAV_RESULT_UNSUPPORTED),
                        (395, M.MAV_RESULT_UNSUPPORTED), (435, M.MAV_RESULT_UNSUPPORTED),
                        (280, M.MAV_RESULT_UNSUPPORTED), (259, M.MAV_RESULT_UNSUPPORTED),
                        (242, M.MAV_RESULT_TEMPORARILY_REJECTED), (NAN, M.MAV_RESULT_DENIED)):
        gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, mid)
        msgs = gcs.collect(vehicle, 1)
        acks = of_type(msgs, "COMMAND_ACK")
        assert len(acks) == 1 and acks[0].result == result, mid
    pv = of_type(gcs.received, "PROTOCOL_VERSION")
    assert len(pv) == 1 and (pv[0].version, pv[0].min_version, pv[0].max_version) == (200, 100, 200)
    t = vehicle.now()
    vehicle.publish("home_position", HomePosition(t, t, 47.0, 8.0, 500.0))
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, 242)
    msgs = gcs.collect(vehicle, 1)
    assert of_type(msgs, "COMMAND_ACK")[0].result == M.MAV_RESULT_ACCEPTED
    hp = of_type(msgs, "HOME_POSITION")[-1]
    assert (hp.latitude, hp.longitude, hp.altitude) == (470000000, 80000000, 500000)


def test_wire_ids_live_only_in_the_mavlink_module() -> None:
    """The typed enums mirror MAVLink's, and no module outside mavfc/modules/mavlink imports the dialect
    or decodes a custom mode (mission item kinds are still MAV_CMD_NAV numbers: see lib/mission_items)."""
    from pathlib import Path

    from mavfc.modules.mavlink.command_map import WIRE_TO_COMMAND
    from mavfc.msgs import FailureType, FailureUnit

    for u in FailureUnit:
        assert getattr(M, f"FAILURE_UNIT_{u.name}") == u
    for f in FailureType:
        assert getattr(M, f"FAILURE_TYPE_{f.name}") == f
    assert len(set(WIRE_TO_COMMAND.values())) == len(WIRE_TO_COMMAND)
    root = Path(__file__).resolve().parents[2] / "mavfc" / "modules"
    for path in root.glob("*.py"):
        text = path.read_text()
        assert "mavlink_dialect" not in text and "custom_mode" not in text, path.name
