"""The attitude page in a real headless Chromium (driven through chromedriver's W3C WebDriver
HTTP API, standard library only), fed by a fake MAVLink vehicle with a known roll and pitch; the
horizon's tilt and offset are measured from screenshots."""

from __future__ import annotations

import base64
import io
import json
import math
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import urllib.request
from collections.abc import Iterator
from typing import Any

import pytest

from gcs_tools import attitude
from gcs_tools.link import M, open_connection

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                reason="needs Debian's chromium and chromium-driver (apt-get install -y chromium "
                                       "chromium-driver)")


def _free_port(kind: int = socket.SOCK_DGRAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class FakeVehicle:
    """A PX4-looking vehicle sending HEARTBEAT, ATTITUDE, VFR_HUD and GLOBAL_POSITION_INT at 20 Hz."""

    def __init__(self, port: int) -> None:
        self.conn = open_connection(f"udpout:127.0.0.1:{port}", sysid=1, compid=1)
        self.roll_deg, self.pitch_deg = 0.0, 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        t0 = time.monotonic()
        while not self._stop.is_set():
            mav = self.conn.mav
            mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 1 | 128, 3 << 16, 4)
            ms = int((time.monotonic() - t0) * 1000)
            mav.attitude_send(ms, math.radians(self.roll_deg), math.radians(self.pitch_deg), math.radians(87.0),
                              0, 0, 0)
            mav.vfr_hud_send(0.0, 1.5, 87, 50, 12.3, 0.1)
            mav.global_position_int_send(ms, 473977419, 85455938, 500300, 12300, 0, 0, 0, 8700)
            time.sleep(0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1)
        self.conn.close()


class Browser:
    """Headless Chromium through chromedriver's WebDriver endpoints."""

    def __init__(self) -> None:
        self.port = _free_port(socket.SOCK_STREAM)
        self.profile = tempfile.mkdtemp(prefix="gcs-chromium-")
        self.proc = subprocess.Popen([CHROMEDRIVER, f"--port={self.port}"], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 15
        while True:
            try:
                if self._call("GET", "/status")["ready"]:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("chromedriver did not start")
            time.sleep(0.1)
        args = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--window-size=800,600", "--force-device-scale-factor=1", f"--user-data-dir={self.profile}"]
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome",
                                                 "goog:chromeOptions": {"binary": CHROMIUM, "args": args}}}}
        self.session = self._call("POST", "/session", caps)["sessionId"]

    def _call(self, method: str, path: str, body: Any = None) -> Any:
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(f"http://127.0.0.1:{self.port}{path}", data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=60) as r:
            return json.loads(r.read())["value"]

    def go(self, url: str) -> None:
        self._call("POST", f"/session/{self.session}/url", {"url": url})

    def js(self, script: str) -> Any:
        return self._call("POST", f"/session/{self.session}/execute/sync", {"script": script, "args": []})

    def screenshot(self) -> Any:
        from PIL import Image

        png = base64.b64decode(self._call("GET", f"/session/{self.session}/screenshot"))
        return Image.open(io.BytesIO(png)).convert("RGB")

    def close(self) -> None:
        try:
            self._call("DELETE", f"/session/{self.session}")
        finally:
            self.proc.terminate()
            self.proc.wait(10)
            shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture
def page() -> Iterator[tuple[FakeVehicle, Browser, str]]:
    mav_port = _free_port()
    telemetry = attitude.Telemetry(f"udpin:127.0.0.1:{mav_port}")
    server = attitude.make_server(telemetry, "127.0.0.1", 0)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    fake = FakeVehicle(mav_port)
    browser = Browser()
    try:
        yield fake, browser, f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        browser.close()
        server.stopping = True  # type: ignore[attr-defined]
        server.shutdown()
        server.server_close()
        fake.close()
        telemetry.close()


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    return tuple(int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]


