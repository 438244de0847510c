"""A burst that arrives while the vehicle is not reading (its receive budget is spent, or it is
between runs) waits in the socket's buffer. Linux's default holds ~220 small datagrams, so the
command behind 200 garbage datagrams could be dropped: the links ask for a bigger buffer."""

from __future__ import annotations

import random
import socket

import pytest
from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.links import UDP_RCVBUF_BYTES, UdpLink


def _granted(link: UdpLink) -> int:
    return int(link._sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))  # type: ignore[union-attr]


def test_a_burst_of_1000_datagrams_is_all_received() -> None:
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    link = UdpLink(0, client.getsockname(), "127.0.0.1")
    try:
        if _granted(link) < UDP_RCVBUF_BYTES:
            pytest.skip(f"the kernel grants {_granted(link)} B (net.core.rmem_max)")
        mav = M.MAVLink(None, 255, 190)
        frame = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3).pack(mav)
        for _ in range(1000):  # all sent before the vehicle reads any
            client.sendto(frame, link.local_address)
        got = 0
        for _ in range(100):
            got += sum(1 for m in link.poll() if m.get_type() == "HEARTBEAT")
        assert got == 1000
    finally:
        link.close()
        client.close()


def test_a_command_behind_a_burst_of_garbage_is_answered(vehicle: Vehicle, gcs: Gcs) -> None:
    """The e2e garbage test's situation, without its retry: 600 random datagrams (3x what the
    default buffer holds) land before the vehicle reads, then one command; it is answered once."""
    if _granted(vehicle.mod.links[0]) < UDP_RCVBUF_BYTES:
        pytest.skip("the kernel does not grant the receive buffer (net.core.rmem_max)")
    rng = random.Random(7)
    for _ in range(600):
        gcs.send_raw(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 280))))
    gcs.command_long(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    acks = of_type(gcs.collect(vehicle, 5), "COMMAND_ACK")
    assert [(a.command, a.result) for a in acks] == [(M.MAV_CMD_REQUEST_MESSAGE, M.MAV_RESULT_ACCEPTED)]
    assert vehicle.mod.links[0].stats.rx_errors > 100  # the garbage was read (and refused), not lost
