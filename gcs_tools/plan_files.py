"""Mission files: QGroundControl ``.plan`` (JSON) and ``QGC WPL 110`` text, read, checked and written.

Pure data and text (no MAVLink I/O), so both formats can be round-tripped in unit tests. The model
is the wire's: an :class:`Item` is one MISSION_ITEM with its seven parameters in natural units
(x/y = latitude/longitude in degrees for global frames, NaN = unset). A :class:`Plan` holds the
three lists MAVLink knows (mission 0, fence 1, rally 2) and the planned home.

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
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

MISSION, FENCE, RALLY = 0, 1, 2
TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}

FRAME_GLOBAL, FRAME_LOCAL_NED, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 1, 2, 3
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
KNOWN_FRAMES = frozenset({0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21})
INT_TO_FLOAT_FRAME = {5: 0, 6: 3, 11: 10}

DO_JUMP = 177
POLYGON_INCLUSION, POLYGON_EXCLUSION, CIRCLE_INCLUSION, CIRCLE_EXCLUSION = 5001, 5002, 5003, 5004
FENCE_RETURN, RALLY_POINT = 5000, 5100
#: commands whose x/y is a position that must be given (NaN refused)
NEEDS_POSITION = frozenset({16, 17, 18, 19, 31, 5000, 5001, 5002, 5003, 5004, 5100})
#: commands whose x/y may be NaN/0 ("here"), but must be in range when given
MAY_HAVE_POSITION = frozenset({20, 21, 22, 82, 84, 85, 201})

_COMMAND_NAMES = {16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS", 19: "NAV_LOITER_TIME",
                  20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND", 22: "NAV_TAKEOFF", 93: "NAV_DELAY",
                  177: "DO_JUMP", 178: "DO_CHANGE_SPEED", 5000: "NAV_FENCE_RETURN_POINT",
                  5001: "NAV_FENCE_POLYGON_VERTEX_INCLUSION", 5002: "NAV_FENCE_POLYGON_VERTEX_EXCLUSION",
                  5003: "NAV_FENCE_CIRCLE_INCLUSION", 5004: "NAV_FENCE_CIRCLE_EXCLUSION", 5100: "NAV_RALLY_POINT"}


class PlanError(ValueError):
    """A file that cannot be used as it is; the message says where and what to fix."""


def command_name(cmd: int) -> str:
    return f"{cmd} ({_COMMAND_NAMES[cmd]})" if cmd in _COMMAND_NAMES else str(cmd)


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@dataclass(frozen=True, eq=False)
class Item:
    """One mission item: seven params in natural units; ``where`` says where it came from."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]
    autocontinue: bool = True
    where: str = field(default="", compare=False)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Item) and (self.command, self.frame, self.autocontinue)
                == (other.command, other.frame, other.autocontinue)
                and all(_same(a, b) for a, b in zip(self.params, other.params)))

    def __hash__(self) -> int:
        return hash((self.command, self.frame))

    def __repr__(self) -> str:
        return f"Item({command_name(self.command)}, frame {self.frame}, {list(self.params)}, ac={self.autocontinue})"

    @property
    def xy_scale(self) -> float:
        """MISSION_ITEM_INT's x/y scale: degE7 for global frames, m*1e4 local, raw for MISSION."""
        return 1e7 if self.frame in GLOBAL_FRAMES else 1.0 if self.frame == FRAME_MISSION else 1e4

    def wire_xy(self) -> tuple[int, int]:
        return tuple(0x7FFFFFFF if math.isnan(v) else int(round(v * self.xy_scale))  # type: ignore[return-value]
                     for v in self.params[4:6])

    def on_wire(self) -> Item:
        """This item as it comes back through MISSION_ITEM_INT (float32 params, integer x/y)."""
        f32 = [struct.unpack("<f", struct.pack("<f", v))[0] for v in (*self.params[:4], self.params[6])]
        x, y = (math.nan if v == 0x7FFFFFFF else (v if self.xy_scale == 1.0 else v / self.xy_scale)
                for v in self.wire_xy())
        return Item(self.command, self.frame, (*f32[:4], float(x), float(y), f32[4]),  # type: ignore[arg-type]
                    self.autocontinue, self.where)


@dataclass
class Plan:
    mission: list[Item] = field(default_factory=list)
    fence: list[Item] = field(default_factory=list)
    rally: list[Item] = field(default_factory=list)
    home: tuple[float, float, float] | None = None  # lat, lon deg, AMSL m

    def items(self, mission_type: int) -> list[Item]:
        return (self.mission, self.fence, self.rally)[mission_type]


# --------------------------------------------------------------------------- checks
def check_items(items: list[Item], mission_type: int, source: str) -> None:
    """Raise PlanError listing every problem (``source: where: what``), or return."""
    errors: list[str] = []
    n = len(items)
    for i, it in enumerate(items):
        where = f"{source}: {it.where or f'{TYPE_NAMES[mission_type]}[{i}]'}"
        name = command_name(it.command)
        if not 0 <= it.command <= 65535:
            errors.append(f"{where}: command {it.command} is not a MAVLink command (0..65535)")
        if it.frame not in KNOWN_FRAMES:
            errors.append(f"{where}: frame {it.frame} is not a MAVLink frame (use 3 = relative altitude, "
                          f"0 = AMSL, 2 = mission for DO_ commands)")
        for k, v in enumerate(it.params, 1):
            if math.isinf(v):
                errors.append(f"{where}: param{k} of command {name} is infinite; give a number (or null = unset)")
        lat, lon, alt = it.params[4:7]
        if it.frame in GLOBAL_FRAMES and (it.command in NEEDS_POSITION or it.command in MAY_HAVE_POSITION):
            optional = it.command in MAY_HAVE_POSITION
            if not (optional and math.isnan(lat)) and not -90.0 <= lat <= 90.0:
                errors.append(f"{where}: command {name} needs a latitude between -90 and 90, got {lat:g}")
            if not (optional and math.isnan(lon)) and not -180.0 <= lon <= 180.0:
                errors.append(f"{where}: command {name} needs a longitude between -180 and 180, got {lon:g}")
            if it.command in (16, 17, 18, 19, 5100) and not math.isfinite(alt):
                errors.append(f"{where}: command {name} needs an altitude in metres, got {alt:g}")
        if it.command == DO_JUMP:
            target = it.params[0]
            if not (math.isfinite(target) and target == int(target) and 0 <= target < n):
                errors.append(f"{where}: DO_JUMP target {target:g} is not an item of this mission "
                              f"(0..{n - 1} on the vehicle; in a .plan, a doJumpId)")
        if it.command in (POLYGON_INCLUSION, POLYGON_EXCLUSION) and not it.params[0] >= 3:
            errors.append(f"{where}: a fence polygon needs at least 3 vertices, got {it.params[0]:g}")
        if it.command in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION) and not it.params[0] > 0:
            errors.append(f"{where}: a fence circle needs a radius above 0 m, got {it.params[0]:g}")
    if errors:
        raise PlanError("\n".join(errors))


def check_plan(plan: Plan, source: str) -> None:
    problems = []
    for t in (MISSION, FENCE, RALLY):
        try:
            check_items(plan.items(t), t, source)
        except PlanError as exc:
            problems.append(str(exc))
    if problems:
        raise PlanError("\n".join(problems))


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


# --------------------------------------------------------------------------- QGC WPL 110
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
