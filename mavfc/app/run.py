"""``mavfc run --config FILE.toml [--emulate]``: the vehicle app on the Pi's drivers.

On hardware the drivers open ``smbus2.SMBus`` and ``serial.Serial`` and the app runs on the
monotonic clock. With ``--emulate`` the very same drivers (same I2C transactions, same PWM
writes) talk to chip emulators fed by the simulator's physics, advanced in lockstep; the
emulation is found through the ``mavfc.emulators`` entry point (name ``chips``), so ``mavfc``
never imports the simulator and a Pi install without it refuses ``--emulate`` with what to install.

Boot: read the file (errors name file and key, exit 2), build the HAL (each device's probe result
is printed; a missing IMU or PWM board stops the boot, exit 2; a missing optional sensor is a
warning and an unhealthy device, which the pre-arm checks then name), boot the app, run until
SIGINT/SIGTERM, then motors to the disarmed pulse.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Protocol, TextIO

from mavfc import kernels
from mavfc.app.board_id import board_uid
from mavfc.clock import Clock, LockstepClock, MonotonicClock, WallClock
from mavfc.drivers.base import DriverError
from mavfc.hal.base import Hal
from mavfc.hal.config import HardwareConfig
from mavfc.hal.pi import build_pi_hal, open_smbus, open_uart
from mavfc.loop import format_loop_stats
from mavfc.modules.pwm_out import pwm_param_overrides

from .config import ConfigError, VehicleConfig
from .ground_truth import SIM_COMPID, SIM_STATE_HZ, sim_state_message
from .runner import StopFn, run_app, run_lockstep, run_realtime
from .vehicle import AppConfig, VehicleApp

EMULATOR_GROUP = "mavfc.emulators"
EMULATOR_NAME = "chips"
SIM_DISTRIBUTION = "mavfc-sim"  # what provides the emulators (the packaging engineer's name for it)
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
REQUIRED = ("imu", "motors")  # without these the vehicle cannot fly: a failed probe stops the boot
SLOW_TO_START = ("gps",)  # configured in the background after boot: not reporting yet is not a failure


class BootError(Exception):
    """The vehicle cannot boot; the message is ready to print (``mavfc run`` exits 2)."""


class Emulation(Protocol):
    """What ``make_emulation(hw, *, seed, home, rate_hz)`` returns (``sim/chips/emulation.py``)."""

    def open_i2c(self, bus: int) -> Any: ...

    def open_serial(self, device: str, baud: int) -> Any: ...

    def step_to(self, t_us: int) -> None: ...

    def truth(self) -> Any: ...


EmulationFactory = Callable[..., Emulation]
HalBuilder = Callable[..., Hal]  # build_pi_hal(hw, *, open_i2c, open_serial, clock) -> Hal


def find_emulation() -> EmulationFactory | None:
    """The ``chips`` factory of the ``mavfc.emulators`` entry-point group, or None if not installed."""
    for ep in entry_points(group=EMULATOR_GROUP):
        if ep.name == EMULATOR_NAME:
            try:
                return ep.load()  # type: ignore[no-any-return]
            except ImportError:
                return None
    return None


def emulation_refused() -> str:
    return f"mavfc run --emulate needs the simulator: pip install {SIM_DISTRIBUTION}"


def _hint(message: str) -> str:
    low = message.lower()
    if "/dev/i2c" in low and ("no such file" in low or "errno 2" in low):
        return "; is I2C enabled? (sudo raspi-config -> Interface Options -> I2C, then reboot)"
    if "/dev/i2c" in low and ("permission" in low or "errno 13" in low):
        return "; is the user in the i2c group? (sudo usermod -aG i2c $USER, then log in again)"
    return ""


def build_hal(cfg: VehicleConfig, *, open_i2c: Callable[[int], Any], open_serial: Callable[[str, int], Any],
              clock: Clock, build: HalBuilder | None = None, out: TextIO | None = None) -> Hal:
    """The HAL the file describes, with each device's probe result printed. Raises BootError."""
    out = out if out is not None else sys.stdout
    builder = build if build is not None else build_pi_hal
    try:
        hal = builder(cfg.hardware, open_i2c=open_i2c, open_serial=open_serial, clock=clock)
    except (DriverError, OSError) as exc:
        raise BootError(f"{cfg.source}: {exc}{_hint(str(exc))}") from None
    devices = tuple(hal.health()) if hal.health is not None else ()
    failed_required = []
    for d in devices:
        reason = d.reason or "not responding"
        if d.present and d.healthy:
            state = "ok"
        elif d.name in SLOW_TO_START and d.name not in REQUIRED:
            state = f"starting ({reason})"  # a receiver is configured over seconds, on the run
        else:
            state = f"FAILED ({reason})"
            if d.name in REQUIRED:
                failed_required.append(f"{d.name} ({d.chip}): {reason}")
            else:
                print(f"mavfc run: warning: {d.name} ({d.chip}) failed its probe: {reason}; "
                      "the pre-arm checks refuse what needs it", file=sys.stderr)
        print(f"  probe {d.name:7s} {d.chip:10s} {state}", file=out)
    missing = [n for n in REQUIRED if getattr(hal, n) is None]
    if failed_required or missing:
        if hal.shutdown is not None:
            hal.shutdown()
        what = "; ".join(failed_required + [f"{n}: absent from the HAL" for n in missing])
        raise BootError(f"{cfg.source}: required device failed: {what}")
    return hal


