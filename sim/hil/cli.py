"""``mavfc-sim``: the physics and sensor models as a PX4 simulator-API server.

    mavfc-sim                                   # TCP 4560 on loopback, the paper's 1.5 kg frame, real time
    mavfc-sim --host 0.0.0.0 --vehicle x500     # open to the network, PX4's generic quad (PX4 motor order)
    mavfc-sim --udp 192.168.1.20:14560          # speak first to an autopilot bound on UDP
    mavfc-sim --serial /dev/ttyACM0:921600      # a board on a cable
    mavfc-sim --speed 10 --seed 3 --wind 2,0,0 --gust 0.5

The speed factor also comes from ``PX4_SIM_SPEED_FACTOR`` (as PX4's simulators read it);
``--speed`` wins. In lockstep (the default) the free-wheel phase before the first actuator message
runs in real time; after it the pair runs at ``--speed`` (``max``: as fast as both can go).
"""

from __future__ import annotations

import argparse
import math
import os
import sys

from .server import HilSimServer, SimServerConfig
from .transport import SerialPort, ServerTransport, TcpServer, UdpClient


def _speed(text: str) -> float:
    if text.lower() == "max":
        return math.inf
    v = float(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"speed must be > 0 or 'max', got {text!r}")
    return v


def _vec3(text: str) -> tuple[float, float, float]:
    parts = [float(x) for x in text.split(",")]
    if len(parts) != 3 or not all(math.isfinite(v) for v in parts):
        raise argparse.ArgumentTypeError(f"expected N,E,D, got {text!r}")
    return parts[0], parts[1], parts[2]


def _host_port(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def _dev_baud(text: str) -> tuple[str, int]:
    dev, _, baud = text.rpartition(":")
    if not dev or not baud.isdigit():
        raise argparse.ArgumentTypeError(f"expected DEVICE:BAUD, got {text!r}")
    return dev, int(baud)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mavfc-sim", description="mavfc's physics as a PX4 simulator-API server "
                                "(HIL_SENSOR / HIL_GPS / HIL_STATE_QUATERNION out, HIL_ACTUATOR_CONTROLS in)")
    p.add_argument("--host", default="127.0.0.1", help="TCP address to listen on (default loopback; 0.0.0.0: all)")
    p.add_argument("--port", type=int, default=4560, help="TCP port (default 4560, PX4's)")
    p.add_argument("--udp", type=_host_port, metavar="HOST:PORT", help="instead of TCP: send to an autopilot "
                   "bound there (PX4 -u, mavfc run --hil udp:...)")
    p.add_argument("--serial", type=_dev_baud, metavar="DEV:BAUD", help="instead of TCP: a board on a serial port")
    p.add_argument("--vehicle", default="ardrone", help="vehicle file: a name in sim/vehicles (ardrone, x500) or "
                   "a path")
    p.add_argument("--rate", type=int, default=250, help="HIL_SENSOR rate, Hz (default 250, PX4's)")
    p.add_argument("--speed", type=_speed, default=None, help="speed factor or 'max' (default "
                   "$PX4_SIM_SPEED_FACTOR, else 1)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise and gust seed")
    p.add_argument("--wind", type=_vec3, default=(0.0, 0.0, 0.0), metavar="N,E,D", help="mean wind, m/s NED")
    p.add_argument("--gust", type=float, default=0.0, help="gust standard deviation, m/s")
    p.add_argument("--home", type=_vec3, default=(47.397742, 8.545594, 488.0), metavar="LAT,LON,ALT")
    p.add_argument("--start-time-us", type=int, default=0, help="added to time_usec on the wire (jMAVSim starts "
                   "at the wall clock's microseconds; default 0, as Gazebo)")
    p.add_argument("--no-lockstep", action="store_true", help="free-run at --speed (HITL in real time)")
    p.add_argument("--stats", action="store_true", help="print the step counts and time split as JSON on exit")
    p.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    return p


def make_transport(args: argparse.Namespace) -> ServerTransport:
    if args.udp is not None:
        return UdpClient(*args.udp)
    if args.serial is not None:
        return SerialPort(*args.serial)
    return TcpServer(args.host, args.port)


def resolve_speed(arg: float | None, environ: dict[str, str] | os._Environ[str]) -> float:
    """``--speed`` if given, else ``PX4_SIM_SPEED_FACTOR`` (as PX4's simulators read it), else 1.
    Raises ValueError for a bad environment value."""
    if arg is not None:
        return arg
    env = environ.get("PX4_SIM_SPEED_FACTOR")
    if not env:
        return 1.0
    try:
        return _speed(env)
    except (ValueError, argparse.ArgumentTypeError):
        raise ValueError(f"PX4_SIM_SPEED_FACTOR={env!r} is not a number > 0 or 'max'") from None


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        speed = resolve_speed(args.speed, os.environ)
    except ValueError as exc:
        print(f"mavfc-sim: {exc}", file=sys.stderr)
        return 2
    cfg = SimServerConfig(vehicle=args.vehicle, rate_hz=args.rate, seed=args.seed, speed=speed,
                          lockstep=not args.no_lockstep, wind_ned_m_s=args.wind, wind_gust_sigma_m_s=args.gust,
                          home=args.home, start_time_us=args.start_time_us)
    try:
        transport = make_transport(args)
    except OSError as exc:
        print(f"mavfc-sim: {exc}", file=sys.stderr)
        return 2
    try:
        server = HilSimServer(cfg, transport, log=lambda m: print(m, file=sys.stderr, flush=True))
    except (ValueError, FileNotFoundError) as exc:
        print(f"mavfc-sim: {exc}", file=sys.stderr)
        return 2
    print(f"mavfc-sim: {server.sim.params.name}, {cfg.rate_hz} Hz, speed {speed:g}, "
          f"{'lockstep' if cfg.lockstep else 'free-run'}; {transport.describe()}; magnetic declination "
          f"{server.sim.params.mag.declination_deg:g} deg (the autopilot's ATT_MAG_DECL)", file=sys.stderr, flush=True)
    try:
        server.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        transport.close()
    if args.stats:
        import json

        print(json.dumps(server.stats()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
