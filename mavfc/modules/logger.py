"""Logger: records bus topics, parameters and status texts to one ULog file per flight.

TRIGGER    none (scheduled at the fastest logged rate, ``SDLOG_FAST_HZ``, at most the inner-loop
           rate); it runs after the flight modules, so a tick's samples are all published.
SUBSCRIBES the topics of :data:`mavfc.log.topics.TABLE`, ``vehicle_status`` (arm/disarm),
           ``parameter_update`` (changes), ``statustext`` (logged strings)
PUBLISHES  nothing
PARAMS     SDLOG_MODE, SDLOG_PROFILE, SDLOG_FAST_HZ, SDLOG_SLOW_HZ, SDLOG_BUF_KB

Configuration that is not a parameter (where logs go, the simulator's truth, the wall clock for
file names) is a :class:`LoggerConfig` bound to a subclass, as the MAVLink module does, because
``Module.__init__`` only receives the context: the app adds logging with one line,
``LoggerModule.configure(log_dir=args.log_dir)``, and ``mavfc sil`` also passes
``groundtruth=sim.truth``.

The fast path (``run``) never touches the disk, and on a vehicle it does not pack either: for
each logged topic with a new sample it queues the record with the emitter that turns it into one
ULog ``D`` message, in :class:`~mavfc.log.writer.LogWriter`'s bounded buffer (each emitter's
message size is fixed, so the bound holds). A writer thread packs and writes (see the writer for
why a thread): bus records are immutable, so packing later reads exactly what was published. The
control loop sleeps most of each period, and the packing happens then, as PX4's logger, a
low-priority task, copies and writes outside the control path. In a lockstep simulation or a
replay (``lossless``) time is virtual and the control thread never sleeps, so handing the work to
another thread under the same GIL only adds switches: there the control thread packs, in one pass
(``LoggerConfig.defer_packing`` overrides; ``mavfc bench --only logger`` measures both). Opening a
log (directory, file, header, parameter dump) also happens on the writer thread.

The wall clock is read only to name the file (and the log's ``time_ref_utc`` / UTC start info),
never for anything the controllers see; every timestamp in the log is the injected clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, ClassVar

from mavfc.log import topics, ulog
from mavfc.log.store import LogStore
from mavfc.log.writer import LogWriter
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.imu import IMU_RATE
from mavfc.params import Param

MODE_DISABLED, MODE_ARMED, MODE_BOOT_UNTIL_DISARM, MODE_BOOT_UNTIL_SHUTDOWN = -1, 0, 1, 2


def _none() -> None:
    return None


def _paired(update: Callable[[], Any], other: Callable[[], Any]) -> Callable[[], Any]:
    """The update of an entry whose emitter also reads another topic (``LoggedTopic.with_topic``):
    (record, that topic's latest value), both taken now, on the control thread; the writer
    thread packs the pair later."""

    def upd() -> Any:
        m = update()
        return None if m is None else (m, other())
    return upd


def _utc_now() -> datetime:
    return datetime.now(timezone.utc)


@dataclass
class LoggerConfig:
    log_dir: Path = Path("logs")
    flat: bool = False  # False: logs/2026-12-15/19_42_07.ulg (PX4); True: logs/2026-12-15_19_42_07.ulg
    # The simulator's ground truth (``Simulator.truth``), read without consuming the HAL source;
    # None on hardware. Mutable so the SIL wiring can set it after building the simulator.
    groundtruth: Callable[[], Any] | None = None
    wall_clock: Callable[[], datetime] = field(default=_utc_now)  # file names only
    sys_name: str = "mavfc"
    ver_hw: str = "SITL"
    ver_sw: str = "mavfc"
    # Wait for the disk instead of dropping when the buffer is full: for a lockstep simulation and
    # for replay, whose time is virtual (a real vehicle must never wait, so False by default).
    lossless: bool = False
    # Who packs the D messages: the writer thread (True: the control tick only queues records, what
    # a real-time vehicle wants) or the control thread (False: one pass, no thread hand-offs, the
    # cheapest in wall time when time is virtual). None = the writer thread unless ``lossless``.
    defer_packing: bool | None = None

    def store(self) -> LogStore:
        """The same directory as the MAVLink log-download protocol sees it:
        ``MavlinkConfig(log_store=cfg.store())``."""
        return LogStore(self.log_dir)


PARAMS: tuple[Param, ...] = (
    Param("SDLOG_MODE", MODE_ARMED, -1, 2, "int", "", "When to log (PX4): -1 never, 0 from arm to disarm, "
          "1 from boot until disarm, 2 from boot until shutdown"),
    Param("SDLOG_PROFILE", topics.PROFILE_DEFAULT | topics.PROFILE_GROUNDTRUTH, 0, 15, "int", "",
          "Logged topic sets (bits): 1 default PX4 topics, 2 high rate (fast topics at the loop rate), "
          "4 ground truth (SIL), 8 debug (controller internals)"),
    Param("SDLOG_FAST_HZ", 50, 1, 1000, "int", "Hz", "Rate of the fast topics (attitude, rates, IMU, "
          "setpoints, outputs); capped at the loop rate; profile bit 2 = the loop rate"),
    Param("SDLOG_SLOW_HZ", 10, 1, 1000, "int", "Hz", "Rate of the other topics (position, status, battery...)"),
    Param("SDLOG_BUF_KB", 256, 16, 65536, "int", "KiB", "Log buffer between the control loop and the "
          "writer thread; when full, samples are dropped and a dropout is logged (takes effect at the next log)"),
)


# One logged topic on the fast path: (subscription.update, record -> D message, the message's
# size); plain tuples, so the loop in run() does no attribute lookups.
_Entry = tuple[Callable[[], Any], Callable[[Any], bytes], int]


class LoggerModule(Module):
    NAME = "logger"
    TRIGGER = None
    SUBSCRIBES = tuple(dict.fromkeys((*topics.bus_topics(), "vehicle_status", "parameter_update",
                                      "statustext", "vehicle_attitude")))
    PUBLISHES = ()
    PARAMS = (IMU_RATE, *PARAMS)
    CONFIG: ClassVar[LoggerConfig] = LoggerConfig()

    @classmethod
    def configure(cls, config: LoggerConfig | None = None, **kwargs: Any) -> type[LoggerModule]:
        """A subclass bound to ``config`` (or ``LoggerConfig(**kwargs)``): what the app lists."""
        cfg = config if config is not None else LoggerConfig(**kwargs)
        return type("LoggerModule", (LoggerModule,), {"CONFIG": cfg})

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self.config = self.CONFIG
        self._status_sub = self.bus.subscription("vehicle_status")
        self._param_sub = self.bus.subscription("parameter_update")
        self._text_sub = self.bus.subscription("statustext")
        self._text_sub.drain()  # texts before the module existed are not this flight's
        self.writer = LogWriter(int(self.p("SDLOG_BUF_KB")) * 1024)
        self.writer.lossless = self.config.lossless
        defer = self.config.defer_packing
        self._defer = (not self.config.lossless) if defer is None else defer
        self._fast: list[_Entry] = []
        self._slow: list[_Entry] = []
        self._truth_fast: list[_Entry] = []
        self._truth_slow: list[_Entry] = []
        self._param_snapshot: dict[str, float] = {}
        self._n = 0
        self._slow_every = 1
        self._booted = False
        self._was_armed = False
        self.logs_started = 0

    # ------------------------------------------------------------------ rates and topic sets
    def rate_hz(self) -> float:
        loop = float(self.p("IMU_RATE_HZ"))
        if int(self.p("SDLOG_MODE")) == MODE_DISABLED:
            return 10.0  # keep watching SDLOG_MODE changes cheaply
        if int(self.p("SDLOG_PROFILE")) & topics.PROFILE_HIGH_RATE:
            return loop
        return min(loop, max(float(self.p("SDLOG_FAST_HZ")), float(self.p("SDLOG_SLOW_HZ"))))

    def on_params(self) -> None:
        self._mode = int(self.p("SDLOG_MODE"))
        if self._mode == MODE_DISABLED:
            self.stop_log()
        self._slow_every = max(1, round(self.rate_hz() / float(self.p("SDLOG_SLOW_HZ"))))

    def _selected(self) -> list[topics.LoggedTopic]:
        prof = int(self.p("SDLOG_PROFILE"))
        out = []
        for t in topics.TABLE:
            bit = t.profile
            if t.profile == topics.PROFILE_DEFAULT:
                bit = topics.PROFILE_DEFAULT | topics.PROFILE_HIGH_RATE
            if not prof & bit:
                continue
            if t.bus_topic == topics.TRUTH and self.config.groundtruth is None:
                continue
            out.append(t)
        return out

    # ------------------------------------------------------------------ log start / stop
    def start_log(self) -> None:
        """Open a new log file (on the writer thread) and subscribe the selected topics afresh."""
        if self.writer.active:
            return
        now = self.clock.now_us()
        selected = self._selected()
        formats: dict[str, ulog.Format] = {}
        self._fast, self._slow, self._truth_fast, self._truth_slow = [], [], [], []
        latest = self.bus.latest
        adds: list[bytes] = []
        ns = topics.expr_namespace(float(self.p("IMU_RATE_HZ")))
        for msg_id, t in enumerate(selected):
            fmt = formats.setdefault(t.ulog_name, t.format())
            emit = t.emitter(fmt, msg_id, latest, ns)
            size = fmt.message_size
            if t.bus_topic == topics.TRUTH:
                (self._truth_fast if t.fast else self._truth_slow).append((_none, emit, size))
            else:
                # A fresh subscription: the first run writes each topic's current value, so topics
                # published rarely (home position, control mode) are in the log too (as PX4 does).
                sub = self.bus.subscription(t.bus_topic)
                if t.with_topic:  # the emitter also reads another topic's value, taken now
                    upd = _paired(sub.update, self.bus.subscription(t.with_topic).latest)
                else:
                    upd = sub.update
                (self._fast if t.fast else self._slow).append((upd, emit, size))
            adds.append(ulog.add_logged(msg_id, t.ulog_name))
        self._param_snapshot = {n: self.params.get(n) for n in self.params.names()}
        snapshot = dict(self._param_snapshot)
        is_int = {n: self.params.declaration(n).is_int for n in snapshot}
        when = self.config.wall_clock()
        cfg = self.config

        def definitions() -> bytes:
            parts = [ulog.header(now), ulog.flag_bits()]
            parts += [f.format_message() for f in formats.values()]
            parts += [ulog.info("sys_name", cfg.sys_name), ulog.info("ver_hw", cfg.ver_hw),
                      ulog.info("ver_sw", cfg.ver_sw), ulog.info("sys_os_name", "Python"),
                      ulog.info("ver_data_format", 2, "uint32_t"), ulog.info("time_ref_utc", 0, "int32_t"),
                      ulog.info("start_time_utc", when.strftime("%Y-%m-%dT%H:%M:%SZ"))]
            parts += [ulog.parameter(n, v, is_int[n]) for n, v in snapshot.items()]
            if "MAV_TYPE" not in snapshot:  # Flight Review's vehicle type (2 = quadrotor); no such param here
                parts.append(ulog.parameter("MAV_TYPE", 2, True))
            parts += adds
            return b"".join(parts)

        self.writer.capacity_bytes = int(self.p("SDLOG_BUF_KB")) * 1024
        self.writer.now_us = now
        self.writer.open(cfg.log_dir, when, definitions, cfg.flat)
        self.logs_started += 1
        self._text_sub.drain()
        self._param_sub.update()
        self._n = 0

    def stop_log(self) -> None:
        self.writer.close()

    def close(self) -> None:
        """Shutdown / reboot: finish the file and stop the writer thread."""
        self.writer.shutdown()

    @property
    def current_path(self) -> Path | None:
        return self.writer.path if self.writer.active else None

    # ------------------------------------------------------------------ the fast path
    def run(self) -> None:
        st = self._status_sub.update()
        if not self._booted or (st is not None and st.armed != self._was_armed):
            self._state(st)
        if not self.writer.active:
            return
        w = self.writer
        w.now_us = self.clock.now_us()
        out: list[Any] = []
        app = out.append
        n = 0
        defer = self._defer
        for upd, emit, size in self._fast:
            m = upd()
            if m is not None:
                app((emit, m) if defer else emit(m))
                n += size
        self._n += 1
        slow = self._n % self._slow_every == 0
        if slow:
            for upd, emit, size in self._slow:
                m = upd()
                if m is not None:
                    app((emit, m) if defer else emit(m))
                    n += size
        if self._truth_fast or self._truth_slow:
            truth = self.config.groundtruth
            s = truth() if truth is not None else None
            if s is not None:
                for _, emit, size in self._truth_fast:
                    app((emit, s) if defer else emit(s))
                    n += size
                if slow:
                    for _, emit, size in self._truth_slow:
                        app((emit, s) if defer else emit(s))
                        n += size
        if self._text_sub.updated():
            for t in self._text_sub.drain():
                b = ulog.logging(t.severity, t.timestamp_us, t.text)
                app(b)
                n += len(b)
        if self._param_sub.updated():
            self._param_sub.update()
            before = len(out)
            self._param_changes(app)
            n += sum(len(b) for b in out[before:])
        if out:
            w.write_deferred(out, n)

    def _state(self, st: Any) -> None:
        mode = self._mode
        armed = bool(st.armed) if st is not None else self._was_armed
        if not self._booted:
            self._booted = True
            if mode in (MODE_BOOT_UNTIL_DISARM, MODE_BOOT_UNTIL_SHUTDOWN):
                self.start_log()
        if mode == MODE_DISABLED:
            pass
        elif armed and not self._was_armed:
            self.start_log()
        elif self._was_armed and not armed and mode != MODE_BOOT_UNTIL_SHUTDOWN:
            self.stop_log()
        self._was_armed = armed

    def _param_changes(self, write: Callable[[bytes], None]) -> None:
        snap = self._param_snapshot
        for n in self.params.names():
            v = self.params.get(n)
            old = snap.get(n)
            if old is None or (v != old and not (isinstance(v, float) and math.isnan(v))):
                snap[n] = v
                write(ulog.parameter(n, v, self.params.declaration(n).is_int))
