"""The ESKF trace-replay benchmark (sim/eskf_bench.py): the replay reproduces the recorded SIL
flight exactly (else its figures would time another filter path), and it reports every method."""

from __future__ import annotations

import dataclasses

from mavfc.lib.eskf import Eskf
from sim.eskf_bench import _replay, eskf_bench, record


def test_replay_reproduces_the_recorded_flight():
    cfg, trace, final = record(seconds=2.0)
    names = {n for n, _, _ in trace}
    assert {"align", "predict", "fuse_gps", "fuse_baro", "fuse_mag_heading"} <= names
    _, by, f = _replay(cfg, trace, split=True)
    assert (f.position, f.velocity, f.q) == final
    assert set(by) == names
    # and the check can fail: the same calls into a filter with another tuning end elsewhere
    _, _, g = _replay(dataclasses.replace(cfg, gps_vel_noise_m_s=0.3), trace, split=False)
    assert isinstance(g, Eskf) and (g.position, g.velocity, g.q) != final


def test_bench_entry_shape():
    r = eskf_bench(seconds=1.0, repeats=1)
    assert r["ticks"] > 200 and r["us_per_tick"] > 0
    assert "predict" in r["by_method_us_per_tick"]
