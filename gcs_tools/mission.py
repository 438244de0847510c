"""``mission``: upload, download and clear missions, fences and rally points, from and to
QGroundControl ``.plan`` files and ``QGC WPL 110`` files (``.waypoints``, ``.txt``).

    python -m gcs_tools mission check survey.plan            # validate only, no vehicle needed
    python -m gcs_tools mission upload survey.plan           # mission + fence + rally, as QGC does
    python -m gcs_tools mission upload route.waypoints       # a mission from MAVProxy / Mission Planner
    python -m gcs_tools mission download backup.plan         # all three lists (WPL: the mission only)
    python -m gcs_tools mission clear --type all

The protocol is MAVLink's mission protocol with MISSION_ITEM_INT (MISSION_COUNT -> the vehicle's
MISSION_REQUEST_INT per item -> MISSION_ACK; MISSION_REQUEST_LIST -> MISSION_COUNT ->
MISSION_REQUEST_INT -> MISSION_ITEM_INT -> our ACK), with ``mission_type`` 0/1/2 on every message.
A vehicle's refusal names the item in the file (``survey.plan: mission.items[3]: ...``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from gcs_tools import plan_files as pf
from gcs_tools.link import GcsError, M, Progress, Vehicle


def needs_vehicle(a: argparse.Namespace) -> bool:
    return bool(a.verb != "check")


STEP_TIMEOUT_S = 1.5  # as QGroundControl, per request / count / ack
RETRIES = 5

MISSION_RESULT_WORDS = {
    1: "error (unspecified)", 2: "frame not supported for this command", 3: "command not supported by this vehicle",
    4: "too many items for the vehicle", 5: "invalid item", 6: "param1 out of range", 7: "param2 out of range",
    8: "param3 out of range", 9: "param4 out of range", 10: "latitude/x (param5) out of range or missing",
    11: "longitude/y (param6) out of range or missing", 12: "altitude/z (param7) out of range or missing",
    13: "items out of sequence", 14: "denied (another transfer is in progress?)", 15: "operation cancelled",
}
_TYPES = {"mission": [pf.MISSION], "fence": [pf.FENCE], "rally": [pf.RALLY], "all": [pf.MISSION, pf.FENCE, pf.RALLY]}


def _refusal(result: int) -> str:
    return f"{MISSION_RESULT_WORDS.get(result, f'result {result}')} (MAV_MISSION_RESULT {result})"


def upload(v: Vehicle, items: list[pf.Item], mission_type: int, source: str = "") -> None:
    """Send ``items`` as ``mission_type``; raise GcsError with the item's place on a refusal."""
    name = pf.TYPE_NAMES[mission_type]
    n = len(items)
    progress = Progress(f"uploading {name}", n)
    sent: set[int] = set()
    last_seq = -1
    v.mav.mission_count_send(v.sysid, 1, n, mission_type)
    misses = 0
    while True:
        m = v.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], STEP_TIMEOUT_S,
                   cond=lambda m: getattr(m, "mission_type", 0) == mission_type)
        if m is None:
            misses += 1
            if misses > RETRIES:
                raise GcsError(f"{name} upload: the vehicle stopped answering after item {last_seq} of {n} "
                               f"(link lost? try again)")
            if not sent:
                v.mav.mission_count_send(v.sysid, 1, n, mission_type)
            continue
        misses = 0
        if m.get_type() == "MISSION_ACK":
            if m.type == M.MAV_MISSION_ACCEPTED and len(sent) == n:
                progress.update(n)
                print(f"{name}: uploaded {n} item{'s' * (n != 1)}, accepted")
                return
            if m.type == M.MAV_MISSION_ACCEPTED:
                continue  # a stale ACK from an earlier transfer
            where = ""
            if 0 <= last_seq < n:
                it = items[last_seq]
                where = f"{source + ': ' if source else ''}{it.where or f'{name}[{last_seq}]'}: "
            raise GcsError(f"{where}the vehicle refused the {name}: {_refusal(m.type)}; nothing was changed on the "
                           f"vehicle" + (f"; item: {items[last_seq]!r}" if where else ""))
        seq = m.seq
        if not 0 <= seq < n:
            raise GcsError(f"{name} upload: the vehicle asked for item {seq} of {n}")
        it = items[seq]
        x, y = it.wire_xy()
        p = it.params
        v.mav.mission_item_int_send(v.sysid, 1, seq, it.frame, it.command, 1 if seq == 0 else 0, int(it.autocontinue),
                                    p[0], p[1], p[2], p[3], x, y, p[6], mission_type)
        sent.add(seq)
        last_seq = seq
        progress.update(len(sent))


