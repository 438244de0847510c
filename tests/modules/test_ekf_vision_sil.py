"""Indoor flight in SIL on the ESKF with motion capture instead of GPS: a stand-in mocap module
publishes ``vehicle_visual_odometry`` (truth + 5 mm noise, 30 Hz), every GPS fix is refused by the
fix-quality check, and the vehicle takes off, steps 1 m north-east and holds."""

from __future__ import annotations

import math
import random

import pytest

from mavfc import frames
from mavfc.modules.base import Module
from mavfc.msgs import VISION_VELOCITY_BODY_FRD, NavState, VehicleVisualOdometry
from sim.experiments import Pilot
from sim.sil import Sil, SilConfig


class MocapFromTruth(Module):
    """A motion-capture system: the simulator's position with noise, in the local NED frame."""

    NAME = "mocap"
    RATE_HZ = 30.0
    PUBLISHES = ("vehicle_visual_odometry",)
    sim = None  # set by the test (the HAL's truth source is read by the truth estimator every tick)

    SEED = 7

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self._pub = self.pub("vehicle_visual_odometry")
        self._rng = random.Random(self.SEED)

    def run(self) -> None:
        s = MocapFromTruth.sim.truth()
        n = self._rng.gauss
        now = self.clock.now_us()
        p = tuple(c + 0.005 * n(0.0, 1.0) for c in s.position_ned_m)
        self._pub.publish(VehicleVisualOdometry(now, s.timestamp_sample_us, p, s.q_wxyz))


def _hover(sil: Sil, yaw_rad: float = 0.0) -> Pilot:
    """Arm in POSCTL holding 1.5 m above the origin and fly there for 6 s (pilot input kept fresh)."""
    MocapFromTruth.sim = sil.sim
    pilot = Pilot(sil)
    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -1.5), yaw_rad=yaw_rad)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    sil.run_for(6.0, lambda s: pilot.refresh())
    return pilot


def test_mocap_only_flight_holds_position():
    sil = Sil(SilConfig(feedback="eskf", seed=3, params={"EKF2_REQ_NSATS": 50, "EKF2_EVP_NOISE": 0.01}),
              extra_modules=[MocapFromTruth])
    ekf = sil.ap.module("ekf")
    pilot = _hover(sil)
    errs: list[float] = []

    def tick(s: Sil) -> None:
        pilot.refresh()
        st = s.sim.state.position_ned
        errs.append(math.dist(st, (1.0, 1.0, -1.5)))

    pilot.set(position_ned_m=(1.0, 1.0, -1.5))
    sil.run_for(6.0, lambda s: pilot.refresh())
    errs.clear()
    sil.run_for(3.0, tick)
    lp = sil.bus.subscription("vehicle_local_position").latest()
    assert ekf.gps_poor > 50 and math.isnan(lp.ref_lat_deg)  # GPS never used: no geodetic origin
    assert lp.xy_valid and lp.z_valid
    assert max(errs) < 0.05, max(errs)
    truth = sil.sim.state.position_ned
    assert math.dist(lp.position_ned_m, truth) < 0.03


class VioVelocityFromTruth(MocapFromTruth):
    """A visual-inertial odometry that gives velocity only, in the body frame (ODOMETRY with
    child_frame_id BODY_FRD and no position): the simulator's velocity rotated into FRD, + 2 cm/s."""

    NAME = "vio"
    SEED = 11

    def run(self) -> None:
        s = MocapFromTruth.sim.truth()
        vb = frames.q_rotate_inv(s.q_wxyz, s.velocity_ned_m_s)  # NED -> body FRD
        n = self._rng.gauss
        v = tuple(c + 0.02 * n(0.0, 1.0) for c in vb)
        now = self.clock.now_us()
        nan3 = (math.nan, math.nan, math.nan)
        self._pub.publish(VehicleVisualOdometry(now, s.timestamp_sample_us, nan3, velocity_m_s=v,
                                                velocity_frame=VISION_VELOCITY_BODY_FRD))


def test_vio_velocity_only_flight_dead_reckons_and_holds():
    """No GPS, no position from vision: the ESKF dead-reckons on the body-frame velocity (EKF2_EV_CTRL
    bit 2), the local position stays valid (no failsafe), and a 1 m step lands within a few cm."""
    sil = Sil(SilConfig(feedback="eskf", seed=4, params={"EKF2_REQ_NSATS": 50}), extra_modules=[VioVelocityFromTruth])
    pilot = _hover(sil, yaw_rad=0.3)
    pilot.set(position_ned_m=(1.0, 1.0, -1.5))
    sil.run_for(8.0, lambda s: pilot.refresh())
    lp = sil.bus.latest("vehicle_local_position")
    st = sil.bus.latest("vehicle_status")
    assert lp.xy_valid and st.armed and st.nav_state == NavState.POSCTL  # no position-loss failsafe
    truth = sil.sim.state.position_ned
    est_err = math.dist(lp.position_ned_m[:2], truth[:2])
    assert est_err < 0.15, est_err  # 14.5 s of dead reckoning on 2 cm/s velocity noise
    assert math.dist(truth[:2], (1.0, 1.0)) < 0.2, truth  # it flew the step (a held origin would not)
    assert math.dist(lp.velocity_ned_m_s, sil.sim.state.velocity_ned) < 0.1


