"""A seeded lockstep HIL run is deterministic: the same seed and the same commands at the same
simulator times give the same trajectory, bit for bit; another seed does not. Both sides run in
this process (two threads) over a real TCP loopback connection, so the test sees every step."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from mavfc.app.config import parse_config
from mavfc.app.run import VehicleRun
from mavfc.hal.hil import run_hil
from mavfc.msgs import CommandId, VehicleCommand
from sim.hil.server import HilSimServer, SimServerConfig
from sim.hil.transport import TcpServer

DURATION_S = 6.0


class RecordingServer(HilSimServer):
    def step(self) -> None:
        super().step()
        self.trace.append((self.sim.time_us, *self.sim.state.as_tuple()))


def fly(tmp_path: Path, seed: int, start_time_us: int = 0) -> list[tuple]:
    srv = RecordingServer(SimServerConfig(seed=seed, speed=float("inf"), start_time_us=start_time_us),
                          TcpServer("127.0.0.1", 0), log=lambda m: None)
    srv.trace = []
    stop = threading.Event()
    t = threading.Thread(target=srv.run, kwargs={"should_stop": stop.is_set}, daemon=True)
    t.start()
    cfg = parse_config(f'[vehicle]\nstate_dir = "{tmp_path}"\n', str(tmp_path / "hil.toml"))
    vr = VehicleRun(cfg, hil=f"tcp:127.0.0.1:{srv.transport.port}", state_dir=tmp_path / f"s{seed}",
                    out=open("/dev/null", "w"))  # noqa: SIM115
    cmd = vr.app.bus.publication("vehicle_command")
    # arm, then take off, at fixed simulator times
    plan = {1_000_000: (CommandId.ARM_DISARM, 1.0), 1_004_000: (CommandId.TAKEOFF,)}
    t_first: list[int] = []

    def step() -> None:
        now = vr.clock.now_us()
        if not t_first:
            t_first.append(now)
        c = plan.get(now - t_first[0])
        if c is not None:
            cmd.publish(VehicleCommand(now, now, *c))
        vr.app.step()

    try:
        run_hil(vr.hil, step, duration_s=DURATION_S)
    finally:
        vr.close()
        stop.set()
        t.join(5)
        srv.transport.close()
    n = int(DURATION_S * 250) - 5
    assert len(srv.trace) >= n
    return srv.trace[:n]


@pytest.mark.e2e
def test_seeded_lockstep_run_is_deterministic(tmp_path: Path) -> None:
    a = fly(tmp_path / "a", 3)
    b = fly(tmp_path / "b", 3)
    c = fly(tmp_path / "c", 4)
    assert min(s[3] for s in a) < -1.0, "it took off"  # z NED
    assert a == b
    assert a != c


@pytest.mark.e2e
def test_simulator_time_starting_at_the_wall_clock(tmp_path: Path) -> None:
    """jMAVSim's lockstep time starts at the wall clock's microseconds, not 0: the autopilot's clock
    jumps there on the first HIL_SENSOR and the same flight happens."""
    a = fly(tmp_path / "a", 3)
    j = fly(tmp_path / "j", 3, start_time_us=1_765_000_000_000_000)
    assert min(s[3] for s in j) < -1.0, "it took off"
    # the same climb; not bit-identical: the navigator works in absolute float seconds
    # (timestamp * 1e-6), whose resolution at 1.7e9 s is 0.24 us, so one decision can flip a tick
    assert max(abs(x[3] - y[3]) for x, y in zip(a, j)) < 0.05
