"""``command``: the paper's command sender over MAVLink (arm, takeoff, land, modes, and the paper's
RATE / ANGLE / POSITION / TRAJECTORY setpoints flown in OFFBOARD).

    python -m gcs_tools command status               # connect and show mode, armed, position, battery
    python -m gcs_tools command arm
    python -m gcs_tools command takeoff 3            # metres above home; waits until there
    python -m gcs_tools command goto 2 2 -3          # offboard position, local NED m; waits within --radius
    python -m gcs_tools command position 0 0 -3 --duration 5   # stream one setpoint for 5 s
    python -m gcs_tools command rates 2 0 0 --duration 3       # body rates deg/s (+ thrust, default hover)
    python -m gcs_tools command angle 5 0 --duration 3         # roll pitch deg (+ thrust, --yaw)
    python -m gcs_tools command trajectory 2,2,-2 -2,2,-2 -2,-2,-2 2,-2,-2 2,2,-2
    python -m gcs_tools command trajectory --file square.txt   # one "north east down" per line
    python -m gcs_tools command mode POSCTL
    python -m gcs_tools command land                 # waits until landed and disarmed
    python -m gcs_tools command interactive          # one connection, verbs typed at a prompt

Offboard setpoints are streamed at 20 Hz (0.5 s before the switch to OFFBOARD, as PX4 needs);
when this program stops streaming, the vehicle's offboard-loss failsafe (``COM_OF_LOSS_T``)
holds position, which is the safe end of every setpoint command here.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from gcs_tools.link import GcsError, M, Vehicle

SETPOINT_PERIOD_S = 0.05
POSITION_MASK = 0x9F8  # ignore velocity, acceleration, yaw rate (MAVSDK set_position_ned)
RATES_MASK = 0x80  # ignore attitude
ATTITUDE_MASK = 0x07  # ignore body rates


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> list[float]:
    """w, x, y, z (FRD -> NED, ZYX Euler angles in rad), as SET_ATTITUDE_TARGET wants it."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def parse_points(texts: list[str], file: str | None) -> list[tuple[float, float, float]]:
    """Points from ``N,E,D`` arguments and/or a file of ``N E D`` (or ``N,E,D``) lines, '#' comments."""
    sources: list[tuple[str, str]] = [(f"argument {i + 1}", t) for i, t in enumerate(texts)]
    if file:
        try:
            lines = Path(file).read_text().splitlines()
        except OSError as exc:
            raise GcsError(f"cannot read {file}: {exc.strerror}") from None
        sources += [(f"{file}: line {n}", ln.split("#", 1)[0]) for n, ln in enumerate(lines, 1)]
    points = []
    for where, text in sources:
        fields = text.replace(",", " ").split()
        if not fields:
            continue
        try:
            n, e, d = (float(v) for v in fields)
        except ValueError:
            raise GcsError(f"{where}: expected a point as three numbers 'north,east,down' in metres, "
                           f"got {text.strip()!r}") from None
        if not all(math.isfinite(v) for v in (n, e, d)):
            raise GcsError(f"{where}: point {text.strip()!r} is not finite")
        points.append((n, e, d))
    if not points:
        raise GcsError("no points: give N,E,D arguments or --file")
    return points


