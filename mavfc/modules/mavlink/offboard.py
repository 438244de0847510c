"""Offboard setpoint messages -> :class:`~mavfc.msgs.OffboardSetpoint` (pure functions).

SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT and SET_ATTITUDE_TARGET carry a ``type_mask`` of
fields to *ignore*. The level published is the highest one used: position > velocity (also for
acceleration-only setpoints, with velocity NaN) for position targets; attitude > body rates for
attitude targets. Ignored fields become NaN (the bus convention for "not set"). A NaN or infinite
value in a field the mask says is used, an unknown frame, or a global setpoint without a local
origin is refused with a reason (the caller turns it into a STATUSTEXT), never half-applied.

Frames accepted: LOCAL_NED (1), LOCAL_OFFSET_NED (7), BODY_NED (8), BODY_OFFSET_NED (9) for the
local message (body frames rotate by the current heading and, for positions, add the current
position, as PX4 does); GLOBAL (0) / GLOBAL_INT (5) = AMSL and GLOBAL_RELATIVE_ALT (3) /
GLOBAL_RELATIVE_ALT_INT (6) = above home for the global one. MAVSDK 4.1 and mavsdk_server 4.0.5
differ in which of each pair they send, so both are accepted.
"""

from __future__ import annotations

import math
from typing import Any

from mavfc import frames
from mavfc.msgs import NAN, OffboardLevel, OffboardSetpoint

Vec3 = tuple[float, float, float]
Result = tuple[OffboardSetpoint | None, str]

POS_IGNORE = 0x007
VEL_IGNORE = 0x038
ACC_IGNORE = 0x1C0
YAW_IGNORE = 0x400
YAW_RATE_IGNORE = 0x800

ATT_RATES_IGNORE = 0x07
ATT_THRUST_IGNORE = 0x40
ATT_ATTITUDE_IGNORE = 0x80

FRAME_GLOBAL, FRAME_LOCAL_NED, FRAME_GLOBAL_REL = 0, 1, 3
FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT = 5, 6
FRAME_LOCAL_OFFSET_NED, FRAME_BODY_NED, FRAME_BODY_OFFSET_NED = 7, 8, 9
LOCAL_FRAMES = (FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED, FRAME_BODY_NED, FRAME_BODY_OFFSET_NED)
GLOBAL_AMSL_FRAMES = (FRAME_GLOBAL, FRAME_GLOBAL_INT)
GLOBAL_REL_FRAMES = (FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT)


def _pick(values: Vec3, mask: int, shift: int, what: str) -> tuple[Vec3, bool, str]:
    """Apply three ignore bits starting at ``shift``; (values with NaN for ignored, any used, error)."""
    out = []
    used = False
    for i, v in enumerate(values):
        if mask & (1 << (shift + i)):
            out.append(NAN)
        else:
            if not math.isfinite(v):
                return (NAN, NAN, NAN), False, f"offboard: {what}[{i}] not finite"
            out.append(float(v))
            used = True
    return (out[0], out[1], out[2]), used, ""


def _rot_yaw(v: Vec3, yaw: float) -> Vec3:
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _yaws(msg: Any, mask: int) -> tuple[float, float, str]:
    yaw = NAN if mask & YAW_IGNORE else float(msg.yaw)
    yaw_rate = NAN if mask & YAW_RATE_IGNORE else float(msg.yaw_rate)
    if not mask & YAW_IGNORE and not math.isfinite(yaw):
        return NAN, NAN, "offboard: yaw not finite"
    if not mask & YAW_RATE_IGNORE and not math.isfinite(yaw_rate):
        return NAN, NAN, "offboard: yaw_rate not finite"
    return yaw, yaw_rate, ""


def _finish(now_us: int, pos: Vec3, pos_used: bool, vel: Vec3, vel_used: bool, acc: Vec3, acc_used: bool,
            yaw: float, yaw_rate: float) -> Result:
    if pos_used:
        level = OffboardLevel.POSITION
    elif vel_used or acc_used:
        level = OffboardLevel.VELOCITY
    else:
        return None, "offboard: type_mask ignores position, velocity and acceleration"
    return OffboardSetpoint(now_us, now_us, level, pos, vel, acc, yaw, yaw_rate), ""


VEC3_UNSET: Vec3 = (NAN, NAN, NAN)


def _vel_acc_yaw(msg: Any, mask: int) -> tuple[tuple[Vec3, bool, Vec3, bool, float, float], str]:
    """The velocity, acceleration and yaw fields both SET_POSITION_TARGET messages share."""
    vel, vel_used, err = _pick((msg.vx, msg.vy, msg.vz), mask, 3, "velocity")
    if not err:
        acc, acc_used, err = _pick((msg.afx, msg.afy, msg.afz), mask, 6, "acceleration")
    if not err:
        yaw, yaw_rate, err = _yaws(msg, mask)
    if err:
        return ((VEC3_UNSET, False, VEC3_UNSET, False, NAN, NAN), err)
    return (vel, vel_used, acc, acc_used, yaw, yaw_rate), ""


