"""RC_CHANNELS_OVERRIDE is the second RC source: mapped by RC_MAP_* into manual_control_setpoint,
which the commander's RC-loss failsafe watches as it watches MANUAL_CONTROL."""

from __future__ import annotations

import math

from mavlink_harness import Gcs, Vehicle

from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.commander import CommanderModule
from mavfc.msgs import CommandId, NavState, VehicleAttitude, VehicleCommand, VehicleLandDetected, VehicleLocalPosition


def _override(g: Gcs, *chans: int) -> None:
    c = list(chans) + [0] * (18 - len(chans))
    g.send(M.MAVLink_rc_channels_override_message(1, 1, *c))


def test_override_is_mapped_by_rc_map(vehicle: Vehicle, gcs: Gcs) -> None:
    sticks = vehicle.bus.subscription("manual_control_setpoint")
    _override(gcs, 2000, 1250, 1000, 1500)  # defaults: 1 roll, 2 pitch, 3 throttle, 4 yaw
    vehicle.step()
    m = sticks.drain()[-1]
    assert (m.roll, m.pitch, m.throttle, m.yaw) == (1.0, -0.5, 0.0, 0.0)
    vehicle.ap.params.set("RC_MAP_YAW", 5)
    _override(gcs, 1500, 1500, 1800, 1500, 1750)
    vehicle.step()
    m = sticks.drain()[-1]
    assert m.yaw == 0.5 and math.isclose(m.throttle, 0.8)
    _override(gcs, 0, 65535, 1500)  # released / ignored channels: not set
    vehicle.step()
    m = sticks.drain()[-1]
    assert math.isnan(m.roll) and math.isnan(m.pitch) and m.throttle == 0.5


def test_override_silence_is_rc_loss() -> None:
    v = Vehicle(extra_modules=[CommanderModule], param_overrides={"NAV_RCL_ACT": 3, "COM_DISARM_PRFLT": -1})
    g = Gcs(v.port)
    try:
        texts = v.bus.subscription("statustext")

        def feed(n: int, rc: bool) -> None:
            for _ in range(n):
                t = v.now()
                v.publish("vehicle_attitude", VehicleAttitude(t, t, (1.0, 0.0, 0.0, 0.0)))
                v.publish("vehicle_local_position", VehicleLocalPosition(t, t, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0)))
                v.publish("vehicle_land_detected", VehicleLandDetected(t, t, False))
                if rc:
                    _override(g, 1500, 1500, 1500, 1500)
                v.step()

        feed(5, True)
        v.publish("vehicle_command", VehicleCommand(v.now(), v.now(), CommandId.ARM_DISARM, 1.0))
        feed(20, True)
        assert v.bus.latest("vehicle_status").armed
        feed(60, False)  # 0.6 s > COM_RC_LOSS_T
        assert v.bus.latest("vehicle_status").nav_state == NavState.AUTO_LAND
        assert any(t.text == "Failsafe: RC lost, land" for t in texts.drain())
    finally:
        g.close()
        v.close()
