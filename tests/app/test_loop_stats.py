"""Per-module loop accounting (``Autopilot.loop_stats()``): achieved rates, times, overruns,
skipped periods, and errors still reported on sampled ticks."""

from __future__ import annotations

import math
import time

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.base import Module
from mavfc.msgs import SensorImu
from sim.sil import Sil, SilConfig


def test_rates_and_times_of_the_stack_in_sil() -> None:
    sil = Sil(SilConfig(rate_hz=250, feedback="madgwick"))  # AHRS + position filter: two modules on sensor_imu
    sil.run_for(2.5)
    st = sil.ap.loop_stats()
    by = {m.name: m for m in st.modules}
    assert st.window_s == 1.0 and st.ticks == 625
    assert by["imu"].rate_hz == 250 and by["imu"].trigger == "" and by["imu"].target_hz == 250
    assert by["commander"].rate_hz == 50 and by["health"].rate_hz == 10
    # due at 0 when booted, first ticked at 4 ms: that one period is the only one skipped
    assert by["imu"].runs == 625 and by["imu"].skipped == 1  # (overruns are wall time: not asserted here)
    ahrs = by["ahrs"]
    assert ahrs.trigger == "sensor_imu" and ahrs.rate_hz == 250 and math.isnan(ahrs.target_hz)
    assert ahrs.runs == 625
    # triggered modules are timed on sampled ticks: inclusive time covers the chain below them
    assert 0 < ahrs.self_us <= ahrs.time_us <= ahrs.max_us
    assert by["rate_control"].time_us >= by["mixer"].time_us > 0
    assert by["imu"].time_us > 0 and not math.isnan(by["imu"].self_us)
    assert 0 < st.load < 1


class _Slow(Module):
    NAME = "slow"
    RATE_HZ = 100.0

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self.sleep_s = 0.0

    def run(self) -> None:
        if self.sleep_s:
            time.sleep(self.sleep_s)


def test_overruns_and_skipped_periods_are_counted() -> None:
    clock = LockstepClock()
    ap = Autopilot(Hal(), clock, [_Slow])
    slow = ap.module("slow")
    slow.sleep_s = 0.011  # longer than its 10 ms period (a sleep is never shorter than asked)
    for k in range(3):
        clock.set_us(k * 10_000)
        ap.tick()
    slow.sleep_s = 0.0
    clock.set_us(75_000)  # due at 30 ms; 40, 50, 60 and 70 ms are missed
    ap.tick()
    s = ap.loop_stats().modules[0]
    assert (s.runs, s.overruns, s.skipped) == (4, 3, 4)
    assert s.max_us >= 11_000


class _Source(Module):
    NAME = "source"
    RATE_HZ = 100.0
    PUBLISHES = ("sensor_imu",)

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self._pub = self.pub("sensor_imu")

    def run(self) -> None:
        now = self.clock.now_us()
        self._pub.publish(SensorImu(now, now, (0.0, 0.0, 0.0), (0.0, 0.0, -9.8)))


class _Broken(Module):
    NAME = "broken"
    TRIGGER = "sensor_imu"

    def run(self) -> None:
        raise RuntimeError("boom")


class _After(Module):
    NAME = "after"
    TRIGGER = "sensor_imu"

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self.runs = 0

    def run(self) -> None:
        self.runs += 1


def test_errors_reported_and_chain_continues_on_sampled_ticks() -> None:
    clock = LockstepClock()
    ap = Autopilot(Hal(), clock, [_Source, _Broken, _After])
    ap.sample_every = 2  # every other tick sampled
    for k in range(10):
        clock.set_us(k * 10_000)
        ap.tick()
    by = {m.name: m for m in ap.loop_stats().modules}
    assert by["broken"].errors == 10 and ap.module("after").runs == 10
    assert by["after"].runs == 10 and not math.isnan(by["after"].self_us)
    assert ap.bus.latest("statustext").text.startswith("broken: RuntimeError")


class _Gated(Module):
    """Scheduled at 100 Hz while ``on``, else rate 0 (as truth_estimator with no truth in the loop)."""

    NAME = "gated"
    RATE_HZ = 100.0

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self.on = False
        self.runs_at: list[int] = []

    def rate_hz(self) -> float:
        return self.RATE_HZ if self.on else 0.0

    def run(self) -> None:
        self.runs_at.append(self.clock.now_us())


def test_a_module_at_rate_zero_is_never_run_and_starts_when_its_rate_returns() -> None:
    clock = LockstepClock()
    ap = Autopilot(Hal(), clock, [_Gated, _Slow])
    gated = ap.module("gated")
    for _ in range(50):
        clock.advance_us(4000)
        ap.tick()
    assert gated.runs_at == [] and ap.next_due_us() <= clock.now_us() + 10_000  # only _Slow is due
    gated.on = True
    ap._update_periods()  # what a parameter change does
    t_on = clock.now_us()
    for _ in range(50):
        clock.advance_us(4000)
        ap.tick()
    # due from the change on: the first tick after it, then every 10 ms up to t_on + 200 ms inclusive
    assert gated.runs_at[0] == t_on + 4000 and len(gated.runs_at) == 21 and gated.runs_at[-1] == t_on + 200_000
    gated.on = False
    ap._update_periods()
    n = len(gated.runs_at)
    for _ in range(50):
        clock.advance_us(4000)
        ap.tick()
    assert len(gated.runs_at) == n
    by = {m.name: m for m in ap.loop_stats().modules}
    assert by["gated"].target_hz == 0 and by["gated"].skipped == 0


def test_truth_estimator_is_not_scheduled_without_truth_in_the_loop() -> None:
    sil = Sil(SilConfig(rate_hz=250, feedback="estimator"))
    sil.run_for(0.2)
    assert {m.name: m for m in sil.ap.loop_stats().modules}["truth_estimator"].runs == 0
    sil2 = Sil(SilConfig(rate_hz=250, feedback="sensors"))  # truth position: every tick
    sil2.run_for(0.2)
    assert {m.name: m for m in sil2.ap.loop_stats().modules}["truth_estimator"].runs == 50
