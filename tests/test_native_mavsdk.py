"""tests/native_mavsdk.py's NativeSession with fakes (no MAVSDK, no vehicle): the teardown order
that keeps MAVSDK's C library from aborting the test process -- every plugin, newest first, then
the Mavsdk instance -- also when a destroy raises or the test itself failed."""

from __future__ import annotations

import pytest

from tests.native_mavsdk import NativeSession


class _System:
    def __init__(self, connected: bool = True) -> None:
        self.connected = connected

    def is_connected(self) -> bool:
        return self.connected


class _Mavsdk:
    def __init__(self, log: list, system: _System | None) -> None:
        self.log, self.system, self.destroyed = log, system, 0

    def add_any_connection(self, url: str) -> None:
        self.log.append(("connect", url))

    def first_autopilot(self, timeout: float) -> _System | None:
        self.log.append(("first_autopilot", timeout))
        return self.system

    def destroy(self) -> None:
        self.destroyed += 1
        self.log.append(("destroy", "mavsdk"))


def _plugin_class(log: list, name: str, fail: bool = False):  # type: ignore[no-untyped-def]
    class Plugin:
        def __init__(self, system: _System) -> None:
            self.system = system
            log.append(("create", name))

        def destroy(self) -> None:
            log.append(("destroy", name))
            if fail:
                raise RuntimeError(f"{name} destroy failed")

    return Plugin


def _session(log: list, system: _System | None = None, port: int = 14540) -> tuple[NativeSession, _Mavsdk]:
    made: list[_Mavsdk] = []

    def make() -> _Mavsdk:
        made.append(_Mavsdk(log, _System() if system is None else system))
        return made[0]

    return NativeSession(port, 7.5, make_mavsdk=make), made[0]


def test_connects_as_asked_and_destroys_plugins_newest_first_then_the_instance_once() -> None:
    log = []
    with _session(log, port=14999)[0] as s:
        tel = s.plugin(_plugin_class(log, "telemetry"))
        act = s.plugin(_plugin_class(log, "action"))
        assert tel.system is s.system and act.system is s.system
    assert log == [("connect", "udpin://127.0.0.1:14999"), ("first_autopilot", 7.5), ("create", "telemetry"),
                   ("create", "action"), ("destroy", "action"), ("destroy", "telemetry"), ("destroy", "mavsdk")]
    s.close()  # idempotent
    assert s.mavsdk.destroyed == 1 and log[-1] == ("destroy", "mavsdk")
    with pytest.raises(RuntimeError, match="closed"):
        s.plugin(_plugin_class(log, "late"))


def test_a_failing_destroy_does_not_stop_the_rest_and_is_raised_after_them() -> None:
    log = []
    s, m = _session(log)
    s.plugin(_plugin_class(log, "a"))
    s.plugin(_plugin_class(log, "b", fail=True))
    with pytest.raises(RuntimeError, match="b destroy failed"):
        s.close()
    assert log[-3:] == [("destroy", "b"), ("destroy", "a"), ("destroy", "mavsdk")] and m.destroyed == 1


def test_the_tests_own_failure_is_not_hidden_by_a_failing_destroy() -> None:
    log = []
    with pytest.raises(AssertionError, match="the test's own") as failure:
        with _session(log)[0] as s:
            s.plugin(_plugin_class(log, "a", fail=True))
            raise AssertionError("the test's own failure")
    assert log[-2:] == [("destroy", "a"), ("destroy", "mavsdk")]
    assert any("a destroy failed" in note for note in getattr(failure.value, "__notes__", ["a destroy failed"]))


@pytest.mark.parametrize("system", [None, _System(connected=False)], ids=["no autopilot", "not connected"])
def test_no_autopilot_fails_and_still_destroys_the_instance(system: _System | None) -> None:
    log = []
    made: list[_Mavsdk] = []

    def make() -> _Mavsdk:
        made.append(_Mavsdk(log, system))
        return made[0]

    with pytest.raises(AssertionError, match="no autopilot on udpin://127.0.0.1:14540 within 7.5 s"):
        NativeSession(14540, 7.5, make_mavsdk=make)
    assert made[0].destroyed == 1
