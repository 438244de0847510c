"""Control strategies: stable ids, own parameters, and method signatures that match their protocol.

A strategy is selected by an integer parameter that lives in saved parameter files, so its id is
part of the file format; its ``configure`` must read exactly the parameters it declares (no more:
another owner's value; no less: a declared parameter that does nothing); and its methods must have
the protocol's signature -- the same parameter names, kinds, defaults and annotations -- because
the module calls every strategy of a kind the same way (a method that merely exists with another
argument order would pass a name check and fly wrong)."""

from __future__ import annotations

import inspect
from typing import Any

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.kernels import load_source
from mavfc.lib.altitude_control import ALTITUDE_CONTROLLERS, AltitudeController
from mavfc.lib.attitude_control import ATTITUDE_CONTROLLERS, AttitudeController
from mavfc.lib.position_control import POSITION_CONTROLLERS, PositionController
from mavfc.lib.rate_control import RATE_CONTROLLERS, RateController
from mavfc.lib.strategy import Strategy, make_registry, own_params, selector_param
from mavfc.loop import Autopilot
from mavfc.modules.att_control import AttControlModule
from mavfc.modules.pos_control import PosControlModule
from mavfc.modules.rate_control import RateControlModule
from mavfc.stack import flight_modules

# kind -> (registry, protocol, module, selector parameter or None, the attribute holding the law)
KINDS: dict[str, tuple[dict[int, type], type, type, str | None, str]] = {
    "position": (POSITION_CONTROLLERS, PositionController, PosControlModule, "MPC_POS_CTRL", "_pos"),
    "altitude": (ALTITUDE_CONTROLLERS, AltitudeController, PosControlModule, "MPC_ALT_CTRL", "_alt"),
    "attitude": (ATTITUDE_CONTROLLERS, AttitudeController, AttControlModule, "MC_ATT_CTRL", "_ctrl"),
    "rate": (RATE_CONTROLLERS, RateController, RateControlModule, None, "_ctrl"),
}

#: The ids as saved in parameter files. Changing a line here breaks every saved file that uses it:
#: add new ids, never renumber.
PINNED_IDS = {
    "position": {0: "paper", 1: "cascade"},
    "altitude": {0: "paper", 1: "cascade"},
    "attitude": {0: "euler", 1: "quat"},
    "rate": {0: "pid"},
}

STRATEGIES = [(kind, cls) for kind, (reg, *_rest) in KINDS.items() for cls in reg.values()]
_IDS = [f"{k}-{c.__name__}" for k, c in STRATEGIES]


def _source(obj: type) -> type:
    """``obj`` as its source defines it: a compiled kernel's functions carry no signature, so
    they are read from the module's ``.py`` (the same text the kernel was compiled from)."""
    return getattr(load_source(obj.__module__), obj.__qualname__)


def _source_member(cls: type, name: str) -> Any:
    """``cls.name`` as the sources define it, looked up along the MRO: a base may live in another
    kernel (``lib/thrust_vector.PositionControlBase``), whose compiled properties are descriptors."""
    for klass in cls.__mro__:
        if klass is object:
            continue
        src = _source(klass)
        if name in vars(src):
            return vars(src)[name]
    return None


def _protocol_members(proto: type) -> dict[str, Any]:
    """The protocol's own methods and properties, its bases' included (``Strategy.configure``)."""
    out: dict[str, Any] = {}
    for klass in reversed(proto.__mro__):
        if klass is object or not getattr(klass, "_is_protocol", False):
            continue
        for name, val in vars(klass).items():
            if name.startswith("_"):
                continue
            if inspect.isfunction(val) or isinstance(val, property):
                out[name] = val
    return out


def _signature(member: Any) -> inspect.Signature:
    fn = member.fget if isinstance(member, property) else member
    return inspect.signature(fn)


