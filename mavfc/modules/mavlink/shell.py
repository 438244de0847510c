"""The MAVLink shell: SERIAL_CONTROL on device SERIAL_CONTROL_DEV_SHELL, as PX4 serves its console
to QGroundControl's MAVLink Console, MAVSDK's Shell plugin and MAVProxy.

The client sends typed bytes in SERIAL_CONTROL (``count`` bytes of ``data``); with the RESPOND
flag it wants the output back, which goes out as SERIAL_CONTROL with the REPLY flag, the same
device, up to 70 bytes each, within the link's byte budget (``Priority.NORMAL``, so a radio is
never overrun). Output goes back even without RESPOND (PX4 would close its shell): MAVSDK 4.1's
Shell plugin sends its first command with ``flags = 0`` although a receiver is subscribed (its
callback list registers the subscription lazily), and would otherwise never see that answer.
EXCLUSIVE, BLOCKING and MULTI are accepted and need nothing here: there is one shell per link and
output is always sent as soon as the budget allows. Lines end at ``\\n`` or ``\\r``;
each line is echoed and ends with the ``nsh> `` prompt, as NuttShell does.

Commands (the researcher's ``rostopic echo``, over the radio):

* ``listener TOPIC [-n N]``: the next N (default 1) messages of a bus topic as they are published
  (the last one at once if it was published within the last second); gives up after 3 s;
* ``param show [PATTERN]`` (``*`` wildcards) and ``param set NAME VALUE`` (refusals change nothing);
* ``status``: arming, mode, battery, position, GCS link;
* ``top``: each module's loop statistics from ``Autopilot.loop_stats()`` when it exists, otherwise
  what every module exposes today (trigger or rate, error count);
* ``help``.

The shell reaches the bus and parameters through the MAVLink module; the module list (for
``top``) comes from the ``autopilot`` callable it is given, or else from the Autopilot that owns
the bus (``bus.on_error`` is its bound method).
"""

from __future__ import annotations

import fnmatch
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mavfc.bus import Bus
from mavfc.clock import Clock
from mavfc.loop import LoopStats, format_loop_stats
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import Link, Priority
from mavfc.msgs import TOPICS, NavState
from mavfc.params import ParamRegistry

DEVICE = M.SERIAL_CONTROL_DEV_SHELL
REPLY = M.SERIAL_CONTROL_FLAG_REPLY
CHUNK = 70
PROMPT = "nsh> "
LISTEN_TIMEOUT_US = 3_000_000
MAX_LINE = 256
HELP = """Commands:
  listener TOPIC [-n N]   print the next N messages of a bus topic
  param show [PATTERN]    list parameters (wildcards: MC_*)
  param set NAME VALUE    set a parameter
  status                  arming, mode, battery, position, link
  top                     per-module loop statistics
  help                    this text
"""


@dataclass
class _Listen:
    topic: str
    sub: Any
    left: int
    deadline_us: int


@dataclass
class _Session:
    link: Link
    line: bytearray = field(default_factory=bytearray)
    out: deque[bytes] = field(default_factory=deque)
    listen: _Listen | None = None


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if hasattr(v, "name") and isinstance(v, int):
        return f"{int(v)} ({v.name})"
    return str(v)


def format_message(topic: str, msg: Any, now_us: int) -> str:
    """PX4 ``listener`` style: the topic, then one field per line."""
    lines = [f"TOPIC: {topic}", f" {type(msg).__name__}"]
    for name, v in zip(msg._fields, msg, strict=True):
        extra = f" ({(now_us - v) / 1e6:.3f} s ago)" if name == "timestamp_us" and isinstance(v, int) else ""
        lines.append(f"    {name}: {_fmt(v)}{extra}")
    return "\n".join(lines) + "\n"


