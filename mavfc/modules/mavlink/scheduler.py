"""Per-link stream scheduling: the default rate profiles and the scheduler that decides which
encoder's message is due on a link (SET_MESSAGE_INTERVAL changes it). Rates are on the wall clock,
because they are for the peer. The encoders themselves are in :mod:`streams`."""

from __future__ import annotations

from collections.abc import Iterable, Iterator

from mavfc.modules.mavlink.streams import ENCODERS, TRUTH_ENCODERS

# --------------------------------------------------------------------------- default rates (Hz)

_ID = {e.__name__: e.MSG_ID for e in ENCODERS}
# HIL_STATE_QUATERNION (ground truth) is in no profile: it goes out only when a client asks.

PROFILES: dict[str, dict[int, float]] = {
    # GCS link (PX4 "Normal"): what QGroundControl needs, since it never asks.
    "normal": {
        _ID["Heartbeat"]: 1, _ID["SysStatus"]: 1, _ID["ExtendedSysState"]: 1, _ID["Attitude"]: 15,
        _ID["AttitudeQuaternion"]: 10, _ID["GlobalPositionInt"]: 5, _ID["LocalPositionNed"]: 1,
        _ID["GpsRawInt"]: 1, _ID["VfrHud"]: 4, _ID["HomePosition"]: 0.5, _ID["BatteryStatus"]: 0.5,
        _ID["Altitude"]: 1, _ID["MissionCurrent"]: 1, _ID["SystemTime"]: 1, _ID["HighresImu"]: 1,
        _ID["AttitudeTarget"]: 2, _ID["PositionTargetLocalNed"]: 1.5, _ID["ServoOutputRaw"]: 1,
        _ID["EstimatorStatus"]: 0.5, _ID["OrbitExecutionStatus"]: 2, _ID["DistanceSensor"]: 0.5,
        _ID["Vibration"]: 0.1, _ID["GpsGlobalOrigin"]: 0.1, _ID["WindCov"]: 0.5,
    },
    # API / offboard link (PX4 "Onboard"): high rates for MAVSDK scripts.
    "onboard": {
        _ID["Heartbeat"]: 1, _ID["SysStatus"]: 5, _ID["ExtendedSysState"]: 5, _ID["Attitude"]: 100,
        _ID["AttitudeQuaternion"]: 50, _ID["GlobalPositionInt"]: 50, _ID["LocalPositionNed"]: 30,
        _ID["GpsRawInt"]: 5, _ID["VfrHud"]: 10, _ID["HomePosition"]: 0.5, _ID["BatteryStatus"]: 0.5,
        _ID["Altitude"]: 10, _ID["MissionCurrent"]: 1, _ID["SystemTime"]: 1, _ID["HighresImu"]: 50,
        _ID["AttitudeTarget"]: 10, _ID["PositionTargetLocalNed"]: 10, _ID["ServoOutputRaw"]: 10,
        _ID["Odometry"]: 30, _ID["EstimatorStatus"]: 1, _ID["OrbitExecutionStatus"]: 5, _ID["DistanceSensor"]: 10,
        # MAVSDK's telemetry.scaled_pressure() has no rate setter: only a streamed message reaches it
        _ID["ScaledPressure"]: 1, _ID["Vibration"]: 0.5, _ID["GpsGlobalOrigin"]: 0.1,
        _ID["WindCov"]: 0.5,  # MAVSDK's telemetry.wind() has no rate setter either
    },
    # Telemetry radio: the essentials at low rates (about 600 B/s of a 4.6 kB/s budget at 57600).
    "serial": {
        _ID["Heartbeat"]: 1, _ID["SysStatus"]: 1, _ID["ExtendedSysState"]: 1, _ID["Attitude"]: 4,
        _ID["GlobalPositionInt"]: 2, _ID["LocalPositionNed"]: 0.5, _ID["GpsRawInt"]: 1, _ID["VfrHud"]: 2,
        _ID["HomePosition"]: 0.5, _ID["BatteryStatus"]: 0.5, _ID["Altitude"]: 0.5, _ID["MissionCurrent"]: 1,
        _ID["SystemTime"]: 0.2, _ID["ServoOutputRaw"]: 0.5,
    },
}
PRIORITY: dict[int, int] = {e.MSG_ID: i for i, e in enumerate(ENCODERS + TRUTH_ENCODERS)}


