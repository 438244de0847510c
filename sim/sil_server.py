"""``mavfc sil``: the autopilot and its built-in simulator in one process, in lockstep, speaking
MAVLink on PX4 SITL's ports so QGroundControl and MAVSDK connect as they would to PX4.

* Ports (instance N): bind 18570+N, send to 14550 (QGroundControl); bind 14580+N, send to
  14540+N (MAVSDK / API). Each socket answers whoever writes to it. sysid = N+1.
* ``--speed``: 1 = real time (default), 10 = ten times, ``max`` = as fast as the CPU allows.
  Timeouts that concern outside peers (link loss, offboard setpoint loss, stream rates) run on
  the wall clock, so real clients keep working at any speed.
* State (parameters, missions) lives in ``--state-dir`` (default ``.mavfc/instance<N>``), written
  atomically on every change, so it survives a restart or a PREFLIGHT_REBOOT_SHUTDOWN.
* The simulator publishes its ground truth as SIM_STATE from its own component id on every link
  (50 Hz on the wall clock), so any client can judge the autopilot's estimate.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

from mavfc.clock import WallClock
from mavfc.frames import euler_from_q, local_ned_to_global, q_rotate_inv
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.mission_proto import MissionProtocol
from mavfc.modules.mavlink.module import MavlinkConfig, SerialLinkSpec, make_mavlink_module, sitl_links
from mavfc.msgs import CommandId
from mavfc.params import ParamRegistry
from mavfc.stack import FEEDBACKS, flight_modules

from .sil import Sil, SilConfig

SIM_COMPID = 51  # MAV_COMP_ID_USER27: the simulator's own component (not the autopilot's 1)
SIM_STATE_HZ = 50.0
GRAVITY = 9.80665


def register_sil(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sil", help="autopilot + built-in simulator, ready for QGroundControl and MAVSDK")
    p.add_argument("--speed", default="1", help="simulation speed factor, or 'max' (default 1 = real time)")
    p.add_argument("--instance", type=int, default=0, help="instance N: sysid N+1, every port offset by N")
    p.add_argument("--home", default="47.397742,8.545594,488.0", help="LAT,LON,ALT of the launch point")
    p.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: the instance number)")
    p.add_argument("--serial", action="append", default=[], metavar="DEVICE:BAUD",
                   help="an extra MAVLink link over a serial port (repeatable)")
    p.add_argument("--param-file", default=None, help="parameter file (default STATE_DIR/params.txt)")
    p.add_argument("--state-dir", default=None, help="where parameters and missions persist")
    p.add_argument("--rate", type=int, default=250, help="inner-loop rate in Hz")
    p.add_argument("--feedback", choices=list(FEEDBACKS), default="estimator",
                   help="estimator (default: no truth in the loop, as on the vehicle), sensors (AHRS + truth "
                   "position) or truth")
    p.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    p.add_argument("--host", default="127.0.0.1", help="where the default remotes (QGC, MAVSDK) are")
    p.set_defaults(func=cmd_sil)


def parse_speed(text: str) -> float:
    if text.lower() == "max":
        return math.inf
    v = float(text)
    if not v > 0:
        raise ValueError("--speed must be > 0 or 'max'")
    return v


def parse_home(text: str) -> tuple[float, float, float]:
    parts = [float(x) for x in text.split(",")]
    if len(parts) != 3 or not (-90 <= parts[0] <= 90 and -180 <= parts[1] <= 180):
        raise ValueError("--home must be LAT,LON,ALT with a valid latitude and longitude")
    return parts[0], parts[1], parts[2]


def parse_serial(text: str) -> SerialLinkSpec:
    dev, _, baud = text.rpartition(":")
    if not dev:
        dev, baud = text, "57600"
    return SerialLinkSpec(dev, int(baud))


def sim_state_message(sil: Sil) -> Any:
    s = sil.sim.state
    q = s.q_wxyz
    roll, pitch, yaw = euler_from_q(q)
    a = sil.sim.dynamics.last_accel_ned
    fx, fy, fz = q_rotate_inv(q, (a[0], a[1], a[2] - GRAVITY))  # specific force, body FRD
    lat0, lon0, alt0 = sil.cfg.home
    lat, lon, alt = local_ned_to_global(s.position_ned, lat0, lon0, alt0)
    vn, ve, vd = s.velocity_ned
    p, qr, r = s.rates_frd
    return M.MAVLink_sim_state_message(
        q[0], q[1], q[2], q[3], roll, pitch, yaw, fx, fy, fz, p, qr, r, lat, lon, alt, 0.0, 0.0, vn, ve, vd,
        int(round(lat * 1e7)), int(round(lon * 1e7)))


class SilServer:
    """Owns the Sil, the MAVLink links and the pacing. ``step()`` is one control tick."""

    def __init__(self, instance: int = 0, speed: float = 1.0, home: tuple[float, float, float] | None = None,
                 seed: int | None = None, serial: list[SerialLinkSpec] | None = None,
                 state_dir: Path | None = None, param_file: Path | None = None, rate_hz: int = 250,
                 feedback: str = "estimator", host: str = "127.0.0.1", links: tuple[Any, ...] | None = None) -> None:
        self.instance = instance
        self.speed = speed
        self.state_dir = Path(state_dir) if state_dir is not None else Path(".mavfc") / f"instance{instance}"
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self.param_file = Path(param_file) if param_file is not None else self.state_dir / "params.txt"
        self.wall = WallClock()
        specs = links if links is not None else (*sitl_links(instance, host), *(serial or []))
        mission_factory = MissionProtocol.factory(storage_path=self.state_dir / "mission.json")
        self.mav_type = make_mavlink_module(MavlinkConfig(links=tuple(specs), wall_clock=self.wall,
                                                          mission_factory=mission_factory))
        cfg = SilConfig(rate_hz=rate_hz, seed=instance if seed is None else seed, feedback=feedback,
                        home=home or (47.397742, 8.545594, 488.0), params={"MAV_SYS_ID": instance + 1})
        self.cfg = cfg
        self.sil = Sil(cfg, extra_modules=[self.mav_type], peer_clock=self.wall, params=self._load_params())
        self._after_boot()
        self._next_sim_state = 0
        self.reboots = 0

    # ------------------------------------------------------------------ boot / reboot
    def _load_params(self) -> ParamRegistry:
        reg = ParamRegistry()
        for m in [*flight_modules(self.cfg.feedback), self.mav_type]:
            reg.declare(m.PARAMS)
        if self.param_file.exists():
            for problem in reg.load(self.param_file):
                print(f"mavfc sil: {self.param_file}: {problem}", file=sys.stderr)
        return reg

    def _after_boot(self) -> None:
        self.sil.ap.params.autosave_path = self.param_file
        self.mav = self.sil.ap.module("mavlink")
        self._acks = self.sil.bus.subscription("vehicle_command_accepted")
        self._reboot_at_us = -1

    def reboot(self) -> None:
        self.sil.reboot(self._load_params())
        self._after_boot()
        self.reboots += 1

    # ------------------------------------------------------------------ running
    def step(self) -> None:
        self.sil.step()
        now_wall = self.wall.now_us()
        if now_wall >= self._next_sim_state:
            self._next_sim_state = now_wall + int(1e6 / SIM_STATE_HZ)
            self.mav.send_from(SIM_COMPID, sim_state_message(self.sil))
        for ack in self._acks.drain():
            if ack.command == CommandId.REBOOT_SHUTDOWN:
                self._reboot_at_us = now_wall + 300_000  # let the ACK go out first
        if 0 <= self._reboot_at_us <= now_wall:
            self.reboot()

    def run(self, duration_s: float | None = None, should_stop: Any = lambda: False) -> None:
        t0_wall = time.monotonic()
        t0_sim = self.sil.t_s
        speed = self.speed
        while not should_stop():
            self.step()
            sim_elapsed = self.sil.t_s - t0_sim
            if duration_s is not None and sim_elapsed >= duration_s:
                break
            if speed != math.inf:
                ahead = t0_wall + sim_elapsed / speed - time.monotonic()
                if ahead > 0.002:
                    time.sleep(ahead)

    def close(self) -> None:
        self.mav.close()


def cmd_sil(args: argparse.Namespace) -> int:
    try:
        speed = parse_speed(args.speed)
        home = parse_home(args.home)
        serial = [parse_serial(s) for s in args.serial]
    except ValueError as exc:
        print(f"mavfc sil: {exc}", file=sys.stderr)
        return 2
    server = SilServer(args.instance, speed, home, args.seed, serial,
                       Path(args.state_dir) if args.state_dir else None,
                       Path(args.param_file) if args.param_file else None, args.rate, args.feedback, args.host)
    n = args.instance
    api = 14540 + n if n <= 9 else 14549
    print(f"mavfc sil: instance {n}, sysid {n + 1}, speed {args.speed}, home {home}, state in {server.state_dir}")
    print(f"  QGroundControl: UDP, listens on 14550 by default (vehicle port {18570 + n})")
    print(f"  MAVSDK: System().connect('udpin://0.0.0.0:{api}')  (vehicle port {14580 + n})")
    for s in serial:
        print(f"  serial: {s.device} at {s.baud} baud")
    sys.stdout.flush()
    stop = {"flag": False}

    def on_signal(signum: int, frame: Any) -> None:
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        server.run(args.duration, lambda: stop["flag"])
    finally:
        server.close()
    return 0