class Sender:
    """Commands and offboard streaming for one vehicle."""

    def __init__(self, v: Vehicle) -> None:
        self.v = v
        self._offboard_streamed_at: float | None = None  # last setpoint of a confirmed OFFBOARD stream

    def _local(self) -> tuple[float, float, float] | None:
        m = self.v.last.get("LOCAL_POSITION_NED")
        return (m.x, m.y, m.z) if m is not None else None

    def _yaw(self) -> float:
        self.v.wait_until(lambda: "ATTITUDE" in self.v.last, 3.0, "ATTITUDE (the vehicle's yaw)")
        return float(self.v.last["ATTITUDE"].yaw)

    def stream(self, send: Callable[[], None], until: Callable[[], bool], timeout_s: float, what: str,
               progress: Callable[[], str] | None = None) -> None:
        """Send ``send()`` every 50 ms, asking for OFFBOARD after 0.5 s, until ``until()`` holds.

        OFFBOARD is asked for even when the heartbeat already shows it: a previous command's stream
        may just have timed out on the vehicle (its failsafe fires on the gap between two
        commands). Only a heartbeat sent after our accepted request confirms the mode; leaving it
        after that is an error (a failsafe or another GCS took over)."""
        if not self.v.armed:
            raise GcsError(f"the vehicle is disarmed (mode {self.v.mode}): take off first (`command takeoff`)")
        t0 = time.monotonic()
        deadline = t0 + timeout_s
        next_send = t0
        requested_at: float | None = None
        hb_at_request = None
        confirmed = False
        if self._offboard_streamed_at is not None and t0 - self._offboard_streamed_at < 0.3:
            requested_at, confirmed = t0, True  # the next point of a trajectory: the stream never stopped
        last_print = t0
        while not until() or not confirmed:
            now = time.monotonic()
            if now > deadline:
                raise GcsError(f"timed out after {timeout_s:g} s waiting for {what} (mode {self.v.mode})")
            if now >= next_send:
                send()
                next_send = now + SETPOINT_PERIOD_S
                self._offboard_streamed_at = now if confirmed else None
            if requested_at is None and now - t0 >= 0.5:
                hb_at_request = self.v.heartbeat
                if self.v.set_mode("OFFBOARD") != 0:
                    raise GcsError("the vehicle refused OFFBOARD: arm and take off first "
                                   "(`command arm`, `command takeoff`)")
                requested_at = now = time.monotonic()
                send()
                next_send = now + SETPOINT_PERIOD_S
            if requested_at is not None and self.v.heartbeat is not hb_at_request:
                if self.v.mode == "OFFBOARD":
                    confirmed = True
                elif confirmed:
                    raise GcsError(f"the vehicle left OFFBOARD (now {self.v.mode}); "
                                   f"a failsafe or another GCS took over")
                hb_at_request = None if confirmed else self.v.heartbeat
            if requested_at is not None and not confirmed and now - requested_at > 4.0:
                raise GcsError(f"OFFBOARD was accepted but the vehicle shows {self.v.mode}")
            if progress and now - last_print >= 1.0:
                last_print = now
                print(f"  {progress()}")
            self.v.recv(None, 0.01)

    def position(self, n: float, e: float, d: float, yaw_deg: float | None, radius: float | None,
                 duration_s: float | None, timeout_s: float) -> None:
        yaw = math.radians(yaw_deg) if yaw_deg is not None else self._yaw()
        mav, sysid = self.v.mav, self.v.sysid

        def send() -> None:
            mav.set_position_target_local_ned_send(0, sysid, 1, M.MAV_FRAME_LOCAL_NED, POSITION_MASK,
                                                   n, e, d, 0, 0, 0, 0, 0, 0, yaw, 0)

        def error() -> float:
            p = self._local()
            return math.dist(p, (n, e, d)) if p else math.inf

        if duration_s is not None:
            t_end = time.monotonic() + duration_s
            self.stream(send, lambda: time.monotonic() >= t_end, duration_s + 10, "the setpoint time",
                        lambda: f"distance to ({n:g}, {e:g}, {d:g}): {error():.2f} m")
        else:
            assert radius is not None
            self.stream(send, lambda: error() <= radius, timeout_s, f"({n:g}, {e:g}, {d:g}) within {radius:g} m",
                        lambda: f"distance to ({n:g}, {e:g}, {d:g}): {error():.2f} m")
        print(f"at ({n:g}, {e:g}, {d:g}): {error():.2f} m away")

    def attitude(self, q: list[float], rates_rad_s: tuple[float, float, float], mask: int, thrust: float | None,
                 duration_s: float) -> None:
        if thrust is None:
            thrust = self.hover_thrust()
        if not 0.0 <= thrust <= 1.0:
            raise GcsError(f"thrust must be between 0 and 1, got {thrust:g}")
        mav, sysid = self.v.mav, self.v.sysid

        def send() -> None:
            mav.set_attitude_target_send(0, sysid, 1, mask, q, *rates_rad_s, thrust)

        def state() -> str:
            a = self.v.last.get("ATTITUDE")
            if a is None:
                return "no ATTITUDE yet"
            return (f"roll {math.degrees(a.roll):6.2f} pitch {math.degrees(a.pitch):6.2f} deg, rates "
                    f"{math.degrees(a.rollspeed):6.2f} {math.degrees(a.pitchspeed):6.2f} "
                    f"{math.degrees(a.yawspeed):6.2f} deg/s")

        t_end = time.monotonic() + duration_s + 0.5
        self.stream(send, lambda: time.monotonic() >= t_end, duration_s + 10, "the setpoint time", state)
        print(f"done: {state()}")

    def hover_thrust(self) -> float:
        """The vehicle's own MPC_THR_HOVER, so a rate or angle setpoint without thrust holds altitude."""
        self.v.mav.param_request_read_send(self.v.sysid, 1, b"MPC_THR_HOVER", -1)
        m = self.v.recv("PARAM_VALUE", 3.0, cond=lambda m: m.param_id.rstrip("\x00") == "MPC_THR_HOVER")
        if m is None:
            raise GcsError("no thrust given and the vehicle has no MPC_THR_HOVER parameter: pass a thrust (0..1)")
        return float(m.param_value)

    def takeoff(self, alt: float | None, wait: bool) -> int:
        if alt is not None:
            if not (math.isfinite(alt) and alt > 0):
                raise GcsError(f"takeoff altitude must be a positive number of metres, got {alt:g}")
            self.v.mav.param_set_send(self.v.sysid, 1, b"MIS_TAKEOFF_ALT", alt, M.MAV_PARAM_TYPE_REAL32)
            m = self.v.recv("PARAM_VALUE", 3.0, cond=lambda m: m.param_id.rstrip("\x00") == "MIS_TAKEOFF_ALT")
            if m is None or abs(m.param_value - alt) > 1e-3:
                raise GcsError(f"the vehicle refused MIS_TAKEOFF_ALT = {alt:g} "
                               f"(it kept {m.param_value:g})" if m else "no answer to MIS_TAKEOFF_ALT")
        else:
            self.v.mav.param_request_read_send(self.v.sysid, 1, b"MIS_TAKEOFF_ALT", -1)
            m = self.v.recv("PARAM_VALUE", 3.0, cond=lambda m: m.param_id.rstrip("\x00") == "MIS_TAKEOFF_ALT")
            alt = float(m.param_value) if m else None
        if not self.v.armed and self.v.command("arm", M.MAV_CMD_COMPONENT_ARM_DISARM, 1) != 0:
            return 1
        r = self.v.command("takeoff", M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
        if r == 0 and wait and alt is not None:
            def rel_alt() -> float:
                g = self.v.last.get("GLOBAL_POSITION_INT")
                return g.relative_alt / 1000.0 if g else 0.0
            self.v.wait_until(lambda: rel_alt() >= alt - 0.2, 60.0, f"the climb to {alt:g} m",
                              lambda: f"altitude {rel_alt():.2f} m")
            print(f"at {rel_alt():.2f} m, mode {self.v.mode}")
        return r

    def wait_disarmed(self, timeout_s: float) -> None:
        def alt() -> str:
            g = self.v.last.get("GLOBAL_POSITION_INT")
            return f"altitude {g.relative_alt / 1000.0:.2f} m, mode {self.v.mode}" if g else self.v.mode
        self.v.wait_until(lambda: not self.v.armed, timeout_s, "landing and disarm", alt)
        print(f"landed and disarmed ({alt()})")


def status(v: Vehicle) -> str:
    """One screen of what a GCS shows first; waits up to 2 s for the streams."""
    want = ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "SYS_STATUS")
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline and not all(k in v.last for k in want):
        v.recv(None, 0.1)
    hb = v.heartbeat
    lines = [f"vehicle {v.sysid} on {v.url}: mode {v.mode}, {'ARMED' if v.armed else 'disarmed'}, "
             f"autopilot {hb.autopilot} type {hb.type}"]
    if (g := v.last.get("GLOBAL_POSITION_INT")) is not None:
        lines.append(f"  position {g.lat / 1e7:.7f}, {g.lon / 1e7:.7f}, {g.alt / 1000:.2f} m AMSL, "
                     f"{g.relative_alt / 1000:.2f} m above home")
    if (p := v.last.get("LOCAL_POSITION_NED")) is not None:
        lines.append(f"  local NED {p.x:.2f} {p.y:.2f} {p.z:.2f} m, velocity {p.vx:.2f} {p.vy:.2f} {p.vz:.2f} m/s")
    if (a := v.last.get("ATTITUDE")) is not None:
        lines.append(f"  attitude roll {math.degrees(a.roll):.1f} pitch {math.degrees(a.pitch):.1f} "
                     f"yaw {math.degrees(a.yaw):.1f} deg")
    if (b := v.last.get("SYS_STATUS")) is not None:
        ready = bool(b.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK)
        lines.append(f"  battery {b.voltage_battery / 1000:.2f} V {b.battery_remaining} %, "
                     f"{'ready to arm' if ready else 'NOT ready to arm (pre-arm checks)'}")
    return "\n".join(lines)


