"""The autopilot: one bus, one parameter registry, the modules, and a single-threaded scheduler.

Two kinds of module run here (PX4 work queues + ArduPilot's scheduler table, in one thread):

* **triggered** modules run synchronously when their trigger topic is published, so one IMU
  sample drives AHRS -> attitude -> rate -> mixer in one pass;
* **scheduled** modules (``TRIGGER = None``) run from a rate table when their period is due.

``tick()`` takes no time argument: time comes from the injected clock. In SIL the simulator
advances a :class:`~mavfc.clock.LockstepClock` and calls ``tick()`` once per control period; on
hardware the app's runner (:mod:`mavfc.app.runner`) sleeps until :meth:`Autopilot.next_due_us`.

Every ``run()`` is guarded: an exception in one module is counted, reported once as a STATUSTEXT
and does not take the vehicle down.

Loop accounting (:meth:`Autopilot.loop_stats`, what a ``top`` shows): every *scheduled* run is
timed (two ``perf_counter_ns`` calls; a scheduled run includes the trigger chain it sets off, so
the IMU module's time is the whole inner loop). The *triggered* modules are timed only on one tick
in ``sample_every``: their timed wrappers are swapped onto the bus for that tick, so the inner
loop pays nothing on the others. Rates come from run counts (scheduled) and the trigger topic's
publication count (triggered), over windows of the autopilot's own clock.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

from mavfc.bus import Bus
from mavfc.clock import Clock
from mavfc.hal.base import Hal
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import LoopStatus, ParameterUpdate, StatusText
from mavfc.params import PROFILES, ParamRegistry

WINDOW_US = 1_000_000  # achieved rates and mean times are over windows of this much autopilot time
SAMPLE_EVERY = 64  # time the triggered modules on one tick in this many (0: never)
_NEVER = 1 << 62  # next_us of a module with no period (rate 0): never due


class ModuleLoopStats(NamedTuple):
    """One module's loop accounting (last complete window; since boot before the first one)."""

    name: str
    trigger: str  # the topic that runs it; "" for a scheduled module
    target_hz: float  # scheduled: its rate; triggered: nan (it runs at its trigger topic's rate)
    rate_hz: float  # achieved, on the autopilot clock
    runs: int  # since boot (triggered: publications of its trigger topic)
    time_us: float  # mean per run, including the triggered modules the run set off (triggered: sampled)
    self_us: float  # mean per sampled run without those (nan until sampled)
    max_us: float  # longest timed run since boot (triggered: of the sampled runs)
    overruns: int  # scheduled runs that took longer than the module's period
    skipped: int  # periods the scheduler skipped because it had fallen behind
    errors: int  # exceptions caught around run()


class LoopStats(NamedTuple):
    timestamp_us: int
    window_s: float  # what the rates and means are over
    ticks: int  # since boot
    load: float  # fraction of the window spent in scheduled runs (their trigger chains included)
    late: int  # ticks a real-time runner started more than one period late (since boot)
    sample_every: int
    modules: tuple[ModuleLoopStats, ...]


def format_loop_stats(st: LoopStats) -> str:
    """A ``top``-like table (what a MAVLink shell ``top`` or the exit summary of ``mavfc run`` prints)."""

    def f(x: float, spec: str) -> str:
        return format(x, spec) if x == x else "-"

    lines = [f"loop: {st.ticks} ticks, load {100 * st.load:.1f}% over {st.window_s:g} s, {st.late} late ticks",
             f"{'module':20s} {'trigger':24s} {'rate Hz':>8s} {'target':>8s} {'us/run':>8s} {'self us':>8s} "
             f"{'max us':>8s} {'overrun':>7s} {'skipped':>7s} {'errors':>6s}"]
    for m in st.modules:
        target = f"{m.target_hz:g} Hz" if m.target_hz == m.target_hz else "-"
        lines.append(f"{m.name:20s} {m.trigger or '(scheduled)':24s} {f(m.rate_hz, '8.1f')} {target:>8s} "
                     f"{f(m.time_us, '8.1f')} {f(m.self_us, '8.1f')} {f(m.max_us, '8.0f')} {m.overruns:7d} "
                     f"{m.skipped:7d} {m.errors:6d}")
    return "\n".join(lines)


