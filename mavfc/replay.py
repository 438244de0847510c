"""``mavfc replay LOG``: a flight log's recorded inputs through the estimator and the controllers again.

What is replayed. A log recorded with the debug profile (``SDLOG_PROFILE`` bit 8, with bit 2 for
loop-rate samples, e.g. 11) holds, besides PX4's topics, every input of the estimator and the
control chain in full precision (:data:`mavfc.log.topics.REPLAY_TOPICS`, ULog topics ``mavfc_*``):
the sensors (``sensor_imu``, ``sensor_mag``, ``sensor_baro``, ``sensor_gps``), the commander's
and land detector's outputs (``vehicle_status``, ``vehicle_control_mode``, ``home_position``,
``vehicle_land_detected``), the outside inputs (``pilot_setpoint``, ``manual_control_setpoint``,
``offboard_setpoint``) and the navigator's ``trajectory_setpoint`` (used in the AUTO modes only).
Those are published again on a fresh bus, on a lockstep clock set to the log's timestamps, into
the estimator (``--feedback``: ``eskf`` or ``madgwick``), the flight-mode manager, the position,
attitude and rate controllers and the mixer; a logger writes the new log.

Why bit-identical. The records are the exact doubles the flight's modules saw, each published at
the tick it was published in the flight (a scheduled producer's sample at its own timestamp,
before the inner loop; an outside input at the first tick after it: the MAVLink module and the
pilot publish after the inner loop ran), the modules are the same classes in the same order, and
the parameters are the flight's. ULog stores parameters as float32, so a logged value equal to
float32(the default) is taken as the default itself (the exact double), and any other value as the
shortest decimal that rounds to it (3.2 is logged as 3.2000000476837158 and replays as 3.2): exact
for every value a person or a config file sets with up to 7 significant digits. ``--param``
overrides are applied after that, so a replay with other gains or another strategy
(``MC_ATT_CTRL``, ``MPC_POS_CTRL``...) differs only by them.

Pure mavfc: no simulator import; the log is read by the small sequential ULog reader below (the
order of messages in the file is needed, which pyulog does not keep).
"""

from __future__ import annotations

import bisect
import math
import shutil
import struct
import tempfile
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.log import topics
from mavfc.log.ulog import BASIC_TYPES, MAGIC
from mavfc.loop import Autopilot
from mavfc.modules.base import Module
from mavfc.msgs import TOPICS, NavState

FEEDBACKS = ("estimator", "eskf", "madgwick")
_AUTO = {NavState.AUTO_MISSION, NavState.AUTO_LOITER, NavState.AUTO_RTL, NavState.AUTO_TAKEOFF,
         NavState.AUTO_LAND, NavState.AUTO_DESCEND,
         NavState.ORBIT, NavState.AUTO_FOLLOW_TARGET}  # the navigator's modes: their setpoints are logged


class ReplayError(Exception):
    """The log cannot be replayed (and why, for a person)."""


# --------------------------------------------------------------------------- reading the log


@dataclass
class RecordedLog:
    start_us: int
    params: dict[str, float]  # initial values (float32 / int32 as stored)
    param_is_int: dict[str, bool]
    # (file order) ("data", bus_topic, record) | ("param", name, value) | ("ptime", "", time of a change)
    events: list[tuple[str, str, Any]] = field(default_factory=list)


def _decoder(bus_topic: str, fmt_fields: list[tuple[str, int, str]]) -> tuple[struct.Struct, Any]:
    """struct + values -> record, checked against the bus type (a log from another version of
    mavfc whose record fields changed is refused, not misread)."""
    cls = TOPICS[bus_topic]
    want = topics.replay_fields(bus_topic)
    got = [(("timestamp_us" if n == "timestamp" else n), t, c) for t, c, n in fmt_fields]
    if got != want:
        raise ReplayError(f"{topics.REPLAY_PREFIX}{bus_topic}: fields differ from this mavfc's {cls.__name__}")
    hints = typing.get_type_hints(cls)
    st = struct.Struct("<" + "".join(f"{c}{BASIC_TYPES[t]}" if c > 1 else BASIC_TYPES[t] for t, c, _ in fmt_fields))
    plan = []
    for name, _t, count in want:
        h = hints[name]
        conv = h if isinstance(h, type) and issubclass(h, IntEnum) else None
        plan.append((count, conv))

    def build(raw: bytes) -> Any:
        vals = st.unpack_from(raw)
        out, i = [], 0
        for count, conv in plan:
            if count > 1:
                out.append(tuple(vals[i:i + count]))
            else:
                v = vals[i]
                out.append(conv(v) if conv is not None else v)
            i += count
        return cls(*out)

    return st, build


