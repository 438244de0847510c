"""Seed sweeps of the paper's experiments: many independent SIL runs, one distribution per metric.

A single seed says little about an estimator in the loop (seed 11 missed the altitude target
while seed 0 met it), so ``mavfc experiment NAME --seeds 0-19 --jobs 2`` flies every
(experiment, seed) pair as its own run and reports, for every metric, the worst value, the
95th percentile and the median, beside the paper's figure and the target; the sweep passes only
if the *worst* run meets the target.

Design points:

* **One pure run function.** :func:`run_one` takes a picklable :class:`RunSpec` and returns the
  metrics as plain dicts: no files, no printing, no shared state. The local process pool and the
  Dask engine call the same function, and a run's numbers do not depend on which engine, worker
  or order ran it (the lockstep SIL is deterministic, see ``tests/sim/test_sweep.py``).
* **Independent processes.** The local engine is a ``ProcessPoolExecutor`` with the ``spawn``
  start method (the same on Linux, macOS and Windows; nothing is inherited by ``fork``) and, on
  Python >= 3.11, one run per worker process, so no run can leak state into the next.
* **"Worst" is judged in the metric's own direction.** For a ``lower``-is-better metric the
  worst is the maximum and "p95" the value 95 % of runs are at or below; for ``higher`` it is the
  minimum and the 5th percentile. ``info`` metrics (rise time, RMS, ...) are summarised as
  ``lower``. A non-finite value (a run that diverged) is worse than every finite one.
* **Many machines** through Dask (``--engine dask --scheduler tcp://HOST:8786``; the workers need
  mavfc and mavfc-sim installed, ``pip install "./sim[dist]"``). Without ``--scheduler`` a local
  Dask cluster of ``--jobs`` worker processes is started, which is how the tests exercise it.
"""

from __future__ import annotations

import math
import multiprocessing
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

MAX_SEEDS = 100_000  # a typo guard: "0-1000000" is a mistake, not a sweep
DASK_CONNECT_TIMEOUT_S = 10.0


class SweepError(RuntimeError):
    """A run of the sweep failed; the message names the experiment and seed."""


# --------------------------------------------------------------------------- command-line values


def parse_seeds(text: str) -> list[int]:
    """``"0-19"``, ``"0,3,7"`` or a mix (``"0-3,7"``) -> sorted, distinct, non-negative seeds.

    Raises ValueError with a message meant for the user on anything else (reversed or open
    ranges, negative numbers, repeats, empty items)."""
    seeds: list[int] = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            raise ValueError(f"--seeds {text!r}: empty item (use A-B or a comma-separated list like 0,3,7)")
        lo_text, dash, hi_text = item.partition("-")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if dash else lo
            if hi < 0:
                raise ValueError
        except ValueError:
            raise ValueError(f"--seeds {text!r}: {item!r} is not a seed or a range A-B of non-negative "
                             f"integers") from None
        if hi < lo:
            raise ValueError(f"--seeds {text!r}: range {item!r} is reversed (write {hi}-{lo})")
        if hi - lo >= MAX_SEEDS:
            raise ValueError(f"--seeds {text!r}: range {item!r} has more than {MAX_SEEDS} seeds")
        seeds.extend(range(lo, hi + 1))
    if len(set(seeds)) != len(seeds):
        dup = sorted({s for s in seeds if seeds.count(s) > 1})
        raise ValueError(f"--seeds {text!r}: seed(s) {dup} given more than once")
    return sorted(seeds)


def parse_vector3(text: str, what: str = "--wind") -> tuple[float, float, float]:
    """``"N,E,D"`` in m/s -> a finite 3-tuple (ValueError with a clear message otherwise)."""
    parts = text.split(",")
    try:
        vec = tuple(float(p) for p in parts)
    except ValueError:
        vec = ()
    if len(vec) != 3 or not all(math.isfinite(v) for v in vec):
        raise ValueError(f"{what} {text!r}: expected three finite numbers N,E,D in m/s, e.g. 3,0,0")
    return vec  # type: ignore[return-value]


def parse_wind(wind: str | None, gust: float) -> tuple[tuple[float, float, float], float]:
    """``--wind N,E,D`` (None: calm) and ``--gust SIGMA`` -> (mean wind, gust sigma), checked
    (ValueError with a clear message otherwise): what ``mavfc experiment`` and ``mavfc sil`` share."""
    if not (math.isfinite(gust) and gust >= 0.0):
        raise ValueError(f"--gust {gust}: must be a finite standard deviation >= 0 m/s")
    return (parse_vector3(wind, "--wind") if wind is not None else (0.0, 0.0, 0.0)), gust


