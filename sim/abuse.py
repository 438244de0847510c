"""Abuse and load against a hovering ``mavfc sil``: a seeded MAVLink frame fuzzer, and the rig that
flies the vehicle while it is fed (shared by ``tests/safety/test_abuse.py`` and ``mavfc bench
--only abuse``).

**What the fuzzer sends** (:class:`FrameFuzzer`). Every message the vehicle handles, the list taken
from the MAVLink module's own handler table (:data:`HANDLED`), plus a share of other dialect
messages (counted as unhandled). Fields are random per type: floats from NaN, ±inf, ±FLT_MAX,
denormals, zero and random magnitudes; integers from their extremes, 0, -1 and random values;
strings of random bytes (not UTF-8, not terminated). Source sysid/compid are random. Frames are
packed by pymavlink (valid CRC) and then, for part of them, corrupted: one bit flipped anywhere
after the start byte (a single-bit error is always caught by the CRC), a CRC byte changed, the
frame truncated, its length byte changed, two frames in one datagram, random garbage before a
frame, or the frame packed as MAVLink 1.

**What it does not send, and why.** A valid frame addressed to us that a well-behaved vehicle
*must* act on would change state legitimately, so such frames are either sent with a target that
is not us (target_system not 0/1: routing must ignore them) or with fields that are invalid by
themselves:

* COMMAND_LONG / COMMAND_INT to us: only the cases of :data:`REFUSED_COMMANDS` (wrong by their
  arguments alone; ``tests/safety/test_refused_changes_nothing.py`` shows each is refused in every
  mode), command ids we do not implement, and the link's own commands (message intervals and
  requests: they change what is streamed, not the vehicle); REQUEST_DATA_STREAM to us freely, for
  the same reason;
* SET_MODE to us: without the custom-mode flag, or with a custom mode that is not a PX4 mode;
* MANUAL_CONTROL and RC_CHANNELS_OVERRIDE: never to us (sticks are an RC source: the RC-loss
  failsafe would rightly act once they stop);
* PARAM_SET to us: an unknown name, or a known name with a NaN/infinite/out-of-range value;
* MISSION_COUNT / MISSION_CLEAR_ALL to us: only with an unknown mission type; MISSION_SET_CURRENT
  to us: only beyond the stored mission; items and requests to us are sent freely (no upload is
  in progress, so an item is answered with an error);
* LOG_ERASE and SETUP_SIGNING: never to us (they erase logs / install a key, by design);
* FILE_TRANSFER_PROTOCOL to us: only read-only or unknown opcodes (writes are a user's right);
* SERIAL_CONTROL (the shell) to us: random bytes, with any ``set`` removed, so no ``param set``.

Offboard setpoints (SET_POSITION_TARGET_*, SET_ATTITUDE_TARGET) go to us with random fields: in
Hold they must be ignored (or refused) whatever they say.
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import shutil
import struct
import subprocess
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.command_map import WIRE_TO_COMMAND
from mavfc.modules.mavlink.handlers import Incoming
from mavfc.modules.mavlink.modes import nav_state_from_px4, split_custom_mode

NAN = math.nan
INF = math.inf
INT32_MAX = 2**31 - 1
HOME = (47.397742, 8.545594, 488.0)
FLT_MAX = 3.4028234663852886e38

# Every message id the MAVLink module dispatches to a handler (derived, not listed by hand).
HANDLED: tuple[int, ...] = tuple(sorted(Incoming(None).table))  # type: ignore[arg-type]
_LOCAL_COMMANDS = tuple(Incoming(None).local_commands)  # type: ignore[arg-type]

# (wire id, name of the case, params 1..7). Every case is wrong by its arguments alone, in every
# mode; home is the SIL default home (HOME) on the ground. Used by the refused-command safety test
# and by the fuzzer.
_LAT, _LON, _HOME_ALT = HOME
REFUSED_COMMANDS: list[tuple[int, str, tuple[float, ...]]] = [
    (400, "arm p1 NaN", (NAN,)),
    (400, "arm p1 inf", (INF,)),
    (400, "arm p1 2", (2.0,)),
    (400, "arm p1 -1", (-1.0,)),
    (400, "arm p1 0.5", (0.5, 21196.0)),
    (176, "mode missing", (1.0, NAN, NAN)),
    (176, "mode inf", (1.0, INF, 0.0)),
    (176, "mode negative", (1.0, -3.0, 0.0)),
    (176, "mode unknown", (1.0, 99.0, 0.0)),
    (176, "mode not custom", (0.0, 4.0, 3.0)),
    (176, "sub mode inf", (1.0, 4.0, INF)),
    (176, "sub mode unknown", (1.0, 4.0, 77.0)),
    (22, "takeoff alt inf", (NAN, NAN, NAN, NAN, NAN, NAN, INF)),
    (22, "takeoff below home", (NAN, NAN, NAN, NAN, NAN, NAN, _HOME_ALT - 5.0)),
    (22, "takeoff too high", (NAN, NAN, NAN, NAN, NAN, NAN, _HOME_ALT + 500.0)),
    (22, "takeoff lat without lon", (NAN, NAN, NAN, NAN, _LAT, NAN, NAN)),
    (22, "takeoff lat out of range", (NAN, NAN, NAN, NAN, 95.0, _LON, NAN)),
    (22, "takeoff yaw inf", (NAN, NAN, NAN, INF, NAN, NAN, NAN)),
    (21, "land lon without lat", (NAN, NAN, NAN, NAN, NAN, _LON, NAN)),
    (21, "land lat out of range", (NAN, NAN, NAN, NAN, 200.0, _LON, NAN)),
    (21, "land alt inf", (NAN, NAN, NAN, NAN, NAN, NAN, INF)),
    (20, "rtl p1 inf", (INF,)),
    (192, "reposition speed negative", (-5.0, 1.0, NAN, NAN, _LAT, _LON, _HOME_ALT + 5)),
    (192, "reposition speed huge", (1000.0, 1.0, NAN, NAN, _LAT, _LON, _HOME_ALT + 5)),
    (192, "reposition flags unknown", (NAN, 7.0, NAN, NAN, _LAT, _LON, _HOME_ALT + 5)),
    (192, "reposition lat without lon", (NAN, 1.0, NAN, NAN, _LAT, NAN, _HOME_ALT + 5)),
    (192, "reposition lon without lat", (NAN, 1.0, NAN, NAN, NAN, _LON, _HOME_ALT + 5)),
    (192, "reposition lat 91", (NAN, 1.0, NAN, NAN, 91.0, _LON, _HOME_ALT + 5)),
    (192, "reposition lon 181", (NAN, 1.0, NAN, NAN, _LAT, 181.0, _HOME_ALT + 5)),
    (192, "reposition 120 km away", (NAN, 1.0, NAN, NAN, _LAT + 1.1, _LON, _HOME_ALT + 5)),
    (192, "reposition alt out of range", (NAN, 1.0, NAN, NAN, _LAT, _LON, _HOME_ALT + 5000)),
    (192, "reposition yaw inf", (NAN, 1.0, NAN, INF, _LAT, _LON, _HOME_ALT + 5)),
    (192, "reposition alt inf", (NAN, 1.0, NAN, NAN, NAN, NAN, INF)),
    (192, "reposition yaw NaN alt 5 km", (NAN, 1.0, NAN, 1.0, NAN, NAN, _HOME_ALT + 5000)),
    (34, "orbit radius 0", (0.0, 2.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit radius 0.5", (-0.5, 2.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit radius 2 km", (2000.0, 2.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit radius inf", (INF, 2.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit speed 0", (10.0, 0.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit speed negative", (10.0, -2.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit speed 100", (10.0, 100.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit speed inf", (10.0, INF, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit yaw behaviour 9", (10.0, 2.0, 9.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit yaw behaviour 0.5", (10.0, 2.0, 0.5, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit yaw by RC", (10.0, 2.0, 4.0, 0.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit turns negative", (10.0, 2.0, 0.0, -1.0, _LAT, _LON, _HOME_ALT + 5)),
    (34, "orbit lat without lon", (10.0, 2.0, 0.0, 0.0, _LAT, NAN, _HOME_ALT + 5)),
    (34, "orbit lat 91", (10.0, 2.0, 0.0, 0.0, 91.0, _LON, _HOME_ALT + 5)),
    (34, "orbit centre 120 km away", (10.0, 2.0, 0.0, 0.0, _LAT + 1.1, _LON, _HOME_ALT + 5)),
    (34, "orbit alt out of range", (10.0, 2.0, 0.0, 0.0, _LAT, _LON, _HOME_ALT + 5000)),
    (34, "orbit alt only out of range", (10.0, 2.0, 0.0, 0.0, NAN, NAN, _HOME_ALT + 5000)),
    (34, "orbit alt inf", (10.0, 2.0, 0.0, 0.0, _LAT, _LON, INF)),
    (178, "speed NaN", (1.0, NAN, -1.0, 0.0)),
    (178, "speed inf", (1.0, INF, -1.0, 0.0)),
    (178, "speed -3", (1.0, -3.0, -1.0, 0.0)),
    (178, "speed 0", (1.0, 0.0, -1.0, 0.0)),
    (178, "speed 100", (1.0, 100.0, -1.0, 0.0)),
    (178, "speed type unknown", (7.0, 3.0, -1.0, 0.0)),
    (178, "speed type climb", (2.0, 3.0, -1.0, 0.0)),
    (178, "throttle 500", (1.0, 3.0, 500.0, 0.0)),
    (178, "relative speed", (1.0, 3.0, -1.0, 1.0)),
    (178, "param4 5", (1.0, 3.0, -1.0, 5.0)),
    (179, "home location missing", (0.0, NAN, NAN, NAN, NAN, NAN, NAN)),
    (179, "home p1 3", (3.0, NAN, NAN, NAN, _LAT, _LON, _HOME_ALT)),
    (179, "home lat 91", (0.0, NAN, NAN, NAN, 91.0, _LON, _HOME_ALT)),
    (179, "home lat without lon", (0.0, NAN, NAN, NAN, _LAT, NAN, _HOME_ALT)),
    (179, "home 180 km away", (0.0, NAN, NAN, NAN, _LAT + 1.6, _LON, _HOME_ALT)),
    (179, "home alt out of range", (0.0, NAN, NAN, NAN, _LAT, _LON, _HOME_ALT + 5000)),
    (179, "home p1 inf", (INF, NAN, NAN, NAN, _LAT, _LON, _HOME_ALT)),
    (300, "mission start beyond", (99.0, 0.0)),
    (300, "mission start negative", (-2.0, 0.0)),
    (300, "mission start fraction", (0.5, 0.0)),
    (300, "mission last before first", (2.0, 1.0)),
    (300, "mission start inf", (INF, 0.0)),
    (224, "current NaN", (NAN,)),
    (224, "current inf", (INF,)),
    (224, "current beyond", (10.0,)),
    (224, "current negative", (-1.0,)),
    (224, "current fraction", (1.5,)),
    (246, "reboot NaN", (NAN,)),
    (246, "reboot 0", (0.0,)),
    (246, "reboot bootloader", (3.0,)),
    (246, "reboot inf", (INF,)),
    (209, "motor 0", (0.0, 0.0, 10.0, 1.0)),
    (209, "motor 5", (5.0, 0.0, 10.0, 1.0)),
    (209, "motor NaN", (NAN, 0.0, 10.0, 1.0)),
    (209, "motor pwm", (1.0, 1.0, 1100.0, 1.0)),
    (209, "motor throttle 150", (1.0, 0.0, 150.0, 1.0)),
    (209, "motor throttle -1", (1.0, 0.0, -1.0, 1.0)),
    (209, "motor timeout 0", (1.0, 0.0, 10.0, 0.0)),
    (209, "motor timeout 10", (1.0, 0.0, 10.0, 10.0)),
    (209, "motor count 4", (1.0, 0.0, 10.0, 1.0, 4.0)),
    (310, "actuator value 2", (2.0, 1.0, NAN, NAN, 1.0)),
    (310, "actuator timeout 0", (0.5, 0.0, NAN, NAN, 1.0)),
    (310, "actuator timeout 10", (0.5, 10.0, NAN, NAN, 1.0)),
    (310, "actuator function 0", (0.5, 1.0, NAN, NAN, 0.0)),
    (310, "actuator servo", (0.5, 1.0, NAN, NAN, 33.0)),
    (310, "actuator value inf", (INF, 1.0, NAN, NAN, 1.0)),
    (241, "calibrate nothing", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    (241, "calibrate two", (1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    (241, "calibrate gyro 2", (2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    (241, "calibrate rc", (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)),
    (241, "calibrate accel 3", (0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0)),
    (241, "calibrate airspeed", (0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)),
    (241, "calibrate inf", (INF, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    (420, "failure unit NaN", (NAN, 1.0, 0.0)),
    (420, "failure unit unknown", (50.0, 1.0, 0.0)),
    (420, "failure optical flow", (5.0, 1.0, 0.0)),
    (420, "failure type unknown", (4.0, 9.0, 0.0)),
    (420, "failure motor stuck", (101.0, 2.0, 0.0)),
    (420, "failure instance -1", (4.0, 1.0, -1.0)),
    (420, "failure instance 99", (4.0, 1.0, 99.0)),
    (420, "failure inf", (INF, 1.0, 0.0)),
]
LOCATED_COMMANDS = {22, 21, 192, 179, 34}


def command_int_form(wire: int, params: tuple[float, ...]) -> tuple[int, tuple[float, ...], int, int, float]:
    """A refused case as COMMAND_INT: degE7 for located commands (frame GLOBAL_INT), raw otherwise
    (frame MISSION). An infinite or out-of-int32 x/y becomes an out-of-range value, NaN the
    "not set" INT32_MAX, so the case stays wrong."""
    p = list(params) + [NAN] * (7 - len(params))
    scale, frame = (1e7, M.MAV_FRAME_GLOBAL_INT) if wire in LOCATED_COMMANDS else (1.0, M.MAV_FRAME_MISSION)

    def to_int(v: float) -> int:
        if math.isnan(v):
            return INT32_MAX
        if math.isinf(v) or abs(v * scale) >= INT32_MAX:
            return INT32_MAX - 1
        return round(v * scale)

    return frame, tuple(p[:4]), to_int(p[4]), to_int(p[5]), p[6]


# --------------------------------------------------------------------------- random fields

_INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "uint8_t_mavlink_version": (0, 255),
               "int16_t": (-32768, 32767), "uint16_t": (0, 65535), "int32_t": (-2**31, 2**31 - 1),
               "uint32_t": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}
_FLOATS = (NAN, INF, -INF, 0.0, -0.0, FLT_MAX, -FLT_MAX, 1e-45, 1e38, -1e38, 1.0, -1.0)
_FTP_READ_ONLY = (0, 1, 2, 3, 4, 5, 14, 15)  # none, terminate, reset, list, open RO, read, CRC32, burst read
_SAFE_MISSION_TYPES = range(3, 255)  # not mission / fence / rally / all
_STATE_CHANGING_LOCAL = (M.MAVLINK_MSG_ID_MANUAL_CONTROL, M.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE,
                         M.MAVLINK_MSG_ID_LOG_ERASE, M.MAVLINK_MSG_ID_SETUP_SIGNING)


class FrameFuzzer:
    """Seeded frames for a vehicle with ``sysid``/``compid`` holding a mission of ``mission_count``
    items. :meth:`frame` returns one datagram (bytes); ``counts`` tallies message types and
    mutations."""

    def __init__(self, seed: int, sysid: int = 1, compid: int = 1, mission_count: int = 0,
                 param_ranges: dict[str, tuple[float, float]] | None = None, unhandled_share: float = 0.1) -> None:
        self.rng = random.Random(seed)
        self.sysid, self.compid = sysid, compid
        self.mission_count = mission_count
        self.param_ranges = dict(param_ranges or {})
        self._param_names = sorted(self.param_ranges)
        self.unhandled_share = unhandled_share
        self._others = tuple(mid for mid in sorted(M.mavlink_map) if mid not in HANDLED)
        self.counts: Counter[str] = Counter()
        self._mav = M.MAVLink(None, 255, 190)

    # ------------------------------------------------------------------ values
    def _float(self) -> float:
        r = self.rng
        if r.random() < 0.5:
            return r.choice(_FLOATS)
        return r.uniform(-1.0, 1.0) * 10.0 ** r.randint(-3, 9)

    def _int(self, t: str) -> int:
        lo, hi = _INT_RANGES[t]
        r = self.rng.random()
        if r < 0.3:
            return self.rng.choice((lo, hi, 0, max(lo, -1), min(hi, 1)))
        return self.rng.randint(lo, hi)

    def _value(self, t: str, n: int) -> Any:
        if t == "char":
            return self.rng.randbytes(self.rng.randint(0, n))
        if n and t in ("uint8_t", "int8_t"):
            data = self.rng.randbytes(n)
            return list(data) if t == "uint8_t" else [b - 256 if b > 127 else b for b in data]
        one = self._float if t in ("float", "double") else (lambda: self._int(t))
        return [one() for _ in range(n)] if n else one()

    def random_message(self, mid: int) -> Any:
        cls = M.mavlink_map[mid]
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        args = [self._value(t, lengths[name]) for name, t in zip(cls.fieldnames, cls.fieldtypes, strict=True)]
        return cls(*args)

    def _not_us(self) -> int:
        return self.rng.choice([s for s in (2, 3, 42, 200, 254, 255) if s != self.sysid])

    # ------------------------------------------------------------------ the policy (module docstring)
    def _aim(self, msg: Any) -> Any:
        """Leave the frame as it is, point it elsewhere, or make it invalid by itself (see the docstring)."""
        mid = msg.get_msgId()
        r = self.rng
        to_us = r.random() < 0.6
        if hasattr(msg, "target_system") and (mid in _STATE_CHANGING_LOCAL or not to_us):
            msg.target_system = self._not_us()
            return msg
        if mid == M.MAVLINK_MSG_ID_MANUAL_CONTROL:
            msg.target = self._not_us()
            return msg
        if hasattr(msg, "target_system"):
            msg.target_system = r.choice((0, self.sysid))
            if hasattr(msg, "target_component"):
                msg.target_component = r.choice((0, self.compid, msg.target_component))
        if mid in (M.MAVLINK_MSG_ID_COMMAND_LONG, M.MAVLINK_MSG_ID_COMMAND_INT):
            return self._command(msg)
        if mid == M.MAVLINK_MSG_ID_SET_MODE:
            if r.random() < 0.5:
                msg.base_mode &= ~M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            else:
                msg.base_mode |= M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                msg.custom_mode = (r.randint(9, 255) << 16) | (r.randint(0, 255) << 24) | r.randint(0, 0xFFFF)
            main, sub = split_custom_mode(msg.custom_mode)
            assert not msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED or nav_state_from_px4(main, sub) is None
        elif mid == M.MAVLINK_MSG_ID_PARAM_SET:
            self._param_set(msg)
        elif mid in (M.MAVLINK_MSG_ID_MISSION_COUNT, M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL):
            msg.mission_type = r.choice(_SAFE_MISSION_TYPES)
        elif mid == M.MAVLINK_MSG_ID_MISSION_SET_CURRENT:
            msg.seq = r.randint(self.mission_count, 65535)
        elif mid == M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL:
            payload = bytearray(msg.payload)
            payload[3] = r.choice(_FTP_READ_ONLY + tuple(range(16, 128)) + tuple(range(130, 256)))
            msg.payload = list(payload)
        elif mid == M.MAVLINK_MSG_ID_SERIAL_CONTROL:
            data = bytes(msg.data).replace(b"set", b"s_t").replace(b"SET", b"S_T")
            msg.data = list(data) + [0] * (70 - len(data))
        return msg

    def _command(self, msg: Any) -> Any:
        r = self.rng
        kind = r.random()
        if kind < 0.5:  # a case refused by its arguments
            wire, _, params = r.choice(REFUSED_COMMANDS)
            if msg.get_msgId() == M.MAVLINK_MSG_ID_COMMAND_LONG:
                p = list(params) + [NAN] * (7 - len(params))
                return M.MAVLink_command_long_message(msg.target_system, msg.target_component, wire,
                                                      msg.confirmation, *p)
            frame, p4, x, y, z = command_int_form(wire, params)
            return M.MAVLink_command_int_message(msg.target_system, msg.target_component, frame, wire, 0, 0, *p4,
                                                 x, y, z)
        if kind < 0.8:  # an id we do not implement (random fields)
            while msg.command in WIRE_TO_COMMAND or msg.command in _LOCAL_COMMANDS:
                msg.command = r.randint(0, 65535)
            return msg
        msg.command = r.choice(_LOCAL_COMMANDS)  # link business, random arguments
        return msg

    def _param_set(self, msg: Any) -> None:
        r = self.rng
        if not self._param_names or r.random() < 0.4:
            msg.param_id = b"ZZ" + r.randbytes(r.randint(0, 14))
            return
        name = r.choice(self._param_names)
        lo, hi = self.param_ranges[name]
        msg.param_id = name.encode()
        msg.param_type = M.MAV_PARAM_TYPE_REAL32
        msg.param_value = r.choice((NAN, INF, -INF, hi + abs(hi) + 1.0, lo - abs(lo) - 1.0))

    # ------------------------------------------------------------------ frames and mutations
    def message(self) -> Any:
        r = self.rng
        mid = r.choice(self._others) if r.random() < self.unhandled_share else r.choice(HANDLED)
        return self._aim(self.random_message(mid))

    def frame(self) -> bytes:
        r = self.rng
        msg = self.message()
        mav = self._mav
        mav.srcSystem, mav.srcComponent = r.randint(0, 255), r.randint(0, 255)
        mav.seq = r.randint(0, 255)
        v1 = r.random() < 0.05 and msg.get_msgId() < 256
        try:
            buf = bytearray(msg.pack(mav, force_mavlink1=v1))
        except (struct.error, OverflowError, ValueError, TypeError):
            self.counts["unpackable"] += 1
            return b""
        self.counts[msg.get_type()] += 1
        k = r.random()
        if k < 0.55:
            kind = "mavlink1" if v1 else "valid"
        elif k < 0.70:
            i = r.randrange(1, len(buf))
            buf[i] ^= 1 << r.randrange(8)
            kind = "bit flip"
        elif k < 0.75:
            buf[-1 - r.randrange(2)] ^= r.randint(1, 255)
            kind = "bad crc"
        elif k < 0.85:
            buf = buf[:r.randrange(1, len(buf))]
            kind = "truncated"
        elif k < 0.90:
            buf[1] = r.choice([x for x in (0, 1, buf[1] + 1, max(buf[1] - 1, 0), 255) if x != buf[1]]) & 0xFF
            kind = "wrong length"
        elif k < 0.95:
            buf = bytearray(r.randbytes(r.randint(1, 40))) + buf
            kind = "garbage first"
        else:
            other = self.message()
            try:
                buf += other.pack(mav)
            except (struct.error, OverflowError, ValueError, TypeError):
                pass
            kind = "two frames"
        self.counts["mutation: " + kind] += 1
        return bytes(buf)

    def frames(self, n: int) -> list[bytes]:
        out = []
        while len(out) < n:
            f = self.frame()
            if f:
                out.append(f)
        return out


# --------------------------------------------------------------------------- serial


@contextlib.contextmanager
def socat_pair(directory: Path) -> Iterator[tuple[str, int] | None]:
    """A socat pty pair: (the vehicle's device path, the ground side's raw non-blocking fd), or
    None when socat is not installed (``apt-get install -y socat``)."""
    exe = shutil.which("socat")
    if exe is None:
        yield None
        return
    a, b = directory / "ttyVehicle", directory / "ttyGround"
    proc = subprocess.Popen([exe, f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    fd = -1
    try:
        deadline = time.monotonic() + 5.0
        while not (a.exists() and b.exists()):
            if time.monotonic() > deadline or proc.poll() is not None:
                yield None
                return
            time.sleep(0.01)
        import termios
        import tty

        fd = os.open(b, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(fd, termios.TCSANOW)
        yield str(a), fd
    finally:
        if fd >= 0:
            os.close(fd)
        proc.terminate()
        proc.wait(timeout=5)


class SerialFeeder:
    """Writes datagrams into the ground side of a pty without blocking (what does not fit waits for
    the next call), and reads back and discards what the vehicle sends."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.pending = bytearray()
        self.bytes_out = self.bytes_in = 0

    def push(self, data: bytes) -> None:
        self.pending += data
        self.flush()

    def flush(self) -> None:
        while self.pending:
            try:
                n = os.write(self.fd, self.pending[:4096])
            except (BlockingIOError, InterruptedError):
                break
            self.bytes_out += n
            del self.pending[:n]
        while True:
            try:
                got = os.read(self.fd, 65536)
            except (BlockingIOError, OSError):
                break
            if not got:
                break
            self.bytes_in += len(got)