class MocapWithReset(MocapFromTruth):
    """The mocap above, whose frame is re-initialised (moved by ``offset``) when ``reset`` is set:
    from then on its positions are in the new frame and ``reset_counter`` is 1."""

    NAME = "mocap_reset"
    offset = (0.0, 0.0, 0.0)
    reset = 0

    def run(self) -> None:
        s = MocapFromTruth.sim.truth()
        n = self._rng.gauss
        now = self.clock.now_us()
        o = MocapWithReset.offset
        p = tuple(c + o[i] + 0.005 * n(0.0, 1.0) for i, c in enumerate(s.position_ned_m))
        self._pub.publish(VehicleVisualOdometry(now, s.timestamp_sample_us, p, s.q_wxyz,
                                                reset_counter=MocapWithReset.reset))


def test_a_vision_frame_reset_moves_the_estimate_not_the_vehicle():
    """The mocap's frame jumps by (2, -1, -0.5) m with a new reset_counter while the vehicle holds in
    POSCTL (no pilot input): the ESKF resets to the new frame, the flight-mode manager moves its hold
    by the same delta (PX4's reset handling), and the vehicle stays where it is. Without the reset
    the jumped positions would be gated out; without the hold's move it would fly 2.3 m."""
    MocapWithReset.offset, MocapWithReset.reset = (0.0, 0.0, 0.0), 0
    sil = Sil(SilConfig(feedback="eskf", seed=3, params={"EKF2_REQ_NSATS": 50, "EKF2_EVP_NOISE": 0.01,
                                                         "FMM_PILOT_TOUT": 0.5}),
              extra_modules=[MocapWithReset])
    _hover(sil)
    sil.run_for(3.0)  # pilot input stale: the manager holds where it was told last
    before = sil.sim.state.position_ned
    lp0 = sil.bus.latest("vehicle_local_position")
    MocapWithReset.offset, MocapWithReset.reset = (2.0, -1.0, -0.5), 1
    worst = 0.0
    for _ in range(40):
        sil.run_for(0.1)
        worst = max(worst, math.dist(sil.sim.state.position_ned, before))
    lp = sil.bus.latest("vehicle_local_position")
    assert lp.xy_reset_counter == lp0.xy_reset_counter + 1 and lp.z_reset_counter == lp0.z_reset_counter + 1
    assert lp.delta_xy_m == pytest.approx((2.0, -1.0), abs=0.05) and lp.delta_z_m == pytest.approx(-0.5, abs=0.05)
    in_new_frame = tuple(c + o for c, o in zip(sil.sim.state.position_ned, (2.0, -1.0, -0.5)))
    assert math.dist(lp.position_ned_m, in_new_frame) < 0.05
    assert worst < 0.1, worst  # the vehicle did not move
    assert lp.xy_valid and sil.bus.latest("vehicle_status").nav_state == NavState.POSCTL


def _reset_during(nav: NavState, params: dict[str, float]) -> tuple[float, float]:
    """Hover on mocap, switch to ``nav`` (Hold, or a 30 m mission leg north), jump the mocap's
    frame by (2, -1, -0.5) m 3 s later: (the vehicle's largest horizontal acceleration, and its
    largest move from where it was, over the 4 s after the jump)."""
    MocapWithReset.offset, MocapWithReset.reset = (0.0, 0.0, 0.0), 0
    sil = Sil(SilConfig(feedback="eskf", seed=3, params={"EKF2_REQ_NSATS": 50, "EKF2_EVP_NOISE": 0.01, **params}),
              extra_modules=[MocapWithReset])
    pilot = _hover(sil)
    if nav == NavState.AUTO_MISSION:
        pilot.mission([(30.0, 0.0, -1.5)], 0.3)
    pilot.mode(nav)
    sil.run_for(3.0)
    assert sil.bus.latest("vehicle_status").nav_state == nav
    before = sil.sim.state.position_ned
    MocapWithReset.offset, MocapWithReset.reset = (2.0, -1.0, -0.5), 1
    accel, moved, v0 = 0.0, 0.0, sil.sim.state.velocity_ned
    for _ in range(80):
        sil.run_for(0.05)
        v = sil.sim.state.velocity_ned
        accel = max(accel, math.hypot(v[0] - v0[0], v[1] - v0[1]) / 0.05)
        v0 = v
        moved = max(moved, math.dist(sil.sim.state.position_ned, before))
    return accel, moved


def test_a_vision_frame_reset_in_hold_keeps_the_vehicle_where_it_is():
    """Hold (AUTO_LOITER) latched its point from the estimate: it moves with the jump (PX4's reset
    handling, as the flight-mode manager's position hold does), so the vehicle does not move."""
    _, moved = _reset_during(NavState.AUTO_LOITER, {})
    assert moved < 0.1, moved


def test_a_vision_frame_reset_on_a_mission_leg_is_made_up_smoothly():
    """On a mission leg the waypoint is the mission's, in the new frame 2.3 m from the old: the
    setpoint moves with the jump, then slews back onto the leg at the cruise speed, MPC_ACC_HOR
    and MPC_JERK_AUTO, instead of the position controller flying the 2.3 m error at once."""
    accel, _ = _reset_during(NavState.AUTO_MISSION, {"MPC_XY_CRUISE": 2.0})
    assert accel < 4.0, accel  # 3.3 m/s^2 measured (MPC_ACC_HOR 3); without the shift 8.0 m/s^2
