"""The remaining modules alone on a bare bus: position control, flight-mode manager, navigator,
land detector, slow sensors and the truth estimator."""

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.hal.base import BaroSample, BatterySample, Hal, TruthState
from mavfc.loop import Autopilot
from mavfc.modules.flight_mode_manager import FlightModeManagerModule
from mavfc.modules.land_detector import LandDetectorModule
from mavfc.modules.navigator import NavigatorModule
from mavfc.modules.pos_control import PosControlModule
from mavfc.modules.sensors import SensorsModule
from mavfc.modules.truth_estimator import TruthEstimatorModule
from mavfc.msgs import (
    ActuatorControls,
    CommandId,
    HoverThrustEstimate,
    Mission,
    MissionItem,
    NavState,
    PilotSetpoint,
    TrajectorySetpoint,
    VehicleAttitude,
    VehicleControlMode,
    VehicleLocalPosition,
    VehicleStatus,
)

HOVER = 0.6126


def _ap(mods, hal=None, params=None):  # type: ignore[no-untyped-def]
    return Autopilot(hal or Hal(), LockstepClock(), mods, param_overrides=params or {})


def _lpos(bus, t, pos=(0.0, 0.0, -2.0), vel=(0.0, 0.0, 0.0)):  # type: ignore[no-untyped-def]
    bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
        t, t, pos, vel, ref_lat_deg=47.0, ref_lon_deg=8.0, ref_alt_amsl_m=400.0))


def test_pos_control_hover_at_setpoint_and_tilts_toward_target():
    ap = _ap([PosControlModule])
    bus = ap.bus
    bus.publication("vehicle_control_mode").publish(VehicleControlMode(0, 0, True, True, True, True, True))
    bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    sp = bus.publication("trajectory_setpoint")
    sp.publish(TrajectorySetpoint(0, 0, (0.0, 0.0, -2.0), (math.nan,) * 3))
    _lpos(bus, 10_000)
    assert abs(bus.latest("vehicle_thrust_setpoint").thrust_norm - HOVER) < 1e-6  # zero error: hover
    a = bus.latest("vehicle_attitude_setpoint")
    assert abs(a.roll_rad) < 1e-9 and abs(a.pitch_rad) < 1e-9
    # GIVEN a target 2 m east WHEN run THEN roll right (positive), no pitch
    sp.publish(TrajectorySetpoint(0, 0, (0.0, 2.0, -2.0), (math.nan,) * 3))
    _lpos(bus, 20_000)
    a = bus.latest("vehicle_attitude_setpoint")
    assert a.roll_rad > 0.05 and abs(a.pitch_rad) < 1e-6
    # and north: nose down (negative pitch)
    sp.publish(TrajectorySetpoint(0, 0, (2.0, 0.0, -2.0), (math.nan,) * 3))
    _lpos(bus, 30_000)
    assert bus.latest("vehicle_attitude_setpoint").pitch_rad < -0.05


def test_pos_control_stands_aside_when_disarmed():
    ap = _ap([PosControlModule])
    bus = ap.bus
    bus.publication("vehicle_control_mode").publish(VehicleControlMode(0, 0, False, True, True, True, True))
    _lpos(ap.bus, 10_000)
    assert bus.latest("vehicle_thrust_setpoint") is None and bus.latest("vehicle_attitude_setpoint") is None


def _status(bus, nav, armed=True, alt_hold=False):  # type: ignore[no-untyped-def]
    bus.publication("vehicle_status").publish(VehicleStatus(0, 0, armed, nav, alt_hold))


