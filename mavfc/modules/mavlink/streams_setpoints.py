"""Setpoint, output and mission telemetry: ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED,
SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS (on request) and MISSION_CURRENT."""

from __future__ import annotations

import math
from typing import Any

from mavfc import frames
from mavfc.modules.mavlink.streams_base import NAN, Encoder, M, StreamContext, clamp_int, fresh
from mavfc.msgs import NavState


class AttitudeTarget(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_ATTITUDE_TARGET
    TOPICS = ("vehicle_attitude_setpoint", "vehicle_rates_setpoint", "vehicle_attitude")

    def build(self) -> Any:
        now = self.ctx.now_us()
        asp = self.ctx.latest("vehicle_attitude_setpoint")
        rsp = self.ctx.latest("vehicle_rates_setpoint")
        asp = asp if fresh(asp, now, 1_000_000) else None
        rsp = rsp if fresh(rsp, now, 1_000_000) else None
        if asp is None and rsp is None:
            return None
        mask = 0
        if asp is not None:
            yaw = asp.yaw_rad
            if not math.isfinite(yaw):
                att = self.ctx.latest("vehicle_attitude")
                yaw = frames.euler_from_q(att.q_wxyz)[2] if att is not None else 0.0
            q = list(frames.q_from_euler(asp.roll_rad, asp.pitch_rad, yaw))
            thrust = asp.thrust_norm
        else:
            q = [1.0, 0.0, 0.0, 0.0]
            mask |= M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
            thrust = rsp.thrust_norm
        if rsp is not None:
            p, qq, r = rsp.rates_frd_rad_s
        else:
            p, qq, r = NAN, NAN, NAN
            mask |= 0x07
        return M.MAVLink_attitude_target_message(self.ctx.boot_ms(), mask, q, p, qq, r, thrust)


class PositionTargetLocalNed(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED
    TOPICS = ("trajectory_setpoint",)

    def build(self) -> Any:
        ts = self.ctx.latest("trajectory_setpoint")
        if not fresh(ts, self.ctx.now_us(), 1_000_000):
            return None
        mask = 0x1C0  # no acceleration setpoint
        x, y, z = ts.position_ned_m
        vx, vy, vz = ts.velocity_ned_m_s
        for i, v in enumerate((x, y, z, vx, vy, vz)):
            if not math.isfinite(v):
                mask |= 1 << i
        if not math.isfinite(ts.yaw_rad):
            mask |= 1 << 10
        if not math.isfinite(ts.yaw_rate_rad_s):
            mask |= 1 << 11
        return M.MAVLink_position_target_local_ned_message(
            self.ctx.boot_ms(), M.MAV_FRAME_LOCAL_NED, mask, x, y, z, vx, vy, vz, NAN, NAN, NAN,
            ts.yaw_rad, ts.yaw_rate_rad_s)


def pulses_us(am: Any) -> list[int]:
    """The motors' pulses as SERVO_OUTPUT_RAW and ACTUATOR_OUTPUT_STATUS report them:
    ``1000 + 1000 x command`` while armed, the minimum (1000) while disarmed."""
    return [clamp_int(1000.0 + 1000.0 * c, 1000, 2000, 1000) if am.armed else 1000 for c in am.control]


class ServoOutputRaw(Encoder):
    MSG_ID = M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
    TOPICS = ("actuator_motors",)

    def build(self) -> Any:
        am = self.ctx.latest("actuator_motors")
        if am is None:
            return None
        pwm = (pulses_us(am) + [0] * 16)[:16]
        return M.MAVLink_servo_output_raw_message(am.timestamp_us & 0xFFFFFFFF, 0, *pwm)


class ActuatorOutputStatus(Encoder):
    """ACTUATOR_OUTPUT_STATUS (375), which MAVSDK's ``actuator_output_status`` reads: the same
    outputs as SERVO_OUTPUT_RAW, as floats (the pulse in microseconds), ``active`` the bitmask of the
    outputs in use."""

    MSG_ID = M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS
    TOPICS = ("actuator_motors",)

    def build(self) -> Any:
        am = self.ctx.latest("actuator_motors")
        if am is None:
            return None
        out = [float(p) for p in pulses_us(am)[:32]]
        n = len(out)
        return M.MAVLink_actuator_output_status_message(am.timestamp_us, (1 << n) - 1, out + [0.0] * (32 - n))


def mission_state(prog: Any, in_mission: bool) -> int:
    """MISSION_CURRENT.mission_state for the navigator's progress of the current mission (MAVSDK's
    ``is_mission_finished`` needs COMPLETE)."""
    if prog.finished:
        return M.MISSION_STATE_COMPLETE
    if in_mission:
        return M.MISSION_STATE_ACTIVE
    if prog.reached_index >= 0 or prog.current_index > 0:
        return M.MISSION_STATE_PAUSED
    return M.MISSION_STATE_NOT_STARTED


def mission_seq(ctx: StreamContext, index: int) -> int:
    """MAVLink sequence number of ``mission.items[index]``. The mission protocol knows the mapping
    (items like DO_CHANGE_SPEED fold into the next waypoint) and may expose ``seq_for_index``."""
    hook = getattr(ctx.mission, "seq_for_index", None)
    seq = hook(index) if hook is not None else index
    return clamp_int(seq, 0, 0xFFFF)


class MissionCurrent(Encoder):
    """MISSION_CURRENT from ``mission`` + ``mission_progress``. A mission protocol object that
    knows the MAVLink sequence numbers can take over with a ``mission_current()`` method."""

    MSG_ID = M.MAVLINK_MSG_ID_MISSION_CURRENT
    TOPICS = ("mission", "mission_progress", "vehicle_status")

    def build(self) -> Any:
        hook = getattr(self.ctx.mission, "mission_current", None)
        if hook is not None:
            return hook()
        seq, total, state, mode = self._fields()
        return M.MAVLink_mission_current_message(seq, total, state, mode)

    def _fields(self) -> tuple[int, int, int, int]:
        mission = self.ctx.latest("mission")
        prog = self.ctx.latest("mission_progress")
        st = self.ctx.latest("vehicle_status")
        in_mission = st is not None and st.nav_state == NavState.AUTO_MISSION
        mode = 1 if in_mission else 0
        if mission is None or not mission.items:
            return 0, 0, M.MISSION_STATE_NO_MISSION, mode
        total = len(mission.items)
        if prog is None or prog.mission_id != mission.mission_id:
            return mission_seq(self.ctx, mission.start_index), total, M.MISSION_STATE_NOT_STARTED, mode
        seq = mission_seq(self.ctx, prog.current_index)
        return seq, total, mission_state(prog, in_mission), mode

    def change_key(self) -> Any:
        if getattr(self.ctx.mission, "mission_current", None) is not None:
            return None
        return self._fields()