def parse_params(items: Sequence[str], feedback: str) -> tuple[tuple[str, float], ...]:
    """``["NAME=VALUE", ...]`` (``--param``, repeatable) -> parameter overrides for every run, checked
    against the flight stack that ``feedback`` flies: a name it does not declare, a value out of the
    parameter's range or a name given twice is a ValueError with a message meant for the user
    (the autopilot itself would silently skip an unknown name)."""
    from mavfc.params import ParamRegistry
    from mavfc.stack import flight_modules

    reg = ParamRegistry()
    for mt in flight_modules(feedback):
        reg.declare(mt.PARAMS)
    out: dict[str, float] = {}
    for item in items:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise ValueError(f"--param {item!r}: expected NAME=VALUE, e.g. MPC_XY_VEL_P=5")
        if name in out:
            raise ValueError(f"--param {name} given more than once")
        r = reg.validate(name, value.strip())
        if not r.ok:
            raise ValueError(f"--param {item!r}: {r.reason}")
        out[name] = float(r.value)
    return tuple(out.items())


# --------------------------------------------------------------------------- one run


@dataclass(frozen=True)
class RunSpec:
    """Everything one run depends on. Picklable, so it crosses process and machine boundaries."""

    experiment: str
    seed: int = 0
    rate_hz: int = 250
    profile: str = "default"
    feedback: str = "truth"
    baseline: bool = False  # also fly the paper profile and add the comparison metrics
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_gust_sigma_m_s: float = 0.0
    params: tuple[tuple[str, float], ...] = field(default=())  # parameter overrides, as (name, value)
    vehicle: str = "ardrone"  # the simulated airframe (sim/vehicles/<name>.toml)


def physics_hz(rate_hz: int) -> int:
    """Physics at 1 kHz or the control rate if faster; always an integer multiple of the control rate."""
    for hz in (1000, 2000, 4000):
        if hz >= rate_hz and hz % rate_hz == 0:
            return hz
    return rate_hz


def sil_config(spec: RunSpec, profile: str | None = None) -> Any:
    """The SilConfig of a spec (``profile`` overrides it, for the baseline run)."""
    from .sil import SilConfig

    return SilConfig(rate_hz=spec.rate_hz, physics_hz=physics_hz(spec.rate_hz), seed=spec.seed,
                     feedback=spec.feedback, profile=profile or spec.profile, params=dict(spec.params),
                     wind_ned_m_s=spec.wind_ned_m_s, wind_gust_sigma_m_s=spec.wind_gust_sigma_m_s,
                     vehicle=spec.vehicle)


def run_one(spec: RunSpec) -> list[dict[str, Any]]:
    """Fly one experiment for one seed; return its metrics (``Metric.as_dict()`` plus ``better``).

    Pure: the result depends on ``spec`` alone. Top-level, so ``spawn`` workers and Dask can
    import it by name."""
    from .experiments import RUNNERS, compare_with_baseline

    if spec.experiment not in RUNNERS:
        raise ValueError(f"unknown experiment {spec.experiment!r} (one of {', '.join(RUNNERS)})")
    run = RUNNERS[spec.experiment](sil_config(spec))
    if spec.baseline:
        run.metrics += compare_with_baseline(run, RUNNERS[spec.experiment](sil_config(spec, "paper")))
    return [{**m.as_dict(), "better": m.better} for m in run.metrics]


# --------------------------------------------------------------------------- engines


def _pool_map(fn: Callable[[RunSpec], Any], specs: Sequence[RunSpec], jobs: int) -> list[Any]:
    ctx = multiprocessing.get_context("spawn")
    kwargs: dict[str, Any] = {"max_workers": max(1, min(jobs, len(specs))), "mp_context": ctx}
    if sys.version_info >= (3, 11):
        kwargs["max_tasks_per_child"] = 1  # each run in a fresh process: nothing carries over
    with ProcessPoolExecutor(**kwargs) as pool:
        futures = [pool.submit(fn, s) for s in specs]
        return [_result(f.result, s) for f, s in zip(futures, specs)]


def _dask_map(fn: Callable[[RunSpec], Any], specs: Sequence[RunSpec], jobs: int, scheduler: str | None) -> list[Any]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise SweepError(f"--engine dask needs Dask: pip install \"mavfc-sim[dist]\" ({exc})") from None
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                               dashboard_address=":0")
    try:
        try:
            client = Client(cluster if cluster is not None else scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with client:
            futures = client.map(fn, list(specs), pure=False)
            return [_result(f.result, s) for f, s in zip(futures, specs)]
    finally:
        if cluster is not None:
            cluster.close()


def _result(get: Callable[[], Any], spec: RunSpec) -> Any:
    try:
        return get()
    except Exception as exc:
        raise SweepError(f"{spec.experiment} seed {spec.seed} failed: {type(exc).__name__}: {exc}") from exc


ENGINES = ("local", "dask")


def run_specs(specs: Sequence[RunSpec], jobs: int = 1, engine: str = "local", scheduler: str | None = None,
              fn: Callable[[RunSpec], Any] = run_one) -> list[Any]:
    """``fn`` over ``specs``, results in the order of ``specs``.

    ``engine="local"`` with ``jobs=1`` runs in this process (the same numbers; no spawn cost);
    otherwise a spawn process pool of ``jobs`` workers, or Dask."""
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r} (one of {', '.join(ENGINES)})")
    if engine == "dask":
        return _dask_map(fn, specs, jobs, scheduler)
    if scheduler is not None:
        raise ValueError("--scheduler is for --engine dask")
    if jobs <= 1:
        return [_result(lambda s=s: fn(s), s) for s in specs]
    return _pool_map(fn, specs, jobs)


