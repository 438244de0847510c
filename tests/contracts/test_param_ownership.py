"""Parameter ownership: each parameter is declared by one module, a module reads only its own, and
a value others need reaches them on the bus (PX4: a parameter belongs to one module, uORB carries
what the others need)."""

from __future__ import annotations

import inspect
import re
from collections import defaultdict

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.base import Module
from mavfc.modules.mavlink import MavlinkConfig, make_mavlink_module
from mavfc.stack import FEEDBACKS, flight_modules

# self.p("X"), p("X") (a local alias of self.p), cfg["X"] / self.cfg["X"] / self.nav.cfg["X"]
_READ = re.compile(r"""(?:\bp\(|cfg\[)\s*["']([A-Z0-9_]+)["']""")
# reading the registry directly by name: only the parameter protocol (it serves every parameter)
_REGISTRY_READ = re.compile(r"""params(?:\.get\(|\[)\s*f?["']""")


def _all_module_types() -> list[type[Module]]:
    mods: dict[str, type[Module]] = {}
    for fb in FEEDBACKS:
        for m in flight_modules(fb):
            mods[m.NAME] = m
    mods["mavlink"] = make_mavlink_module(MavlinkConfig(links=()))
    return list(mods.values())


def test_each_parameter_has_one_declaration() -> None:
    """A name appears in several modules only as the very same declaration, imported from its owner
    (the scheduler rates ``IMU_RATE_HZ`` and ``EST_POS_RATE_HZ`` that two estimators share)."""
    decls: dict[str, set[int]] = defaultdict(set)
    for m in _all_module_types():
        for p in m.PARAMS:
            decls[p.name].add(id(p))
    assert not {n for n, ids in decls.items() if len(ids) > 1}


_TYPES = _all_module_types()


@pytest.mark.parametrize("mod", _TYPES, ids=lambda m: m.NAME)
def test_a_module_reads_only_what_it_declares(mod: type[Module]) -> None:
    src = inspect.getsource(inspect.getmodule(mod))  # type: ignore[arg-type]
    declared = {p.name for p in mod.PARAMS} | ({mod.RATE_PARAM} if mod.RATE_PARAM else set())
    read = set(_READ.findall(src))
    assert read <= declared, f"{mod.NAME} reads parameters it does not own: {sorted(read - declared)}"


def test_the_read_pattern_sees_the_reads() -> None:
    """Guard for the test above: if the code's style changed, the pattern would find nothing."""
    found = sum(len(_READ.findall(inspect.getsource(inspect.getmodule(m)))) for m in _TYPES)  # type: ignore[arg-type]
    assert found > 80


def test_only_the_parameter_protocol_reads_the_registry_by_name() -> None:
    import mavfc.modules as pkg

    root = inspect.getfile(pkg).rsplit("/", 1)[0]
    allowed = {"base.py", "params_proto.py", "module.py"}  # Module.p itself; PARAM_*; MAV_<i>_RATE (own)
    from pathlib import Path

    for path in Path(root).rglob("*.py"):
        if path.name in allowed:
            continue
        assert not _REGISTRY_READ.search(path.read_text()), f"{path.name} reads the registry by name"


def test_p_refuses_an_undeclared_parameter() -> None:
    ap = Autopilot(Hal(), LockstepClock(), flight_modules("truth"))
    lander = ap.module("land_detector")
    with pytest.raises(KeyError, match="undeclared parameter 'MPC_THR_HOVER'"):
        lander.p("MPC_THR_HOVER")
    assert ap.module("pos_control").p("MPC_THR_HOVER") == ap.params.get("MPC_THR_HOVER")


def test_shared_values_reach_the_others_on_the_bus_and_follow_changes() -> None:
    ap = Autopilot(Hal(), LockstepClock(), flight_modules("truth"))
    hover = ap.bus.latest("hover_thrust_estimate")
    assert hover.hover_thrust_norm == ap.params.get("MPC_THR_HOVER")
    defaults = ap.bus.latest("navigator_defaults")
    assert (defaults.takeoff_alt_m, defaults.cruise_speed_m_s) == (ap.params.get("MIS_TAKEOFF_ALT"),
                                                                  ap.params.get("MPC_XY_CRUISE"))
    assert ap.params.set("MPC_THR_HOVER", 0.5).ok and ap.params.set("MIS_TAKEOFF_ALT", 7.0).ok
    assert ap.bus.latest("hover_thrust_estimate").hover_thrust_norm == 0.5
    assert ap.bus.latest("navigator_defaults").takeoff_alt_m == 7.0
