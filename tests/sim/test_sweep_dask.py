"""The same sweep on Dask, the distributed engine for more than one machine: a local cluster of
two worker processes stands in for the machines, reached through its scheduler address as a
remote one would be (``--engine dask --scheduler ADDRESS``)."""

from __future__ import annotations

import json

import pytest

from sim.sweep import RunSpec, run_one, run_specs

distributed = pytest.importorskip("dask.distributed", reason="Dask is optional: pip install \"./sim[dist]\"")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as c:
        yield c


def test_dask_sweep_equals_the_single_runs_exactly(cluster):
    specs = [RunSpec("rate-step", seed, feedback="estimator") for seed in (0, 1)]
    alone = [run_one(s) for s in specs]
    assert alone[0] != alone[1]
    assert run_specs(specs, jobs=2, engine="dask", scheduler=cluster.scheduler_address) == alone


def test_cli_on_a_dask_scheduler(cluster, capsys):
    from mavfc.cli import main

    rc = main(["experiment", "rate-step", "--feedback", "estimator", "--no-baseline", "--json", "--seeds", "0,1",
               "--engine", "dask", "--scheduler", cluster.scheduler_address])
    rep = json.loads(capsys.readouterr().out)
    assert rep["engine"] == "dask" and rep["runs"] == 2
    err = next(m for m in rep["metrics"] if m["metric"] == "rate_error_max")
    single = {str(s): next(m["value"] for m in run_one(RunSpec("rate-step", s, feedback="estimator"))
                           if m["metric"] == "rate_error_max") for s in (0, 1)}
    assert err["values"] == single
    assert rc == (0 if rep["pass"] else 1)


def test_without_a_scheduler_a_local_dask_cluster_is_started():
    spec = RunSpec("rate-step", 2, feedback="estimator")
    assert run_specs([spec], jobs=1, engine="dask") == [run_one(spec)]


def test_an_unreachable_scheduler_is_a_clear_error(monkeypatch, capsys):
    import socket

    import sim.sweep
    from mavfc.cli import main

    monkeypatch.setattr(sim.sweep, "DASK_CONNECT_TIMEOUT_S", 1.0)
    s = socket.socket()
    s.bind(("127.0.0.1", 0))  # a port nobody listens on
    port = s.getsockname()[1]
    s.close()
    rc = main(["experiment", "rate-step", "--no-baseline", "--seeds", "0", "--engine", "dask",
               "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err
    assert rc == 1 and "cannot reach the Dask scheduler" in err and "Traceback" not in err
