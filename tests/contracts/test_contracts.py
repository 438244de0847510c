"""Contract checks read from the module declarations (RotorPy/PX4 style)."""

import ast
import pathlib

from mavfc.loop import module_graph
from mavfc.msgs import TOPICS
from mavfc.params import ParamRegistry
from mavfc.stack import flight_modules

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_declared_topics_exist_and_inputs_have_publishers():
    mods = flight_modules("sensors")
    published = {t for m in mods for t in m.PUBLISHES}
    # published by the MAVLink module or a ground-side client, which are not in the flight stack list
    external = {"pilot_setpoint", "manual_control_setpoint", "offboard_setpoint", "mission", "vehicle_command",
                "telemetry_status", "sensor_health",  # sensor_health: the app's HAL health monitor
                "geofence", "rally_points",  # the MAVLink module's mission store
                "follow_target",  # the MAVLink module's FOLLOW_TARGET input (Follow Me)
                "gps_inject_data",  # the MAVLink module's GPS_RTCM_DATA input (RTK corrections)
                "loop_status"}  # published by the loop itself (mavfc.loop.Autopilot)
    for m in mods:
        for t in (m.TRIGGER, *m.SUBSCRIBES, *m.PUBLISHES):
            assert t is None or t in TOPICS, f"{m.NAME}: unknown topic {t}"
        for t in (m.TRIGGER, *m.SUBSCRIBES):
            if t is not None:
                assert t in published or t in external, f"{m.NAME} reads {t}, which nothing publishes"
    assert ("ahrs", "vehicle_angular_velocity", "rate_control") in module_graph(mods)


def test_parameters_unique_and_mavlink_sized():
    reg = ParamRegistry()
    for feedback in ("truth", "sensors"):
        for m in flight_modules(feedback):
            reg.declare(m.PARAMS)  # raises on conflicting duplicates
    assert all(len(n) <= 16 for n in reg.names())
    assert len(reg) > 50


def test_layering_lib_is_pure_and_mavfc_never_imports_sim():
    for path in (ROOT / "mavfc").rglob("*.py"):
        if "_generated" in path.parts:
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert not n.startswith(("sim", "gcs_tools")), f"{path} imports {n}"
                if "lib" in path.parts:
                    assert not n.startswith(("mavfc.bus", "mavfc.modules", "mavfc.hal", "mavfc.clock",
                                             "mavfc.params", "time")), f"{path} imports {n}"


def test_parameter_reference_is_current(capsys):  # type: ignore[no-untyped-def]
    from mavfc.cli import main

    main(["params", "--markdown"])
    current = capsys.readouterr().out
    assert (ROOT / "docs" / "PARAMETERS.md").read_text() == current, "run: mavfc params --markdown > docs/PARAMETERS.md"