class VehicleRun:
    """A booted ``mavfc run``: the HAL, the app, and (with an emulation) the lockstep plant."""

    def __init__(self, cfg: VehicleConfig, *, emulation_factory: EmulationFactory | None = None,
                 speed: float = 1.0, seed: int = 0, home: tuple[float, float, float] = DEFAULT_HOME,
                 state_dir: Path | None = None, build: HalBuilder | None = None, out: TextIO | None = None,
                 feedback: str = "estimator", hil: str | None = None, log_dir: Path | None = None) -> None:
        """``feedback="sensors"`` takes the position from ``hal.truth`` (a motion-capture rig, or the
        emulation's truth in tests); the default, as on a vehicle, uses no truth at all.
        ``hil="tcp:HOST:PORT"`` (or ``udp:``/``serial:``) takes the sensors from a PX4 simulator-API
        peer instead of the drivers (:mod:`mavfc.hal.hil`); its clock is the simulator's."""
        out = out if out is not None else sys.stdout
        self.cfg = cfg
        self.speed = speed
        self.emu: Emulation | None = None
        self.hil: Any = None
        clock: Clock
        if hil is not None:
            from mavfc.hal.hil import HilInterface
            from mavfc.hal.hil_link import open_transport, parse_endpoint

            try:
                endpoint = parse_endpoint(hil)
                transport = open_transport(endpoint)
            except (ValueError, OSError) as exc:
                raise BootError(f"--hil: {exc}") from None
            clock = self.lockstep = LockstepClock()
            peer = WallClock()
            self.hil = HilInterface(transport, clock, sysid=cfg.sysid, wall=peer)
            open_i2c, open_serial = open_smbus, open_uart  # unused: no drivers with --hil
        elif emulation_factory is not None:
            self.emu = emulation_factory(cfg.hardware, seed=seed, home=home, rate_hz=cfg.rate_hz)
            # The emulated chips sample on the emulation's own lockstep clock as the physics steps;
            # the drivers and the app must read that same clock (else a fresh one).
            emu_clock = getattr(self.emu, "clock", None)
            clock = self.lockstep = emu_clock if isinstance(emu_clock, LockstepClock) else LockstepClock()
            peer: Clock = WallClock()  # peer timeouts stay real at any --speed
            open_i2c, open_serial = self.emu.open_i2c, self.emu.open_serial
        else:
            clock = peer = MonotonicClock()
            open_i2c, open_serial = open_smbus, open_uart
        self.clock = clock
        self.wall = peer
        print(f"mavfc run: {cfg.source}: sysid {cfg.sysid}, {cfg.rate_hz} Hz"
              + (f", emulated chips, speed {speed:g}" if self.emu is not None else "")
              + (f", HIL on {hil}" if self.hil is not None else ""), file=out)
        print(f"mavfc run: {kernels.summary()}", file=out)

        def open_hal() -> Hal:
            hal = build_hal(cfg, open_i2c=open_i2c, open_serial=open_serial, clock=clock, build=build, out=out)
            if self.emu is not None:  # emulated chips: the plant's truth, for HIL_STATE_QUATERNION on request
                hal.groundtruth = self.emu.truth
            return hal

        if self.hil is not None:  # the sensors come from the simulator: no driver probes
            hal = self.hil.hal()
            print("  probe   imu mag baro gps motors: from the simulator (HIL)", file=out)
        else:
            hal = open_hal()
        desk = self.emu is not None or self.hil is not None
        sub = "emulated" if self.emu is not None else "hil"
        sd = Path(state_dir) if state_dir is not None else (cfg.state_dir / sub if desk else cfg.state_dir)
        app_cfg = AppConfig(sysid=cfg.sysid, rate_hz=cfg.rate_hz, state_dir=sd,
                            param_file=cfg.param_file if state_dir is None and not desk else None,
                            log_dir=Path(log_dir) if log_dir is not None else cfg.log_dir, links=cfg.links,
                            feedback=feedback,
                            # emulated: lockstep time waits for the disk, and the plant's truth is logged
                            groundtruth=self.emu.truth if self.emu is not None else None,
                            log_lossless=self.emu is not None,
                            param_defaults={**(pwm_param_overrides(cfg.hardware.pwm) if cfg.hardware.pwm else {}),
                                            **cfg.params},
                            name="mavfc run",
                            board="RPI-EMULATED" if self.emu is not None else
                            "RPI-HIL" if self.hil is not None else "RPI",
                            # a real board says who it is; the emulated one keeps the fixed id (as SIL)
                            hardware_uid=(board_uid() or b"") if self.emu is None else b"")
        try:
            # a reboot keeps the HIL link (no hal_factory: the simulator's HAL stays, as in SIL)
            self.app = VehicleApp(app_cfg, hal, clock, peer_clock=None if not desk else peer, wall=peer,
                                  hal_factory=None if self.hil is not None else open_hal)
        except ValueError as exc:  # a [params] entry the declarations refuse
            if hal.shutdown is not None:
                hal.shutdown()
            raise ConfigError(f"{cfg.source}: [params] {exc}") from None
        except OSError as exc:  # a link that cannot open (port in use)
            if hal.shutdown is not None:
                hal.shutdown()
            raise BootError(f"{cfg.source}: [[link]]: {exc}") from None
        for link in self.app.mav.links:
            print(f"  link    {link.describe()}", file=out)
        print(f"  state in {self.app.state_dir}, logs in {app_cfg.log_dir or '(none)'}", file=out)
        out.flush()
        self._next_truth_us = 0

    @property
    def hal(self) -> Hal:
        return self.app.hal

    def _send_truth(self) -> None:
        """SIM_STATE on the GCS links for logging and comparison (never to the controllers)."""
        truth = self.emu.truth() if self.emu is not None else self.hil.truth if self.hil is not None else None
        if truth is None:
            return
        now = self.wall.now_us()
        if now >= self._next_truth_us:
            self._next_truth_us = now + int(1e6 / SIM_STATE_HZ)
            self.app.mav.send_from(SIM_COMPID, sim_state_message(truth))

    def run(self, duration_s: float | None = None, should_stop: StopFn = lambda: False) -> None:
        if self.hil is not None:
            from mavfc.hal.hil import run_hil

            run_hil(self.hil, self.app.step, duration_s=duration_s, should_stop=should_stop,
                    after_step=self._send_truth)
        elif self.emu is not None:
            run_lockstep(self.app, self.lockstep, self.emu.step_to, speed=self.speed, duration_s=duration_s,
                         should_stop=should_stop, after_step=self._send_truth)
        else:
            run_realtime(self.app, should_stop, duration_s)

    def close(self) -> None:
        self.app.shutdown()

    def summary(self) -> str:
        return format_loop_stats(self.app.ap.loop_stats())


def run_vehicle(cfg: VehicleConfig, *, emulation_factory: EmulationFactory | None = None, speed: float = 1.0,
                duration_s: float | None = None, should_stop: StopFn | None = None, **kwargs: Any) -> VehicleRun:
    """Boot and run until a signal, ``should_stop()`` or ``duration_s``; the safe state on every exit.
    Returns the (shut down) run for inspection."""
    vr = VehicleRun(cfg, emulation_factory=emulation_factory, speed=speed, **kwargs)
    try:
        run_app(vr.app, lambda stop: vr.run(duration_s, stop), should_stop)
    finally:
        print(vr.summary(), file=sys.stderr)
    return vr


def with_links(cfg: VehicleConfig, links: tuple[Any, ...]) -> VehicleConfig:
    """The same vehicle on other links (tests on free ports)."""
    return dataclasses.replace(cfg, links=links)


__all__ = ["BootError", "Emulation", "HardwareConfig", "VehicleRun", "build_hal", "find_emulation", "run_vehicle",
           "with_links"]
