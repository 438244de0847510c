"""``attitude``: a live attitude indicator in the browser (the paper's visualisation plugin).

    python -m gcs_tools attitude                      # then open http://127.0.0.1:8080
    python -m gcs_tools attitude --url udpin:0.0.0.0:14540 --port 8081

An artificial horizon (SVG) rotated by roll and shifted by pitch, with heading, flight mode,
armed state and altitude, fed from ATTITUDE, VFR_HUD, HEARTBEAT and GLOBAL_POSITION_INT.
Endpoints: ``/`` the page, ``/state`` one JSON snapshot, ``/events`` Server-Sent Events at 20 Hz
(the page uses them; it falls back to polling ``/state`` if the stream breaks). Standard library
only (``http.server``); the page needs no network, so it works on a field laptop.

Drawing convention (an aircraft's attitude indicator): a right roll turns the world
anticlockwise on the screen (the horizon's right end rises); nose up moves the horizon down,
``PX_PER_DEG`` pixels per degree along the aircraft's vertical axis.
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from gcs_tools.link import GcsError, M, mode_name, open_connection

PX_PER_DEG = 4.0
SKY, GROUND = "#3b8fd9", "#8a5a2b"


class Telemetry:
    """Reads a MAVLink connection in a thread and keeps the latest attitude state (thread-safe)."""

    def __init__(self, url: str) -> None:
        self.conn = open_connection(url)
        self._lock = threading.Lock()
        self._state: dict[str, Any] = {"connected": False, "roll_deg": 0.0, "pitch_deg": 0.0, "yaw_deg": 0.0,
                                       "heading_deg": None, "mode": "-", "armed": False, "alt_m": None,
                                       "relative_alt_m": None, "groundspeed_m_s": None, "climb_m_s": None,
                                       "sysid": None, "age_s": None}
        self._last_rx = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="attitude-mavlink")
        self._thread.start()

    def _run(self) -> None:
        last_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now - last_hb > 1.0:
                last_hb = now
                try:
                    self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                except OSError:
                    pass  # udpin before the vehicle's first packet: nowhere to send yet
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is not None:
                self.update(msg)

    def update(self, msg: Any) -> None:
        t = msg.get_type()
        if msg.get_srcComponent() != 1:  # the autopilot only (not the simulator's component 51)
            return
        with self._lock:
            s = self._state
            if s["sysid"] is not None and msg.get_srcSystem() != s["sysid"]:
                return  # the first vehicle seen; one page per vehicle
            if t == "HEARTBEAT":
                if msg.type == M.MAV_TYPE_GCS:
                    return
                s.update(mode=mode_name(msg.custom_mode), armed=bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED),
                         sysid=msg.get_srcSystem())
            elif t == "ATTITUDE":
                s.update(roll_deg=math.degrees(msg.roll), pitch_deg=math.degrees(msg.pitch),
                         yaw_deg=math.degrees(msg.yaw) % 360.0)
            elif t == "VFR_HUD":
                s.update(heading_deg=float(msg.heading), groundspeed_m_s=msg.groundspeed, climb_m_s=msg.climb)
            elif t == "GLOBAL_POSITION_INT":
                s.update(alt_m=msg.alt / 1000.0, relative_alt_m=msg.relative_alt / 1000.0)
                if msg.hdg != 65535 and s["heading_deg"] is None:
                    s["heading_deg"] = msg.hdg / 100.0
            else:
                return
            s["connected"] = True
            self._last_rx = time.monotonic()

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            s = dict(self._state)
        s["age_s"] = round(time.monotonic() - self._last_rx, 2) if self._last_rx else None
        if s["age_s"] is not None and s["age_s"] > 3.0:
            s["connected"] = False  # as QGC: communication lost after ~3 s without messages
        return s

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self.conn.close()


PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>mavfc attitude</title>
<style>
 body { background:#202428; color:#eee; font:16px system-ui, sans-serif; margin:0; }
 #wrap { display:flex; gap:24px; padding:16px; align-items:flex-start; }
 table td { padding:2px 10px 2px 0; } .v { font-weight:bold; font-variant-numeric:tabular-nums; }
 #link.lost { color:#f55; }
</style></head><body><div id="wrap">
<svg id="adi" width="400" height="400" viewBox="-200 -200 400 400">
 <defs><clipPath id="dial"><circle r="190"/></clipPath></defs>
 <g clip-path="url(#dial)">
  <g id="world">
   <rect x="-1000" y="-1000" width="2000" height="1000" fill="__SKY__"/>
   <rect x="-1000" y="0" width="2000" height="1000" fill="__GROUND__"/>
   <line x1="-1000" y1="0" x2="1000" y2="0" stroke="#fff" stroke-width="2"/>
   <g id="ladder" stroke="#fff" stroke-width="1.5"></g>
  </g>
 </g>
 <circle r="190" fill="none" stroke="#111" stroke-width="6"/>
 <g id="aircraft" stroke="#ffd400" stroke-width="5" fill="none">
  <polyline points="-70,0 -25,0 -12,12 0,0 12,12 25,0 70,0"/><circle r="3" fill="#ffd400"/>
 </g>
</svg>
<div><h2 style="margin:0 0 8px">Attitude</h2><table>
 <tr><td>link</td><td class="v" id="link">waiting</td></tr>
 <tr><td>mode</td><td class="v" id="mode">-</td></tr>
 <tr><td>armed</td><td class="v" id="armed">-</td></tr>
 <tr><td>roll</td><td class="v" id="roll">-</td></tr>
 <tr><td>pitch</td><td class="v" id="pitch">-</td></tr>
 <tr><td>heading</td><td class="v" id="heading">-</td></tr>
 <tr><td>altitude</td><td class="v" id="alt">-</td></tr>
 <tr><td>ground speed</td><td class="v" id="gs">-</td></tr>
</table></div></div>
<script>
const K = __PX_PER_DEG__;
const ladder = document.getElementById('ladder');
for (let p = -30; p <= 30; p += 10) { if (p === 0) continue;
  const l = document.createElementNS('http://www.w3.org/2000/svg', 'line');
  const w = 18; l.setAttribute('x1', -w); l.setAttribute('x2', w);
  l.setAttribute('y1', -p * K); l.setAttribute('y2', -p * K); ladder.appendChild(l); }
const fmt = (v, d, u) => (v === null || v === undefined) ? '-' : v.toFixed(d) + u;
function show(s) {
  document.getElementById('world').setAttribute('transform',
      `rotate(${-s.roll_deg}) translate(0 ${s.pitch_deg * K})`);
  const link = document.getElementById('link');
  link.textContent = s.connected ? `sysid ${s.sysid ?? '?'}` : 'no data';
  link.className = 'v' + (s.connected ? '' : ' lost');
  document.getElementById('mode').textContent = s.mode;
  document.getElementById('armed').textContent = s.armed ? 'ARMED' : 'disarmed';
  document.getElementById('roll').textContent = fmt(s.roll_deg, 1, '°');
  document.getElementById('pitch').textContent = fmt(s.pitch_deg, 1, '°');
  document.getElementById('heading').textContent = fmt(s.heading_deg ?? s.yaw_deg, 0, '°');
  document.getElementById('alt').textContent = s.relative_alt_m === null ? '-' :
      `${s.relative_alt_m.toFixed(1)} m (AMSL ${s.alt_m.toFixed(1)} m)`;
  document.getElementById('gs').textContent = fmt(s.groundspeed_m_s, 1, ' m/s');
  document.body.dataset.updates = String(Number(document.body.dataset.updates || 0) + 1);
}
function poll() { fetch('/state').then(r => r.json()).then(show).catch(() => {}).finally(() => setTimeout(poll, 200)); }
if (window.EventSource) {
  const es = new EventSource('/events');
  es.onmessage = e => show(JSON.parse(e.data));
  es.onerror = () => { es.close(); poll(); };
} else { poll(); }
</script></body></html>
"""


