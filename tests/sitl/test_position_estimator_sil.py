"""SIL flight on the position estimator alone: no truth position anywhere in the loop.

The flight stack is the ``--feedback sensors`` one with the truth estimator's position publication
removed and :class:`PositionEstimatorModule` fusing IMU + AHRS attitude + GPS (10 Hz, 0.12 s late,
drifting bias) + baro, all with sensor noise on (seed 0). The vehicle takes off to 2 m, holds
(0, 0), then steps to (2, 2) and holds; the errors are measured against the simulator's truth.
Run with ``-s`` to see the numbers."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import pytest

import mavfc.profiles  # noqa: F401  (registers the gain profiles, as mavfc.stack does)
from mavfc.clock import LockstepClock
from mavfc.loop import Autopilot
from mavfc.modules.ahrs import AhrsModule
from mavfc.modules.att_control import AttControlModule
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.commander import CommanderModule
from mavfc.modules.flight_mode_manager import FlightModeManagerModule
from mavfc.modules.imu import ImuModule
from mavfc.modules.land_detector import LandDetectorModule
from mavfc.modules.mixer import MixerModule
from mavfc.modules.navigator import NavigatorModule
from mavfc.modules.pos_control import PosControlModule
from mavfc.modules.position_estimator import PositionEstimatorModule
from mavfc.modules.pwm_out import PwmOutModule
from mavfc.modules.rate_control import RateControlModule
from mavfc.modules.sensors import SensorsModule
from mavfc.modules.truth_estimator import TruthEstimatorModule
from mavfc.msgs import NavState, VehicleAngularVelocity, VehicleAttitude
from sim.experiments import Pilot
from sim.sitl import Simulator, SimulatorConfig

RATE_HZ = 250
ALT_M = 2.0
GOAL = (2.0, 2.0)
SETTLE_S, HOLD_S, WINDOW_S = 8.0, 10.0, 5.0


class TruthAttitudeOnly(TruthEstimatorModule):
    """The truth estimator without its position publication (what ``EST_TRUTH_POS = 0`` would do):
    with ``EST_TRUTH_ATT = 0`` it publishes nothing at all, but keeps its parameters declared."""

    PUBLISHES = ("vehicle_attitude", "vehicle_angular_velocity")

    def __init__(self, ctx: ModuleContext) -> None:
        Module.__init__(self, ctx)
        self._att_pub = self.pub("vehicle_attitude")
        self._rates_pub = self.pub("vehicle_angular_velocity")

    def run(self) -> None:
        if not self._att or self.hal.truth is None or (s := self.hal.truth.read()) is None:
            return
        now = self.clock.now_us()
        self._att_pub.publish(VehicleAttitude(now, s.timestamp_sample_us, s.q_wxyz, True))
        self._rates_pub.publish(VehicleAngularVelocity(now, s.timestamp_sample_us, s.rates_frd_rad_s))


MODULES: list[type[Module]] = [
    CommanderModule, LandDetectorModule, SensorsModule, TruthAttitudeOnly, ImuModule, AhrsModule,
    PositionEstimatorModule, FlightModeManagerModule, NavigatorModule, PosControlModule, AttControlModule,
    RateControlModule, MixerModule, PwmOutModule]


class Runner:
    """The lockstep loop of ``sim.sil.Sil`` with a custom module list (what Pilot needs: bus, clock)."""

    def __init__(self, seed: int = 0) -> None:
        self.sim = Simulator(SimulatorConfig(physics_hz=1000, imu_hz=RATE_HZ, seed=seed, integrator="semi_implicit",
                                             sensor_noise=True))
        self.clock = LockstepClock()
        overrides = {"IMU_RATE_HZ": RATE_HZ, "EST_TRUTH_ATT": 0, "ATT_MAG_DECL": self.sim.params.mag.declination_deg}
        self.ap = Autopilot(self.sim.hal(), self.clock, MODULES, param_overrides=overrides)
        self.bus = self.ap.bus
        self.period_us = 1_000_000 // RATE_HZ

    @property
    def t_s(self) -> float:
        return self.clock.now_us() * 1e-6

    def step(self) -> None:
        t = self.clock.now_us() + self.period_us
        self.sim.step_to(t)
        self.clock.set_us(t)
        self.ap.tick()


@dataclass
class Flight:
    rows: list[tuple] = field(default_factory=list)  # (t, truth pos, est pos, truth vel, est vel, msg)
    wall_s: float = 0.0
    sim_s: float = 0.0
    runner: Runner | None = None
    armed_valid: bool = False  # xy_valid and z_valid when the arm command went out


def fly(seed: int = 0) -> Flight:
    r = Runner(seed)
    pilot = Pilot(r)  # type: ignore[arg-type]  # duck-typed: it only uses .bus and .clock
    lpos = r.bus.subscription("vehicle_local_position")
    out = Flight(runner=r)
    n = 0

    def run(seconds: float) -> None:
        nonlocal n
        for _ in range(int(round(seconds * RATE_HZ))):
            r.step()
            n += 1
            if n % 25 == 0:
                pilot.refresh()
            m = lpos.update()
            if m is not None:
                s = r.sim.state
                out.rows.append((r.t_s, s.position_ned, m.position_ned_m, s.velocity_ned, m.velocity_ned_m_s, m))

    w0 = time.perf_counter()
    run(0.5)  # on the ground: GPS origin, baro datum
    lp = lpos.latest()
    out.armed_valid = lp is not None and lp.xy_valid and lp.z_valid
    pilot.set(position_ned_m=(0.0, 0.0, -ALT_M), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    run(SETTLE_S)
    pilot.set(position_ned_m=(GOAL[0], GOAL[1], -ALT_M))
    run(HOLD_S)
    out.wall_s = time.perf_counter() - w0
    out.sim_s = r.t_s
    return out


@pytest.fixture(scope="module")
def flight() -> Flight:
    return fly(0)


def _rms(v: list[float]) -> float:
    return math.sqrt(sum(x * x for x in v) / len(v))


def test_only_the_estimator_publishes_the_local_position():
    assert [m.NAME for m in MODULES if "vehicle_local_position" in m.PUBLISHES] == ["position_estimator"]


def test_holds_the_step_on_the_estimate_alone(flight: Flight):
    r = flight.runner
    status = r.bus.latest("vehicle_status")
    assert flight.armed_valid and status.armed and status.nav_state == NavState.POSCTL
    last = [row for row in flight.rows if row[0] >= flight.sim_s - WINDOW_S]
    hold_h = max(math.hypot(p[0] - GOAL[0], p[1] - GOAL[1]) for _, p, *_ in last)
    hold_z = max(abs(p[2] + ALT_M) for _, p, *_ in last)
    print(f"\nSIL hold on the estimate (truth, last {WINDOW_S:g} s): horizontal max {hold_h:.3f} m, "
          f"altitude max {hold_z:.3f} m; {flight.sim_s:.1f} s flown in {flight.wall_s:.2f} s of wall time")
    assert hold_h <= 0.15 and hold_z <= 0.1


def test_estimator_error_against_truth(flight: Flight):
    rows = [row for row in flight.rows if row[0] >= 0.5]  # from arming to the end
    eh = [math.hypot(e[0] - p[0], e[1] - p[1]) for _, p, e, *_ in rows]
    ez = [abs(e[2] - p[2]) for _, p, e, *_ in rows]
    evh = [math.hypot(ve[0] - v[0], ve[1] - v[1]) for _, _, _, v, ve, _ in rows]
    evz = [abs(ve[2] - v[2]) for _, _, _, v, ve, _ in rows]
    print(f"\nestimate - truth over the flight: horizontal RMS {_rms(eh):.3f} max {max(eh):.3f} m, "
          f"vertical RMS {_rms(ez):.3f} max {max(ez):.3f} m; velocity horizontal RMS {_rms(evh):.3f} "
          f"max {max(evh):.3f} m/s, vertical RMS {_rms(evz):.3f} max {max(evz):.3f} m/s")
    assert _rms(eh) < 0.05 and max(eh) < 0.1
    assert _rms(ez) < 0.05 and max(ez) < 0.1
    assert _rms(evh) < 0.1 and _rms(evz) < 0.1


def test_estimate_is_clean_and_nothing_was_rejected(flight: Flight):
    r = flight.runner
    mod = r.ap.module("position_estimator")
    est = mod.est
    msgs = [row[5] for row in flight.rows]
    assert all(math.isfinite(v) for m in msgs for v in (*m.position_ned_m, *m.velocity_ned_m_s,
                                                         *m.acceleration_ned_m_s2, m.heading_rad))
    assert all(m.xy_valid and m.z_valid for m in msgs if m.timestamp_sample_us >= 500_000)
    assert abs(msgs[-1].ref_lat_deg - r.sim.config.home_lat_deg) < 1e-5  # the first fix, within GPS error
    assert abs(msgs[-1].ref_alt_amsl_m - r.sim.config.home_alt_m) < 0.5
    assert mod.errors == 0 and est.divergences == 0 and est.bad_inputs == 0 and mod.gps_poor == 0
    assert est.gps_pos_rejects == est.gps_vel_rejects == est.gps_alt_rejects == est.baro_rejects == 0
    assert est.xy_resets == est.z_resets == 0