def download(v: Vehicle, mission_type: int) -> list[pf.Item]:
    name = pf.TYPE_NAMES[mission_type]
    count = None
    for _ in range(RETRIES):
        v.mav.mission_request_list_send(v.sysid, 1, mission_type)
        count = v.recv("MISSION_COUNT", STEP_TIMEOUT_S, cond=lambda m: m.mission_type == mission_type)
        if count is not None:
            break
    if count is None:
        raise GcsError(f"{name} download: no MISSION_COUNT from the vehicle "
                       f"(does it support mission_type {mission_type}?)")
    n = count.count
    progress = Progress(f"downloading {name}", n)
    items: list[pf.Item] = []
    for seq in range(n):
        for _ in range(RETRIES):
            v.mav.mission_request_int_send(v.sysid, 1, seq, mission_type)
            m = v.recv(["MISSION_ITEM_INT", "MISSION_ACK"], STEP_TIMEOUT_S,
                       cond=lambda m, s=seq: m.mission_type == mission_type
                       and (m.get_type() == "MISSION_ACK" or m.seq == s))
            if m is not None:
                break
        else:
            raise GcsError(f"{name} download: item {seq} of {n} never came (link lost? try again)")
        if m.get_type() == "MISSION_ACK":
            raise GcsError(f"{name} download stopped by the vehicle at item {seq}: {_refusal(m.type)}")
        items.append(_from_wire(m, f"{name}[{seq}]"))
        progress.update(seq + 1)
    v.mav.mission_ack_send(v.sysid, 1, M.MAV_MISSION_ACCEPTED, mission_type)
    print(f"{name}: downloaded {n} item{'s' * (n != 1)}")
    return items


def _from_wire(m: Any, where: str) -> pf.Item:
    frame = pf.INT_TO_FLOAT_FRAME.get(m.frame, m.frame)  # as QGC: 5/6 on the wire, 0/3 in files
    probe = pf.Item(m.command, frame, (0.0,) * 7)  # type: ignore[arg-type]
    scale = probe.xy_scale
    x, y = (math.nan if v == 0x7FFFFFFF else (float(v) if scale == 1.0 else v / scale) for v in (m.x, m.y))
    return pf.Item(m.command, frame, (m.param1, m.param2, m.param3, m.param4, x, y, m.z), bool(m.autocontinue), where)


def clear(v: Vehicle, mission_type: int) -> None:
    name = pf.TYPE_NAMES[mission_type]
    for _ in range(RETRIES):
        v.mav.mission_clear_all_send(v.sysid, 1, mission_type)
        ack = v.recv("MISSION_ACK", STEP_TIMEOUT_S, cond=lambda m: m.mission_type == mission_type)
        if ack is not None:
            if ack.type != M.MAV_MISSION_ACCEPTED:
                raise GcsError(f"the vehicle refused to clear the {name}: {_refusal(ack.type)}")
            print(f"{name}: cleared")
            return
    raise GcsError(f"clear {name}: no MISSION_ACK from the vehicle")


def home_position(v: Vehicle) -> tuple[float, float, float] | None:
    v.mav.command_long_send(v.sysid, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
    h = v.recv("HOME_POSITION", 2.0)
    return (h.latitude / 1e7, h.longitude / 1e7, h.altitude / 1000.0) if h is not None else None


def add_arguments(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest="verb", required=True, metavar="VERB")
    for verb, text in (("check", "validate a .plan or WPL file (no vehicle needed)"),
                       ("upload", "upload a .plan (mission, fence, rally) or a WPL file (mission)"),
                       ("download", "download to a .plan (all three) or a WPL file (mission only)")):
        p = sub.add_parser(verb, help=text)
        p.add_argument("file")
        if verb != "check":
            p.add_argument("--type", choices=list(_TYPES), help="only this list (default: all a file can hold)")
    p = sub.add_parser("clear", help="clear lists on the vehicle")
    p.add_argument("--type", choices=list(_TYPES), default="mission")


def run(a: argparse.Namespace, v: Vehicle | None) -> int:
    try:
        if a.verb == "check":
            plan = pf.load(a.file)
            print(f"{a.file}: OK: {len(plan.mission)} mission items, {len(plan.fence)} fence items, "
                  f"{len(plan.rally)} rally points")
            return 0
        assert v is not None
        if a.verb == "clear":
            for t in _TYPES[a.type]:
                clear(v, t)
            return 0
        is_plan = pf.is_plan_path(a.file)
        types = _TYPES[a.type] if a.type else _TYPES["all" if is_plan else "mission"]
        if a.verb == "upload":
            plan = pf.load(a.file)
            if not is_plan and types != [pf.MISSION]:
                raise GcsError(f"{a.file} is a WPL file: it holds a mission only (use a .plan for fence and rally)")
            for t in types:
                upload(v, plan.items(t), t, Path(a.file).name)
            return 0
        if a.verb == "download":
            plan = pf.Plan(home=home_position(v))
            if not is_plan and types != [pf.MISSION]:
                raise GcsError(f"{a.file}: a WPL file holds a mission only; download fence and rally to a .plan")
            for t in types:
                plan.items(t).extend(download(v, t))
            pf.save(plan, a.file)
            print(f"wrote {a.file}")
            return 0
    except pf.PlanError as exc:
        raise GcsError(str(exc)) from None
    raise GcsError(f"unknown verb {a.verb}")
