"""Mission files: QGroundControl ``.plan`` (JSON) and ``QGC WPL 110`` text, read, checked and written.

Pure data and text (no MAVLink I/O), so both formats can be round-tripped in unit tests. The
model (:class:`Item`, :class:`Plan`, the checks) is :mod:`gcs_tools.mission_model`, re-exported
here; the WPL reader and writer are :mod:`gcs_tools.wpl_files`.

Format choices, each for a reason (sim-logs-formats.md sections 5 and 6):

* ``.plan``: QGC numbers items from 1 with home at 0, and DO_JUMP's ``params[0]`` names the
  *target's doJumpId*; the vehicle (PX4-style, no home item) wants a 0-based sequence, so jump
  targets are remapped both ways. Survey/corridor ``ComplexItem``s are flattened from their stored
  ``TransectStyleComplexItem.Items``. Fence polygons become runs of 5001/5002 vertices (param1 =
  vertex count), circles 5003/5004 (param1 = radius), rally points 5100 in the relative frame.
* WPL 110: row 0 is the home position when it is ``current 1, frame 0, command 16`` (as QGC,
  Mission Planner and MAVProxy write it); otherwise it is a mission item. WPL carries a mission
  only. Numbers are written in Python's shortest round-trip form so parse -> write -> parse is exact.

Every error names the file, the place (``mission.items[3]`` or ``line 7``) and what to change.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from gcs_tools.mission_model import (  # noqa: F401  (re-exported: the one import for callers)
    CIRCLE_EXCLUSION,
    CIRCLE_INCLUSION,
    DO_JUMP,
    FENCE,
    FENCE_RETURN,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_MISSION,
    GLOBAL_FRAMES,
    INT_TO_FLOAT_FRAME,
    MISSION,
    POLYGON_EXCLUSION,
    POLYGON_INCLUSION,
    RALLY,
    RALLY_POINT,
    TYPE_NAMES,
    Item,
    Plan,
    PlanError,
    check_items,
    check_plan,
    command_name,
)
from gcs_tools.wpl_files import WPL_HEADER, parse_wpl, write_wpl  # noqa: F401


# --------------------------------------------------------------------------- .plan
def _num(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise PlanError(f"{where}: expected a number or null, got {json.dumps(v)}")
    return float(v)


def _simple(obj: Any, where: str) -> Item:
    if not isinstance(obj, dict):
        raise PlanError(f"{where}: expected an object")
    for key in ("command", "frame", "params"):
        if key not in obj:
            raise PlanError(f"{where}: missing \"{key}\" (a SimpleItem needs command, frame, params, autoContinue)")
    params = obj["params"]
    if not isinstance(params, list) or len(params) != 7:
        raise PlanError(f"{where}.params: expected exactly 7 numbers (param1-4, latitude, longitude, altitude), "
                        f"got {len(params) if isinstance(params, list) else json.dumps(params)}")
    cmd, frame = obj["command"], obj["frame"]
    for key, v in (("command", cmd), ("frame", frame)):
        if isinstance(v, bool) or not isinstance(v, int):
            raise PlanError(f"{where}.{key}: expected an integer, got {json.dumps(v)}")
    auto = obj.get("autoContinue", True)
    if not isinstance(auto, bool):
        raise PlanError(f"{where}.autoContinue: expected true or false, got {json.dumps(auto)}")
    values = tuple(_num(p, f"{where}.params[{k}]") for k, p in enumerate(params))
    return Item(cmd, frame, values, auto, where)  # type: ignore[arg-type]


def _mission_items(items: Any, source: str) -> list[Item]:
    try:
        return _mission_items_unchecked(items, source)
    except PlanError as exc:
        text = str(exc)
        raise PlanError(text if text.startswith(source + ": ") else f"{source}: {text}") from None


def _mission_items_unchecked(items: Any, source: str) -> list[Item]:
    if not isinstance(items, list):
        raise PlanError(f"{source}: mission.items: expected a list")
    out: list[Item] = []
    jump_ids: dict[int, int] = {}
    for i, obj in enumerate(items):
        where = f"mission.items[{i}]"
        kind = obj.get("type") if isinstance(obj, dict) else None
        if kind == "SimpleItem":
            if isinstance(obj.get("doJumpId"), int):
                jump_ids[obj["doJumpId"]] = len(out)
            out.append(_simple(obj, where))
        elif kind == "ComplexItem":
            inner = (obj.get("TransectStyleComplexItem") or {}).get("Items")
            if not isinstance(inner, list):
                raise PlanError(f"{source}: {where}: complex item {obj.get('complexItemType')!r} stores no waypoints "
                                f"here; open the plan in QGroundControl and save it again, or replace it "
                                f"with simple waypoints")
            out += [_simple(o, f"{where}.TransectStyleComplexItem.Items[{k}]") for k, o in enumerate(inner)]
        else:
            raise PlanError(f"{source}: {where}: unknown item type {kind!r} (expected SimpleItem or ComplexItem)")
    for k, it in enumerate(out):  # DO_JUMP: doJumpId -> 0-based vehicle sequence
        if it.command == DO_JUMP:
            target = it.params[0]
            if not (math.isfinite(target) and int(target) in jump_ids):
                raise PlanError(f"{source}: {it.where}: DO_JUMP to doJumpId {target:g}, which no item has")
            out[k] = Item(it.command, it.frame, (float(jump_ids[int(target)]), *it.params[1:]),
                          it.autocontinue, it.where)
    return out


def _latlon(v: Any, where: str) -> list[float]:
    if not isinstance(v, list) or len(v) not in (2, 3):
        raise PlanError(f"{where}: expected [latitude, longitude]")
    return [_num(x, where) for x in v[:2]]


def parse_plan(text: str, source: str = "plan") -> Plan:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanError(f"{source}: line {exc.lineno} column {exc.colno}: not valid JSON ({exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise PlanError(f"{source}: not a QGroundControl plan (needs \"fileType\": \"Plan\")")
    if doc.get("version") != 1:
        raise PlanError(f"{source}: plan version {doc.get('version')!r} is not supported (expected 1)")
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise PlanError(f"{source}: missing the \"mission\" object")
    plan = Plan(mission=_mission_items(mission.get("items", []), source))
    home = mission.get("plannedHomePosition")
    if isinstance(home, list) and len(home) == 3:
        plan.home = tuple(_num(v, f"{source}: mission.plannedHomePosition") for v in home)  # type: ignore[assignment]
    fence = doc.get("geoFence") or {}
    for i, poly in enumerate(fence.get("polygons", [])):
        where = f"geoFence.polygons[{i}]"
        verts = poly.get("polygon") if isinstance(poly, dict) else None
        if not isinstance(verts, list):
            raise PlanError(f"{source}: {where}: expected \"polygon\": [[lat, lon], ...]")
        cmd = POLYGON_INCLUSION if poly.get("inclusion", True) else POLYGON_EXCLUSION
        for k, vert in enumerate(verts):
            lat, lon = _latlon(vert, f"{source}: {where}.polygon[{k}]")
            plan.fence.append(Item(cmd, FRAME_GLOBAL, (float(len(verts)), 0.0, 0.0, 0.0, lat, lon, 0.0),
                                   True, f"{where}.polygon[{k}]"))
    for i, circ in enumerate(fence.get("circles", [])):
        where = f"geoFence.circles[{i}]"
        c = circ.get("circle") if isinstance(circ, dict) else None
        if not isinstance(c, dict):
            raise PlanError(f"{source}: {where}: expected \"circle\": {{\"center\": [lat, lon], \"radius\": m}}")
        lat, lon = _latlon(c.get("center"), f"{source}: {where}.circle.center")
        cmd = CIRCLE_INCLUSION if circ.get("inclusion", True) else CIRCLE_EXCLUSION
        plan.fence.append(Item(cmd, FRAME_GLOBAL, (_num(c.get("radius"), f"{source}: {where}.circle.radius"),
                                                   0.0, 0.0, 0.0, lat, lon, 0.0), True, where))
    ret = fence.get("breachReturn")
    if isinstance(ret, list) and len(ret) == 3:
        lat, lon, alt = (_num(v, f"{source}: geoFence.breachReturn") for v in ret)
        plan.fence.append(Item(FENCE_RETURN, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, 0.0, lat, lon, alt),
                               True, "geoFence.breachReturn"))
    for i, pt in enumerate((doc.get("rallyPoints") or {}).get("points", [])):
        where = f"rallyPoints.points[{i}]"
        if not isinstance(pt, list) or len(pt) != 3:
            raise PlanError(f"{source}: {where}: expected [latitude, longitude, altitude above home]")
        lat, lon, alt = (_num(v, f"{source}: {where}") for v in pt)
        plan.rally.append(Item(RALLY_POINT, FRAME_GLOBAL_RELATIVE_ALT, (0.0, 0.0, 0.0, 0.0, lat, lon, alt),
                               True, where))
    check_plan(plan, source)
    return plan


def _json_num(v: float) -> float | int | None:
    if math.isnan(v):
        return None
    return int(v) if v == int(v) and abs(v) < 2**53 else v


def write_plan(plan: Plan) -> str:
    items = []
    for i, it in enumerate(plan.mission):
        params = list(it.params)
        if it.command == DO_JUMP:
            params[0] = params[0] + 1  # 0-based sequence -> target's doJumpId
        items.append({"type": "SimpleItem", "command": it.command, "frame": it.frame, "autoContinue": it.autocontinue,
                      "doJumpId": i + 1, "params": [_json_num(p) for p in params]})
    home = plan.home or next(((it.params[4], it.params[5], 0.0) for it in plan.mission
                              if it.frame in GLOBAL_FRAMES and math.isfinite(it.params[4])), (0.0, 0.0, 0.0))
    polygons, circles, breach = [], [], None
    k = 0
    while k < len(plan.fence):
        it = plan.fence[k]
        if it.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            count = max(1, int(it.params[0]))
            verts = plan.fence[k:k + count]
            polygons.append({"inclusion": it.command == POLYGON_INCLUSION, "version": 1,
                             "polygon": [[v.params[4], v.params[5]] for v in verts]})
            k += count
            continue
        if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            circles.append({"inclusion": it.command == CIRCLE_INCLUSION, "version": 1,
                            "circle": {"center": [it.params[4], it.params[5]], "radius": _json_num(it.params[0])}})
        elif it.command == FENCE_RETURN:
            breach = [it.params[4], it.params[5], _json_num(it.params[6])]
        k += 1
    fence: dict[str, Any] = {"version": 2, "circles": circles, "polygons": polygons}
    if breach:
        fence["breachReturn"] = breach
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 5,
                       "plannedHomePosition": [_json_num(v) for v in home], "items": items},
           "geoFence": fence,
           "rallyPoints": {"version": 2, "points": [[p.params[4], p.params[5], _json_num(p.params[6])]
                                                    for p in plan.rally]}}
    return json.dumps(doc, indent=4) + "\n"


# --------------------------------------------------------------------------- files
def is_plan_path(path: str | Path) -> bool:
    return str(path).lower().endswith(".plan")


def load(path: str | Path) -> Plan:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise PlanError(f"cannot read {p}: {exc.strerror}") from None
    return parse_plan(text, p.name) if is_plan_path(p) or text.lstrip().startswith("{") else parse_wpl(text, p.name)


def save(plan: Plan, path: str | Path) -> None:
    p = Path(path)
    p.write_text(write_plan(plan) if is_plan_path(p) else write_wpl(plan))