class StreamEntry:
    """One message on one link. The interval in force is, most specific first: the client's own
    SET_MESSAGE_INTERVAL (``explicit``), else a REQUEST_DATA_STREAM group rate (``group_us``), else
    the profile default. So MAVProxy re-sending its data-stream request every 15 s never undoes a
    per-message interval that a client (MAVSDK, a script) set on the same link."""

    __slots__ = ("msg_id", "interval_us", "default_us", "next_us", "group_us", "explicit")

    def __init__(self, msg_id: int, interval_us: int, default_us: int, next_us: int) -> None:
        self.msg_id = msg_id
        self.interval_us = interval_us  # <= 0: stopped
        self.default_us = default_us  # 0: not in the profile (off by default)
        self.next_us = next_us
        self.group_us: int | None = None  # REQUEST_DATA_STREAM rate; 0 = stopped; None = never asked
        self.explicit = False  # interval_us came from SET_MESSAGE_INTERVAL

    def fallback_us(self) -> int:
        """The interval when no explicit SET_MESSAGE_INTERVAL applies."""
        return self.default_us if self.group_us is None else self.group_us


class StreamScheduler:
    """Per-link message intervals, in priority order (wall time: rates are for the peer)."""

    def __init__(self, rates_hz: dict[int, float], now_us: int, streamable: set[int]) -> None:
        self.streamable = streamable
        self._entries: dict[int, StreamEntry] = {}
        for i, (mid, hz) in enumerate(sorted(rates_hz.items(), key=lambda kv: PRIORITY.get(kv[0], 99))):
            iv = int(1e6 / hz) if hz > 0 else 0
            # Stagger the first sends by 1 ms each so the streams do not all fall on one run.
            self._entries[mid] = StreamEntry(mid, iv, iv, now_us + 1000 * i)
        self._order: list[StreamEntry] = []
        self._sort()

    def _sort(self) -> None:
        self._order = sorted(self._entries.values(), key=lambda e: PRIORITY.get(e.msg_id, 99))

    def interval_us(self, msg_id: int) -> int:
        """Current interval; -1 when the message is not streamed (MESSAGE_INTERVAL semantics)."""
        e = self._entries.get(msg_id)
        return e.interval_us if e is not None and e.interval_us > 0 else -1

    def _entry(self, msg_id: int, now_us: int) -> StreamEntry:
        e = self._entries.get(msg_id)
        if e is None:
            e = self._entries[msg_id] = StreamEntry(msg_id, 0, 0, now_us)
            self._sort()
        return e

    def set_interval(self, msg_id: int, interval_us: int, now_us: int) -> bool:
        """SET_MESSAGE_INTERVAL: -1 stops, 0 restores the default (the data-stream group rate if
        one was requested on this link, else the profile's), > 0 sets. False if unknown id."""
        if msg_id not in self.streamable:
            return False
        e = self._entry(msg_id, now_us)
        if interval_us == 0:
            e.explicit = False
            e.interval_us = e.fallback_us()
        elif interval_us < 0:
            e.explicit = True
            e.interval_us = 0
        else:
            e.explicit = True
            e.interval_us = int(interval_us)
        e.next_us = now_us
        return True

    def set_group_interval(self, msg_ids: Iterable[int], interval_us: int, now_us: int) -> list[int]:
        """REQUEST_DATA_STREAM for a group of messages: ``interval_us`` > 0 sets, 0 stops. Messages
        a client set one by one (SET_MESSAGE_INTERVAL) keep their interval; ids this link cannot
        stream are skipped. Re-asking for the rate already in force changes nothing (MAVProxy
        repeats its request every 15 s: the streams keep their phase). Returns the ids applied."""
        iv = max(0, int(interval_us))
        applied: list[int] = []
        changed: list[StreamEntry] = []
        for mid in msg_ids:
            if mid not in self.streamable:
                continue
            e = self._entry(mid, now_us)
            e.group_us = iv
            applied.append(mid)
            if not e.explicit and e.interval_us != iv:
                e.interval_us = iv
                changed.append(e)
        # Spread the group's first sends over one interval: all due at once, they would come out
        # as one burst per period, which a radio's byte budget cannot take in one run.
        for k, e in enumerate(changed):
            e.next_us = now_us + (iv * k) // len(changed)
        return applied

    def force(self, msg_id: int, now_us: int) -> None:
        """Send this message on the next run (state changed), whatever its interval."""
        e = self._entries.get(msg_id)
        if e is not None and e.interval_us > 0:
            e.next_us = min(e.next_us, now_us)

    def due(self, now_us: int) -> Iterator[StreamEntry]:
        for e in self._order:
            if e.interval_us > 0 and now_us >= e.next_us:
                yield e

    @staticmethod
    def mark_sent(e: StreamEntry, now_us: int) -> None:
        e.next_us += e.interval_us
        if e.next_us <= now_us:  # fell behind (budget, pause): no burst to catch up
            e.next_us = now_us + e.interval_us