class _Scheduled:
    __slots__ = ("module", "period_us", "next_us", "run", "budget_ns", "runs", "ns", "max_ns", "overruns",
                 "skipped", "self_n", "self_ns", "snap", "win", "ovr_snap")

    def __init__(self, module: Module) -> None:
        self.module = module
        self.run: Callable[[], None] = module.run
        self.period_us = 0
        self.next_us = _NEVER  # no period yet (Autopilot._update_periods sets both)
        self.budget_ns = 1 << 62
        self.runs = self.ns = self.max_ns = self.overruns = self.skipped = self.self_n = self.self_ns = 0
        self.snap = (0, 0, 0, 0)  # runs, ns, self_n, self_ns at the start of the current window
        self.win: tuple[float, float, float] | None = None  # rate_hz, time_us, self_us of the last window
        self.ovr_snap = 0  # overruns at the start of the current window


class _Triggered:
    __slots__ = ("module", "topic", "n", "incl_ns", "self_ns", "max_ns", "snap", "win")

    def __init__(self, module: Module, topic: str) -> None:
        self.module = module
        self.topic = topic
        self.n = self.incl_ns = self.self_ns = self.max_ns = 0
        self.snap = (0, 0, 0, 0)  # generation, n, incl_ns, self_ns
        self.win: tuple[float, float, float] | None = None


def _mean_us(ns: int, n: int) -> float:
    return ns / n / 1000.0 if n else math.nan


