"""The ``mavfc run`` subcommand: options and exit codes. Kept apart from :mod:`mavfc.app.run` so
``mavfc --help`` does not load the flight stack and the MAVLink dialect."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

DEFAULT_HOME = (47.397742, 8.545594, 488.0)


def example_config() -> str:
    from importlib.resources import files

    return (files("mavfc.app") / "examples" / "paper-build.toml").read_text()


def register_run(sub: Any) -> None:
    p = sub.add_parser("run", help="fly: the autopilot on the Raspberry Pi's drivers (--emulate: against "
                       "chip emulators fed by the simulator)")
    p.add_argument("--config", metavar="FILE.toml", help="vehicle, hardware and links (see --example-config)")
    p.add_argument("--example-config", action="store_true", help="print the paper's build as a config to start from")
    p.add_argument("--emulate", action="store_true", help="the same drivers against emulated chips (no hardware)")
    p.add_argument("--hil", default=None, metavar="tcp:HOST:PORT|udp:HOST:PORT|serial:DEV:BAUD",
                   help="hardware-in-the-loop: sensors from a PX4 simulator-API peer (mavfc-sim, jMAVSim, Gazebo "
                   "classic) instead of the drivers; the simulator's time is the clock (hardware tables optional)")
    p.add_argument("--speed", default=None, help="with --emulate: speed factor or 'max' (default 1)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds (emulated: simulated)")
    p.add_argument("--seed", type=int, default=0, help="with --emulate: sensor-noise seed")
    p.add_argument("--home", default=None, help="with --emulate: LAT,LON,ALT of the launch point")
    p.add_argument("--state-dir", default=None, help="override [vehicle] state_dir (with --emulate the default "
                   "is STATE_DIR/emulated, so desk runs never touch the flight parameters)")
    p.add_argument("--log-dir", default=None, help="override [vehicle] log_dir: where the flight logs go "
                   "(default ./logs when the config names none)")
    p.set_defaults(func=cmd_run)


def _parse_speed(text: str) -> float:
    if text.lower() == "max":
        return math.inf
    v = float(text)
    if not v > 0:
        raise ValueError
    return v


def _parse_home(text: str) -> tuple[float, float, float]:
    parts = [float(x) for x in text.split(",")]
    if len(parts) != 3 or not (-90 <= parts[0] <= 90 and -180 <= parts[1] <= 180):
        raise ValueError
    return parts[0], parts[1], parts[2]


def cmd_run(args: Any) -> int:
    from .config import ConfigError, load_config
    from .run import BootError, emulation_refused, find_emulation, run_vehicle

    def fail(msg: str) -> int:
        print(f"mavfc run: {msg}" if not msg.startswith("mavfc run") else msg, file=sys.stderr)
        return 2

    if args.example_config:
        sys.stdout.write(example_config())
        return 0
    if not args.config:
        return fail("--config FILE.toml is required (start from: mavfc run --example-config > pi.toml)")
    hil = getattr(args, "hil", None)
    if hil is not None and args.emulate:
        return fail("--hil and --emulate are exclusive (the sensors come from one place)")
    if hil is not None and (args.speed is not None or args.home is not None):
        return fail("with --hil the simulator sets the speed and the home (mavfc-sim --speed, --home)")
    if not args.emulate and hil is None and (args.speed is not None or args.home is not None):
        return fail("--speed and --home need --emulate (real hardware runs in real time, where it is)")
    try:
        speed = _parse_speed(args.speed) if args.speed is not None else 1.0
    except ValueError:
        return fail(f"--speed: expected a number > 0 or 'max', got {args.speed!r}")
    try:
        home = _parse_home(args.home) if args.home is not None else DEFAULT_HOME
    except ValueError:
        return fail(f"--home: expected LAT,LON,ALT with a valid latitude and longitude, got {args.home!r}")
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        return fail(str(exc))
    factory = None
    if args.emulate:
        factory = find_emulation()
        if factory is None:
            return fail(emulation_refused())
    state_dir = Path(args.state_dir) if args.state_dir else None
    log_dir = args.log_dir or cfg.log_dir or Path("logs")  # the issue: "--log-dir DIR ... (default ./logs)"
    try:
        run_vehicle(cfg, emulation_factory=factory, speed=speed, duration_s=args.duration, seed=args.seed,
                    home=home, state_dir=state_dir, log_dir=Path(log_dir), **({"hil": hil} if hil is not None else {}))
    except (ConfigError, BootError) as exc:
        return fail(str(exc))
    return 0
