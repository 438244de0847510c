"""Incoming MAVLink: a ``{msg_id: handler}`` table, not an if/elif chain.

Nothing here changes vehicle state. Commands, mode requests, sticks and offboard setpoints become
bus messages for the commander and controllers; only the MAVLink module's own business (message
intervals, message requests, parameters, ping/timesync) is answered here directly.

Targeting: a message addressed to another system, or to a component other than ours or 0
(broadcast), is ignored, as MAVLink routing requires.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink import offboard
from mavfc.modules.mavlink.command_map import translate
from mavfc.modules.mavlink.commands import CommandTracker
from mavfc.modules.mavlink.data_streams import DataStreamRequests
from mavfc.modules.mavlink.distance_in import DistanceInput
from mavfc.modules.mavlink.follow_target import FollowTargetInput
from mavfc.modules.mavlink.links import Link
from mavfc.modules.mavlink.log_proto import IDS as LOG_IDS
from mavfc.modules.mavlink.modes import nav_state_from_px4, split_custom_mode
from mavfc.modules.mavlink.params_proto import ParamProtocol
from mavfc.modules.mavlink.rtcm_in import RtcmInput
from mavfc.modules.mavlink.vision import VisionInput
from mavfc.msgs import NAN, CommandId, ManualControlSetpoint, VehicleCommand

Handler = Callable[[Link, Any], None]


class _LocalCommand(NamedTuple):
    """A command the MAVLink module answers itself (link business), in wire form."""

    command: int
    param1: float
    param2: float
    param3: float
    param4: float
    param5: float
    param6: float
    param7: float
    source_system: int
    source_component: int

# Commands the MAVLink module answers itself: they concern the link, not the vehicle.
CMD_SET_MESSAGE_INTERVAL = M.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
CMD_GET_MESSAGE_INTERVAL = M.MAV_CMD_GET_MESSAGE_INTERVAL  # 510
CMD_REQUEST_MESSAGE = M.MAV_CMD_REQUEST_MESSAGE  # 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES  # 520
CMD_REQUEST_PROTOCOL_VERSION = M.MAV_CMD_REQUEST_PROTOCOL_VERSION  # 519
INT16_MAX = 32767
INT32_MAX = 2**31 - 1
# COMMAND_INT frames whose x/y are not degE7: MISSION (raw) and the local ones (metres * 1e4).
_FRAME_MISSION = M.MAV_FRAME_MISSION
_LOCAL_FRAMES = {M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_LOCAL_ENU, M.MAV_FRAME_LOCAL_OFFSET_NED,
                 M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED, M.MAV_FRAME_BODY_FRD,
                 M.MAV_FRAME_LOCAL_FRD, M.MAV_FRAME_LOCAL_FLU}


class Host(Protocol):
    """What the handlers need from the module (kept explicit so they test in isolation)."""

    sysid: int
    compid: int
    tracker: CommandTracker
    params_proto: ParamProtocol

    def now_us(self) -> int: ...  # control clock (message timestamps)
    def wall_us(self) -> int: ...  # wall clock (peer timeouts)
    def latest(self, topic: str) -> Any: ...
    def publish(self, topic: str, msg: Any) -> None: ...
    def reject(self, key: str, text: str) -> None: ...  # rate-limited STATUSTEXT
    def send_ack(self, link_id: int, command: int, result: int, target_system: int,
                 target_component: int, progress: int = 0, result_param2: int = 0) -> None: ...
    def stream_set_interval(self, link: Link, msg_id: int, interval_us: int) -> bool: ...
    def stream_interval(self, link: Link, msg_id: int) -> int: ...
    def stream_set_group(self, link: Link, msg_ids: tuple[int, ...], interval_us: int) -> list[int]: ...
    def build_message(self, msg_id: int) -> Any | None: ...
    def can_supply(self, msg_id: int) -> bool: ...
    def mission_handle(self, link: Link, msg: Any) -> bool: ...
    def heading_rad(self) -> float: ...
    def gcs_heartbeat(self, link: Link, msg: Any) -> None: ...
    def log_handle(self, link: Link, msg: Any) -> bool: ...  # log download (log_proto.py)
    def shell_handle(self, link: Link, msg: Any) -> bool: ...  # SERIAL_CONTROL shell (shell.py)
    def ftp_handle(self, link: Link, msg: Any) -> bool: ...  # MAVLink FTP (ftp.py)
    def statustext(self, severity: int, text: str) -> None: ...

    signing: Any  # signing.VehicleSigning
    rc_map: tuple[int, int, int, int]  # RC_MAP_ROLL, _PITCH, _YAW, _THROTTLE
    mission: Any  # the mission store (index_for_seq, items)


def _mission_ids() -> list[int]:
    return sorted(mid for mid, cls in M.mavlink_map.items() if cls.msgname.startswith("MISSION_"))


class Incoming:
    def __init__(self, host: Host) -> None:
        self.h = host
        self.unhandled: dict[str, int] = {}  # message types nobody handles (counted, not errors)
        self.ignored_target = 0
        self.table: dict[int, Handler] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self.on_heartbeat,
            M.MAVLINK_MSG_ID_COMMAND_LONG: self.on_command_long,
            M.MAVLINK_MSG_ID_COMMAND_INT: self.on_command_int,
            M.MAVLINK_MSG_ID_SET_MODE: self.on_set_mode,
            M.MAVLINK_MSG_ID_SET_GPS_GLOBAL_ORIGIN: self.on_set_gps_global_origin,
            M.MAVLINK_MSG_ID_MANUAL_CONTROL: self.on_manual_control,
            M.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE: self.on_rc_channels_override,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self.on_set_position_target_local_ned,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT: self.on_set_position_target_global_int,
            M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: self.on_set_attitude_target,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self.on_param,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self.on_param,
            M.MAVLINK_MSG_ID_PARAM_SET: self.on_param,
            M.MAVLINK_MSG_ID_PING: self.on_ping,
            M.MAVLINK_MSG_ID_TIMESYNC: self.on_timesync,
            M.MAVLINK_MSG_ID_SETUP_SIGNING: self.on_setup_signing,
        }
        for mid in _mission_ids():
            self.table[mid] = self.on_mission
        for mid in LOG_IDS:
            self.table[mid] = self.on_log
        self.table[M.MAVLINK_MSG_ID_SERIAL_CONTROL] = lambda link, msg: self.h.shell_handle(link, msg)
        self.table[M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL] = lambda link, msg: self.h.ftp_handle(link, msg)
        self.vision = VisionInput(host)  # external vision / motion capture (vision.py)
        self.table[M.MAVLINK_MSG_ID_VISION_POSITION_ESTIMATE] = self.vision.on_vision_position_estimate
        self.table[M.MAVLINK_MSG_ID_ODOMETRY] = self.vision.on_odometry
        self.follow = FollowTargetInput(host)  # Follow Me target reports (follow_target.py)
        self.table[M.MAVLINK_MSG_ID_FOLLOW_TARGET] = self.follow.on_follow_target
        self.distance = DistanceInput(host)  # a companion's rangefinder (distance_in.py)
        self.table[M.MAVLINK_MSG_ID_DISTANCE_SENSOR] = self.distance.on_distance_sensor
        self.rtcm = RtcmInput(host)  # RTK corrections for the GPS (rtcm_in.py)
        self.table[M.MAVLINK_MSG_ID_GPS_RTCM_DATA] = self.rtcm.on_gps_rtcm_data
        self.data_streams = DataStreamRequests(host, self._for_us)  # MAVProxy's stream groups (data_streams.py)
        self.table[M.MAVLINK_MSG_ID_REQUEST_DATA_STREAM] = self.data_streams.on_request_data_stream
        self.local_commands: dict[int, Callable[[Link, _LocalCommand], int | None]] = {
            CMD_SET_MESSAGE_INTERVAL: self.cmd_set_message_interval,
            CMD_GET_MESSAGE_INTERVAL: self.cmd_get_message_interval,
            CMD_REQUEST_MESSAGE: self.cmd_request_message,
            CMD_REQUEST_AUTOPILOT_CAPABILITIES: self.cmd_request_autopilot_capabilities,
            CMD_REQUEST_PROTOCOL_VERSION: self.cmd_request_protocol_version,
        }

    def dispatch(self, link: Link, msg: Any) -> None:
        handler = self.table.get(msg.get_msgId())
        if handler is None:
            t = msg.get_type()
            self.unhandled[t] = self.unhandled.get(t, 0) + 1
            return
        handler(link, msg)

    def _for_us(self, target_system: int, target_component: int | None = None) -> bool:
        ok = target_system in (0, self.h.sysid) and (target_component is None
                                                     or target_component in (0, self.h.compid))
        if not ok:
            self.ignored_target += 1
        return ok

    # ------------------------------------------------------------------ identity / liveness
    def on_heartbeat(self, link: Link, msg: Any) -> None:
        if msg.type == M.MAV_TYPE_GCS:
            self.h.gcs_heartbeat(link, msg)

    def on_ping(self, link: Link, msg: Any) -> None:
        # A request has target 0/0; a targeted ping is someone's answer to a ping (we send none).
        if msg.target_system == 0 and msg.target_component == 0:
            link.send(M.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))

    def on_timesync(self, link: Link, msg: Any) -> None:
        if msg.tc1 == 0:  # a request; tc1 != 0 is a reply to someone else's request
            link.send(M.MAVLink_timesync_message(self.h.now_us() * 1000, msg.ts1))

    # ------------------------------------------------------------------ commands
    def _index_for_seq(self, seq: int) -> int:
        """Navigator index for MAVLink mission seq ``seq``; -1 when the stored mission has no such item."""
        mission = self.h.mission
        if seq >= len(mission.items()):
            return -1
        return int(mission.index_for_seq(seq))

    def _command(self, link: Link, wire_command: int, params: tuple[float, ...], frame: int | None,
                 src: tuple[int, int]) -> None:
        local = self.local_commands.get(wire_command)
        if local is not None:
            cmd = _LocalCommand(wire_command, *params, src[0], src[1])
            result = local(link, cmd)
            if result is not None:
                self.h.send_ack(link.link_id, wire_command, result, src[0], src[1])
            return
        home = self.h.latest("home_position")
        home_alt = home.alt_amsl_m if home is not None and home.valid else NAN
        has_store = callable(getattr(self.h.mission, "index_for_seq", None))
        t = translate(wire_command, params, frame, home_alt, self._index_for_seq if has_store else None)
        if t.command is None:
            if t.reason:
                self.h.reject(f"cmd{wire_command}", t.reason)
            self.h.send_ack(link.link_id, wire_command, t.result, src[0], src[1])
            return
        now = self.h.now_us()
        cmd = VehicleCommand(now, now, t.command, *t.params, source_system=src[0], source_component=src[1],
                             link_id=link.link_id, nav_state=t.nav_state)
        wire = (*params, float(-1 if frame is None else frame))
        self.h.tracker.submit(wire_command, wire, cmd, self.h.wall_us())

    def on_command_long(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target_system, msg.target_component):
            return
        params = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4), float(msg.param5),
                  float(msg.param6), float(msg.param7))
        self._command(link, int(msg.command), params, None, (msg.get_srcSystem(), msg.get_srcComponent()))

    def on_command_int(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target_system, msg.target_component):
            return
        frame = int(msg.frame)
        if frame == _FRAME_MISSION:
            scale = 1.0
        elif frame in _LOCAL_FRAMES:
            scale = 1e-4
        else:
            scale = 1e-7
        x = NAN if msg.x == INT32_MAX else msg.x * scale
        y = NAN if msg.y == INT32_MAX else msg.y * scale
        params = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4), x, y, float(msg.z))
        self._command(link, int(msg.command), params, frame, (msg.get_srcSystem(), msg.get_srcComponent()))

    def on_set_mode(self, link: Link, msg: Any) -> None:
        """QGC's PX4 mode change: SET_MODE carries the full custom_mode and *our* base_mode echoed
        back (armed bit included), so only CUSTOM_MODE_ENABLED is taken from base_mode. The
        commander's answer is consumed silently: SET_MODE has no ACK; QGC watches the heartbeat."""
        if not self._for_us(msg.target_system):
            return
        main, sub = split_custom_mode(msg.custom_mode)
        nav = nav_state_from_px4(main, sub) if msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED else None
        if nav is None:
            self.h.reject("set_mode", f"SET_MODE: unknown mode {main}/{sub}")
            return
        now = self.h.now_us()
        cmd = VehicleCommand(now, now, CommandId.SET_MODE, source_system=msg.get_srcSystem(),
                             source_component=msg.get_srcComponent(), link_id=link.link_id, nav_state=nav)
        wire = (float(msg.custom_mode), float(msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED))
        self.h.tracker.submit(M.MAVLINK_MSG_ID_SET_MODE << 16, wire, cmd, self.h.wall_us(), silent=True)

    def on_set_gps_global_origin(self, link: Link, msg: Any) -> None:
        """SET_GPS_GLOBAL_ORIGIN (MAVSDK's ``action.set_gps_global_origin``, MAVROS): the local
        frame's origin for flight without GPS (motion capture, vision), so the vehicle has a global
        position (QGroundControl's map, global missions) indoors. A message without an ACK, so the
        commander's answer is consumed silently as for SET_MODE (a refusal is said in a
        STATUSTEXT); the new origin goes out in GPS_GLOBAL_ORIGIN."""
        if not self._for_us(msg.target_system):
            return
        now = self.h.now_us()
        cmd = VehicleCommand(now, now, CommandId.SET_GLOBAL_ORIGIN, param5=msg.latitude * 1e-7,
                             param6=msg.longitude * 1e-7, param7=msg.altitude * 1e-3,
                             source_system=msg.get_srcSystem(), source_component=msg.get_srcComponent(),
                             link_id=link.link_id)
        wire = (float(msg.latitude), float(msg.longitude), float(msg.altitude))
        self.h.tracker.submit(M.MAVLINK_MSG_ID_SET_GPS_GLOBAL_ORIGIN << 16, wire, cmd, self.h.wall_us(), silent=True)

    # 511
    def cmd_set_message_interval(self, link: Link, cmd: _LocalCommand) -> int:
        if not math.isfinite(cmd.param1) or cmd.param1 != int(cmd.param1) or cmd.param1 < 0:
            return M.MAV_RESULT_DENIED
        mid = int(cmd.param1)
        iv = cmd.param2
        if not math.isfinite(iv):
            iv = 0.0  # NaN = "use the default"
        iv_us = int(iv)
        if iv_us < -1:
            return M.MAV_RESULT_DENIED
        if mid == M.MAVLINK_MSG_ID_HEARTBEAT and iv_us < 0:
            return M.MAV_RESULT_DENIED  # never silence the heartbeat: clients would drop us
        if not self.h.stream_set_interval(link, mid, iv_us):
            return M.MAV_RESULT_UNSUPPORTED
        return M.MAV_RESULT_ACCEPTED

    # 510
    def cmd_get_message_interval(self, link: Link, cmd: _LocalCommand) -> int | None:
        if not math.isfinite(cmd.param1) or not self.h.can_supply(int(cmd.param1)):
            return M.MAV_RESULT_UNSUPPORTED
        mid = int(cmd.param1)
        self.h.send_ack(link.link_id, cmd.command, M.MAV_RESULT_ACCEPTED, cmd.source_system, cmd.source_component)
        link.send(M.MAVLink_message_interval_message(mid, self.h.stream_interval(link, mid)))
        return None  # the ack went out first, before the reply

    def _reply_with(self, link: Link, cmd: _LocalCommand, msg_id: int) -> int | None:
        """ACK ACCEPTED then the message (contract: ack first, message within 1 s)."""
        if not self.h.can_supply(msg_id):
            return M.MAV_RESULT_UNSUPPORTED
        msg = self.h.build_message(msg_id)
        if msg is None:
            return M.MAV_RESULT_TEMPORARILY_REJECTED  # we could, but have no data yet (e.g. home)
        self.h.send_ack(link.link_id, cmd.command, M.MAV_RESULT_ACCEPTED, cmd.source_system, cmd.source_component)
        link.send(msg)
        return None

    # 512
    def cmd_request_message(self, link: Link, cmd: _LocalCommand) -> int | None:
        if not math.isfinite(cmd.param1) or cmd.param1 < 0 or cmd.param1 != int(cmd.param1):
            return M.MAV_RESULT_DENIED
        return self._reply_with(link, cmd, int(cmd.param1))

    # 520
    def cmd_request_autopilot_capabilities(self, link: Link, cmd: _LocalCommand) -> int | None:
        if cmd.param1 == 0:
            return M.MAV_RESULT_ACCEPTED  # "do not send" is a valid, if odd, request
        return self._reply_with(link, cmd, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)

    # 519
    def cmd_request_protocol_version(self, link: Link, cmd: _LocalCommand) -> int | None:
        return self._reply_with(link, cmd, M.MAVLINK_MSG_ID_PROTOCOL_VERSION)

    # ------------------------------------------------------------------ pilot and offboard
    def on_manual_control(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target):
            return

        def axis(v: int, lo: float) -> float:
            if v == INT16_MAX:  # "axis invalid / not used"
                return NAN
            return min(max(v / 1000.0, lo), 1.0)

        now = self.h.now_us()
        self.h.publish("manual_control_setpoint", ManualControlSetpoint(
            now, now, roll=axis(msg.y, -1.0), pitch=axis(msg.x, -1.0), yaw=axis(msg.r, -1.0),
            throttle=axis(msg.z, 0.0)))

    def on_rc_channels_override(self, link: Link, msg: Any) -> None:
        """A GCS's RC override as sticks (the other RC source): channels chosen by RC_MAP_*, PWM
        1000..2000 us -> -1..1 (throttle 0..1); 0 and UINT16_MAX mean "this channel not
        overridden" (NaN: centred axis / hover throttle downstream). High PWM on the pitch channel
        is stick forward."""
        if not self._for_us(msg.target_system, msg.target_component):
            return
        chans = [getattr(msg, f"chan{i}_raw", 0) for i in range(1, 19)]

        def pwm(ch: int, lo: float) -> float:
            if not 1 <= ch <= 18:
                return NAN
            v = chans[ch - 1]
            if v in (0, 65535) or (ch > 8 and v in (0, 65534)):
                return NAN
            x = (v - 1500) / 500.0 if lo < 0 else (v - 1000) / 1000.0
            return min(max(x, lo), 1.0)

        roll, pitch, yaw, throttle = self.h.rc_map
        now = self.h.now_us()
        self.h.publish("manual_control_setpoint", ManualControlSetpoint(
            now, now, roll=pwm(roll, -1.0), pitch=pwm(pitch, -1.0), yaw=pwm(yaw, -1.0),
            throttle=pwm(throttle, 0.0)))

    def _offboard(self, key: str, result: tuple[Any, str]) -> None:
        sp, err = result
        if sp is None:
            self.h.reject(key, err)
            return
        self.h.publish("offboard_setpoint", sp)

    def on_set_position_target_local_ned(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target_system, msg.target_component):
            return
        lp = self.h.latest("vehicle_local_position")
        pos = lp.position_ned_m if lp is not None and lp.xy_valid else None
        self._offboard("sp_local", offboard.decode_local_ned(msg, self.h.now_us(), pos, self.h.heading_rad()))

    def on_set_position_target_global_int(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target_system, msg.target_component):
            return
        lp = self.h.latest("vehicle_local_position")
        ref = (lp.ref_lat_deg, lp.ref_lon_deg, lp.ref_alt_amsl_m) if lp is not None else None
        home = self.h.latest("home_position")
        home_alt = home.alt_amsl_m if home is not None and home.valid else (ref[2] if ref else NAN)
        self._offboard("sp_global", offboard.decode_global_int(msg, self.h.now_us(), ref, home_alt))

    def on_set_attitude_target(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target_system, msg.target_component):
            return
        self._offboard("sp_attitude", offboard.decode_attitude_target(msg, self.h.now_us()))

    # ------------------------------------------------------------------ signing
    def on_setup_signing(self, link: Link, msg: Any) -> None:
        """A new key (or none) from a secure source; never answered on the wire, never logged."""
        if msg.target_system != self.h.sysid:  # never broadcast, never forwarded
            self.ignored_target += 1
            return
        text = self.h.signing.setup(msg, bool(getattr(msg, "rx_secure", False)))
        self.h.statustext(4 if "refused" in text else 6, text)

    # ------------------------------------------------------------------ delegated protocols
    def on_param(self, link: Link, msg: Any) -> None:
        self.h.params_proto.handle(link, msg)

    def on_log(self, link: Link, msg: Any) -> None:
        self.h.log_handle(link, msg)

    def on_mission(self, link: Link, msg: Any) -> None:
        if not self.h.mission_handle(link, msg):
            t = msg.get_type()
            self.unhandled[t] = self.unhandled.get(t, 0) + 1
