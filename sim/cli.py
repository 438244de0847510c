"""``mavfc experiment``, ``mavfc bench`` and ``mavfc sil``: the simulator's commands, registered into
the ``mavfc`` CLI through the ``mavfc.commands`` entry point."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from mavfc.stack import FEEDBACKS

from .sil import SilConfig


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    ex = sub.add_parser("experiment", help="fly the paper's experiments in SIL and compare with the paper")
    ex.add_argument("name", choices=["all", "rate-step", "angle-step", "position-hold", "trajectory",
                                     "altitude-hold"])
    ex.add_argument("--seed", type=int, default=0)
    ex.add_argument("--out", default="experiments_out", help="directory for CSV and PNG files")
    ex.add_argument("--rate", type=int, default=250, help="inner-loop rate in Hz (100 = the paper)")
    ex.add_argument("--profile", choices=["default", "paper"], default="default")
    ex.add_argument("--feedback", choices=list(FEEDBACKS), default="truth")
    ex.add_argument("--json", action="store_true", help="print the metrics as a JSON list")
    ex.add_argument("--no-baseline", action="store_true",
                    help="with --profile default, skip flying the paper profile for comparison")
    ex.add_argument("--no-plots", action="store_true")
    ex.set_defaults(func=cmd_experiment)

    b = sub.add_parser("bench", help="inner-loop cost per tick and SIL real-time factor")
    b.add_argument("--json", action="store_true")
    b.add_argument("--seconds", type=float, default=60.0, help="simulated hover length for the RTF runs")
    b.add_argument("--ticks", type=int, default=5000, help="inner-loop ticks to time")
    b.add_argument("--only", action="append", choices=["loop", "kernels", "drivers", "logger"], default=None,
                   help="run only these parts (repeatable; default: all)")
    b.set_defaults(func=cmd_bench)

    try:
        from .sil_server import register_sil
    except ImportError as exc:  # the MAVLink stack failed to import: say so rather than hide `sil`
        print(f"mavfc: 'sil' unavailable: {exc}", file=sys.stderr)
        return
    register_sil(sub)


def _physics_hz(rate: int) -> int:
    """Physics at 1 kHz or the control rate if faster; always an integer multiple of the control rate."""
    for hz in (1000, 2000, 4000):
        if hz >= rate and hz % rate == 0:
            return hz
    return rate


def cmd_experiment(args: argparse.Namespace) -> int:
    from .experiments import EXPERIMENTS, RUNNERS, compare_with_baseline, write_csv, write_plot

    names = list(EXPERIMENTS) if args.name == "all" else [args.name]
    out = Path(args.out)
    metrics = []
    for name in names:
        cfg = SilConfig(rate_hz=args.rate, physics_hz=_physics_hz(args.rate), seed=args.seed,
                        feedback=args.feedback, profile=args.profile)
        run = RUNNERS[name](cfg)
        base = None
        if args.profile == "default" and not args.no_baseline:
            base = RUNNERS[name](SilConfig(rate_hz=args.rate, physics_hz=_physics_hz(args.rate), seed=args.seed,
                                           feedback=args.feedback, profile="paper"))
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
              f"seed {args.seed}; files in {out}/")
        print(f"{'experiment':14s} {'metric':34s} {'value':>10s} {'unit':6s} {'paper':>7s} {'target':>8s}  pass")
        for m in metrics:
            paper = f"{m.paper:g}" if m.paper is not None else "-"
            target = f"{m.target:.4g}" if m.target is not None and math.isfinite(m.target) else "-"
            mark = "" if m.target is None or m.better == "info" else ("yes" if m.passed else "NO")
            print(f"{m.experiment:14s} {m.metric:34s} {m.value:10.4f} {m.unit:6s} {paper:>7s} {target:>8s}  {mark}")
        print("ALL TARGETS MET" if ok else "SOME TARGETS MISSED")
    return 0 if ok else 1


def cmd_bench(args: argparse.Namespace) -> int:
    from .sil_bench import run_bench

    parts = set(args.only or ["loop", "kernels", "drivers", "logger"])
    res: dict[str, object] = {}
    if "loop" in parts:
        res.update(run_bench(seconds=args.seconds, ticks=args.ticks))
    if "kernels" in parts:
        from .kernel_bench import kernel_costs

        res["kernels_us"] = kernel_costs()
    if "drivers" in parts:
        from .driver_bench import driver_bench

        res["drivers"] = driver_bench(ticks=min(args.ticks, 2000), seconds=min(args.seconds, 10.0))
    if "logger" in parts:
        from .logger_bench import run_bench as logger_bench

        res["logger"] = logger_bench(ticks=args.ticks, seconds=min(args.seconds, 10.0))
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    if "inner_loop" in res:
        il = res["inner_loop"]
        print(f"inner loop (IMU -> AHRS -> attitude -> rate -> mixer via the bus, {il['ticks']} ticks):")
        print(f"  back-to-back replay: median {il['replay_median_us']:.1f} us, p99 {il['replay_p99_us']:.1f} us")
        print(f"  in SIL (cold caches after each physics step): median {il['median_us']:.1f} us, "
              f"p99 {il['p99_us']:.1f} us")
        for r in res["rtf"]:
            print(f"SIL real-time factor, {r['rate_hz']} Hz control / {r['physics_hz']} Hz physics, "
                  f"{r['sim_s']:.0f} s hover, full stack: {r['rtf']:.1f}x ({r['wall_s']:.2f} s wall)")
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
        for key, label in (("default", "SIL default"), ("default_no_groundtruth", "vehicle default"),
                           ("high_rate", "high rate")):
            r = lg[key]
            print(f"logger ({label}): {r['per_tick_median_us']:.2f} us per tick = "
                  f"{100 * r['fraction_of_inner_loop_median']:.1f} % of the inner loop (target < 10 %), "
                  f"{r['bytes_per_s'] / 1024:.0f} KiB/s, {r['dropouts']} dropouts")
    sys.stdout.flush()
    return 0