class Autopilot:
    def __init__(self, hal: Hal, clock: Clock, module_types: Sequence[type[Module]],
                 params: ParamRegistry | None = None, profile: str = "default",
                 param_overrides: dict[str, float] | None = None,
                 peer_clock: Clock | None = None) -> None:
        self.clock = clock
        self.hal = hal
        self.bus = Bus()
        self.params = params if params is not None else ParamRegistry()
        for mt in module_types:
            self.params.declare(mt.PARAMS)
        if profile != "default":
            if profile not in PROFILES:
                raise ValueError(f"unknown profile {profile!r}; known: default, {', '.join(sorted(PROFILES))}")
            self._apply(PROFILES[profile])
        if param_overrides:
            self._apply(param_overrides)
        self.ctx = ModuleContext(self.bus, self.params, clock, hal, peer_clock)
        self.modules: list[Module] = [mt(self.ctx) for mt in module_types]
        self._scheduled: list[_Scheduled] = []
        self._param_pub = self.bus.publication("parameter_update")
        self._text_pub = self.bus.publication("statustext")
        self._loop_pub = self.bus.publication("loop_status")  # for whoever reports overruns (loop_monitor)
        self._owner: dict[Callable[[], None], Module] = {}
        self._triggered: list[_Triggered] = []
        self._timed: dict[Callable[[], None], Callable[[], None]] = {}  # plain trigger -> timed wrapper
        self._trigger_topics: list[str] = []
        self._child_ns = 0  # time spent in timed triggered modules below the current one (sampled ticks)
        self._sample_every = self._countdown = SAMPLE_EVERY
        self.ticks = 0
        self.late = 0  # counted by a real-time runner
        self._boot_us = self._window_start_us = clock.now_us()
        self._window_end_us = self._boot_us + WINDOW_US
        self._last_window_s = 0.0
        self.bus.on_error = self._trigger_error
        for m in self.modules:
            m.on_params()
            if m.TRIGGER is not None:
                # The bus catches the exception itself (no wrapper frame on the inner loop).
                self._owner[m.run] = m
                self.bus.add_trigger(m.TRIGGER, m.run)
                tr = _Triggered(m, m.TRIGGER)
                self._triggered.append(tr)
                self._timed[m.run] = self._timed_trigger(tr)
                if m.TRIGGER not in self._trigger_topics:
                    self._trigger_topics.append(m.TRIGGER)
            else:
                s = _Scheduled(m)
                s.run = self._guard(s)
                self._scheduled.append(s)
        self._update_periods()
        self.params.on_change(self._on_param_change)

    def _apply(self, values: dict[str, float]) -> None:
        known = {k: v for k, v in values.items() if k in self.params}
        bad = [r.reason for r in self.params.set_many(known) if not r.ok]
        if bad:
            raise ValueError("; ".join(bad))

    # ------------------------------------------------------------------ guards and params
    def _guard(self, s: _Scheduled) -> Callable[[], None]:
        m = s.module
        run = m.run
        clock_ns = time.perf_counter_ns

        def guarded() -> None:
            t0 = clock_ns()
            try:
                run()
            except Exception as exc:  # noqa: BLE001 - a module must never take the vehicle down
                self._report(m, exc)
            dt = clock_ns() - t0
            s.runs += 1
            s.ns += dt
            if dt > s.max_ns:
                s.max_ns = dt
            if dt > s.budget_ns:
                s.overruns += 1

        return guarded

    def _timed_trigger(self, tr: _Triggered) -> Callable[[], None]:
        """The wrapper used on sampled ticks: inclusive and self time (children subtracted)."""
        run = tr.module.run
        clock_ns = time.perf_counter_ns

        def timed() -> None:
            outer = self._child_ns
            self._child_ns = 0
            t0 = clock_ns()
            try:
                run()
            finally:  # an exception still reaches the bus, which reports it through _trigger_error
                dt = clock_ns() - t0
                tr.n += 1
                tr.incl_ns += dt
                tr.self_ns += dt - self._child_ns
                if dt > tr.max_ns:
                    tr.max_ns = dt
                self._child_ns = outer + dt

        self._owner[timed] = tr.module
        return timed

    def _trigger_error(self, callback: Callable[[], None], exc: Exception) -> None:
        m = self._owner.get(callback)
        if m is None:
            raise exc
        self._report(m, exc)

    def _report(self, m: Module, exc: Exception) -> None:
        m.errors += 1
        if m.errors == 1 or m.errors % 1000 == 0:
            self.statustext(3, f"{m.NAME}: {type(exc).__name__}: {exc}"[:50])
            traceback.print_exception(exc)

    def statustext(self, severity: int, text: str) -> None:
        now = self.clock.now_us()
        self._text_pub.publish(StatusText(now, now, severity, text))

    def _on_param_change(self, name: str, value: float) -> None:
        for m in self.modules:
            try:
                m.on_params()
            except Exception as exc:  # noqa: BLE001
                self.statustext(3, f"{m.NAME} params: {exc}"[:50])
        self._update_periods()
        now = self.clock.now_us()
        self._param_pub.publish(ParameterUpdate(now, now, self.params.instance, name))

    def _update_periods(self) -> None:
        now = self.clock.now_us()
        for s in self._scheduled:
            hz = s.module.rate_hz()
            period = int(round(1e6 / hz)) if hz > 0 and math.isfinite(hz) else 0
            if period != s.period_us:
                s.period_us = period
                s.next_us = now if period else _NEVER  # never due: tick() compares next_us alone
                s.budget_ns = period * 1000 if period else 1 << 62

    # ------------------------------------------------------------------ running
    def tick(self) -> None:
        """Run every scheduled module that is due (in declaration order). A module without a
        period has ``next_us`` = ``_NEVER``, so one comparison per module decides."""
        now = self.clock.now_us()
        self.ticks += 1
        if now >= self._window_end_us:
            self._roll_window(now)
        self._countdown -= 1
        if self._countdown == 0:
            self._sampled_tick(now)
            return
        for s in self._scheduled:
            if now >= s.next_us:
                s.run()
                nxt = s.next_us + s.period_us  # read after run(): a parameter change may reset both
                if nxt <= now and s.period_us:  # fell behind by more than a period: skip, do not burst
                    s.skipped += (now - nxt) // s.period_us + 1
                    nxt = now + s.period_us
                s.next_us = nxt

    @property
    def sample_every(self) -> int:
        """Time the triggered modules on one tick in this many (0: never)."""
        return self._sample_every

    @sample_every.setter
    def sample_every(self, every: int) -> None:
        self._sample_every = self._countdown = max(0, int(every))

    def _sampled_tick(self, now: int) -> None:
        """The same tick with every triggered module timed (self time of scheduled runs too)."""
        self._countdown = self._sample_every
        bus, timed = self.bus, self._timed
        plain = {}
        for name in self._trigger_topics:
            cbs = bus.swap_triggers(name, [])
            plain[name] = cbs
            bus.swap_triggers(name, [timed.get(cb, cb) for cb in cbs])
        clock_ns = time.perf_counter_ns
        try:
            for s in self._scheduled:
                if now >= s.next_us:
                    self._child_ns = 0
                    t0 = clock_ns()
                    s.run()
                    s.self_ns += clock_ns() - t0 - self._child_ns
                    s.self_n += 1
                    nxt = s.next_us + s.period_us
                    if nxt <= now and s.period_us:
                        s.skipped += (now - nxt) // s.period_us + 1
                        nxt = now + s.period_us
                    s.next_us = nxt
        finally:
            for name, cbs in plain.items():
                bus.swap_triggers(name, cbs)

    def _roll_window(self, now: int) -> None:
        span_s = (now - self._window_start_us) / 1e6
        self._window_start_us = now
        self._window_end_us = now + WINDOW_US
        self._last_window_s = span_s
        busy_ns = 0
        overruns: list[tuple[str, int]] = []
        for s in self._scheduled:
            runs, ns, self_n, self_ns = s.snap
            s.win = ((s.runs - runs) / span_s, _mean_us(s.ns - ns, s.runs - runs),
                     _mean_us(s.self_ns - self_ns, s.self_n - self_n))
            s.snap = (s.runs, s.ns, s.self_n, s.self_ns)
            busy_ns += s.ns - ns
            if s.overruns != s.ovr_snap:
                overruns.append((s.module.NAME, s.overruns - s.ovr_snap))
                s.ovr_snap = s.overruns
        for tr in self._triggered:
            gen, n, incl, self_ns = tr.snap
            g = self.bus.generation(tr.topic)
            tr.win = ((g - gen) / span_s, _mean_us(tr.incl_ns - incl, tr.n - n),
                      _mean_us(tr.self_ns - self_ns, tr.n - n))
            tr.snap = (g, tr.n, tr.incl_ns, tr.self_ns)
        self._loop_pub.publish(LoopStatus(now, now, span_s, busy_ns / (span_s * 1e9) if span_s > 0 else 0.0,
                                          tuple(overruns)))

    def loop_stats(self) -> LoopStats:
        """Per-module accounting over the last complete window (since boot before the first one)."""
        now = self.clock.now_us()
        since_boot_s = max((now - self._boot_us) / 1e6, 1e-9)
        window_s = self._last_window_s if self._last_window_s > 0 else since_boot_s
        out = []
        busy_us = 0.0
        for s in self._scheduled:
            if s.win is not None:
                rate, t_us, self_us = s.win
            else:
                rate, t_us, self_us = s.runs / since_boot_s, _mean_us(s.ns, s.runs), _mean_us(s.self_ns, s.self_n)
            if rate > 0 and t_us == t_us:
                busy_us += rate * t_us
            out.append(ModuleLoopStats(s.module.NAME, "", s.module.rate_hz(), rate, s.runs, t_us, self_us,
                                       s.max_ns / 1000.0, s.overruns, s.skipped, s.module.errors))
        for tr in self._triggered:
            if tr.win is not None:
                rate, t_us, self_us = tr.win
            else:
                rate = self.bus.generation(tr.topic) / since_boot_s
                t_us, self_us = _mean_us(tr.incl_ns, tr.n), _mean_us(tr.self_ns, tr.n)
            out.append(ModuleLoopStats(tr.module.NAME, tr.topic, math.nan, rate, self.bus.generation(tr.topic),
                                       t_us, self_us, tr.max_ns / 1000.0, 0, 0, tr.module.errors))
        return LoopStats(now, window_s, self.ticks, busy_us / 1e6, self.late, self.sample_every, tuple(out))

    def next_due_us(self) -> int:
        due = [s.next_us for s in self._scheduled if s.period_us]
        return min(due) if due else self.clock.now_us() + 1000

    def module(self, name: str) -> Module:
        for m in self.modules:
            if m.NAME == name:
                return m
        raise KeyError(name)


def module_graph(module_types: Iterable[type[Module]]) -> list[tuple[str, str, str]]:
    """(publisher module, topic, subscriber module) edges, for docs and the contract test."""
    types = list(module_types)
    edges = []
    for pub in types:
        for topic in pub.PUBLISHES:
            for sub in types:
                if topic == sub.TRIGGER or topic in sub.SUBSCRIBES:
                    edges.append((pub.NAME, topic, sub.NAME))
    return edges
