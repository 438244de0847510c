"""``QGC WPL 110`` mission text files (MAVProxy ``wp load`` / ``wp save``, Mission Planner, QGC).

Row 0 is the home position when it is ``current 1, frame 0, command 16`` (as QGC, Mission Planner
and MAVProxy write it); otherwise it is a mission item. DO_JUMP targets count the home row, the
vehicle's sequence does not. WPL carries a mission only. Numbers are written in Python's shortest
round-trip form so parse -> write -> parse is exact.
"""

from __future__ import annotations

import math

from gcs_tools.mission_model import DO_JUMP, MISSION, Item, Plan, PlanError, check_items

WPL_HEADER = "QGC WPL 110"
WPL_FIELDS = "seq current frame command param1 param2 param3 param4 latitude longitude altitude autocontinue"


def parse_wpl(text: str, source: str = "waypoints") -> Plan:
    lines = text.splitlines()
    if not lines or lines[0].strip() != WPL_HEADER:
        got = lines[0].strip()[:40] if lines else "an empty file"
        raise PlanError(f"{source}: line 1: expected the header {WPL_HEADER!r}, got {got!r}")
    plan = Plan()
    rows = 0
    for n, line in enumerate(lines[1:], 2):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split()
        where = f"line {n}"
        if len(fields) != 12:
            raise PlanError(f"{source}: {where}: expected 12 fields ({WPL_FIELDS}), got {len(fields)}")
        try:
            seq, current, frame, command = (int(f) for f in fields[:4])
            auto = int(fields[11])
        except ValueError:
            raise PlanError(f"{source}: {where}: seq, current, frame, command and autocontinue "
                            f"must be integers") from None
        try:
            values = tuple(float(f) for f in fields[4:11])
        except ValueError as exc:
            raise PlanError(f"{source}: {where}: {exc}; params and position must be numbers (or nan)") from None
        if seq != rows:
            raise PlanError(f"{source}: {where}: seq {seq} out of order (expected {rows}); "
                            f"number the rows 0, 1, 2, ...")
        if rows == 0 and current == 1 and frame == 0 and command == 16:
            plan.home = values[4:7]  # type: ignore[assignment]
        else:
            plan.mission.append(Item(command, frame, values, bool(auto), where))  # type: ignore[arg-type]
        rows += 1
    if plan.home is not None:  # DO_JUMP targets count the home row; the vehicle's sequence does not
        plan.mission = [Item(it.command, it.frame, (it.params[0] - 1, *it.params[1:]), it.autocontinue, it.where)
                        if it.command == DO_JUMP else it for it in plan.mission]
    check_items(plan.mission, MISSION, source)
    return plan


def _wpl_num(v: float) -> str:
    if math.isnan(v):
        return "nan"
    return str(int(v)) if v == int(v) and abs(v) < 2**53 else repr(v)


def write_wpl(plan: Plan) -> str:
    if plan.fence or plan.rally:
        raise PlanError("a QGC WPL file holds a mission only: save fences and rally points to a .plan file")
    lat, lon, alt = plan.home or (0.0, 0.0, 0.0)
    rows = [f"0\t1\t0\t16\t0\t0\t0\t0\t{_wpl_num(lat)}\t{_wpl_num(lon)}\t{_wpl_num(alt)}\t1"]
    for seq, it in enumerate(plan.mission, 1):
        params = (it.params[0] + 1, *it.params[1:]) if it.command == DO_JUMP else it.params
        rows.append("\t".join([str(seq), "0", str(it.frame), str(it.command), *(_wpl_num(p) for p in params),
                               "1" if it.autocontinue else "0"]))
    return WPL_HEADER + "\n" + "\n".join(rows) + "\n"
