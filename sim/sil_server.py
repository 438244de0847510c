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

A thin composition: the vehicle app (:mod:`mavfc.app`: boot, parameter file, mission store,
reboot, shutdown, lockstep pacing) on the simulator's HAL. Only what is simulator-specific lives
here: the plant, SIM_STATE, the PX4 SITL port plan and the options.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from mavfc import kernels
from mavfc.app.ground_truth import SIM_COMPID, SIM_STATE_HZ
from mavfc.app.ground_truth import sim_state_message as truth_message
from mavfc.app.runner import run_app, run_lockstep
from mavfc.app.vehicle import AppConfig, VehicleApp
from mavfc.bus import Bus
from mavfc.clock import LockstepClock, WallClock
from mavfc.loop import Autopilot
from mavfc.modules.mavlink.config import SerialLinkSpec, sitl_links
from mavfc.stack import FEEDBACKS

from .sil import SilConfig, make_simulator, site_params
from .sitl import Simulator
from .sweep import parse_wind

DEFAULT_HOME = (47.397742, 8.545594, 488.0)


def register_sil(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("sil", help="autopilot + built-in simulator, ready for QGroundControl and MAVSDK")
    p.add_argument("--speed", default="1", help="simulation speed factor, or 'max' (default 1 = real time)")
    p.add_argument("--instance", type=int, default=0, help="instance N: sysid N+1, every port offset by N")
    p.add_argument("--home", default="47.397742,8.545594,488.0", help="LAT,LON,ALT of the launch point")
    p.add_argument("--geoid-sep", type=float, default=47.4, metavar="M",
                   help="geoid separation at the launch point: the GPS's ellipsoid height minus its AMSL altitude "
                   "(default 47.4, Zurich)")
    p.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: the instance number)")
    p.add_argument("--serial", action="append", default=[], metavar="DEVICE:BAUD",
                   help="an extra MAVLink link over a serial port (repeatable)")
    p.add_argument("--param-file", default=None, help="parameter file (default STATE_DIR/params.txt)")
    p.add_argument("--state-dir", default=None, help="where parameters, missions and the signing key persist")
    p.add_argument("--log-dir", default="logs", help="where the flight logs go (ULog; default ./logs), also "
                   "served over MAVLink log download and FTP (/fs/microsd/log)")
    p.add_argument("--rate", type=int, default=250, help="inner-loop rate in Hz")
    p.add_argument("--feedback", choices=list(FEEDBACKS), default="estimator",
                   help="estimator (default: no truth in the loop, as on the vehicle), sensors (AHRS + truth "
                   "position) or truth")
    p.add_argument("--vehicle", default="ardrone", metavar="NAME|PATH",
                   help="simulated airframe: sim/vehicles/NAME.toml or a .toml path (ardrone_rng: with a downward "
                   "rangefinder)")
    p.add_argument("--wind", default=None, metavar="N,E,D", help="mean wind (air velocity NED, m/s; default calm)")
    p.add_argument("--gust", type=float, default=0.0, metavar="SIGMA",
                   help="gust standard deviation per axis, m/s (Gauss-Markov, 2 s correlation time)")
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


def sim_state_message(sim: Simulator) -> Any:
    """SIM_STATE: the simulator's ground truth, for any client to judge the estimate against."""
    return truth_message(sim.truth())