class Shell:
    def __init__(self, bus: Bus, params: ParamRegistry, clock: Clock, wall: Clock,
                 autopilot: Callable[[], Any] | None = None) -> None:
        self.bus, self.params, self.clock, self.wall = bus, params, clock, wall
        self._autopilot = autopilot
        self._sessions: dict[int, _Session] = {}
        self.commands = 0

    # ------------------------------------------------------------------ MAVLink side
    def handle(self, link: Link, msg: Any) -> bool:
        if msg.device != DEVICE or msg.flags & REPLY:
            return False
        s = self._sessions.get(link.link_id)
        if s is None:
            s = self._sessions[link.link_id] = _Session(link)
        s.link = link
        n = max(0, min(int(msg.count), CHUNK))
        for b in bytes(msg.data[:n]):
            if b in (10, 13):
                if s.line or b == 10:
                    self._run_line(s, s.line.decode("utf-8", "replace"))
                s.line.clear()
            elif b in (8, 127):  # backspace
                del s.line[-1:]
            elif b == 3:  # Ctrl-C stops a listener
                s.listen = None
                self._write(s, "^C\n" + PROMPT)
            elif len(s.line) < MAX_LINE:
                s.line.append(b)
        return True

    def poll(self) -> None:
        """Continue listeners and send queued output within each link's budget."""
        for s in self._sessions.values():
            if s.listen is not None:
                try:
                    self._continue_listen(s)
                except Exception as exc:  # noqa: BLE001 - the streams after us must still go out
                    s.listen = None
                    self._write(s, f"listener: error: {exc}\n{PROMPT}")
            while s.out:
                data = s.out[0]
                frame = M.MAVLink_serial_control_message(DEVICE, REPLY, 0, 0, len(data),
                                                         data + bytes(CHUNK - len(data)))
                if not s.link.send(frame, Priority.NORMAL):
                    break
                s.out.popleft()

    def _write(self, s: _Session, text: str) -> None:
        raw = text.replace("\r\n", "\n").replace("\n", "\r\n").encode("utf-8", "replace")
        for i in range(0, len(raw), CHUNK):
            s.out.append(raw[i:i + CHUNK])

    # ------------------------------------------------------------------ commands
    def _run_line(self, s: _Session, line: str) -> None:
        line = line.strip()
        self._write(s, line + "\n")
        if not line:
            self._write(s, PROMPT)
            return
        self.commands += 1
        argv = line.split()
        cmd = {"help": self._help, "listener": self._listener, "param": self._param, "status": self._status,
               "top": self._top}.get(argv[0])
        try:
            out = cmd(s, argv[1:]) if cmd is not None else f"{argv[0]}: command not found (try help)\n"
        except Exception as exc:  # noqa: BLE001 - a bad command must not stop the link
            out = f"{argv[0]}: error: {type(exc).__name__}: {exc}\n"
        if out is None:  # a listener in progress prints the prompt when it ends
            return
        self._write(s, out + PROMPT)

    def _help(self, s: _Session, args: list[str]) -> str:
        return HELP

    def _listener(self, s: _Session, args: list[str]) -> str | None:
        if not args:
            return "usage: listener TOPIC [-n N]\n"
        topic, n = args[0], 1
        if topic not in TOPICS:
            close = [t for t in TOPICS if topic in t]
            return f"listener: unknown topic {topic}" + (f" (did you mean: {', '.join(close[:5])})" if close
                                                         else "") + "\n"
        if "-n" in args:
            i = args.index("-n")
            try:
                n = int(args[i + 1])
            except (IndexError, ValueError):
                return "listener: -n needs a number\n"
            if not 1 <= n <= 100:
                return "listener: -n must be 1..100\n"
        sub = self.bus.subscription(topic)
        now = self.clock.now_us()
        last = sub.latest()
        s.listen = _Listen(topic, sub, n, self.wall.now_us() + LISTEN_TIMEOUT_US)
        if last is not None and now - last.timestamp_us <= 1_000_000:
            sub.update()
            self._write(s, format_message(topic, last, now))
            s.listen.left -= 1
        if s.listen.left <= 0:
            s.listen = None
            return ""
        return None

    def _continue_listen(self, s: _Session) -> None:
        ls = s.listen
        assert ls is not None
        msg = ls.sub.update()
        if msg is not None:
            self._write(s, format_message(ls.topic, msg, self.clock.now_us()))
            ls.left -= 1
        if ls.left <= 0:
            s.listen = None
            self._write(s, PROMPT)
        elif self.wall.now_us() > ls.deadline_us:
            s.listen = None
            self._write(s, f"listener: no (more) {ls.topic} messages within 3 s\n{PROMPT}")

    def _param(self, s: _Session, args: list[str]) -> str:
        if not args or args[0] not in ("show", "set"):
            return "usage: param show [PATTERN] | param set NAME VALUE\n"
        if args[0] == "show":
            pat = args[1].upper() if len(args) > 1 else "*"
            names = [n for n in self.params.names() if fnmatch.fnmatchcase(n, pat)]
            lines = []
            for n in names:
                v = self.params.get(n)
                d = self.params.declaration(n)
                lines.append(f"  {n:<16} {v:d}" if d.is_int else f"  {n:<16} {v:.6g}")
            return "\n".join(lines) + f"\n {len(names)}/{len(self.params)} parameters\n"
        if len(args) != 3:
            return "usage: param set NAME VALUE\n"
        name = args[1].upper()
        r = self.params.set(name, args[2])
        if not r.ok:
            return f"param set: refused: {r.reason}\n"
        return f"  {name}: {_fmt(r.value)}\n"

    def _status(self, s: _Session, args: list[str]) -> str:
        latest = self.bus.latest
        st, bat, lp = latest("vehicle_status"), latest("battery_status"), latest("vehicle_local_position")
        tel = latest("telemetry_status")
        out = [f"uptime: {self.clock.now_us() / 1e6:.1f} s"]
        if st is not None:
            out.append(f"armed: {st.armed}  mode: {NavState(st.nav_state).name}  failsafe: {st.failsafe}"
                       f"  prearm_ok: {st.prearm_ok}")
        if bat is not None:
            out.append(f"battery: {bat.voltage_v:.2f} V  {bat.current_a:.1f} A  {100 * bat.remaining_frac:.0f} %")
        if lp is not None:
            p = lp.position_ned_m
            out.append(f"position NED: {p[0]:.2f} {p[1]:.2f} {p[2]:.2f} m")
        if tel is not None:
            out.append(f"GCS heartbeat age: {tel.gcs_heartbeat_age_s:.1f} s")
        return "\n".join(out) + "\n"

    def _find_autopilot(self) -> Any:
        if self._autopilot is not None:
            return self._autopilot()
        return getattr(self.bus.on_error, "__self__", None)

    def _top(self, s: _Session, args: list[str]) -> str:
        ap = self._find_autopilot()
        if ap is None:
            return "top: no module information\n"
        stats = getattr(ap, "loop_stats", None)
        if callable(stats):
            st = stats()
            if isinstance(st, LoopStats):  # the Autopilot's typed records
                return format_loop_stats(st) + "\n"
            return _format_stats(st)
        lines = [f"{'module':<22}{'runs on':<28}{'errors':>7}"]
        for m in getattr(ap, "modules", ()):
            how = f"{m.rate_hz():g} Hz" if m.TRIGGER is None else f"on {m.TRIGGER}"
            lines.append(f"{m.NAME:<22}{how:<28}{m.errors:>7}")
        lines.append("(loop times need Autopilot.loop_stats())")
        return "\n".join(lines) + "\n"


def _format_stats(stats: Any) -> str:
    """``loop_stats()`` as a table: a mapping of module name -> mapping of figures, or a list of
    mappings with a ``name``; every figure is printed as it comes."""
    rows = list(stats.items()) if isinstance(stats, dict) else [(r.get("name", "?"), r) for r in stats]
    out = []
    for name, r in rows:
        if isinstance(r, dict):
            figures = r
        elif hasattr(r, "_asdict"):
            figures = r._asdict()
        elif hasattr(r, "__dict__"):
            figures = vars(r)
        else:
            figures = {"value": r}
        out.append(f"{name:<22}" + "  ".join(f"{k}={_fmt(v)}" for k, v in figures.items() if k != "name"))
    return "\n".join(out) + "\n"
