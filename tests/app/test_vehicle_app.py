"""The vehicle app's lifecycle on the simulator's HAL: parameters (site defaults, file, autosave),
reboot on an accepted PREFLIGHT_REBOOT_SHUTDOWN only, and the safe state first on every exit."""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
from pathlib import Path

import pytest

from mavfc.app.runner import run_app, run_lockstep
from mavfc.app.vehicle import AppConfig, VehicleApp
from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.modules.base import Module
from mavfc.msgs import CommandId, VehicleCommand
from sim.sil import SilConfig, make_simulator


class _Recorder:
    """A HAL around the simulator's, recording motor writes and the shutdown call in order."""

    def __init__(self) -> None:
        self.sim = make_simulator(SilConfig(feedback="estimator"))
        self.events: list[str] = []
        base = self.sim.hal()
        rec = self

        class Motors:
            def write(self, control, armed):  # type: ignore[no-untyped-def]
                if not armed:
                    rec.events.append("motors disarmed") if not rec.events or rec.events[-1] != "motors disarmed" \
                        else None
                base.motors.write(control, armed)

        self.hal = Hal(imu=base.imu, mag=base.mag, baro=base.baro, gps=base.gps, battery=base.battery,
                       motors=Motors(), health=base.health, shutdown=lambda: self.events.append("hal.shutdown"))


class _Closing(Module):
    NAME = "closing"
    EVENTS: list[str] = []

    def run(self) -> None:
        pass

    def close(self) -> None:
        self.EVENTS.append("module closed")


def _app(tmp_path: Path, rec: _Recorder, **kw) -> tuple[VehicleApp, LockstepClock]:  # type: ignore[no-untyped-def]
    clock = LockstepClock()
    cfg = AppConfig(state_dir=tmp_path / "state", rate_hz=250, **kw)
    return VehicleApp(cfg, rec.hal, clock, wall=clock, extra_modules=[_Closing]), clock


def _step(app: VehicleApp, clock: LockstepClock, rec: _Recorder, seconds: float) -> None:
    for _ in range(int(seconds * 250)):
        t = clock.now_us() + 4000
        rec.sim.step_to(t)
        clock.set_us(t)
        app.step()


def test_site_defaults_then_file_then_autosave(tmp_path: Path) -> None:
    rec = _Recorder()
    app, _ = _app(tmp_path, rec, param_defaults={"ATT_MAG_DECL": 3.2}, sysid=7)
    assert app.ap.params.get("ATT_MAG_DECL") == pytest.approx(3.2) and app.ap.params.get("MAV_SYS_ID") == 7
    assert app.ap.params.set("ATT_MAG_DECL", 1.5).ok  # e.g. from QGroundControl: saved at once
    assert "ATT_MAG_DECL\t1.5" in (tmp_path / "state" / "params.txt").read_text()
    app.shutdown()
    app2, _ = _app(tmp_path, _Recorder(), param_defaults={"ATT_MAG_DECL": 3.2})
    assert app2.ap.params.get("ATT_MAG_DECL") == pytest.approx(1.5)  # the file wins over the site default
    assert not [p for p in (tmp_path / "state").iterdir() if p.name.startswith("params.txt") and p.name != "params.txt"]
    app2.shutdown()


def test_reboot_only_on_accepted_command(tmp_path: Path) -> None:
    rec = _Recorder()
    app, clock = _app(tmp_path, rec)
    _step(app, clock, rec, 0.5)
    assert app.ap.params.set("MPC_XY_CRUISE", 2.5).ok
    first = app.ap
    cmd = app.bus.publication("vehicle_command")
    now = clock.now_us()
    cmd.publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))  # arm: a reboot is refused while armed
    _step(app, clock, rec, 0.1)
    cmd.publish(VehicleCommand(now, now, CommandId.REBOOT_SHUTDOWN, 1.0))
    _step(app, clock, rec, 0.5)
    assert app.reboots == 0 and app.ap is first
    cmd.publish(VehicleCommand(clock.now_us(), clock.now_us(), CommandId.ARM_DISARM, 0.0, 21196.0))  # force disarm
    _step(app, clock, rec, 0.1)
    cmd.publish(VehicleCommand(clock.now_us(), clock.now_us(), CommandId.REBOOT_SHUTDOWN, 1.0))
    _step(app, clock, rec, 0.2)
    assert app.reboots == 0  # the ACK goes out first (300 ms)
    _step(app, clock, rec, 0.2)
    assert app.reboots == 1 and app.ap is not first
    assert app.ap.params.get("MPC_XY_CRUISE") == 2.5  # reloaded from the file
    assert "module closed" in _Closing.EVENTS
    app.shutdown()