def test_flight_mode_manager_routes_pilot_input_by_mode():
    ap = _ap([FlightModeManagerModule])
    bus = ap.bus
    pilot = bus.publication("pilot_setpoint")
    pilot.publish(PilotSetpoint(0, 0, rates_frd_rad_s=(0.1, 0.0, 0.0), thrust_norm=0.5, roll_rad=0.2,
                                altitude_m=3.0, position_ned_m=(1.0, 2.0, -3.0)))
    _status(bus, NavState.ACRO)
    _lpos(bus, 1000)
    r = bus.latest("vehicle_rates_setpoint")
    assert r.rates_frd_rad_s == (0.1, 0.0, 0.0) and r.thrust_norm == 0.5
    _status(bus, NavState.ALTCTL)
    _lpos(bus, 2000)
    a = bus.latest("vehicle_attitude_setpoint")
    assert a.roll_rad == 0.2 and math.isnan(a.thrust_norm)  # thrust comes from the altitude loop
    assert bus.latest("trajectory_setpoint").position_ned_m[2] == -3.0
    _status(bus, NavState.POSCTL)
    _lpos(bus, 3000)
    assert bus.latest("trajectory_setpoint").position_ned_m == (1.0, 2.0, -3.0)


def test_flight_mode_manager_holds_when_pilot_input_is_stale():
    ap = _ap([FlightModeManagerModule], params={"FMM_PILOT_TOUT": 0.1})
    bus = ap.bus
    bus.publication("pilot_setpoint").publish(PilotSetpoint(0, 0, position_ned_m=(5.0, 5.0, -5.0)))
    _status(bus, NavState.POSCTL)
    ap.clock.set_us(1_000_000)  # 1 s later: the command is stale
    _lpos(bus, 1_000_000, pos=(0.5, 0.0, -2.0))
    assert bus.latest("trajectory_setpoint").position_ned_m == (0.5, 0.0, -2.0)  # holds where it is


def test_flight_mode_manager_moves_its_hold_with_an_estimator_reset():
    """PX4's reset handling: the estimator jumps its position by (3, -1, -0.5) m (a GPS reset, a new
    vision frame); the held position jumps with it, so the vehicle does not fly the jump back. A
    pilot's absolute position is not moved, and a counter seen for the first time moves nothing."""
    ap = _ap([FlightModeManagerModule], params={"FMM_PILOT_TOUT": 0.1})
    bus = ap.bus
    lp = bus.publication("vehicle_local_position")
    _status(bus, NavState.POSCTL)

    def publish(t, pos, xy=(5, (0.0, 0.0)), z=(2, 0.0)):  # type: ignore[no-untyped-def]
        ap.clock.set_us(t)
        lp.publish(VehicleLocalPosition(t, t, pos, (0.0, 0.0, 0.0), xy_reset_counter=xy[0], delta_xy_m=xy[1],
                                        z_reset_counter=z[0], delta_z_m=z[1]))
        return bus.latest("trajectory_setpoint").position_ned_m

    assert publish(10_000, (1.0, 1.0, -2.0)) == (1.0, 1.0, -2.0)  # hold latched where it is
    assert publish(20_000, (1.0, 1.0, -2.0)) == (1.0, 1.0, -2.0)
    sp = publish(30_000, (4.0, 0.0, -2.5), xy=(6, (3.0, -1.0)), z=(3, -0.5))
    assert sp == pytest.approx((4.0, 0.0, -2.5))  # moved with the estimate: the vehicle stays put
    assert publish(40_000, (4.0, 0.0, -2.5), xy=(6, (3.0, -1.0)), z=(3, -0.5)) == pytest.approx((4.0, 0.0, -2.5))
    bus.publication("pilot_setpoint").publish(PilotSetpoint(40_000, 40_000, position_ned_m=(7.0, 7.0, -3.0)))
    assert publish(50_000, (4.0, 0.0, -2.5), xy=(7, (1.0, 1.0))) == (7.0, 7.0, -3.0)  # absolute: not moved


def test_navigator_flies_mission_points_in_order_and_reports_progress():
    ap = _ap([NavigatorModule])
    bus = ap.bus
    items = (MissionItem((2.0, 0.0, -2.0), 0.2), MissionItem((2.0, 2.0, -2.0), 0.2))
    bus.publication("mission").publish(Mission(0, 0, items, mission_id=7))
    _status(bus, NavState.AUTO_MISSION)
    pos = (0.0, 0.0, -2.0)
    t = 0
    for _ in range(2000):  # an ideal vehicle that sits on the carrot
        t += 10_000
        ap.clock.set_us(t)
        _lpos(bus, t, pos)
        pos = bus.latest("trajectory_setpoint").position_ned_m
    prog = bus.latest("mission_progress")
    assert prog.mission_id == 7 and prog.reached_index == 1 and prog.finished
    assert pos == (2.0, 2.0, -2.0)


