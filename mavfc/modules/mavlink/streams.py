"""Outgoing telemetry: one small encoder per message and a per-link stream scheduler.

Each encoder (PX4 ``streams/ATTITUDE.hpp`` in Python) reads the *latest* value of a few bus topics
and builds one message, or returns ``None`` when it has nothing to say (no estimate yet, no home).
Encoders are shared by all links and built at most once per module run; each link has its own
:class:`~mavfc.modules.mavlink.scheduler.StreamScheduler` with per-message intervals (profile
defaults, changed by SET_MESSAGE_INTERVAL) in priority order, so when a serial link's budget runs
out the low-priority streams are skipped first and HEARTBEAT never is.

The encoders live by message family: :mod:`streams_status` (identity, health, battery),
:mod:`streams_position` (attitude, position, GPS, home), :mod:`streams_setpoints` (setpoints,
outputs, mission), :mod:`streams_truth` (SIL ground truth, offered only when the HAL has it);
the shared machinery is in :mod:`streams_base`. This module is the one the rest imports.

Units on the wire are MAVLink's (mm, cm/s, cdeg, degE7, mV, cA); the bus is SI. Every integer is
clamped to its field's range before packing: a NaN or absurd estimate must produce a valid (if
"unknown") field, never a ``struct.error`` in the middle of a run.
"""

from __future__ import annotations

from typing import Any

from mavfc.modules.mavlink.streams_base import (
    CAPABILITIES,
    Encoder,
    Identity,
    M,
    StreamContext,
    clamp_int,
    fresh,
)
from mavfc.modules.mavlink.streams_estimator import EstimatorStatus, GpsGlobalOrigin, WindCov
from mavfc.modules.mavlink.streams_nav import OrbitExecutionStatus
from mavfc.modules.mavlink.streams_position import (
    Altitude,
    Attitude,
    AttitudeQuaternion,
    DistanceSensor,
    GlobalPositionInt,
    GpsRawInt,
    HighresImu,
    HomePosition,
    LocalPositionNed,
    Odometry,
    ScaledImu,
    ScaledPressure,
    VfrHud,
    global_position,
    heading_rad,
)
from mavfc.modules.mavlink.streams_setpoints import (
    ActuatorOutputStatus,
    AttitudeTarget,
    MissionCurrent,
    PositionTargetLocalNed,
    ServoOutputRaw,
    mission_seq,
    mission_state,
)
from mavfc.modules.mavlink.streams_status import (
    AutopilotVersion,
    BatteryStatus,
    ExtendedSysState,
    FlightInformation,
    Heartbeat,
    ProtocolVersion,
    SysStatus,
    SystemTime,
    Vibration,
)
from mavfc.modules.mavlink.streams_truth import HilStateQuaternion

__all__ = [
    "CAPABILITIES", "ENCODERS", "ENCODER_TOPICS", "TRUTH_ENCODERS", "Encoder", "Identity", "StreamContext",
    "clamp_int", "fresh", "global_position", "heading_rad", "mission_seq", "mission_state", "statustext_messages",
    "Altitude", "Attitude", "AttitudeQuaternion", "AttitudeTarget", "AutopilotVersion", "BatteryStatus",
    "DistanceSensor", "EstimatorStatus", "ExtendedSysState", "GlobalPositionInt", "GpsRawInt", "Heartbeat",
    "HighresImu", "HilStateQuaternion", "HomePosition", "LocalPositionNed", "MissionCurrent", "Odometry",
    "OrbitExecutionStatus",
    "PositionTargetLocalNed", "ProtocolVersion", "ServoOutputRaw", "SysStatus", "SystemTime", "VfrHud",
    "ActuatorOutputStatus", "ScaledImu", "ScaledPressure", "Vibration", "GpsGlobalOrigin",
    "FlightInformation", "WindCov",
]

ENCODERS: tuple[type[Encoder], ...] = (
    Heartbeat, SysStatus, ExtendedSysState, Attitude, AttitudeQuaternion, GlobalPositionInt,
    LocalPositionNed, GpsRawInt, VfrHud, HomePosition, BatteryStatus, Altitude, MissionCurrent,
    SystemTime, Odometry, EstimatorStatus, HighresImu, AttitudeTarget, PositionTargetLocalNed, ServoOutputRaw,
    DistanceSensor, AutopilotVersion, ProtocolVersion, OrbitExecutionStatus, Vibration, GpsGlobalOrigin,
    WindCov,
    # in no profile: on request (MAVSDK's set_rate_*, info.subscribe_flight_information)
    ScaledImu, ScaledPressure, ActuatorOutputStatus, FlightInformation,
)
"""In priority order: when a link is over budget, later entries are skipped first."""

TRUTH_ENCODERS: tuple[type[Encoder], ...] = (HilStateQuaternion,)
"""Only where the HAL offers the simulator's truth (``Hal.groundtruth``), and streamed only on
request: a real vehicle has no such message at all (SET_MESSAGE_INTERVAL answers UNSUPPORTED)."""

ENCODER_TOPICS: tuple[str, ...] = tuple(sorted({t for e in ENCODERS for t in e.TOPICS}))


def statustext_messages(severity: int, text: str, chunk_id: int) -> list[Any]:
    """STATUSTEXT frames for one text: one frame up to 50 characters, else MAVLink 2 chunks
    sharing ``chunk_id`` (the last chunk is shorter than 50 characters, or empty, to end it)."""
    raw = text.encode("ascii", errors="replace")
    sev = clamp_int(severity, 0, 7, 6)
    if len(raw) <= 50:
        return [M.MAVLink_statustext_message(sev, raw, 0, 0)]
    chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
    if len(chunks[-1]) == 50:
        chunks.append(b"")
    return [M.MAVLink_statustext_message(sev, c, chunk_id & 0xFFFF, i & 0xFF) for i, c in enumerate(chunks[:255])]
