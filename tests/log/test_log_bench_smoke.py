"""``sim.logger_bench`` runs and reports what ``mavfc bench`` needs (no timing assertions: speed
claims belong in the benchmark)."""

from __future__ import annotations

from sim.logger_bench import fast_path


def test_fast_path_bench_reports() -> None:
    r = fast_path(250)
    assert r["ticks"] == 250 and r["logger_run"]["runs"] == 50  # SDLOG_FAST_HZ 50 of 250 Hz
    assert r["per_tick_us"] > 0 and 0 < r["fraction_of_period"] < 1
    assert r["bytes_per_s"] > 10_000 and r["dropouts"] == 0
    assert r["writer_pack_per_tick_us"] > 0  # the records were packed, on the writer thread