def test_navigator_takeoff_climbs_to_mis_takeoff_alt_then_asks_for_hold():
    ap = _ap([NavigatorModule], params={"MIS_TAKEOFF_ALT": 3.0})
    bus = ap.bus
    cmds = bus.subscription("vehicle_command")
    _status(bus, NavState.AUTO_TAKEOFF)
    _lpos(bus, 1000, pos=(1.0, 1.0, 0.0))
    sp = bus.latest("trajectory_setpoint")
    assert sp.position_ned_m == (1.0, 1.0, 0.0) and sp.velocity_ned_m_s[2] == -1.5  # MPC_TKO_SPEED
    _lpos(bus, 1_001_000, pos=(1.0, 1.0, -1.4))
    assert bus.latest("trajectory_setpoint").position_ned_m == pytest.approx((1.0, 1.0, -1.5))  # 1 s later
    _lpos(bus, 1_901_000, pos=(1.0, 1.0, -2.9))  # close, but the carrot (-2.85) is not at the top yet
    assert not cmds.drain()
    _lpos(bus, 3_001_000, pos=(1.0, 1.0, -2.8))
    sp = bus.latest("trajectory_setpoint")
    assert sp.position_ned_m == (1.0, 1.0, -3.0) and math.isnan(sp.velocity_ned_m_s[2])  # the carrot stops there
    assert not cmds.drain()
    _lpos(bus, 3_002_000, pos=(1.0, 1.0, -2.95))
    c = cmds.drain()
    assert c and c[-1].command == CommandId.SET_MODE and c[-1].nav_state == NavState.AUTO_LOITER


def test_land_detector_landed_after_low_thrust_and_no_motion():
    ap = _ap([LandDetectorModule])
    bus = ap.bus
    _status(bus, NavState.POSCTL)
    bus.publication("hover_thrust_estimate").publish(HoverThrustEstimate(0, 0, 0.6))  # from pos_control
    ctl = bus.publication("actuator_controls")
    ctl.publish(ActuatorControls(0, 0, (0.0, 0.0, 0.0), 0.7))  # climbing thrust: airborne
    _lpos(bus, 0, vel=(0.0, 0.0, -0.5))
    ap.tick()
    assert not bus.latest("vehicle_land_detected").landed
    ctl.publish(ActuatorControls(0, 0, (0.0, 0.0, 0.0), 0.1))
    _lpos(bus, 0)
    for k in range(1, 80):  # 1.6 s at 50 Hz
        ap.clock.set_us(k * 20_000)
        ap.tick()
    assert bus.latest("vehicle_land_detected").landed


def test_sensors_and_truth_estimator_publish_from_the_hal():
    class One:
        def __init__(self, s):  # type: ignore[no-untyped-def]
            self.s = s

        def read(self):  # type: ignore[no-untyped-def]
            s, self.s = self.s, None
            return s

    truth = TruthState(0, (1.0, 2.0, -3.0), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0),
                       (0.0, 0.0, 0.1), 47.0, 8.0, 400.0)
    hal = Hal(baro=One(BaroSample(0, 95000.0, 20.0)), battery=One(BatterySample(0, 16.0, 10.0, 2500.0)),
              truth=One(truth))
    ap = _ap([SensorsModule, TruthEstimatorModule], hal)
    ap.tick()
    bus = ap.bus
    assert abs(bus.latest("sensor_baro").altitude_amsl_m - 540.0) < 5.0  # ISA: 95 kPa ~ 540 m
    assert bus.latest("battery_status").remaining_frac == 0.5  # 2500 of 5000 mAh
    lp = bus.latest("vehicle_local_position")
    assert lp.position_ned_m == (1.0, 2.0, -3.0) and lp.ref_lat_deg == 47.0
    assert bus.latest("vehicle_angular_velocity").rates_frd_rad_s == (0.0, 0.0, 0.1)