def interactive(v: Vehicle, lines: Iterable[str] | None = None) -> int:
    """The paper's command sender as a prompt: each line is a verb as on the command line. One
    connection throughout, so a trajectory typed after a goto continues the same vehicle session."""
    parser = argparse.ArgumentParser(prog="", add_help=False, exit_on_error=False)
    add_arguments(parser)
    tty = lines is None and sys.stdin.isatty()
    reader = iter(lines) if lines is not None else None
    print("connected; verbs as on the command line (status, arm, takeoff 3, goto 1 0 -3, ...); 'help', 'quit'")
    failures = 0
    while True:
        if tty:
            print("mavfc> ", end="", flush=True)
        line = sys.stdin.readline() if reader is None else next(reader, None)
        if line is None or line == "" or line.strip() in ("quit", "exit"):
            return 1 if failures else 0
        words = [" " + w if w[:1] == "-" and w[1:2].isdigit() and "," in w else w for w in shlex.split(line)]
        if not words:
            continue
        if words[0] == "help":
            parser.print_help()
            continue
        try:
            a = parser.parse_args(words)
            if a.verb == "interactive":
                continue
            failures += run(a, v) != 0
        except (argparse.ArgumentError, SystemExit) as exc:
            print(f"? {exc}" if isinstance(exc, argparse.ArgumentError) else "? type 'help' for the verbs")
            failures += 1
        except GcsError as exc:
            print(f"error: {exc}")
            failures += 1