def read_log(path: Path | str) -> RecordedLog:
    data = Path(path).read_bytes()
    if data[:7] != MAGIC:
        raise ReplayError(f"{path}: not a ULog file")
    start_us = struct.unpack_from("<Q", data, 8)[0]
    log = RecordedLog(start_us, {}, {})
    formats: dict[str, list[tuple[str, int, str]]] = {}
    subs: dict[int, tuple[str, Any]] = {}
    in_data = False
    pos = 16
    n = len(data)
    while pos + 3 <= n:
        size, kind = struct.unpack_from("<HB", data, pos)
        body = data[pos + 3:pos + 3 + size]
        pos += 3 + size
        if len(body) < size:
            break  # cut short mid-write: everything before it is still good
        k = chr(kind)
        if k == "F":
            name, _, rest = body.decode("ascii", "replace").partition(":")
            flds = []
            for part in rest.split(";"):
                if not part:
                    continue
                t, fname = part.split()
                count = 1
                if "[" in t:
                    t, c = t[:-1].split("[")
                    count = int(c)
                flds.append((t, count, fname))
            formats[name] = flds
        elif k == "A":
            in_data = True
            msg_id = struct.unpack_from("<H", body, 1)[0]
            name = body[3:].decode("ascii", "replace")
            if name == topics.PARAM_TIME.ulog_name:
                subs[msg_id] = ("", lambda raw: struct.unpack_from("<Q", raw)[0])
            elif name.startswith(topics.REPLAY_PREFIX):
                bus = name[len(topics.REPLAY_PREFIX):]
                if bus in topics.REPLAY_TOPICS and name in formats:
                    subs[msg_id] = (bus, _decoder(bus, formats[name])[1])
        elif k == "D":
            in_data = True
            msg_id = struct.unpack_from("<H", body)[0]
            sub = subs.get(msg_id)
            if sub is not None:
                log.events.append(("data", sub[0], sub[1](body[2:])) if sub[0] else ("ptime", "", sub[1](body[2:])))
        elif k == "P":
            klen = body[0]
            ptype, pname = body[1:1 + klen].decode("ascii").split(" ", 1)
            raw = body[1 + klen:]
            is_int = ptype == "int32_t"
            value = struct.unpack_from("<i" if is_int else "<f", raw)[0]
            if in_data:
                log.events.append(("param", pname, value))
            else:
                log.params[pname] = value
                log.param_is_int[pname] = is_int
    if not any(e[1] == "sensor_imu" for e in log.events if e[0] == "data"):
        raise ReplayError(f"{path}: no {topics.REPLAY_PREFIX}sensor_imu samples: record the flight with the "
                          "debug profile at the loop rate (SDLOG_PROFILE 11) and from boot (SDLOG_MODE 1)")
    return log


# --------------------------------------------------------------------------- replaying


def _f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def shortest_double(v32: float) -> float:
    """The shortest decimal that rounds to this float32: the value a person or a config set
    (3.2 logged as 3.2000000476837158 is 3.2 again)."""
    for digits in range(1, 10):
        d = float(f"{v32:.{digits}g}")
        if _f32(d) == v32:
            return d
    return v32


def flight_params(log: RecordedLog, reg: Any) -> dict[str, float]:
    """The flight's parameters as exact as the log allows (see the module docstring)."""
    out: dict[str, float] = {}
    for name, v in log.params.items():
        if name not in reg:
            continue
        decl = reg.declaration(name)
        cur = reg.get(name)
        if decl.is_int:
            if int(v) != int(cur):
                out[name] = int(v)
        elif not (v == _f32(cur) or (math.isnan(v) and math.isnan(cur))):
            out[name] = shortest_double(float(v))
    return out


def replay_modules(feedback: str) -> list[type[Module]]:
    """The estimator and the control chain, in the flight stack's order (``stack.flight_modules``)."""
    from mavfc.modules.ahrs import AhrsModule
    from mavfc.modules.att_control import AttControlModule
    from mavfc.modules.ekf import EkfModule
    from mavfc.modules.flight_mode_manager import FlightModeManagerModule
    from mavfc.modules.mixer import MixerModule
    from mavfc.modules.pos_control import PosControlModule
    from mavfc.modules.position_estimator import PositionEstimatorModule
    from mavfc.modules.rate_control import RateControlModule
    from mavfc.stack import ESTIMATOR

    est = ESTIMATOR if feedback == "estimator" else feedback
    if est == "eskf":
        mods: list[type[Module]] = [EkfModule]
    elif est == "madgwick":
        mods = [AhrsModule, PositionEstimatorModule]
    else:
        raise ReplayError(f"--feedback must be one of {FEEDBACKS} (replay has no truth source), got {feedback!r}")
    return [*mods, FlightModeManagerModule, PosControlModule, AttControlModule, RateControlModule, MixerModule]


@dataclass
class ReplayResult:
    out: Path
    ticks: int
    params_applied: dict[str, float]
    module_errors: dict[str, int]


def _close(ap: Autopilot) -> None:
    for m in ap.modules:
        close = getattr(m, "close", None)
        if close is not None:
            close()