def test_shutdown_safe_state_first_even_after_an_error(tmp_path: Path) -> None:
    rec = _Recorder()
    _Closing.EVENTS = rec.events  # one ordered log
    app, clock = _app(tmp_path, rec)

    def loop(stop) -> None:  # type: ignore[no-untyped-def]
        _step(app, clock, rec, 0.1)
        raise RuntimeError("unhandled")

    with pytest.raises(RuntimeError):
        run_app(app, loop)
    assert rec.events.index("hal.shutdown") < rec.events.index("module closed")
    n = len(rec.events)
    app.shutdown()  # idempotent
    assert len(rec.events) == n


def test_sigterm_stops_the_loop_and_shuts_down(tmp_path: Path) -> None:
    rec = _Recorder()
    _Closing.EVENTS = rec.events
    app, clock = _app(tmp_path, rec)
    before = signal.getsignal(signal.SIGTERM)
    threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGTERM)).start()
    run_app(app, lambda stop: run_lockstep(app, clock, rec.sim.step_to, speed=math.inf, duration_s=60.0,
                                           should_stop=stop))
    assert 0 < clock.now_us() < 60_000_000  # ended by the signal, not the duration
    assert rec.events.index("hal.shutdown") < rec.events.index("module closed")
    assert signal.getsignal(signal.SIGTERM) is before


class _Blocking(Module):
    """Blocks the loop once, as a stuck bus transaction would."""

    NAME = "blocking"
    RATE_HZ = 250.0

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self.runs = 0

    def run(self) -> None:
        self.runs += 1
        if self.runs == 10:
            import time

            time.sleep(0.03)  # 7 periods


def test_realtime_runner_paces_on_the_monotonic_clock_and_counts_late_ticks(tmp_path: Path) -> None:
    from mavfc.app.runner import run_realtime
    from mavfc.clock import MonotonicClock

    clock = MonotonicClock()
    hal = Hal(motors=None)
    app = VehicleApp(AppConfig(state_dir=tmp_path, rate_hz=250), hal, clock, extra_modules=[_Blocking])
    run_app(app, lambda stop: run_realtime(app, stop, duration_s=0.3))
    st = app.ap.loop_stats()
    blocking = next(m for m in st.modules if m.name == "blocking")
    assert 0.3e6 <= clock.now_us() < 2e6
    assert st.late >= 1 and blocking.overruns == 1 and blocking.max_us >= 30_000
    assert blocking.runs < 0.3 * 250 + 5  # paced: no burst to catch up after the stall


def test_sil_refuses_a_rate_the_physics_cannot_lockstep(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from mavfc.cli import main

    assert main(["sil", "--rate", "300", "--state-dir", str(tmp_path)]) == 2
    assert "must be a multiple of the control rate" in capsys.readouterr().err


def test_inner_loop_rate_changed_from_a_gcs_does_not_break_lockstep(tmp_path: Path) -> None:
    rec = _Recorder()
    app, clock = _app(tmp_path, rec)
    _step(app, clock, rec, 0.2)
    assert app.ap.params.set("IMU_RATE_HZ", 300).ok  # 3333 us: not on the 1 kHz physics grid
    run_lockstep(app, clock, rec.sim.step_to, speed=math.inf, duration_s=0.5)
    assert clock.now_us() % 4000 == 0 and app.ap.module("imu").errors == 0
    app.shutdown()


def test_a_signal_inside_the_signal_handler_cannot_hang_the_loop() -> None:
    """A second SIGTERM can run the handler again inside the first one (Python runs handlers
    between bytecodes). A handler that takes a lock then waits for itself: with threading.Event
    the autopilot hung for good. The handler must take no lock at all; its every call is traced."""
    from mavfc.app.runner import stop_on_signals

    calls: list[str] = []

    def prof(frame, event, arg):  # type: ignore[no-untyped-def]
        if event in ("call", "c_call"):
            calls.append(f"{frame.f_code.co_filename}:{getattr(arg, '__qualname__', frame.f_code.co_name)}")

    with stop_on_signals() as stopped:
        handler = signal.getsignal(signal.SIGTERM)
        assert callable(handler) and not stopped()
        sys.setprofile(prof)
        try:
            handler(signal.SIGTERM, None)
            handler(signal.SIGINT, None)  # a second one changes nothing
        finally:
            sys.setprofile(None)
        assert stopped()
    assert not [c for c in calls if "threading" in c or "acquire" in c or "__enter__" in c], calls
