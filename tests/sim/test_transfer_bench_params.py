"""How fast the vehicle streams a parameter list, counted in module runs on a synthetic wall
clock (no timing): on UDP the list is no longer held to a fixed 500 PARAM_VALUE/s, and a radio
link is still held to half its byte budget."""

from __future__ import annotations

import socket

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import UdpLink
from mavfc.modules.mavlink.params_proto import MAX_PARAMS_PER_RUN, ParamProtocol
from mavfc.params import Param, ParamRegistry

RUN_US = 10_000  # the MAVLink module's 100 Hz


def _setup(n: int, budget_bytes_s: float) -> tuple[ParamProtocol, UdpLink, socket.socket]:
    reg = ParamRegistry()
    reg.declare([Param(f"TEST_P{i:03d}", 0.0, -1.0, 1.0) for i in range(n)])
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    client.setblocking(False)
    link = UdpLink(0, client.getsockname(), "127.0.0.1", budget_bytes_s=budget_bytes_s)
    link.link_id = 0
    proto = ParamProtocol(reg, 1, 1, lambda sev, text: None)
    return proto, link, client


def _runs_to_finish(proto: ParamProtocol, link: UdpLink, max_runs: int) -> tuple[int, list[int]]:
    """Module runs until the download ends, and how many PARAM_VALUEs each run sent."""
    now = 0
    link.refill(now)
    proto.poll(now)  # the module was already running when the request came
    proto.on_request_list(link, M.MAVLink_param_request_list_message(1, 1))
    per_run = []
    for run in range(1, max_runs + 1):
        now += RUN_US
        link.refill(now)
        before = link.stats.tx_packets
        proto.poll(now)
        per_run.append(link.stats.tx_packets - before)
        if not proto.busy():
            return run, per_run
    return max_runs + 1, per_run


def test_udp_list_goes_out_in_bursts_of_20_per_run():
    proto, link, client = _setup(180, 2_000_000.0)
    try:
        runs, per_run = _runs_to_finish(proto, link, 100)
        assert sum(per_run) == 180 and max(per_run) == MAX_PARAMS_PER_RUN
        assert runs == 9  # 180 / 20: 90 ms at 100 Hz (was 36 runs, 0.36 s, at the fixed 500/s)
        got = 0
        while True:
            try:
                client.recvfrom(4096)
                got += 1
            except BlockingIOError:
                break
        assert got == 180  # every one reached the client's socket
    finally:
        link.close()
        client.close()


def test_radio_budget_still_paces_the_list():
    proto, link, client = _setup(180, 4608.0)  # a 57600-baud radio's budget (80 % of baud / 10)
    link.param_rate_hz = 0.5 * 4608.0 / 37.0  # what SerialLink sets
    try:
        runs, per_run = _runs_to_finish(proto, link, 1000)
        assert sum(per_run) == 180 and max(per_run) <= 4  # ~62 per second: 3 per run at most, plus rounding
        assert 280 <= runs <= 300  # 180 / 62.3 per second = 2.9 s
    finally:
        link.close()
        client.close()