def _schedule(log: RecordedLog) -> tuple[list[int], list[list[tuple[str, str, Any]]]]:
    """Tick times (the IMU samples) and, per tick, what to publish / set before its inner loop."""
    ticks = sorted({rec.timestamp_us for kind, topic, rec in log.events if kind == "data" and topic == "sensor_imu"})
    due: list[list[tuple[str, str, Any]]] = [[] for _ in ticks]
    last_imu_tick = -1
    param_time: int | None = None
    for kind, topic, value in log.events:
        if kind == "ptime":
            param_time = value
            continue
        if kind == "param":
            # from the first tick after the change (its parameter_update time); without that
            # record, from the tick after the one it was logged in
            i = bisect.bisect_right(ticks, param_time) if param_time is not None else last_imu_tick + 1
        else:
            t = value.timestamp_us
            if topics.REPLAY_TOPICS[topic] == "next":
                i = bisect.bisect_right(ticks, t)
            else:
                i = bisect.bisect_left(ticks, t)
            if topic == "sensor_imu":
                last_imu_tick = i
        if 0 <= i < len(ticks):
            due[i].append((kind, topic, value))
    for d in due:  # the IMU sample last: it starts the inner loop
        d.sort(key=lambda e: e[1] == "sensor_imu")
    return ticks, due


def replay(log_path: Path | str, out: Path | str | None = None, params: dict[str, float] | None = None,
           feedback: str = "estimator") -> ReplayResult:
    from mavfc.modules.logger import LoggerConfig, LoggerModule

    log = read_log(log_path)
    ticks, due = _schedule(log)
    out_path = Path(out) if out is not None else Path(log_path).with_suffix(".replay.ulg")
    tmp = Path(tempfile.mkdtemp(prefix="mavfc-replay-"))
    try:
        lcfg = LoggerConfig(log_dir=tmp, flat=True, ver_hw="REPLAY", lossless=True)  # every sample
        mods = [*replay_modules(feedback), LoggerModule.configure(lcfg)]
        clock = LockstepClock(ticks[0])
        probe = Autopilot(Hal(), clock, mods, param_overrides={"SDLOG_MODE": -1})
        applied = flight_params(log, probe.params)
        _close(probe)
        overrides = {**applied, **dict(params or {}), "SDLOG_MODE": 2}
        unknown = [k for k in (params or {}) if k not in probe.params]
        if unknown:
            raise ReplayError(f"unknown parameter(s) {', '.join(unknown)} (see `mavfc params`)")
        ap = Autopilot(Hal(), clock, mods, param_overrides=overrides)
        pubs = {t: ap.bus.publication(t) for t in topics.REPLAY_TOPICS}
        status: Any = None
        for t, events in zip(ticks, due, strict=True):
            clock.set_us(t)
            for kind, topic, value in events:
                if kind == "param":
                    if topic in ap.params and topic not in (params or {}) and not topic.startswith("SDLOG_"):
                        ap.params.set(topic, value if ap.params.declaration(topic).is_int
                                      else shortest_double(value))
                    continue
                if topic == "vehicle_status":
                    status = value
                if topic == "trajectory_setpoint" and (status is None or status.nav_state not in _AUTO):
                    continue  # the flight-mode manager makes it again outside the AUTO modes
                pubs[topic].publish(value)
            ap.tick()
        logger: Any = ap.module("logger")
        written = logger.current_path
        _close(ap)
        if written is None or not Path(written).exists():
            raise ReplayError("the replay logger wrote no file")
        out_path.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(written), out_path)
        return ReplayResult(out_path, len(ticks), applied, {m.NAME: m.errors for m in ap.modules if m.errors})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------- the command


def parse_params(items: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise ReplayError(f"--param {item!r}: expected NAME=VALUE")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ReplayError(f"--param {item!r}: {value!r} is not a number") from None
    return out


def register(sub: Any) -> None:
    """The ``replay`` subcommand (``mavfc.cli`` adds it beside ``params``)."""
    p = sub.add_parser("replay", help="feed a log's recorded sensors through the estimator and controllers again")
    p.add_argument("log", type=Path, help="a ULog recorded with SDLOG_PROFILE 11 and SDLOG_MODE 1")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter different from the flight's (repeatable)")
    p.add_argument("--feedback", "--strategy", dest="feedback", choices=FEEDBACKS, default="estimator",
                   help="the estimator to replay through (default: the stack's default, as in `mavfc sil`)")
    p.add_argument("--out", type=Path, default=None, help="the new log (default: LOG with .replay.ulg)")
    p.set_defaults(func=_cmd_replay)


def _cmd_replay(args: Any) -> int:
    try:
        r = replay(args.log, args.out, parse_params(args.param), args.feedback)
    except (ReplayError, OSError) as exc:
        print(f"mavfc replay: {exc}")
        return 2
    print(f"replayed {r.ticks} ticks -> {r.out}")
    if r.params_applied:
        print("flight parameters that differ from the defaults: " +
              ", ".join(f"{k}={v:g}" for k, v in sorted(r.params_applied.items())))
    for name, n in r.module_errors.items():
        print(f"warning: module {name} raised {n} time(s) during the replay")
    return 0

