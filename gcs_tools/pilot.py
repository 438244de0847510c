"""The paper's "command sender" under its old name: ``python -m gcs_tools.pilot VERB ...`` is
``python -m gcs_tools command VERB ...`` (see :mod:`gcs_tools.command`).

    python -m gcs_tools.pilot arm
    python -m gcs_tools.pilot takeoff
    python -m gcs_tools.pilot goto 2 2 -3               # offboard position, local NED metres
    python -m gcs_tools.pilot rates 0.05 0 0 0.62       # body rates in rad/s (as before) + thrust, 3 s
    python -m gcs_tools.pilot land

It listens on UDP 14550 (``--url`` to change), where ``mavfc sil``'s GCS link sends.
"""

from __future__ import annotations

import math
import sys


def main(argv: list[str] | None = None) -> int:
    from gcs_tools.__main__ import main as gcs_main

    args = list(sys.argv[1:] if argv is None else argv)
    url: list[str] = []
    if "--url" in args:
        i = args.index("--url")
        url = args[i:i + 2]
        del args[i:i + 2]
    if args and args[0] == "rates":  # the old pilot took rad/s; the command sender takes deg/s
        nums = [f"{math.degrees(float(v)):.6g}" for v in args[1:4]]
        rest = args[4:]
        duration = ["--duration", rest.pop(1)] if len(rest) > 1 else []
        args = ["rates", *nums, *rest, *duration]
    return gcs_main(["command", *url, *args])


if __name__ == "__main__":
    raise SystemExit(main())
