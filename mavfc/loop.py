"""The autopilot: one bus, one parameter registry, the modules, and a single-threaded scheduler.

Two kinds of module run here (PX4 work queues + ArduPilot's scheduler table, in one thread):

* **triggered** modules run synchronously when their trigger topic is published, so one IMU
  sample drives AHRS -> attitude -> rate -> mixer in one pass;
* **scheduled** modules (``TRIGGER = None``) run from a rate table when their period is due.

``tick()`` takes no time argument: time comes from the injected clock. In SIL the simulator
advances a :class:`~mavfc.clock.LockstepClock` and calls ``tick()`` once per control period; on
hardware a runner sleeps until :meth:`Autopilot.next_due_us`.

Every ``run()`` is guarded: an exception in one module is counted, reported once as a STATUSTEXT
and does not take the vehicle down.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Iterable, Sequence

from mavfc.bus import Bus
from mavfc.clock import Clock
from mavfc.hal.base import Hal
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import ParameterUpdate, StatusText
from mavfc.params import PROFILES, ParamRegistry


class _Scheduled:
    __slots__ = ("module", "period_us", "next_us", "run")

    def __init__(self, module: Module, run: Callable[[], None]) -> None:
        self.module = module
        self.run = run
        self.period_us = 0
        self.next_us = 0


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
        self._owner: dict[Callable[[], None], Module] = {}
        self.bus.on_error = self._trigger_error
        for m in self.modules:
            m.on_params()
            if m.TRIGGER is not None:
                # The bus catches the exception itself (no wrapper frame on the inner loop).
                self._owner[m.run] = m
                self.bus.add_trigger(m.TRIGGER, m.run)
            else:
                self._scheduled.append(_Scheduled(m, self._guard(m)))
        self._update_periods()
        self.params.on_change(self._on_param_change)

    def _apply(self, values: dict[str, float]) -> None:
        known = {k: v for k, v in values.items() if k in self.params}
        bad = [r.reason for r in self.params.set_many(known) if not r.ok]
        if bad:
            raise ValueError("; ".join(bad))

    # ------------------------------------------------------------------ guards and params
    def _guard(self, m: Module) -> Callable[[], None]:
        run = m.run

        def guarded() -> None:
            try:
                run()
            except Exception as exc:  # noqa: BLE001 - a module must never take the vehicle down
                self._report(m, exc)

        return guarded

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
                s.next_us = now

    # ------------------------------------------------------------------ running
    def tick(self) -> None:
        """Run every scheduled module that is due (in declaration order)."""
        now = self.clock.now_us()
        for s in self._scheduled:
            if s.period_us and now >= s.next_us:
                s.run()
                s.next_us += s.period_us
                if s.next_us <= now:  # fell behind by more than a period: skip, do not burst
                    s.next_us = now + s.period_us

    def next_due_us(self) -> int:
        due = [s.next_us for s in self._scheduled if s.period_us]
        return min(due) if due else self.clock.now_us() + 1000

    def module(self, name: str) -> Module:
        for m in self.modules:
            if m.NAME == name:
                return m
        raise KeyError(name)

    def run_realtime(self, should_stop: Callable[[], bool] = lambda: False) -> None:
        """Hardware runner: sleep until the next module is due. Sleeping belongs here, in the
        runner, never in a module."""
        while not should_stop():
            delay = (self.next_due_us() - self.clock.now_us()) / 1e6
            if delay > 0:
                time.sleep(min(delay, 0.01))
            self.tick()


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
