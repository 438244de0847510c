"""``python -m gcs_tools SUBCOMMAND ...`` (console script ``mavfc-gcs``): the ground tools.

    command   the command sender: arm, takeoff, land, rtl, mode, goto, position, rates, angle, trajectory
    mission   upload / download / clear missions, fences, rally points (.plan and QGC WPL 110 files)
    params    dump / load / diff / set parameters (plain NAME VALUE files and QGroundControl .params)
    attitude  a live attitude indicator in the browser (http://127.0.0.1:8080)
    plot      tracking and step-response plots, and a tracking-error summary, from a ULog
    drag      the airframe's drag coefficient (EKF2_MCOEF) and the mean wind, fitted to a ULog

Every subcommand that talks to a vehicle takes ``--url`` (MAVProxy connection strings; default
``udpin:0.0.0.0:14550``, where ``mavfc sil``'s GCS link sends, like QGroundControl; use
``udpin:0.0.0.0:14540`` for the API link while QGroundControl holds 14550) and
(``--connect-timeout``: seconds to wait for the first heartbeat).
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys

SUBCOMMANDS = {
    "command": ("gcs_tools.command", "the paper's command sender (arm, takeoff, goto, rates, angle, trajectory, ...)"),
    "mission": ("gcs_tools.mission", "upload, download and clear missions, fences and rally points"),
    "params": ("gcs_tools.params", "dump, load, diff and set parameters"),
    "attitude": ("gcs_tools.attitude", "live attitude indicator web page"),
    "plot": ("gcs_tools.plot", "plots and tracking-error summary from a ULog"),
    "drag": ("gcs_tools.drag", "fit the airframe's drag coefficient (EKF2_MCOEF) and the wind to a ULog"),
}
NEEDS_VEHICLE = {"command", "mission", "params"}


def build_parser() -> argparse.ArgumentParser:
    from gcs_tools.link import DEFAULT_URL

    ap = argparse.ArgumentParser(prog="mavfc-gcs", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="tool", required=True, metavar="SUBCOMMAND")
    for name, (module, text) in SUBCOMMANDS.items():
        mod = importlib.import_module(module)
        p = sub.add_parser(name, help=text, description=mod.__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if name in NEEDS_VEHICLE or name == "attitude":
            p.add_argument("--url", default=DEFAULT_URL, help=f"MAVLink connection (default {DEFAULT_URL})")
            p.add_argument("--connect-timeout", type=float, default=5.0, metavar="S",
                           help="seconds to wait for the vehicle's first heartbeat (default 5)")
        mod.add_arguments(p)
    return ap


def main(argv: list[str] | None = None) -> int:
    from gcs_tools.link import GcsError, Vehicle

    args = list(sys.argv[1:] if argv is None else argv)
    # A point like "-2,2,-3" looks like an option to argparse (it only knows plain negative
    # numbers); a leading space makes it a positional, and the point parser ignores the space.
    args = [" " + s if re.match(r"^-\d[\d.]*,", s) else s for s in args]
    a = build_parser().parse_args(args)
    mod = importlib.import_module(SUBCOMMANDS[a.tool][0])
    try:
        if a.tool in NEEDS_VEHICLE and getattr(mod, "needs_vehicle", lambda a: True)(a):
            with Vehicle(a.url, a.connect_timeout) as v:
                return int(mod.run(a, v))
        return int(mod.run(a, None))
    except GcsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
