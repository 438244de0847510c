"""REQUEST_DATA_STREAM (66): the deprecated, ArduPilot-era way to ask for telemetry by group.

Why a PX4-like vehicle answers it at all: PX4 stopped handling it years ago (its receiver no longer
dispatches message 66), but MAVProxy sends ``REQUEST_DATA_STREAM(MAV_DATA_STREAM_ALL, streamrate,
start)`` on every link at connect and again every 15 s (``streamrate`` 4 Hz by default, ``-1`` =
do not ask), and DroneKit and older ground stations send it too. Ignoring it, as PX4 does, leaves
``set streamrate`` without effect, which is what MAVProxy users trip on with PX4: they lower it to
spare a radio link and nothing changes. So we do what ArduPilot's ``handle_request_data_stream``
does, on our own messages:

- Each ``MAV_DATA_STREAM`` id names a group (:data:`GROUPS`), modelled on ArduPilot's SRx_ groups
  with our PX4 messages in the nearest place (ESTIMATOR_STATUS where ArduPilot has
  EKF_STATUS_REPORT, HIGHRES_IMU and SCALED_IMU for RAW_IMU, beside SCALED_PRESSURE as ArduPilot has it,
  ATTITUDE_QUATERNION beside ATTITUDE). ALL is every
  group. HEARTBEAT is in none (it is never stopped), nor are the messages ArduPilot has no group
  for (HOME_POSITION, ODOMETRY, ORBIT_EXECUTION_STATUS, the version messages, simulator truth):
  they keep their profile rates.
- ``start_stop`` 1 sets every message of the group, on the link the request came from only, to
  ``req_message_rate`` Hz (lower or higher than the profile: MAVProxy users lower it for radios);
  ``start_stop`` 0, or a rate of 0 (as ArduPilot, which treats it as "stop"), stops the group.
  Other ``start_stop`` values are ignored, as ArduPilot does.
- It never overrides what SET_MESSAGE_INTERVAL set for one message on that link (the most specific
  request wins; see :class:`~mavfc.modules.mavlink.scheduler.StreamEntry`), and rates above
  :data:`MAX_RATE_HZ` are capped there. The link's byte budget still applies on top, in priority
  order, so no request can overrun a radio or starve HEARTBEAT.
- A link that never sends it keeps its PX4 profile exactly (QGroundControl, MAVSDK).

There is no acknowledgement in the protocol. DATA_STREAM (67), the deprecated reply, is not sent:
ArduPilot does not send it, MAVProxy and DroneKit do not wait for it, and the messages themselves
arriving is the answer. Bad input (unknown stream id, odd ``start_stop``) changes nothing and gets
a rate-limited STATUSTEXT warning, the only error channel this message has; a request addressed to
another system or component is ignored as MAVLink routing requires.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import Link

MAX_RATE_HZ = 50
"""The highest rate a data-stream request sets (ArduPilot documents its SRx_ rates as 0..50 Hz).
Half the module's 100 Hz run rate, so it is delivered evenly; SET_MESSAGE_INTERVAL can ask for the
same or more, one message at a time."""

GROUPS: dict[int, tuple[int, ...]] = {
    M.MAV_DATA_STREAM_RAW_SENSORS: (M.MAVLINK_MSG_ID_HIGHRES_IMU, M.MAVLINK_MSG_ID_SCALED_IMU,
                                   M.MAVLINK_MSG_ID_SCALED_PRESSURE),
    M.MAV_DATA_STREAM_EXTENDED_STATUS: (
        M.MAVLINK_MSG_ID_SYS_STATUS, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_GPS_RAW_INT,
        M.MAVLINK_MSG_ID_MISSION_CURRENT, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED),
    M.MAV_DATA_STREAM_RC_CHANNELS: (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,),
    M.MAV_DATA_STREAM_RAW_CONTROLLER: (M.MAVLINK_MSG_ID_ATTITUDE_TARGET,),
    M.MAV_DATA_STREAM_POSITION: (
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_ALTITUDE),
    M.MAV_DATA_STREAM_EXTRA1: (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
    M.MAV_DATA_STREAM_EXTRA2: (M.MAVLINK_MSG_ID_VFR_HUD,),
    M.MAV_DATA_STREAM_EXTRA3: (
        M.MAVLINK_MSG_ID_SYSTEM_TIME, M.MAVLINK_MSG_ID_BATTERY_STATUS, M.MAVLINK_MSG_ID_DISTANCE_SENSOR,
        M.MAVLINK_MSG_ID_ESTIMATOR_STATUS),
}
"""MAV_DATA_STREAM id -> the messages it sets (ArduPilot's groups, our messages)."""

GROUPS[M.MAV_DATA_STREAM_ALL] = tuple(mid for ids in GROUPS.values() for mid in ids)

_NAMES = {i: M.enums["MAV_DATA_STREAM"][i].name for i in GROUPS}


class Host(Protocol):
    """What this needs from the module (a subset of ``handlers.Host``)."""

    def stream_set_group(self, link: Link, msg_ids: tuple[int, ...], interval_us: int) -> list[int]: ...
    def reject(self, key: str, text: str) -> None: ...


class DataStreamRequests:
    """The REQUEST_DATA_STREAM handler; ``for_us`` is the handlers' target check."""

    def __init__(self, host: Host, for_us: Callable[[int, int | None], bool]) -> None:
        self.h = host
        self._for_us = for_us
        self.applied = 0  # requests that set or stopped a group
        self.refused = 0  # requests that changed nothing (bad stream id, start_stop)

    def on_request_data_stream(self, link: Link, msg: Any) -> None:
        if not self._for_us(msg.target_system, msg.target_component):
            return
        sid, start, hz = int(msg.req_stream_id), int(msg.start_stop), int(msg.req_message_rate)
        ids = GROUPS.get(sid)
        if ids is None:
            self.refused += 1
            self.h.reject("data_stream_id", f"REQUEST_DATA_STREAM: no stream {sid}; use SET_MESSAGE_INTERVAL")
            return
        if start not in (0, 1):
            self.refused += 1
            self.h.reject("data_stream_start", f"REQUEST_DATA_STREAM: start_stop {start} is neither 0 nor 1")
            return
        if start == 0 or hz <= 0:
            interval_us = 0
        else:
            if hz > MAX_RATE_HZ:
                self.h.reject("data_stream_rate", f"REQUEST_DATA_STREAM {_NAMES[sid]}: {hz} Hz capped at "
                              f"{MAX_RATE_HZ} Hz")
                hz = MAX_RATE_HZ
            interval_us = 1_000_000 // hz
        self.h.stream_set_group(link, ids, interval_us)
        self.applied += 1