@pytest.mark.parametrize("kind", list(KINDS))
def test_ids_are_stable(kind: str) -> None:
    reg = KINDS[kind][0]
    assert {i: cls.NAME for i, cls in reg.items()} == PINNED_IDS[kind]
    assert all(cls.ID == i for i, cls in reg.items())


def test_the_registry_refuses_duplicates_and_gaps() -> None:
    class A:
        ID, NAME, PARAMS = 0, "a", ()

    class B:
        ID, NAME, PARAMS = 2, "b", ()

    class C:
        ID, NAME, PARAMS = 0, "c", ()

    with pytest.raises(ValueError, match="without gaps"):
        make_registry(A, B)
    with pytest.raises(ValueError, match="duplicate"):
        make_registry(A, C)
    assert make_registry(A) == {0: A}


@pytest.mark.parametrize(("kind", "cls"), STRATEGIES, ids=_IDS)
def test_methods_match_the_protocol_signatures(kind: str, cls: type) -> None:
    proto = KINDS[kind][1]
    members = _protocol_members(_source(proto))
    assert "configure" in members and "update" in members
    for name, want in members.items():
        have = _source_member(cls, name)
        assert have is not None, f"{cls.__name__} lacks {name}"
        assert isinstance(have, property) == isinstance(want, property), f"{cls.__name__}.{name}: property?"
        sw, sh = _signature(want), _signature(have)
        # same parameters in the same order, kinds, defaults and annotations, and the same return
        assert [(p.name, p.kind, p.default, p.annotation) for p in sh.parameters.values()] == \
               [(p.name, p.kind, p.default, p.annotation) for p in sw.parameters.values()], \
               f"{cls.__name__}.{name}{sh} does not match the protocol's {name}{sw}"
        assert sh.return_annotation == sw.return_annotation, f"{cls.__name__}.{name} returns {sh.return_annotation}"
    assert isinstance(cls(), proto) and isinstance(cls(), Strategy)


@pytest.mark.parametrize(("kind", "cls"), STRATEGIES, ids=_IDS)
def test_configure_reads_exactly_what_the_strategy_declares(kind: str, cls: type) -> None:
    declared = {p.name: p.default for p in cls.PARAMS}
    read: list[str] = []

    def get(name: str) -> float:
        read.append(name)
        return declared[name]

    cls().configure(own_params(get, cls))
    assert set(read) == set(declared), f"declared but unread: {set(declared) - set(read)}"
    # AND the guarded getter refuses a name the strategy does not own
    with pytest.raises(KeyError, match="undeclared"):
        own_params(get, cls)("MPC_THR_HOVER")


@pytest.mark.parametrize("kind", list(KINDS))
def test_the_module_declares_the_selector_and_every_strategy_parameter(kind: str) -> None:
    reg, _, module, selector, _ = KINDS[kind]
    names = {p.name for p in module.PARAMS}
    for cls in reg.values():
        assert {p.name for p in cls.PARAMS} <= names
    if selector is not None:
        sel = next(p for p in module.PARAMS if p.name == selector)
        assert (sel.type, sel.min, sel.max) == ("int", min(reg), max(reg))
        assert sel == selector_param(selector, reg, int(sel.default), sel.description.split(":")[0])


@pytest.mark.parametrize("kind", [k for k, v in KINDS.items() if v[3] is not None])
def test_each_selector_value_flies_its_strategy_configured(kind: str) -> None:
    reg, _, module, selector, attr = KINDS[kind]
    ap = Autopilot(Hal(), LockstepClock(), flight_modules("truth"))
    mod = ap.module(module.NAME)
    for sid, cls in reg.items():
        # WHEN a saved value selects the law / THEN the module runs that class
        assert ap.params.set(selector, sid).ok
        assert type(getattr(mod, attr)) is cls
    # AND an id no strategy has is refused, leaving the law unchanged
    before = type(getattr(mod, attr))
    assert not ap.params.set(selector, max(reg) + 1).ok
    assert type(getattr(mod, attr)) is before
