"""RTK corrections from MAVSDK 4.1 (native) ``rtk.send_rtcm_data``, as a base-station script sends
them to PX4: MAVSDK splits a large block into GPS_RTCM_DATA fragments, and the bytes reach the
simulated receiver whole and in order (``Simulator.gps_rtcm``; the Pi's driver writes them to the
receiver's UART, tests/drivers/test_gps.py)."""

from __future__ import annotations

import base64
import random

import pytest

from sim.chips.gps import rtcm3_frame
from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession


def test_native_rtcm_reaches_the_gps(vehicle: Vehicle, native: NativeSession) -> None:
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.rtk import RtcmData, Rtk

    rtk = native.plugin(Rtk)
    rng = random.Random(9)
    blocks = [b"".join(rtcm3_frame(bytes(rng.randrange(256) for _ in range(n))) for n in sizes)
              for sizes in ((19, 100), (300, 250), (40,))]  # 131, 562 (four fragments), 46 bytes
    for block in blocks:
        rtk.send_rtcm_data(RtcmData(base64.b64encode(block).decode()))
    sim = vehicle.server.sil.sim
    want = b"".join(blocks)
    wait_for(lambda: sim.gps_rtcm_bytes >= len(want), 5, "the corrections at the GPS")
    assert bytes(sim.gps_rtcm) == want and sim.gps_rtcm_bytes == len(want)
    assert vehicle.server.ap.module("sensors").injected_bytes == len(want)
