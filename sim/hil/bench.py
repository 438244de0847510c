"""The HIL pair's real-time factor on loopback, with the link's cost per step broken out.

``hil_bench(rate_hz)`` starts ``mavfc-sim`` as its own process (``--speed max``, lockstep, TCP on a
free loopback port), runs ``mavfc run --hil`` in this process (the whole stack, estimator feedback,
no truth in the loop), arms and takes off at fixed simulator times, and hovers for
``duration_s`` of simulator time. Returned (a dict, for ``mavfc bench``):

* ``rtf``: simulated seconds per wall second over the whole run (first HIL_SENSOR to the last reply);
* per step, in microseconds: ``wall_per_step_us``; the two computations, ``ap_tick_us`` (the
  autopilot's tick: every module) and ``sim_physics_us`` (plant and sensor models);
* ``link_us`` = ``wall_per_step_us - ap_tick_us - sim_physics_us``: everything the link adds to a
  step (pymavlink encode and decode on both sides, the syscalls, loopback delivery, waking the
  other process). That is what running both in one process (``mavfc sil``) does not pay;
* for information, ``ap_link_us`` and ``sim_link_us``: the time each process spends in its link
  code. They overlap with the other process's work (a ``send`` that wakes the peer on the same
  core returns only when the scheduler comes back), so they need not add up.

Run: ``python -c "from sim.hil.bench import hil_bench; print(hil_bench(250))"``.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

_ROOT = Path(__file__).resolve().parents[2]


def _free_tcp_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def hil_bench(rate_hz: int = 250, duration_s: float = 20.0, seed: int = 0) -> dict[str, Any]:
    from mavfc.app.config import parse_config
    from mavfc.app.run import VehicleRun
    from mavfc.msgs import CommandId, VehicleCommand

    port = _free_tcp_port()
    env = dict(os.environ)
    env["PYTHONPATH"] = str(_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    sim = subprocess.Popen([sys.executable, "-m", "sim.hil", "--port", str(port), "--speed", "max", "--rate",
                            str(rate_hz), "--seed", str(seed), "--stats"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = parse_config(f'[vehicle]\nrate_hz = {rate_hz}\nstate_dir = "{tmp}"\n', str(Path(tmp) / "bench.toml"))
        vr = VehicleRun(cfg, hil=f"tcp:127.0.0.1:{port}", state_dir=Path(tmp) / "s", out=open(os.devnull, "w"))  # noqa: SIM115
        iface, app = vr.hil, vr.app
        cmd = app.bus.publication("vehicle_command")
        plan = {1_000_000: (CommandId.ARM_DISARM, 1.0), 1_000_000 + 1_000_000 // rate_hz: (CommandId.TAKEOFF,)}
        pc = time.perf_counter
        tick_s = link_s = 0.0
        steps = 0
        t_first = -1
        wall0 = 0.0
        deadline = time.monotonic() + 30.0
        try:
            while True:
                if not iface.service(0.05):
                    if time.monotonic() > deadline and t_first < 0:
                        raise RuntimeError("mavfc-sim did not start")
                    continue
                a = pc()
                t = iface.next_sensor()
                if t is None:
                    continue
                if t_first < 0:
                    t_first, wall0 = t, a
                c = plan.get(t - t_first)
                if c is not None:
                    cmd.publish(VehicleCommand(t, t, *c))
                b = pc()
                app.step()
                d = pc()
                iface.reply()
                e = pc()
                tick_s += d - b
                link_s += (b - a) + (e - d)
                steps += 1
                if t - t_first >= duration_s * 1e6:
                    break
            wall = pc() - wall0
            alt = -app.bus.latest("vehicle_local_position").position_ned_m[2]
        finally:
            vr.close()
            sim.send_signal(signal.SIGINT)
            try:
                out, _ = sim.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                sim.kill()
                out, _ = sim.communicate()
    stats = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    n = max(1, steps)
    per = {
        "ap_tick_us": 1e6 * tick_s / n,
        "ap_link_us": 1e6 * link_s / n,
        "sim_physics_us": 1e6 * stats.get("physics_s", 0.0) / max(1, stats.get("steps", n)),
        "sim_link_us": 1e6 * stats.get("link_s", 0.0) / max(1, stats.get("steps", n)),
    }
    wall_per_step_us = 1e6 * wall / n
    return {
        "rate_hz": rate_hz, "sim_s": steps / rate_hz, "wall_s": wall, "rtf": (steps / rate_hz) / wall,
        "steps": steps, "wall_per_step_us": wall_per_step_us, **per,
        "link_us": wall_per_step_us - per["ap_tick_us"] - per["sim_physics_us"], "hover_alt_m": alt,
    }


def main() -> int:
    for rate in (250, 1000):
        r = hil_bench(rate)
        print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in r.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
