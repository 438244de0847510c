"""``mavfc experiment``, ``mavfc bench`` and ``mavfc sil``: the simulator's commands, registered into
the ``mavfc`` CLI through the ``mavfc.commands`` entry point."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from mavfc.stack import FEEDBACKS

from .experiments import EXPERIMENTS as EXPERIMENT_NAMES
from .sweep import (
    ENGINES,
    RunSpec,
    SweepError,
    parse_params,
    parse_seeds,
    parse_wind,
    sil_config,
    spec_description,
    sweep,
)
from .vehicle import load_vehicle


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    ex = sub.add_parser("experiment", help="fly the paper's experiments in SIL and compare with the paper")
    ex.add_argument("name", choices=["all", *EXPERIMENT_NAMES])
    seeds = ex.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, default=0)
    seeds.add_argument("--seeds", default=None, metavar="A-B|A,B,C",
                       help="sweep: fly each experiment once per seed (e.g. 0-19 or 0,3,7) and report the worst, "
                       "p95 and median of every metric; exits non-zero if the worst misses a target")
    ex.add_argument("--jobs", type=int, default=1, help="sweep: runs in parallel (separate processes)")
    ex.add_argument("--engine", choices=list(ENGINES), default="local",
                    help="sweep: local process pool, or dask (a cluster at --scheduler, else a local one)")
    ex.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="sweep with --engine dask: the Dask scheduler, e.g. tcp://10.0.0.5:8786")
    ex.add_argument("--wind", default=None, metavar="N,E,D", help="mean wind (air velocity NED, m/s)")
    ex.add_argument("--gust", type=float, default=0.0, metavar="SIGMA",
                    help="gust standard deviation per axis, m/s (Gauss-Markov, 2 s correlation time)")
    ex.add_argument("--out", default="experiments_out", help="directory for CSV and PNG files (single seed)")
    ex.add_argument("--rate", type=int, default=250, help="inner-loop rate in Hz (100 = the paper)")
    ex.add_argument("--profile", choices=["default", "paper"], default="default")
    ex.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="parameter override for every run (repeatable), e.g. MPC_XY_VEL_P=5; checked against "
                    "the parameters the flight stack declares")
    ex.add_argument("--vehicle", default="ardrone", metavar="NAME|PATH",
                    help="simulated airframe: sim/vehicles/NAME.toml or a .toml path (default ardrone, the "
                    "paper's; ardrone_rng adds a downward rangefinder)")
    ex.add_argument("--feedback", choices=list(FEEDBACKS), default="truth")
    ex.add_argument("--json", action="store_true", help="print the metrics as JSON")
    ex.add_argument("--no-baseline", action="store_true",
                    help="with --profile default, skip flying the paper profile for comparison")
    ex.add_argument("--no-plots", action="store_true")
    ex.set_defaults(func=cmd_experiment)

    b = sub.add_parser("bench", help="inner-loop cost per tick and SIL real-time factor")
    b.add_argument("--json", action="store_true")
    b.add_argument("--seconds", type=float, default=60.0, help="simulated hover length for the RTF runs")
    b.add_argument("--ticks", type=int, default=5000, help="inner-loop ticks to time")
    b.add_argument("--repeats", type=int, default=3,
                   help="rounds of the loop part (median judged, range reported; the machine is noisy)")
    b.add_argument("--only", action="append",
                   choices=["loop", "kernels", "eskf", "drivers", "logger", "hil", "transfer", "abuse"],
                   default=None,
                   help="run only these parts (repeatable; default: all)")
    b.set_defaults(func=cmd_bench)

    try:
        from .sil_server import register_sil
    except ImportError as exc:  # the MAVLink stack failed to import: say so rather than hide `sil`
        print(f"mavfc: 'sil' unavailable: {exc}", file=sys.stderr)
        return
    register_sil(sub)


def _experiment_options(args: argparse.Namespace) -> dict[str, object]:
    """The RunSpec fields shared by every run (ValueError with a user-facing message if bad)."""
    if args.rate <= 0:
        raise ValueError(f"--rate {args.rate}: must be a positive number of Hz")
    wind, gust = parse_wind(args.wind, args.gust)
    try:
        load_vehicle(args.vehicle)
    except (OSError, KeyError, ValueError) as exc:
        raise ValueError(f"--vehicle {args.vehicle}: {exc}") from exc
    return {"vehicle": args.vehicle, "rate_hz": args.rate, "profile": args.profile, "feedback": args.feedback,
            "baseline": args.profile == "default" and not args.no_baseline,
            "wind_ned_m_s": wind, "wind_gust_sigma_m_s": gust,
            "params": parse_params(args.param, args.feedback)}


def cmd_experiment(args: argparse.Namespace) -> int:
    names = list(EXPERIMENT_NAMES) if args.name == "all" else [args.name]
    try:
        options = _experiment_options(args)
        if args.seeds is None:
            if args.jobs != 1 or args.engine != "local" or args.scheduler is not None:
                raise ValueError("--jobs, --engine and --scheduler are for sweeps: give --seeds A-B")
        else:
            seeds = parse_seeds(args.seeds)
            if args.jobs < 1:
                raise ValueError(f"--jobs {args.jobs}: must be at least 1")
            if args.scheduler is not None and args.engine != "dask":
                raise ValueError("--scheduler is for --engine dask")
    except ValueError as exc:
        print(f"mavfc experiment: {exc}", file=sys.stderr)
        return 2
    if args.seeds is not None:
        return _cmd_sweep(args, names, seeds, options)
    return _cmd_single(args, names, options)


def _cmd_single(args: argparse.Namespace, names: list[str], options: dict[str, object]) -> int:
    from .experiments import RUNNERS, compare_with_baseline, write_csv, write_plot

    out = Path(args.out)
    metrics = []
    for name in names:
        spec = RunSpec(name, args.seed, **options)  # type: ignore[arg-type]
        run = RUNNERS[name](sil_config(spec))
        base = None
        if spec.baseline:
            base = RUNNERS[name](sil_config(spec, "paper"))
            run.metrics += compare_with_baseline(run, base)
        write_csv(run, out)
        if base is not None:
            write_csv(base, out)
        if not args.no_plots:
            write_plot(run, out, base)
        metrics += run.metrics
    ok = all(m.passed for m in metrics)
    if args.json:
        print(json.dumps([m.as_dict() for m in metrics], indent=1))
    else:
        print(f"mavfc experiments: profile {args.profile}, feedback {args.feedback}, {args.rate} Hz, "
              f"seed {args.seed}{_wind_text(options)}; files in {out}/")
        print(f"{'experiment':14s} {'metric':34s} {'value':>10s} {'unit':6s} {'paper':>7s} {'target':>8s}  pass")
        for m in metrics:
            paper = f"{m.paper:g}" if m.paper is not None else "-"
            target = f"{m.target:.4g}" if m.target is not None and math.isfinite(m.target) else "-"
            mark = "" if m.target is None or m.better == "info" else ("yes" if m.passed else "NO")
            print(f"{m.experiment:14s} {m.metric:34s} {m.value:10.4f} {m.unit:6s} {paper:>7s} {target:>8s}  {mark}")
        print("ALL TARGETS MET" if ok else "SOME TARGETS MISSED")
    return 0 if ok else 1


def _wind_text(options: dict[str, object]) -> str:
    wind, gust = options["wind_ned_m_s"], options["wind_gust_sigma_m_s"]
    params = options.get("params") or ()
    extra = "".join(f", {name}={value:g}" for name, value in params)  # type: ignore[attr-defined]
    vehicle = f", vehicle {options['vehicle']}"
    if wind == (0.0, 0.0, 0.0) and not gust:
        return f"{vehicle}, no wind" + extra
    return f"{vehicle}, wind NED {wind} m/s, gust sigma {gust} m/s" + extra


def _cmd_sweep(args: argparse.Namespace, names: list[str], seeds: list[int], options: dict[str, object]) -> int:
    t0 = time.perf_counter()
    try:
        specs, summaries = sweep(names, seeds, jobs=args.jobs, engine=args.engine, scheduler=args.scheduler,
                                 **options)
    except SweepError as exc:
        print(f"mavfc experiment: {exc}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - t0
    ok = all(s.passed for s in summaries)
    if args.json:
        print(json.dumps({"seeds": seeds, "experiments": names, "config": spec_description(specs[0]),
                          "engine": args.engine, "jobs": args.jobs, "runs": len(specs), "wall_s": wall,
                          "pass": ok, "metrics": [s.as_dict() for s in summaries]}, indent=1))
        return 0 if ok else 1
    seed_text = args.seeds if len(seeds) > 1 else str(seeds[0])
    print(f"mavfc experiment sweep: profile {args.profile}, feedback {args.feedback}, {args.rate} Hz, "
          f"{len(seeds)} seeds ({seed_text}){_wind_text(options)}; {len(specs)} runs on {args.engine} "
          f"with {args.jobs} jobs in {wall:.1f} s")
    print(f"{'experiment':14s} {'metric':34s} {'unit':6s} {'paper':>7s} {'target':>8s} {'worst':>10s} "
          f"{'(seed)':>6s} {'p95':>10s} {'median':>10s}  pass")
    for s in summaries:
        paper = f"{s.paper:g}" if s.paper is not None else "-"
        target = f"{s.target:.4g}" if s.target is not None and math.isfinite(s.target) else "-"
        mark = "" if s.target is None or s.better == "info" else ("yes" if s.passed else "NO")
        st = s.stats
        print(f"{s.experiment:14s} {s.metric:34s} {s.unit:6s} {paper:>7s} {target:>8s} {st['worst']:10.4f} "
              f"{s.worst_seed:6d} {st['p95']:10.4f} {st['median']:10.4f}  {mark}")
    print("ALL TARGETS MET (worst case)" if ok else "SOME TARGETS MISSED (worst case)")
    return 0 if ok else 1


def cmd_bench(args: argparse.Namespace) -> int:
    from mavfc import kernels

    from .sil_bench import run_bench

    parts = set(args.only or ["loop", "kernels", "eskf", "drivers", "logger", "hil", "transfer", "abuse"])
    # every figure below depends on it: the compiled kernels or their pure sources (mavfc/kernels.py)
    res: dict[str, object] = {"compiled_kernels": kernels.status()}
    if "loop" in parts:
        res.update(run_bench(seconds=args.seconds, ticks=args.ticks, repeats=args.repeats))
    if "kernels" in parts:
        from .kernel_bench import kernel_costs

        res["kernels_us"] = kernel_costs()
    if "drivers" in parts:
        from .driver_bench import driver_bench

        res["drivers"] = driver_bench(ticks=min(args.ticks, 2000), seconds=min(args.seconds, 10.0))
    if "logger" in parts:
        from .logger_bench import run_bench as logger_bench

        res["logger"] = logger_bench(ticks=args.ticks, seconds=min(args.seconds, 10.0))
    if "hil" in parts:
        from .hil.bench import hil_bench

        res["hil"] = [hil_bench(rate, duration_s=min(args.seconds, 20.0)) for rate in (250, 1000)]
    if "transfer" in parts:
        from .transfer_bench import transfer_bench

        res["transfer"] = transfer_bench()
    if "abuse" in parts:
        from .abuse_bench import abuse_bench

        res["abuse"] = abuse_bench()
    if "eskf" in parts:
        from .eskf_bench import eskf_bench

        res["eskf"] = eskf_bench()
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    print(kernels.summary())
    if "inner_loop" in res:
        il = res["inner_loop"]

        def verdict(e: dict[str, object], unit: str) -> str:
            return f"issue 9 target {e['target_op']} {e['target']:g}{unit}: {'met' if e['met'] else 'MISSED'}"

        def rng(e: dict[str, object], k: str, spec: str) -> str:
            lo, hi = e[f"{k}_range"]  # type: ignore[misc]
            return f"range {lo:{spec}}-{hi:{spec}} over {e['repeats']} rounds"

        la = res["load_average"]
        print(f"load average (1/5/15 min) at start {la['start'][0]:.2f}/{la['start'][1]:.2f}/{la['start'][2]:.2f}, "
              f"at end {la['end'][0]:.2f}/{la['end'][1]:.2f}/{la['end'][2]:.2f}")
        print(f"inner loop (IMU -> AHRS -> attitude -> rate -> mixer via the bus, {il['ticks']} ticks):")
        print(f"  back-to-back replay: median {il['replay_median_us']:.1f} us ({rng(il, 'replay_median_us', '.1f')}), "
              f"p99 {il['replay_p99_us']:.1f} us -- {verdict(il, ' us')}")
        print(f"  hand-written float chain on the same samples (sim/reference_chain.py): median "
              f"{il['reference_chain_us']:.1f} us; ours / reference {il['ratio_to_reference']:.2f} "
              f"({rng(il, 'ratio_to_reference', '.2f')})")
        print(f"  in SIL (cold caches after each physics step): median {il['median_us']:.1f} us "
              f"({rng(il, 'median_us', '.1f')}), p99 {il['p99_us']:.1f} us")
        for r in res["rtf"]:
            print(f"SIL real-time factor, {r['rate_hz']} Hz control / {r['physics_hz']} Hz physics, "
                  f"{r['sim_s']:.0f} s hover, full stack, no truth: {r['rtf']:.1f}x ({rng(r, 'rtf', '.1f')}) "
                  f"-- {verdict(r, 'x')}; on CPU time {r['rtf_cpu']:.1f}x ({rng(r, 'rtf_cpu', '.1f')})")
    if "eskf" in res:
        e = res["eskf"]
        lo, hi = e["us_per_tick_range"]
        print(f"ESKF per IMU sample, replaying a recorded {e['sim_s']:g} s SIL flight: {e['us_per_tick']:.1f} us CPU "
              f"(range {lo:.1f}-{hi:.1f} over {e['repeats']} rounds)")
    if "kernels_us" in res:
        print("maths kernels, cost per call (best of 5 batches):")
        for name, us in res["kernels_us"].items():
            print(f"  {name:36s} {us:6.2f} us")
    if "drivers" in res:
        d = res["drivers"]
        for mode in ("polling", "fifo"):
            p, il = d[f"imu_{mode}"], d[f"inner_loop_{mode}"]
            print(f"MPU-6050 driver path ({mode}, emulated bus): {p['transactions_per_sample']:.2f} I2C transactions "
                  f"and {p['bytes_per_sample']:.0f} bytes per sample; inner loop with the driver: median "
                  f"{il['median_us']:.1f} us, p99 {il['p99_us']:.1f} us")
    if "logger" in res:
        lg = res["logger"]
        for key, label in (("default", "default profile + truth, real time"),
                           ("default_no_groundtruth", "default profile, vehicle"),
                           ("high_rate", "high rate, real time"),
                           ("default_lockstep", "default profile + truth, lockstep SIL: control thread packs")):
            r = lg[key]
            target = " (target < 10 %)" if key == "default" else ""
            print(f"logger ({label}): {r['per_tick_median_us']:.2f} us per tick on the control thread = "
                  f"{100 * r['fraction_of_inner_loop_median']:.1f} % of the inner loop{target}, "
                  f"+ {r['writer_pack_per_tick_us']:.2f} us on the writer thread, "
                  f"{r['bytes_per_s'] / 1024:.0f} KiB/s, {r['dropouts']} dropouts")
        print(f"logger target (< 10 % of the inner loop on the control thread): "
              f"{'met' if lg['target_met'] else 'MISSED'}")
        for key, label in (("whole_default", "lockstep, as mavfc sil"), ("whole_realtime", "real-time logger")):
            w = lg[key]
            print(f"logger, whole hover ({label}): {w['overhead_per_tick_us']:.1f} us per tick of wall time (best "
                  f"of {w['repeats']}: {w['wall_with_s']:.3f} s with, {w['wall_without_s']:.3f} s without)")
    for h in res.get("hil", []):
        target = " (target >= 10x)" if h["rate_hz"] == 250 else ""
        print(f"HIL pair on loopback (mavfc-sim + mavfc run --hil, lockstep), {h['rate_hz']} Hz: "
              f"{h['rtf']:.1f}x real time{target}; per step {h['wall_per_step_us']:.0f} us, "
              f"of which link {h['link_us']:.0f} us")
    if "transfer" in res:
        for what, label, target in (("param_download", "full parameter download", "0.3"),
                                    ("mission_upload_100", "100-item mission upload", "1")):
            for client, r in res["transfer"][what].items():
                if "median_s" in r:
                    mark = "meets" if r["pass"] else "MISSES"
                    print(f"{label} over UDP ({client}): median {r['median_s']:.3f} s ({mark} < {target} s)")
                else:
                    print(f"{label} over UDP ({client}): not measured ({r})")
    if "abuse" in res:
        from .abuse_bench import describe

        print("\n".join(describe(res["abuse"])))
    sys.stdout.flush()
    return 0
