"""One vehicle: the flight stack plus the MAVLink module on a HAL, with its state on disk.

What a vehicle needs beyond the modules, in one place whatever the HAL (the Pi's drivers, chip
emulators, or the simulator):

* **parameters** declared by every module, then the site defaults (``[params]`` of the config),
  then the parameter file, then what the platform fixes (inner-loop rate, system id, estimator
  flags). Every accepted change is written to the file at once, atomically
  (:meth:`mavfc.params.ParamRegistry.save`: temp file, fsync, rename), so a power cut never leaves
  half a file;
* **missions** stored by the MAVLink mission protocol in ``STATE_DIR/mission.json`` (atomic too);
* **reboot** on an accepted PREFLIGHT_REBOOT_SHUTDOWN: motors to the disarmed output, links
  closed, the HAL opened again if the app has a ``hal_factory`` (the drivers re-probe their
  chips), then a new bus and new modules with the parameters reloaded from the file;
* **shutdown**: ``hal.shutdown()`` first (every motor to the disarmed pulse, buses released),
  then the links. The runner calls it on every exit, including after an unhandled error.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavfc.bus import Bus
from mavfc.clock import Clock, WallClock
from mavfc.durable import backup_path
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.base import Module
from mavfc.modules.logger import LoggerConfig, LoggerModule
from mavfc.modules.mavlink.config import LinkSpec, MavlinkConfig
from mavfc.modules.mavlink.ftp import FtpConfig
from mavfc.modules.mavlink.links import Link
from mavfc.modules.mavlink.mission_proto import MissionProtocol
from mavfc.modules.mavlink.module import make_mavlink_module
from mavfc.modules.mavlink.streams_base import Identity
from mavfc.msgs import CommandId
from mavfc.params import ParamRegistry
from mavfc.stack import feedback_overrides, flight_modules

REBOOT_DELAY_US = 300_000  # wall time between the accepted reboot and doing it: the ACK goes out first
_ZERO4 = (0.0, 0.0, 0.0, 0.0)


def reboot_trigger(bus: Bus) -> Callable[[], bool]:
    """The one place that decides the app reboots: a function returning True once per
    PREFLIGHT_REBOOT_SHUTDOWN the commander accepted (``vehicle_command_accepted``; the commander
    alone decides, and refuses it while armed)."""
    accepted = bus.subscription("vehicle_command_accepted")
    return lambda: any(a.command == CommandId.REBOOT_SHUTDOWN for a in accepted.drain())


@dataclass(frozen=True)
class AppConfig:
    sysid: int = 1
    rate_hz: int = 250  # inner loop (IMU_RATE_HZ)
    state_dir: Path = Path(".mavfc")
    param_file: Path | None = None  # None: STATE_DIR/params.txt
    log_dir: Path | None = None  # ULog flight logs (the logger module) and MAVLink log download; None: no logs
    links: tuple[LinkSpec | Link, ...] = ()
    feedback: str = "estimator"  # a real vehicle has no truth: always "estimator" outside SIL
    profile: str = "default"
    param_defaults: Mapping[str, float] = field(default_factory=dict)  # before the file (site values)
    param_overrides: Mapping[str, float] = field(default_factory=dict)  # after the file (platform facts)
    name: str = "mavfc"  # prefix of the messages on stderr
    board: str = "SITL"  # the hardware name the flight logs carry (ver_hw)
    # SIL only: the simulator's truth, logged as PX4's *_groundtruth topics (None on a vehicle)
    groundtruth: Callable[[], Any] | None = None
    log_lossless: bool = False  # lockstep simulation: the logger waits for the disk instead of dropping
    ftp: bool = True  # serve the logs and the state directory (not the signing key) over MAVLink FTP
    hardware_uid: bytes = b""  # the board's unique id (mavfc.app.board_id) for AUTOPILOT_VERSION; b"": none

    @property
    def signing_key_path(self) -> Path:
        """Where the MAVLink signing key persists across restarts (owner-only, never served)."""
        return Path(self.state_dir) / "signing.key"

    @property
    def params_path(self) -> Path:
        return Path(self.param_file) if self.param_file is not None else Path(self.state_dir) / "params.txt"


class VehicleApp:
    """Owns the Autopilot across reboots. ``step()`` is one tick; the runner calls it."""

    def __init__(self, cfg: AppConfig, hal: Hal, clock: Clock, *, peer_clock: Clock | None = None,
                 wall: Clock | None = None, extra_modules: Sequence[type[Module]] = (),
                 hal_factory: Callable[[], Hal] | None = None) -> None:
        """``hal_factory``: how to open the HAL again on a reboot (the drivers re-probe and
        reconfigure their chips, as after a power cycle). Without one the HAL is kept (the
        simulator's)."""
        self.cfg = cfg
        self.hal = hal
        self._hal_factory = hal_factory
        self.clock = clock
        self.wall = wall if wall is not None else WallClock()
        self.peer_clock = peer_clock
        self.state_dir = Path(cfg.state_dir)
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self.param_file = Path(cfg.params_path)
        mission_factory = MissionProtocol.factory(storage_path=self.state_dir / "mission.json")
        logging: list[type[Module]] = []
        log_store = None
        if cfg.log_dir is not None:
            Path(cfg.log_dir).mkdir(parents=True, exist_ok=True)
            log_cfg = LoggerConfig(log_dir=Path(cfg.log_dir), ver_hw=cfg.board, groundtruth=cfg.groundtruth,
                                   lossless=cfg.log_lossless)
            logging, log_store = [LoggerModule.configure(log_cfg)], log_cfg.store()
        key = cfg.signing_key_path
        hidden = [key, backup_path(key)]  # the key and its last good copy never leave the vehicle
        ftp = FtpConfig.for_vehicle(cfg.log_dir, self.state_dir, hidden=hidden) if cfg.ftp else None
        self.mav_type = make_mavlink_module(MavlinkConfig(links=tuple(cfg.links), wall_clock=self.wall,
                                                          mission_factory=mission_factory, log_store=log_store,
                                                          ftp=ftp, signing_key_path=str(key),
                                                          identity=Identity(hardware_uid=cfg.hardware_uid)))
        # the logger after the flight modules (a tick's samples are all published), the links last
        self.module_types: list[type[Module]] = [*flight_modules(cfg.feedback), *extra_modules, *logging,
                                                 self.mav_type]
        self.reboots = 0
        self._closed = False
        self.boot()

    # ------------------------------------------------------------------ boot / reboot
    def declared_params(self) -> ParamRegistry:
        reg = ParamRegistry()
        for m in self.module_types:
            reg.declare(m.PARAMS)
        return reg

    def _load_params(self) -> ParamRegistry:
        reg = self.declared_params()
        bad = [r.reason for r in reg.set_many(dict(self.cfg.param_defaults)) if not r.ok]
        if bad:
            raise ValueError("; ".join(bad))
        if self.param_file.exists():
            for problem in reg.load(self.param_file):
                print(f"{self.cfg.name}: {self.param_file}: {problem}", file=sys.stderr)
        return reg

    def boot(self) -> None:
        cfg = self.cfg
        overrides = {"IMU_RATE_HZ": cfg.rate_hz, "MAV_SYS_ID": cfg.sysid, **feedback_overrides(cfg.feedback),
                     **cfg.param_overrides}
        self.ap = Autopilot(self.hal, self.clock, self.module_types, params=self._load_params(),
                            profile=cfg.profile, param_overrides=overrides, peer_clock=self.peer_clock)
        self.ap.params.autosave_path = self.param_file
        self.bus = self.ap.bus
        self.mav = self.ap.module("mavlink")
        self._reboot_requested = reboot_trigger(self.bus)
        self._reboot_at_us = -1

    def reboot(self) -> None:
        """PREFLIGHT_REBOOT_SHUTDOWN: restart the autopilot with the parameters in the file. A
        HAL that cannot be opened again (a required chip gone) raises: the vehicle stays down."""
        self._motors_safe()
        self._close_modules()
        if self._hal_factory is not None:
            if self.hal.shutdown is not None:
                self.hal.shutdown()
            self.hal = self._hal_factory()
        self.boot()
        self.reboots += 1
        print(f"{self.cfg.name}: rebooted ({self.reboots})", file=sys.stderr)

    # ------------------------------------------------------------------ running
    def step(self) -> None:
        self.ap.tick()
        if self._reboot_requested():
            self._reboot_at_us = self.wall.now_us() + REBOOT_DELAY_US
        if self._reboot_at_us >= 0 and self.wall.now_us() >= self._reboot_at_us:
            self.reboot()

    @property
    def period_us(self) -> int:
        """The tick period, fixed by the config: a GCS changing IMU_RATE_HZ in flight must not move
        the lockstep grid (the plant needs whole physics steps); it takes effect at the next boot
        only as far as the platform allows (the rate is a platform fact, re-applied at boot)."""
        return 1_000_000 // self.cfg.rate_hz

    # ------------------------------------------------------------------ exit
    def _motors_safe(self) -> None:
        if self.hal.motors is not None:
            self.hal.motors.write(_ZERO4, False)

    def _close_modules(self) -> None:
        for m in self.ap.modules:
            close = getattr(m, "close", None)
            if close is not None:
                try:
                    close()
                except Exception as exc:  # noqa: BLE001 - closing the rest matters more
                    print(f"{self.cfg.name}: closing {m.NAME}: {exc}", file=sys.stderr)

    def shutdown(self) -> None:
        """Safe state first (``hal.shutdown``: motors to the disarmed pulse, buses released; without
        one, the disarmed motor output), then close the links. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            if self.hal.shutdown is not None:
                self.hal.shutdown()
            else:
                self._motors_safe()
        finally:
            self._close_modules()
