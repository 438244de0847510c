"""The mission model shared by the file formats and the protocol client: an :class:`Item` is one
MISSION_ITEM with its seven parameters in natural units (x/y = latitude/longitude in degrees for
global frames, NaN = unset), a :class:`Plan` the three lists MAVLink knows (mission 0, fence 1,
rally 2) and the planned home; :func:`check_items` finds what a person must fix before an upload,
naming the file and the place (``mission.items[3]``, ``line 7``).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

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