def add_arguments(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest="verb", required=True, metavar="VERB")
    sub.add_parser("status", help="connect and print the vehicle's mode, arming, position and battery")
    sub.add_parser("interactive", help="keep one connection and read verbs from the terminal ('help', 'quit')")
    for name in ("arm", "disarm"):
        p = sub.add_parser(name, help=f"{name} the motors")
        p.add_argument("--force", action="store_true", help="skip the pre-arm checks / disarm in the air")
    p = sub.add_parser("takeoff", help="arm if needed and climb to ALT m above home (default MIS_TAKEOFF_ALT)")
    p.add_argument("alt", nargs="?", type=float)
    p.add_argument("--no-wait", action="store_true")
    for name in ("land", "rtl"):
        p = sub.add_parser(name, help="land here" if name == "land" else "return to launch and land")
        p.add_argument("--no-wait", action="store_true")
        p.add_argument("--timeout", type=float, default=120.0)
    p = sub.add_parser("mode", help="switch flight mode (PX4 names: POSCTL, ALTCTL, ACRO, HOLD, MISSION, ...)")
    p.add_argument("name")
    for name, text in (("goto", "fly to a local NED position (m) and wait within --radius"),
                       ("position", "stream a local NED position setpoint (m) for --duration s")):
        p = sub.add_parser(name, help=text)
        for axis in ("north", "east", "down"):
            p.add_argument(axis, type=float)
        p.add_argument("--yaw", type=float, help="heading in degrees (default: keep the current one)")
        p.add_argument("--radius", type=float, default=0.3, help="arrival radius in m (goto)")
        p.add_argument("--duration", type=float, default=None if name == "goto" else 5.0)
        p.add_argument("--timeout", type=float, default=60.0)
    p = sub.add_parser("rates", help="RATE mode: body rates in deg/s and thrust 0..1 for --duration s")
    for axis in ("roll", "pitch", "yaw"):
        p.add_argument(axis, type=float)
    p.add_argument("thrust", nargs="?", type=float, help="0..1 (default: the vehicle's MPC_THR_HOVER)")
    p.add_argument("--duration", type=float, default=3.0)
    p = sub.add_parser("angle", help="ANGLE mode: roll and pitch in degrees and thrust 0..1 for --duration s")
    for axis in ("roll", "pitch"):
        p.add_argument(axis, type=float)
    p.add_argument("thrust", nargs="?", type=float, help="0..1 (default: the vehicle's MPC_THR_HOVER)")
    p.add_argument("--yaw", type=float, help="heading in degrees (default: keep the current one)")
    p.add_argument("--duration", type=float, default=3.0)
    p = sub.add_parser("trajectory", help="TRAJECTORY: fly through points N,E,D (m), each within --radius")
    p.add_argument("points", nargs="*")
    p.add_argument("--file", help="a file of 'north east down' lines")
    p.add_argument("--radius", type=float, default=0.3)
    p.add_argument("--yaw", type=float)
    p.add_argument("--timeout", type=float, default=60.0, help="seconds allowed per point")