class SilServer:
    """The vehicle app on the simulator's HAL, plus SIM_STATE. ``step()`` is one control tick.

    ``server.sil`` is the server itself (``.ap``, ``.bus``, ``.sim``, ``.cfg``), the shape tests
    and tools used before the app moved into :mod:`mavfc.app`."""

    def __init__(self, instance: int = 0, speed: float = 1.0, home: tuple[float, float, float] | None = None,
                 seed: int | None = None, serial: list[SerialLinkSpec] | None = None,
                 state_dir: Path | None = None, param_file: Path | None = None, rate_hz: int = 250,
                 feedback: str = "estimator", host: str = "127.0.0.1", links: tuple[Any, ...] | None = None,
                 log_dir: Path | None = None, geoid_separation_m: float = 47.4, vehicle: str = "ardrone",
                 wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0), wind_gust_sigma_m_s: float = 0.0) -> None:
        """``log_dir``: the flight logs (ground truth included, nothing dropped: lockstep time waits
        for the disk); None, the default for tests and tools, logs nothing."""
        self.instance = instance
        self.speed = speed
        self.cfg = SilConfig(rate_hz=rate_hz, seed=instance if seed is None else seed, feedback=feedback,
                             home=home or DEFAULT_HOME, geoid_separation_m=geoid_separation_m, vehicle=vehicle,
                             wind_ned_m_s=wind_ned_m_s, wind_gust_sigma_m_s=wind_gust_sigma_m_s)
        self.sim = make_simulator(self.cfg)
        self.clock = LockstepClock()
        self.wall = WallClock()
        specs = links if links is not None else (*sitl_links(instance, host), *(serial or []))
        self.app = VehicleApp(
            AppConfig(sysid=instance + 1, rate_hz=rate_hz,
                      state_dir=Path(state_dir) if state_dir is not None else Path(".mavfc") / f"instance{instance}",
                      param_file=Path(param_file) if param_file is not None else None, links=tuple(specs),
                      feedback=feedback, param_overrides=site_params(self.sim), name="mavfc sil",
                      log_dir=Path(log_dir) if log_dir is not None else None, groundtruth=self.sim.truth,
                      log_lossless=True),
            self.sim.hal(), self.clock, peer_clock=self.wall, wall=self.wall)
        self.state_dir = self.app.state_dir
        self.param_file = self.app.param_file
        self._next_sim_state = 0

    # what callers used to reach through the in-process Sil
    @property
    def sil(self) -> SilServer:
        return self

    @property
    def ap(self) -> Autopilot:
        return self.app.ap

    @property
    def bus(self) -> Bus:
        return self.app.bus

    @property
    def mav(self) -> Any:
        return self.app.mav

    @property
    def reboots(self) -> int:
        return self.app.reboots

    @property
    def t_s(self) -> float:
        return self.clock.now_us() * 1e-6

    def reboot(self) -> None:
        self.app.reboot()

    # ------------------------------------------------------------------ running
    def _send_sim_state(self) -> None:
        now_wall = self.wall.now_us()
        if now_wall >= self._next_sim_state:
            self._next_sim_state = now_wall + int(1e6 / SIM_STATE_HZ)
            self.app.mav.send_from(SIM_COMPID, sim_state_message(self.sim))

    def step(self) -> None:
        t = self.clock.now_us() + self.app.period_us
        self.sim.step_to(t)
        self.clock.set_us(t)
        self.app.step()
        self._send_sim_state()

    def run(self, duration_s: float | None = None, should_stop: Any = lambda: False) -> None:
        run_lockstep(self.app, self.clock, self.sim.step_to, speed=self.speed, duration_s=duration_s,
                     should_stop=should_stop, after_step=self._send_sim_state)

    def close(self) -> None:
        self.app.shutdown()


def cmd_sil(args: argparse.Namespace) -> int:
    try:
        speed = parse_speed(args.speed)
        home = parse_home(args.home)
        serial = [parse_serial(s) for s in args.serial]
        wind, gust = parse_wind(args.wind, args.gust)
        server = SilServer(args.instance, speed, home, args.seed, serial,
                           Path(args.state_dir) if args.state_dir else None,
                           Path(args.param_file) if args.param_file else None, args.rate, args.feedback, args.host,
                           log_dir=Path(args.log_dir) if args.log_dir else None, geoid_separation_m=args.geoid_sep,
                           vehicle=args.vehicle, wind_ned_m_s=wind, wind_gust_sigma_m_s=gust)
    except (ValueError, OSError, KeyError) as exc:  # a bad option, a port already in use
        print(f"mavfc sil: {exc}", file=sys.stderr)
        return 2
    n = args.instance
    api = 14540 + n if n <= 9 else 14549
    print(f"mavfc sil: instance {n}, sysid {n + 1}, speed {args.speed}, home {home}, state in {server.state_dir}, "
          f"logs in {args.log_dir or '(none)'}")
    if any(wind) or gust:
        print(f"  wind {wind[0]:g},{wind[1]:g},{wind[2]:g} m/s NED, gusts {gust:g} m/s")
    print(f"  {kernels.summary()}")
    print(f"  QGroundControl: UDP, listens on 14550 by default (vehicle port {18570 + n})")
    print(f"  MAVSDK: System().connect('udpin://0.0.0.0:{api}')  (vehicle port {14580 + n})")
    for s in serial:
        print(f"  serial: {s.device} at {s.baud} baud")
    sys.stdout.flush()
    run_app(server.app, lambda stop: server.run(args.duration, stop))
    return 0