def test_sticks_fly_acro_and_stabilized_with_the_stick_limits():
    from mavfc.msgs import ManualControlSetpoint

    ap = _ap([FlightModeManagerModule])
    bus = ap.bus
    bus.publication("manual_control_setpoint").publish(ManualControlSetpoint(0, 0, 0.5, -1.0, 0.0, 0.6))
    _status(bus, NavState.ACRO)
    _lpos(bus, 1000)
    r = bus.latest("vehicle_rates_setpoint")
    assert r.rates_frd_rad_s[0] == math.radians(180.0) * 0.5  # MC_ACRO_R_MAX
    assert r.rates_frd_rad_s[1] == math.radians(180.0) and r.thrust_norm == 0.6  # stick back = nose up
    _status(bus, NavState.STABILIZED)
    _lpos(bus, 2000)
    a = bus.latest("vehicle_attitude_setpoint")
    assert a.roll_rad == math.radians(35.0) * 0.5 and a.pitch_rad == math.radians(35.0)  # MPC_MAN_TILT_MAX
    assert a.thrust_norm == 0.6
    # an unused axis (NaN) is centred, and a missing throttle holds hover thrust rather than idling
    bus.publication("manual_control_setpoint").publish(
        ManualControlSetpoint(0, 0, math.nan, 0.0, math.nan, math.nan))
    bus.publication("hover_thrust_estimate").publish(HoverThrustEstimate(0, 0, 0.55))  # its owner: pos_control
    _lpos(bus, 3000)
    a = bus.latest("vehicle_attitude_setpoint")
    assert a.roll_rad == 0.0 and a.yaw_rate_rad_s == 0.0 and a.thrust_norm == 0.55


def test_navigator_reposition_goto_and_altitude_only():
    """PX4's Goto: a line to the point at the cruise speed, heading towards it, then Hold there; an
    altitude-only reposition keeps the held horizontal position. The vehicle here sits on the
    carrot each step (perfect tracking), so the timing is the trajectory's own."""
    from mavfc.frames import local_ned_to_global
    from mavfc.msgs import VehicleAttitude, VehicleCommandAccepted

    ap = _ap([NavigatorModule])
    bus = ap.bus
    _status(bus, NavState.AUTO_LOITER)
    bus.publication("vehicle_attitude").publish(VehicleAttitude(0, 0, (1.0, 0.0, 0.0, 0.0)))
    _lpos(bus, 1000)
    lat, lon, alt = local_ned_to_global((30.0, -40.0, -4.0), 47.0, 8.0, 400.0)  # 50 m away
    cmd = bus.publication("vehicle_command_accepted")  # what the commander publishes once it accepted
    cmd.publish(VehicleCommandAccepted(0, 0, CommandId.REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, alt))
    pos, t, speeds, arrived = (0.0, 0.0, -2.0), 1000, [], None
    for _ in range(1000):  # 20 s at 50 Hz
        t += 20_000
        _lpos(bus, t, pos=pos)
        sp = bus.latest("trajectory_setpoint")
        v = sp.velocity_ned_m_s
        if math.isfinite(v[0]):
            speeds.append(math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2))
        pos = sp.position_ned_m
        if arrived is None and all(abs(a - b) < 0.01 for a, b in zip(pos, (30.0, -40.0, -4.0))):
            arrived = t * 1e-6
    assert max(speeds) == pytest.approx(5.0, abs=0.01)  # MPC_XY_CRUISE
    assert arrived is not None and 50.0 / 5.0 < arrived < 50.0 / 5.0 + 5.0 / 3.0 + 1.0  # + MPC_ACC_HOR ramps
    assert sp.yaw_rad == pytest.approx(math.atan2(-40.0, 30.0))  # turned towards the point
    cmd.publish(VehicleCommandAccepted(0, 0, CommandId.REPOSITION, -1.0, 1.0, 0.0, math.nan, math.nan, math.nan,
                                       410.0))
    for _ in range(500):
        t += 20_000
        _lpos(bus, t, pos=pos)
        pos = bus.latest("trajectory_setpoint").position_ned_m
    assert all(abs(a - b) < 0.01 for a, b in zip(pos, (30.0, -40.0, -10.0)))
