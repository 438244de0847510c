"""Indoor flight in SIL on the ESKF with motion capture instead of GPS: a stand-in mocap module
publishes ``vehicle_visual_odometry`` (truth + 5 mm noise, 30 Hz), every GPS fix is refused by the
fix-quality check, and the vehicle takes off, steps 1 m north-east and holds."""

from __future__ import annotations

import math
import random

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

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self._pub = self.pub("vehicle_visual_odometry")
        self._rng = random.Random(7)

    def run(self) -> None:
        s = MocapFromTruth.sim.truth()
        n = self._rng.gauss
        now = self.clock.now_us()
        p = tuple(c + 0.005 * n(0.0, 1.0) for c in s.position_ned_m)
        self._pub.publish(VehicleVisualOdometry(now, s.timestamp_sample_us, p, s.q_wxyz))


def test_mocap_only_flight_holds_position():
    sil = Sil(SilConfig(feedback="eskf", seed=3, params={"EKF2_REQ_NSATS": 50, "EKF2_EVP_NOISE": 0.01}),
              extra_modules=[MocapFromTruth])
    MocapFromTruth.sim = sil.sim
    ekf = sil.ap.module("ekf")
    pilot = Pilot(sil)
    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -1.5), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    errs: list[float] = []

    def tick(s: Sil) -> None:
        pilot.refresh()
        st = s.sim.state.position_ned
        errs.append(math.dist(st, (1.0, 1.0, -1.5)))

    sil.run_for(6.0, lambda s: pilot.refresh())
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


class VioVelocityFromTruth(Module):
    """A visual-inertial odometry that gives velocity only, in the body frame (ODOMETRY with
    child_frame_id BODY_FRD and no position): the simulator's velocity rotated into FRD, + 2 cm/s."""

    NAME = "vio"
    RATE_HZ = 30.0
    PUBLISHES = ("vehicle_visual_odometry",)
    sim = None

    def __init__(self, ctx) -> None:  # type: ignore[no-untyped-def]
        super().__init__(ctx)
        self._pub = self.pub("vehicle_visual_odometry")
        self._rng = random.Random(11)

    def run(self) -> None:
        s = VioVelocityFromTruth.sim.truth()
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
    VioVelocityFromTruth.sim = sil.sim
    pilot = Pilot(sil)
    sil.run_for(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -1.5), yaw_rad=0.3)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    sil.run_for(6.0, lambda s: pilot.refresh())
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
