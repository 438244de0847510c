"""Helpers for the HIL tests: a PX4-like simulator client, processes on free ports, a cuttable TCP
proxy (link loss), and the autopilot's config file."""

from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from mavfc.mavlink_dialect import mavlink as M

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e.pop("PX4_SIM_SPEED_FACTOR", None)
    return e


def start_sim(*args: str, log: Path | None = None) -> subprocess.Popen:
    out = open(log, "w") if log is not None else subprocess.DEVNULL  # noqa: SIM115
    return subprocess.Popen([PY, "-m", "sim.hil", *args], env=env(), stdout=out, stderr=subprocess.STDOUT, cwd=ROOT)


def start_autopilot(config: Path, hil: str, *args: str, log: Path | None = None) -> subprocess.Popen:
    out = open(log, "w") if log is not None else subprocess.DEVNULL  # noqa: SIM115
    # the logs beside the config (a tmp dir), never in the cwd (the repo): `mavfc run` logs to ./logs by default
    return subprocess.Popen([PY, "-m", "mavfc.cli", "run", "--config", str(config), "--hil", hil,
                             "--log-dir", str(config.parent / "logs"), *args],
                            env=env(), stdout=out, stderr=subprocess.STDOUT, cwd=ROOT)


def stop(proc: subprocess.Popen, timeout: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout)


def write_config(path: Path, gcs_port: int, state_dir: Path, rate_hz: int = 250,
                 params: dict[str, float] | None = None) -> Path:
    """A HIL vehicle: no hardware tables (the sensors come from the simulator), one GCS link, and the
    site's magnetic declination as an operator sets it (mavfc-sim prints it: 3.2 deg for Zurich)."""
    lines = ["[vehicle]", "sysid = 1", f"rate_hz = {rate_hz}", f'state_dir = "{state_dir}"', ""]
    params = {"ATT_MAG_DECL": 3.2, **(params or {})}
    lines += ["[params]", *(f"{k} = {v}" for k, v in params.items()), ""]
    lines += ["[[link]]", 'type = "udp"', "bind = \"127.0.0.1:0\"", f'remote = "127.0.0.1:{gcs_port}"',
              'profile = "onboard"']
    path.write_text("\n".join(lines) + "\n")
    return path


class Px4Client:
    """Acts as PX4's SimulatorMavlink: TCP client of the simulator, HEARTBEAT first, then
    SET_MESSAGE_INTERVAL(HIL_STATE_QUATERNION), then one HIL_ACTUATOR_CONTROLS per HIL_SENSOR."""

    def __init__(self, port: int, timeout: float = 15.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", port), timeout=1.0)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = M.MAVLink(None, 1, 1)
        self.parser = M.MAVLink(None, 0, 0)
        self.parser.robust_parsing = True
        self.queue: list = []

    def send(self, msg) -> None:  # type: ignore[no-untyped-def]
        self.sock.sendall(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256

    def heartbeat(self, armed: bool) -> None:
        self.send(M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 1 | (128 if armed else 0),
                                              0, M.MAV_STATE_STANDBY, 3))

    def request_truth(self, interval_us: int = 5000) -> None:
        self.send(M.MAVLink_command_long_message(0, 0, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                 M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, interval_us, 0, 0, 0, 0, 0))

    def actuators(self, t_us: int, controls, armed: bool) -> None:  # type: ignore[no-untyped-def]
        c = list(controls) + [0.0] * (16 - len(controls))
        self.send(M.MAVLink_hil_actuator_controls_message(t_us, c, 1 | (128 if armed else 0), 1))

    def recv(self, timeout: float = 2.0):  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout
        while not self.queue:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            r, _, _ = select.select([self.sock], [], [], left)
            if r:
                data = self.sock.recv(65536)
                if not data:
                    return None
                self.queue += [m for m in self.parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
        return self.queue.pop(0)

    def until(self, type_: str, timeout: float = 5.0, seen: list | None = None):  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.recv(deadline - time.monotonic())
            if m is None:
                continue
            if seen is not None:
                seen.append(m)
            if m.get_type() == type_:
                return m
        raise AssertionError(f"no {type_} within {timeout} s")

    def close(self) -> None:
        self.sock.close()


class CutProxy:
    """TCP proxy between the autopilot and the simulator; ``cut()`` drops both sides (link loss)."""

    def __init__(self, target_port: int) -> None:
        self.target = target_port
        self.srv = socket.socket()
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(1)
        self.port = self.srv.getsockname()[1]
        self.down = threading.Event()
        self._pairs: list[tuple[socket.socket, socket.socket]] = []
        self._stop = False
        self.connections = 0
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self._stop:
            r, _, _ = select.select([self.srv], [], [], 0.1)
            if not r:
                continue
            a, _ = self.srv.accept()
            if self.down.is_set():
                a.close()
                continue
            try:
                b = socket.create_connection(("127.0.0.1", self.target))
            except OSError:
                a.close()
                continue
            for s in (a, b):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._pairs.append((a, b))
            self.connections += 1
            threading.Thread(target=self._pump, args=(a, b), daemon=True).start()

    def _pump(self, a: socket.socket, b: socket.socket) -> None:
        try:
            while True:
                r, _, _ = select.select([a, b], [], [], 0.2)
                for s in r:
                    data = s.recv(65536)
                    if not data:
                        raise OSError
                    (b if s is a else a).sendall(data)
        except (OSError, ValueError):
            for s in (a, b):
                try:
                    s.close()
                except OSError:
                    pass

    def cut(self) -> None:
        self.down.set()
        for a, b in self._pairs:
            for s in (a, b):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
        self._pairs.clear()

    def restore(self) -> None:
        self.down.clear()

    def close(self) -> None:
        self._stop = True
        self.cut()
        self.srv.close()
