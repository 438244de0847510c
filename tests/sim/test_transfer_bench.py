"""The transfer benchmark (sim/transfer_bench.py) against a real ``mavfc sil`` process: it must
complete both transfers with both clients and report each number beside its target. The timings
themselves are the benchmark's business (``mavfc bench``), not asserted here."""

from __future__ import annotations

import math

import pytest

from sim.transfer_bench import (
    MISSION_TARGET_S,
    PARAM_TARGET_S,
    PymavlinkGcs,
    VehicleProcess,
    _pymavlink_items,
    mission_points,
    transfer_bench,
)

pytestmark = pytest.mark.e2e


def _vehicle_param_count(tmp_path) -> int:
    from sim.sil_server import SilServer

    server = SilServer(state_dir=tmp_path, links=())
    try:
        return len(server.sil.ap.params)
    finally:
        server.close()


def test_bench_reports_every_transfer_beside_its_target(tmp_path):
    pytest.importorskip("mavsdk")
    res = transfer_bench(repeats=1)
    n_params = _vehicle_param_count(tmp_path)
    for client in ("pymavlink", "mavsdk"):
        pd, mu = res["param_download"][client], res["mission_upload_100"][client]
        assert pd["params"] == n_params, client  # every parameter, nothing left out
        assert mu["items"] == 100
        assert pd["target_s"] == PARAM_TARGET_S and mu["target_s"] == MISSION_TARGET_S
        for entry in (pd, mu):
            assert 0 < entry["min_s"] <= entry["median_s"] <= entry["max_s"] < 30 and entry["runs"] == 1
            assert entry["pass"] == (entry["median_s"] < entry["target_s"])


def test_pymavlink_client_sees_a_refused_upload():
    """The client does not report a refused upload as a transfer: a 200 deg latitude is refused with
    its MISSION_ACK code, and the next good upload still goes through."""
    points = mission_points(5)
    bad = _pymavlink_items(points)
    bad[2].x = 2_000_000_000  # latitude 200 deg
    with VehicleProcess() as vehicle:
        gcs = PymavlinkGcs(vehicle.pymavlink_port)
        try:
            gcs.wait_heartbeat()
            with pytest.raises(RuntimeError, match="refused"):
                gcs.mission_upload(bad)
            ok = gcs.mission_upload(_pymavlink_items(points))
            assert ok["items"] == 5 and math.isfinite(ok["seconds"])
        finally:
            gcs.close()
