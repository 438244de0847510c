"""HEARTBEAT: PX4 identity, custom_mode for every NavState, sent at once on arm/mode change."""

from __future__ import annotations

import pytest
from mavlink_harness import Gcs, Vehicle, of_type

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.mavlink.modes import decode_do_set_mode, nav_state_from_px4, px4_custom_mode
from mavfc.msgs import NavState

EXPECTED = {  # contract section 3
    NavState.MANUAL: 0x00010000, NavState.ACRO: 0x00050000, NavState.STABILIZED: 0x00070000,
    NavState.ALTCTL: 0x00020000, NavState.POSCTL: 0x00030000, NavState.AUTO_TAKEOFF: 0x02040000,
    NavState.AUTO_LOITER: 0x03040000, NavState.AUTO_MISSION: 0x04040000, NavState.AUTO_RTL: 0x05040000,
    NavState.AUTO_LAND: 0x06040000, NavState.OFFBOARD: 0x00060000,
    NavState.AUTO_DESCEND: 0x06040000,  # PX4 reports DESCEND as AUTO.LAND
    NavState.ORBIT: 0x01030000,  # PX4: POSCTL main mode, ORBIT sub mode
    NavState.AUTO_FOLLOW_TARGET: 0x08040000,  # PX4: AUTO main mode, FOLLOW_TARGET sub mode
}


def test_every_nav_state_has_a_px4_mode() -> None:
    assert set(EXPECTED) == set(NavState)


@pytest.mark.parametrize("nav", list(NavState))
@pytest.mark.parametrize("armed", [False, True])
def test_heartbeat_fields(vehicle: Vehicle, gcs: Gcs, nav: NavState, armed: bool) -> None:
    vehicle.status(armed, nav)
    hb = gcs.wait(vehicle, "HEARTBEAT", lambda m: m.custom_mode == EXPECTED[nav]
                  and bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) == armed
                  and m.system_status != M.MAV_STATE_BOOT)
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == M.MAV_TYPE_QUADROTOR and hb.autopilot == M.MAV_AUTOPILOT_PX4
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.system_status == (M.MAV_STATE_ACTIVE if armed else M.MAV_STATE_STANDBY)
    assert hb.mavlink_version == 3
    assert hb.get_header().mlen > 0 and hb._msgbuf[0] == 0xFD  # MAVLink 2 frame


def test_heartbeat_rate_is_1hz_and_without_status_still_sent(vehicle: Vehicle, gcs: Gcs) -> None:
    got = of_type(gcs.collect(vehicle, 500), "HEARTBEAT")  # 5 s
    assert 4 <= len(got) <= 6
    assert got[-1].system_status == M.MAV_STATE_BOOT


def test_immediate_heartbeat_on_mode_and_arm_change(vehicle: Vehicle, gcs: Gcs) -> None:
    vehicle.status(False, NavState.POSCTL)
    gcs.wait(vehicle, "HEARTBEAT", lambda m: m.custom_mode == EXPECTED[NavState.POSCTL])
    gcs.collect(vehicle, 5)
    # Republishing the same state must not spam heartbeats ...
    for _ in range(20):
        vehicle.status(False, NavState.POSCTL)
        vehicle.step()
    assert not of_type(gcs.poll(), "HEARTBEAT")
    # ... a change must go out on the very next run, far sooner than the 1 s period.
    vehicle.status(False, NavState.AUTO_LOITER)
    got = of_type(gcs.collect(vehicle, 1), "HEARTBEAT")
    assert got and got[-1].custom_mode == EXPECTED[NavState.AUTO_LOITER]
    vehicle.status(True, NavState.AUTO_LOITER)
    got = of_type(gcs.collect(vehicle, 1), "HEARTBEAT")
    assert got and got[-1].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED


def test_failsafe_is_critical(vehicle: Vehicle, gcs: Gcs) -> None:
    vehicle.status(True, NavState.AUTO_RTL, failsafe=True)
    hb = gcs.wait(vehicle, "HEARTBEAT", lambda m: m.custom_mode == EXPECTED[NavState.AUTO_RTL])
    assert hb.system_status == M.MAV_STATE_CRITICAL


def test_mode_table_round_trip() -> None:
    for nav, cm in EXPECTED.items():
        assert px4_custom_mode(nav) == cm
        asked = NavState.AUTO_LAND if nav == NavState.AUTO_DESCEND else nav  # AUTO.LAND asks for Land
        assert nav_state_from_px4((cm >> 16) & 0xFF, (cm >> 24) & 0xFF) == asked
    nan = float("nan")
    assert decode_do_set_mode(129, 4, 3) == NavState.AUTO_LOITER  # MAVSDK hold, armed
    assert decode_do_set_mode(1, 6, nan) == NavState.OFFBOARD
    assert decode_do_set_mode(1, 0x04040000, nan) == NavState.AUTO_MISSION  # full custom_mode in p2
    assert decode_do_set_mode(1, nan, nan) is None
    assert nav_state_from_px4(4, 1) == NavState.AUTO_LOITER  # AUTO.READY
    assert nav_state_from_px4(8, 0) is None
