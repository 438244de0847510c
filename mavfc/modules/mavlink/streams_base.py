"""The encoder framework the telemetry streams share: the context an encoder reads, the base class,
and the integer clamping every wire field goes through (see :mod:`streams` for the overview).

Every integer is clamped to its field's range before packing: a NaN or absurd estimate must
produce a valid (if "unknown") field, never a ``struct.error`` in the middle of a run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from mavfc.clock import Clock
from mavfc.mavlink_dialect import mavlink

M = mavlink
NAN = math.nan
INT32_MAX = 2**31 - 1

# AUTOPILOT_VERSION capabilities PX4 advertises and we implement (contract section 8).
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)


def clamp_int(v: float, lo: int, hi: int, invalid: int | None = None) -> int:
    """Round to an int inside [lo, hi]; NaN/inf become ``invalid`` (or lo)."""
    if not math.isfinite(v):
        return lo if invalid is None else invalid
    i = int(round(v))
    return lo if i < lo else hi if i > hi else i


def fresh(msg: Any, now_us: int, max_age_us: int) -> bool:
    return msg is not None and now_us - msg.timestamp_us <= max_age_us


@dataclass
class Identity:
    """What AUTOPILOT_VERSION says about us."""

    flight_sw_version: int = (1 << 24) | (15 << 16) | (0 << 8) | 255  # PX4-compatible 1.15.0 official
    custom_version: tuple[int, int, int] = (0, 1, 0)  # mavfc major, minor, patch -> bytes [2], [1], [0]
    vendor_id: int = 0
    product_id: int = 0
    uid: int = 0x6D61766663000000  # "mavfc" + sysid in the low byte
    # the board's own unique id (:mod:`mavfc.app.board_id`): b"" = none (the simulator), then the
    # fixed ``uid`` above is sent and uid2 is zero, as PX4 SITL does
    hardware_uid: bytes = b""


class StreamContext:
    """Everything an encoder may read: latest topic values, the clocks, our identity."""

    def __init__(self, subs: dict[str, Any], clock: Clock, unix_clock: Clock | None, sysid: int,
                 compid: int, identity: Identity, extra_capabilities: int = 0,
                 comm_stats: Callable[[], tuple[int, int]] | None = None,
                 groundtruth: Callable[[], Any] | None = None) -> None:
        self._subs = subs
        self.clock = clock
        self.unix_clock = unix_clock
        self.sysid = sysid
        self.compid = compid
        self.identity = identity
        self.extra_capabilities = extra_capabilities
        self.comm_stats = comm_stats or (lambda: (0, 0))
        self.mission: Any = None  # the mission protocol object, for optional hooks
        # the HAL's simulator truth (``Hal.groundtruth``): None on a vehicle, so no truth stream exists
        self.groundtruth = groundtruth
        self.metadata: Any = None  # the component metadata files (metadata.MetadataFiles), when served

    def latest(self, topic: str) -> Any:
        return self._subs[topic].latest()

    def now_us(self) -> int:
        return self.clock.now_us()

    def boot_ms(self) -> int:
        return (self.clock.now_us() // 1000) & 0xFFFFFFFF


class Encoder:
    """Build one outgoing message from the bus. Subclasses set MSG_ID and implement build()."""

    MSG_ID: ClassVar[int] = -1
    TOPICS: ClassVar[tuple[str, ...]] = ()

    def __init__(self, ctx: StreamContext) -> None:
        self.ctx = ctx

    def build(self) -> Any:
        raise NotImplementedError

    def change_key(self) -> Any:
        """A value that, when it changes, makes the message go out at once (None: rate only)."""
        return None