def horizon_line(img: Any, cx: float, cy: float) -> tuple[float, float]:
    """Fit the sky/ground boundary in the dial (away from the aircraft symbol): (roll deg, offset px
    of the boundary below the centre, measured along the screen's vertical at x = cx)."""
    sky, ground = _rgb(attitude.SKY), _rgb(attitude.GROUND)
    px = img.load()

    def near(c: tuple[int, int, int], ref: tuple[int, int, int]) -> bool:
        return sum(abs(a - b) for a, b in zip(c, ref)) < 60

    xs, ys = [], []
    for dx in [*range(-160, -80, 4), *range(84, 164, 4)]:
        x = int(cx + dx)
        half = int(math.sqrt(182 ** 2 - dx ** 2))
        column = [(y, px[x, y]) for y in range(int(cy - half), int(cy + half))]
        last_sky = max((y for y, c in column if near(c, sky)), default=None)
        first_ground = min((y for y, c in column if near(c, ground)), default=None)
        if last_sky is not None and first_ground is not None and 0 < first_ground - last_sky < 8:
            xs.append(dx)
            ys.append((last_sky + first_ground) / 2 - cy)
    assert len(xs) > 30, f"horizon found in only {len(xs)} columns"
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    offset = my - slope * mx
    return math.degrees(math.atan(-slope)), offset


def _wait_text(browser: Browser, element: str, text: str, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    got = None
    while time.monotonic() < deadline:
        got = browser.js(f"return document.getElementById('{element}').textContent")
        if got == text:
            return
        time.sleep(0.1)
    raise AssertionError(f"#{element} shows {got!r}, expected {text!r}")


def test_attitude_page_tilts_the_horizon_by_the_roll(page: tuple[FakeVehicle, Browser, str]) -> None:
    fake, browser, url = page
    fake.roll_deg, fake.pitch_deg = 25.0, 0.0
    browser.go(url)
    _wait_text(browser, "roll", "25.0°")
    for element, text in (("mode", "POSCTL"), ("armed", "ARMED"), ("heading", "87°"),
                          ("alt", "12.3 m (AMSL 500.3 m)"), ("link", "sysid 1")):
        _wait_text(browser, element, text)
    rect = browser.js("const r = document.getElementById('adi').getBoundingClientRect();"
                      "return [r.left + r.width / 2, r.top + r.height / 2, window.devicePixelRatio]")
    cx, cy, ratio = rect
    assert ratio == 1
    time.sleep(0.3)
    roll, offset = horizon_line(browser.screenshot(), cx, cy)
    assert roll == pytest.approx(25.0, abs=1.0), roll  # right roll: the horizon's right end is up
    assert abs(offset) < 3.0

    # live update through the event stream: roll left and nose up, same page, no reload
    updates = browser.js("return Number(document.body.dataset.updates)")
    fake.roll_deg, fake.pitch_deg = -12.0, 5.0
    _wait_text(browser, "roll", "-12.0°")
    _wait_text(browser, "pitch", "5.0°")
    assert browser.js("return Number(document.body.dataset.updates)") > updates
    time.sleep(0.3)
    roll, offset = horizon_line(browser.screenshot(), cx, cy)
    assert roll == pytest.approx(-12.0, abs=1.0), roll
    # nose up moves the horizon down by PX_PER_DEG per degree along the aircraft's vertical axis
    assert offset == pytest.approx(5.0 * attitude.PX_PER_DEG / math.cos(math.radians(12.0)), abs=2.5), offset


def test_state_endpoint_reports_the_vehicle(page: tuple[FakeVehicle, Browser, str]) -> None:
    fake, _, url = page
    fake.roll_deg = 7.5
    deadline = time.monotonic() + 10
    while True:
        with urllib.request.urlopen(url + "state", timeout=5) as r:
            s = json.loads(r.read())
        if s["connected"] and abs(s["roll_deg"] - 7.5) < 1e-3 or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert s["connected"] and s["roll_deg"] == pytest.approx(7.5, abs=1e-3) and s["mode"] == "POSCTL"
    assert s["relative_alt_m"] == pytest.approx(12.3) and s["heading_deg"] == 87.0 and s["armed"] is True
