"""The ``mavfc`` command. Subcommands are plugins found through the ``mavfc.commands`` entry-point
group: the simulator package contributes ``sil``, ``experiment`` and ``bench``, so the autopilot
itself never imports the simulator and a Pi install without it simply lacks those commands.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mavfc", description="Modular MAVLink quadcopter autopilot")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    params = sub.add_parser("params", help="list the parameters (name, default, range, unit, description)")
    params.add_argument("--markdown", action="store_true", help="print a Markdown table")
    params.set_defaults(func=_cmd_params)
    for ep in sorted(entry_points(group="mavfc.commands"), key=lambda e: e.name):
        try:
            register = ep.load()
        except ImportError as exc:  # e.g. the simulator is not installed on this machine
            print(f"mavfc: plugin {ep.name!r} unavailable: {exc}", file=sys.stderr)
            continue
        register(sub)
    return parser


def _cmd_params(args: argparse.Namespace) -> int:
    from mavfc.params import ParamRegistry
    from mavfc.stack import flight_modules

    reg = ParamRegistry()
    for m in flight_modules("sensors"):
        reg.declare(m.PARAMS)
    if args.markdown:
        print("| name | default | min | max | unit | description |\n|---|---|---|---|---|---|")
    for n in reg.names():
        p = reg.declaration(n)
        if args.markdown:
            print(f"| `{n}` | {p.default:g} | {p.min:g} | {p.max:g} | {p.unit} | {p.description} |")
        else:
            print(f"{n:16s} {p.default:>10g}  [{p.min:g}, {p.max:g}] {p.unit:10s} {p.description}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