def page() -> bytes:
    return (PAGE.replace("__SKY__", SKY).replace("__GROUND__", GROUND)
            .replace("__PX_PER_DEG__", repr(PX_PER_DEG)).encode())


def make_server(telemetry: Telemetry, host: str = "127.0.0.1", port: int = 8080,
                rate_hz: float = 20.0) -> ThreadingHTTPServer:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args: Any) -> None:  # keep the terminal for errors
            pass

        def _send(self, body: bytes, ctype: str) -> None:
            self.send_response(200)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            path = self.path.split("?", 1)[0]
            if path == "/":
                self._send(page(), "text/html; charset=utf-8")
            elif path == "/state":
                self._send(json.dumps(telemetry.snapshot()).encode(), "application/json")
            elif path == "/events":
                self.send_response(200)
                self.send_header("Content-Type", "text/event-stream")
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                try:
                    while not getattr(self.server, "stopping", False):
                        self.wfile.write(f"data: {json.dumps(telemetry.snapshot())}\n\n".encode())
                        self.wfile.flush()
                        time.sleep(1.0 / rate_hz)
                except (BrokenPipeError, ConnectionResetError):
                    pass
            else:
                self.send_error(404, "try / , /state or /events")

    server = ThreadingHTTPServer((host, port), Handler)
    server.daemon_threads = True
    return server


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--host", default="127.0.0.1", help="address to serve on (0.0.0.0 for other machines)")
    ap.add_argument("--port", type=int, default=8080)


def run(a: argparse.Namespace, _v: object = None) -> int:
    telemetry = Telemetry(a.url)
    try:
        server = make_server(telemetry, a.host, a.port)
    except OSError as exc:
        telemetry.close()
        raise GcsError(f"cannot serve on {a.host}:{a.port}: {exc.strerror} (use --port)") from None
    print(f"attitude indicator on http://{a.host}:{server.server_address[1]}/  (MAVLink from {a.url}; Ctrl-C stops)")
    try:
        server.serve_forever()
    finally:
        server.stopping = True  # type: ignore[attr-defined]
        server.server_close()
        telemetry.close()
    return 0