# --------------------------------------------------------------------------- the distribution


def quantile(sorted_values: Sequence[float], q: float) -> float:
    """Linear interpolation between closest ranks (numpy's default ``linear`` method)."""
    if not sorted_values:
        return math.nan
    pos = q * (len(sorted_values) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(sorted_values) - 1)
    a, b = sorted_values[lo], sorted_values[hi]
    if a == b or pos == lo:  # also keeps inf from turning into nan (inf - inf)
        return a
    return a + (b - a) * (pos - lo)


def distribution(values: Sequence[float], better: str) -> dict[str, float]:
    """Worst, p95 and median of ``values``, judged in the metric's direction.

    The values are put in order from best to worst (non-finite ones last, as the worst), so
    ``worst`` is the last one and ``p95`` the 95th percentile of that order: at least 95 % of
    the runs are as good as it or better. ``best`` closes the range."""
    if not values:
        raise ValueError("no values")
    sign = -1.0 if better == "higher" else 1.0  # order by "badness": larger = worse
    bad = sorted((sign * v if math.isfinite(v) else math.inf) for v in values)

    def back(x: float) -> float:
        return sign * x if math.isfinite(x) else math.nan

    return {"worst": back(bad[-1]), "p95": back(quantile(bad, 0.95)), "median": back(quantile(bad, 0.5)),
            "best": back(bad[0]), "n": len(values)}


@dataclass
class MetricSummary:
    experiment: str
    metric: str
    unit: str
    paper: float | None
    target: float | None
    better: str
    values: list[tuple[int, float]]  # (seed, value), in seed order
    stats: dict[str, float] = field(default_factory=dict)
    worst_seed: int | None = None

    @property
    def passed(self) -> bool:
        """The worst run meets the target (the same rule as a single run's ``Metric.passed``)."""
        from .experiments import Metric

        return Metric(self.experiment, self.metric, self.stats["worst"], self.unit, self.paper, self.target,
                      self.better).passed

    def as_dict(self) -> dict[str, Any]:
        return {"experiment": self.experiment, "metric": self.metric, "unit": self.unit, "paper": self.paper,
                "target": self.target, "better": self.better, **self.stats, "worst_seed": self.worst_seed,
                "pass": self.passed, "values": {str(s): v for s, v in self.values}}


def summarize(specs: Sequence[RunSpec], results: Sequence[Iterable[dict[str, Any]]]) -> list[MetricSummary]:
    """Group the per-run metrics by (experiment, metric), in first-seen order, and summarise each."""
    groups: dict[tuple[str, str], MetricSummary] = {}
    for spec, metrics in zip(specs, results):
        for m in metrics:
            key = (m["experiment"], m["metric"])
            g = groups.get(key)
            if g is None:
                g = groups[key] = MetricSummary(m["experiment"], m["metric"], m["unit"], m["paper"], m["target"],
                                                m.get("better", "lower"), [])
            g.values.append((spec.seed, float(m["value"])))
    for g in groups.values():
        g.values.sort()
        direction = "higher" if g.better == "higher" else "lower"
        g.stats = distribution([v for _, v in g.values], direction)
        worst = g.stats["worst"]
        g.worst_seed = next(s for s, v in g.values if v == worst or (math.isnan(worst) and not math.isfinite(v)))
    return list(groups.values())


def sweep(names: Sequence[str], seeds: Sequence[int], jobs: int = 1, engine: str = "local",
          scheduler: str | None = None, **spec_fields: Any) -> tuple[list[RunSpec], list[MetricSummary]]:
    """Fly every experiment in ``names`` for every seed and summarise. ``spec_fields`` go to RunSpec."""
    specs = [RunSpec(name, seed, **spec_fields) for name in names for seed in seeds]
    results = run_specs(specs, jobs=jobs, engine=engine, scheduler=scheduler)
    return specs, summarize(specs, results)


def spec_description(spec: RunSpec) -> dict[str, Any]:
    """The sweep's shared configuration (a spec without experiment and seed), for the JSON report."""
    d = asdict(spec)
    del d["experiment"], d["seed"]
    d["params"] = dict(spec.params)
    return d
