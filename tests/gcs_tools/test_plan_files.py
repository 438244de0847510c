"""QGroundControl .plan and QGC WPL 110 files: round trips and errors a person can act on."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gcs_tools import plan_files as pf

DATA = Path(__file__).parent / "data"


def test_plan_round_trip_is_exact() -> None:
    plan = pf.load(DATA / "square.plan")
    assert [len(plan.mission), len(plan.fence), len(plan.rally)] == [8, 5, 2]
    assert plan.home == (47.3977419, 8.5455938, 488.0)
    jump = plan.mission[6]
    assert jump.command == pf.DO_JUMP and jump.params[0] == 2.0  # doJumpId 3 -> the third item, seq 2
    assert math.isnan(plan.mission[0].params[3])  # null -> NaN
    again = pf.parse_plan(pf.write_plan(plan), "again.plan")
    assert again == plan
    assert pf.write_plan(again) == pf.write_plan(plan)
    doc = json.loads(pf.write_plan(plan))  # what QGroundControl requires of a plan file
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and doc["groundStation"] == "QGroundControl"
    assert doc["mission"]["items"][6]["params"][0] == 3 and doc["mission"]["items"][0]["params"][3] is None
    assert len(doc["geoFence"]["polygons"][0]["polygon"]) == 4 and doc["geoFence"]["circles"][0]["inclusion"]


def test_wpl_round_trip_is_exact(tmp_path: Path) -> None:
    plan = pf.load(DATA / "square.waypoints")
    assert plan.home == (47.3977419, 8.5455938, 488.0) and len(plan.mission) == 5
    assert plan.mission[3].command == pf.DO_JUMP and plan.mission[3].params[0] == 1.0  # row 2 -> seq 1
    pf.save(plan, tmp_path / "out.waypoints")
    again = pf.load(tmp_path / "out.waypoints")
    assert again == plan
    assert (tmp_path / "out.waypoints").read_text() == pf.write_wpl(again)


def test_plan_to_wpl_and_back_keeps_the_mission(tmp_path: Path) -> None:
    plan = pf.load(DATA / "square.plan")
    mission_only = pf.Plan(mission=plan.mission, home=plan.home)
    pf.save(mission_only, tmp_path / "m.waypoints")
    assert pf.load(tmp_path / "m.waypoints") == mission_only
    with pytest.raises(pf.PlanError, match="holds a mission only"):
        pf.save(plan, tmp_path / "all.waypoints")


def _plan_with(item: dict) -> str:
    doc = json.loads((DATA / "square.plan").read_text())
    doc["mission"]["items"][3] = item
    return json.dumps(doc)


@pytest.mark.parametrize(("item", "message"), [
    ({"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True, "params": [0, 0, 0, 0, 123.4, 8.5, 3]},
     "mission.plan: mission.items[3]: command 16 (NAV_WAYPOINT) needs a latitude between -90 and 90, got 123.4"),
    ({"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True, "params": [0, 0, 0, 0, 47.3]},
     "mission.plan: mission.items[3].params: expected exactly 7 numbers"),
    ({"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
      "params": [0, 0, 0, 0, 47.3, 8.5, "high"]},
     "mission.plan: mission.items[3].params[6]: expected a number or null, got \"high\""),
    ({"type": "SimpleItem", "command": 16, "frame": 99, "autoContinue": True, "params": [0, 0, 0, 0, 47.3, 8.5, 3]},
     "mission.plan: mission.items[3]: frame 99 is not a MAVLink frame"),
    ({"type": "SimpleItem", "command": 177, "frame": 2, "autoContinue": True, "params": [42, 1, 0, 0, 0, 0, 0]},
     "mission.plan: mission.items[3]: DO_JUMP to doJumpId 42, which no item has"),
    ({"type": "ComplexItem", "complexItemType": "StructureScan"},
     "mission.plan: mission.items[3]: complex item 'StructureScan' stores no waypoints"),
])
def test_plan_errors_name_the_place_and_the_fix(item: dict, message: str) -> None:
    with pytest.raises(pf.PlanError) as err:
        pf.parse_plan(_plan_with(item), "mission.plan")
    assert message in str(err.value)


def test_plan_file_level_errors() -> None:
    with pytest.raises(pf.PlanError, match=r"x.plan: line 1 column 2: not valid JSON"):
        pf.parse_plan("{oops", "x.plan")
    with pytest.raises(pf.PlanError, match="needs \"fileType\": \"Plan\""):
        pf.parse_plan("{}", "x.plan")


def test_wpl_errors_name_the_line() -> None:
    good = (DATA / "square.waypoints").read_text().splitlines()
    with pytest.raises(pf.PlanError, match=r"r.waypoints: line 5: expected 12 fields .* got 11"):
        pf.parse_wpl("\n".join(good[:4] + [good[4].rsplit("\t", 1)[0]] + good[5:]), "r.waypoints")
    with pytest.raises(pf.PlanError, match=r"line 1: expected the header 'QGC WPL 110'"):
        pf.parse_wpl("QGC WPL 100\n", "r.waypoints")
    bad_lat = good[:4] + [good[4].replace("47.3977599", "95.5", 1)] + good[5:]
    with pytest.raises(pf.PlanError, match=r"r.waypoints: line 5: command 16 \(NAV_WAYPOINT\) needs a latitude"):
        pf.parse_wpl("\n".join(bad_lat), "r.waypoints")


def test_on_wire_quantises_like_mission_item_int() -> None:
    it = pf.Item(16, 3, (0.1, 0.5, 0.0, math.nan, 47.123456789, 8.5, 3.3))
    w = it.on_wire()
    assert w.params[4] == 47.1234568 and w.params[0] == pytest.approx(0.1, abs=1e-8) and w.params[0] != 0.1
    assert math.isnan(w.params[3]) and w.on_wire() == w