def run(a: argparse.Namespace, v: Vehicle) -> int:
    if a.verb == "interactive":
        return interactive(v)
    s = Sender(v)
    if a.verb == "status":
        print(status(v))
        return 0
    if a.verb in ("arm", "disarm"):
        magic = (2989 if a.verb == "arm" else 21196) if a.force else 0
        return 0 if v.command(a.verb, M.MAV_CMD_COMPONENT_ARM_DISARM, 1 if a.verb == "arm" else 0, magic) == 0 else 1
    if a.verb == "takeoff":
        return 0 if s.takeoff(a.alt, not a.no_wait) == 0 else 1
    if a.verb in ("land", "rtl"):
        cmd = M.MAV_CMD_NAV_LAND if a.verb == "land" else M.MAV_CMD_NAV_RETURN_TO_LAUNCH
        if v.command(a.verb, cmd, *[math.nan] * 7) != 0:
            return 1
        if not a.no_wait:
            s.wait_disarmed(a.timeout)
        return 0
    if a.verb == "mode":
        return 0 if v.set_mode(a.name) == 0 else 1
    if a.verb in ("goto", "position"):
        s.position(a.north, a.east, a.down, a.yaw, a.radius, a.duration, a.timeout)
        return 0
    if a.verb in ("rates", "angle"):
        if a.verb == "rates":
            rates = (math.radians(a.roll), math.radians(a.pitch), math.radians(a.yaw))
            s.attitude([0.0, 0.0, 0.0, 0.0], rates, RATES_MASK, a.thrust, a.duration)
        else:
            yaw = math.radians(a.yaw) if a.yaw is not None else s._yaw()
            q = quaternion_from_euler(math.radians(a.roll), math.radians(a.pitch), yaw)
            s.attitude(q, (0.0, 0.0, 0.0), ATTITUDE_MASK, a.thrust, a.duration)
        return 0
    if a.verb == "trajectory":
        points = parse_points(a.points, a.file)
        for i, (n, e, d) in enumerate(points, 1):
            print(f"point {i}/{len(points)}: ({n:g}, {e:g}, {d:g})")
            s.position(n, e, d, a.yaw, a.radius, None, a.timeout)
        print(f"trajectory done: {len(points)} points")
        return 0
    raise GcsError(f"unknown verb {a.verb}")