def decode_local_ned(msg: Any, now_us: int, position_ned_m: Vec3 | None, heading_rad: float) -> Result:
    """SET_POSITION_TARGET_LOCAL_NED. ``position_ned_m`` / ``heading_rad`` are the current estimate
    (None / NaN when unknown), needed only by the offset and body frames."""
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    if frame not in LOCAL_FRAMES:
        return None, f"offboard: frame {frame} not supported"
    pos, pos_used, err = _pick((msg.x, msg.y, msg.z), mask, 0, "position")
    if err:
        return None, err
    rest, err = _vel_acc_yaw(msg, mask)
    if err:
        return None, err
    vel, vel_used, acc, acc_used, yaw, yaw_rate = rest
    if frame in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
        if not math.isfinite(heading_rad):
            return None, "offboard: body frame needs a heading"
        pos, vel, acc = _rot_yaw(pos, heading_rad), _rot_yaw(vel, heading_rad), _rot_yaw(acc, heading_rad)
    if frame != FRAME_LOCAL_NED and pos_used:
        if position_ned_m is None or not all(math.isfinite(v) for v in position_ned_m):
            return None, "offboard: offset frame needs a position estimate"
        pos = _add(pos, position_ned_m)  # NaN (ignored) axes stay NaN
    return _finish(now_us, pos, pos_used, vel, vel_used, acc, acc_used, yaw, yaw_rate)


def decode_global_int(msg: Any, now_us: int, ref: tuple[float, float, float] | None,
                      home_alt_amsl_m: float) -> Result:
    """SET_POSITION_TARGET_GLOBAL_INT. ``ref`` = (lat, lon, alt AMSL) of the local origin."""
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    if frame not in GLOBAL_AMSL_FRAMES + GLOBAL_REL_FRAMES:
        return None, f"offboard: frame {frame} not supported"
    lat_used = not mask & 0x1
    lon_used = not mask & 0x2
    alt_used = not mask & 0x4
    if lat_used != lon_used:
        return None, "offboard: lat and lon must be used together"
    rest, err = _vel_acc_yaw(msg, mask)
    if err:
        return None, err
    vel, vel_used, acc, acc_used, yaw, yaw_rate = rest
    pos: Vec3 = (NAN, NAN, NAN)
    if lat_used or alt_used:
        if ref is None or not all(math.isfinite(v) for v in ref):
            return None, "offboard: no local origin for a global setpoint"
        alt = float(msg.alt)
        if alt_used and not math.isfinite(alt):
            return None, "offboard: alt not finite"
        if alt_used and frame in GLOBAL_REL_FRAMES:
            if not math.isfinite(home_alt_amsl_m):
                return None, "offboard: relative altitude needs a home position"
            alt += home_alt_amsl_m
        lat = msg.lat_int * 1e-7 if lat_used else ref[0]
        lon = msg.lon_int * 1e-7 if lon_used else ref[1]
        if lat_used and not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            return None, "offboard: lat/lon out of range"
        n, e, d = frames.global_to_local_ned(lat, lon, alt if alt_used else ref[2], ref[0], ref[1], ref[2])
        pos = (n if lat_used else NAN, e if lon_used else NAN, d if alt_used else NAN)
    return _finish(now_us, pos, lat_used or alt_used, vel, vel_used, acc, acc_used, yaw, yaw_rate)


def decode_attitude_target(msg: Any, now_us: int) -> Result:
    """SET_ATTITUDE_TARGET: attitude (+ optional feed-forward rates) or body rates, with thrust."""
    mask = int(msg.type_mask)
    thrust = NAN
    if not mask & ATT_THRUST_IGNORE:
        thrust = float(msg.thrust)
        if not math.isfinite(thrust) or not (-1e-6 <= thrust <= 1.0 + 1e-6):
            return None, "offboard: thrust outside [0, 1]"
        thrust = min(max(thrust, 0.0), 1.0)
    rates, rates_used, err = _pick((msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate), mask, 0, "rate")
    if err:
        return None, err
    if not mask & ATT_ATTITUDE_IGNORE:
        q = tuple(float(v) for v in msg.q)
        n = math.sqrt(sum(v * v for v in q)) if all(math.isfinite(v) for v in q) else NAN
        if not (math.isfinite(n) and n > 1e-3):
            return None, "offboard: attitude quaternion invalid"
        qn = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
        return OffboardSetpoint(now_us, now_us, OffboardLevel.ATTITUDE, q_wxyz=qn, rates_frd_rad_s=rates,
                                yaw_rate_rad_s=rates[2], thrust_norm=thrust), ""
    if mask & ATT_RATES_IGNORE:
        return None, "offboard: rate setpoint needs all three body rates"
    if not rates_used:  # pragma: no cover - covered by the mask test above
        return None, "offboard: nothing to control"
    return OffboardSetpoint(now_us, now_us, OffboardLevel.RATES, rates_frd_rad_s=rates, thrust_norm=thrust), ""
