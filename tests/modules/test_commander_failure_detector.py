"""The commander's attitude failure detector on a bus: a vehicle on its back refuses arming with
PX4's reason, and arms once it is righted; FD_FAIL_R = 0 turns the check off."""

from __future__ import annotations

from mavfc.clock import LockstepClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.commander import CommanderModule
from mavfc.msgs import CommandId, CommandResult, VehicleAttitude, VehicleCommand, VehicleLocalPosition

UPSIDE_DOWN = (0.0, 1.0, 0.0, 0.0)  # roll 180 deg
LEVEL = (1.0, 0.0, 0.0, 0.0)


def _ap(params=None):  # type: ignore[no-untyped-def]
    ap = Autopilot(Hal(), LockstepClock(), [CommanderModule], param_overrides=params)
    ap.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(0, 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    return ap, ap.bus.subscription("vehicle_command_ack")


def _hold(ap, q, seconds: float) -> None:  # type: ignore[no-untyped-def]
    att = ap.bus.publication("vehicle_attitude")
    for _ in range(int(seconds * 50)):
        now = ap.clock.now_us()
        att.publish(VehicleAttitude(now, now, q))
        ap.clock.advance_us(20_000)
        ap.tick()


def _arm(ap):  # type: ignore[no-untyped-def]
    now = ap.clock.now_us()
    ap.bus.publication("vehicle_command").publish(VehicleCommand(now, now, CommandId.ARM_DISARM, 1.0))
    ap.clock.advance_us(20_000)
    ap.tick()


def test_on_its_back_arming_is_refused_then_allowed_when_righted():
    ap, acks = _ap()
    _hold(ap, UPSIDE_DOWN, 0.5)
    assert not ap.bus.latest("vehicle_status").prearm_ok
    _arm(ap)
    ack = acks.drain()[-1]
    assert ack.result == CommandResult.DENIED and ack.reason == "Preflight Fail: attitude failure (roll)"
    assert not ap.bus.latest("vehicle_status").armed
    _hold(ap, LEVEL, 0.1)
    _arm(ap)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED and ap.bus.latest("vehicle_status").armed


def test_a_short_tilt_does_not_refuse_and_zero_turns_it_off():
    ap, acks = _ap()
    _hold(ap, UPSIDE_DOWN, 0.2)  # less than FD_FAIL_R_TTRI
    _arm(ap)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED
    ap, acks = _ap({"FD_FAIL_R": 0})
    _hold(ap, UPSIDE_DOWN, 1.0)
    _arm(ap)
    assert acks.drain()[-1].result == CommandResult.ACCEPTED
