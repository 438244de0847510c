"""The wind estimator on a bare bus: it fuses only in flight, one measurement per 0.1 s window of
vehicle_local_position, reaches the wind the drag says; on the ground it publishes the aged estimate
once a second; switched off it publishes nothing."""

from __future__ import annotations

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.frames import GRAVITY_M_S2, q_from_euler, q_rotate, q_rotate_inv
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.wind_estimator import WindEstimatorModule
from mavfc.msgs import NavState, VehicleAttitude, VehicleLandDetected, VehicleLocalPosition, VehicleStatus

MCOEF = 0.2
WIND = (2.5, -1.0)
RATE_HZ = 100  # EST_POS_RATE_HZ's default


class Bench:
    def __init__(self, **params: float) -> None:
        self.ap = Autopilot(Hal(), LockstepClock(), [WindEstimatorModule],
                            param_overrides={"EKF2_MCOEF": MCOEF, **params})
        self.bus = self.ap.bus
        self.t = 0
        self._lpos = self.bus.publication("vehicle_local_position")
        self._att = self.bus.publication("vehicle_attitude")
        self.wind = self.bus.subscription("vehicle_wind")
        self.published = 0
        self.set_state(armed=True, landed=False)

    def set_state(self, armed: bool, landed: bool, contact: bool = False) -> None:
        self.bus.publication("vehicle_status").publish(VehicleStatus(self.t, self.t, armed, NavState.POSCTL))
        self.bus.publication("vehicle_land_detected").publish(VehicleLandDetected(self.t, self.t, landed, contact))

    def fly(self, seconds: float, wind: tuple[float, float] = WIND, xy_valid: bool = True) -> None:
        """Hover facing 30 deg with the tilt that holds the vehicle in ``wind``: the body x/y specific
        force is the drag of the air going past."""
        q = q_from_euler(0.02, -0.03, math.radians(30))
        for _ in range(int(seconds * RATE_HZ)):
            self.t += 1_000_000 // RATE_HZ
            self.ap.clock.set_us(self.t)
            rb = q_rotate_inv(q, (-wind[0], -wind[1], 0.0))
            f_ned = q_rotate(q, (-MCOEF * rb[0], -MCOEF * rb[1], -GRAVITY_M_S2))
            acc = (f_ned[0], f_ned[1], f_ned[2] + GRAVITY_M_S2)
            self._att.publish(VehicleAttitude(self.t, self.t, q))
            self._lpos.publish(VehicleLocalPosition(self.t, self.t, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), acc,
                                                    xy_valid=xy_valid, ref_alt_amsl_m=488.0))
            if self.wind.updated():
                self.published += 1
                self.wind.update()
            self.ap.tick()
        if self.wind.updated():
            self.published += 1


def test_in_flight_it_reaches_the_wind_the_drag_says() -> None:
    b = Bench()
    b.fly(30.0)
    w = b.wind.latest()
    assert w is not None
    assert w.wind_ne_m_s == pytest.approx(WIND, abs=1e-3)
    assert w.fused == pytest.approx(300, abs=2) and w.rejected == 0  # one per 0.1 s window
    assert all(0.0 < v < 0.1 for v in w.variance_ne_m2_s2)
    assert w.variability_m_s < 0.1  # a steady wind


@pytest.mark.parametrize("state", [dict(armed=False, landed=True), dict(armed=True, landed=True),
                                   dict(armed=True, landed=False, contact=True)])
def test_nothing_is_fused_on_the_ground(state: dict[str, bool]) -> None:
    b = Bench()
    b.set_state(**state)
    b.fly(5.0)
    assert b.wind.latest() is None  # never flown: nothing to report


def test_nothing_is_fused_without_a_horizontal_estimate() -> None:
    b = Bench()
    b.fly(5.0, xy_valid=False)
    assert b.wind.latest() is None


def test_on_the_ground_the_last_wind_ages_and_goes_out_once_a_second() -> None:
    b = Bench()
    b.fly(20.0)
    flown = b.wind.latest()
    b.set_state(armed=False, landed=True)
    b.published = 0
    b.fly(10.0, wind=(0.0, 0.0))  # the landed vehicle's accelerometer says nothing of the wind
    w = b.wind.latest()
    assert b.published == pytest.approx(11, abs=1)  # at the landing, then once a second
    assert w.wind_ne_m_s == pytest.approx(flown.wind_ne_m_s, abs=1e-3) and w.fused == flown.fused
    grown = 0.05 ** 2 * 10.0  # EKF2_WIND_NSD^2 x 10 s
    assert w.variance_ne_m2_s2[0] == pytest.approx(flown.variance_ne_m2_s2[0] + grown, rel=0.15)


def test_a_landing_undoes_the_windows_the_legs_held() -> None:
    """Between touchdown and the land detector's verdict the legs hold the vehicle against the wind:
    those windows read calm. Declared landed, the estimate goes back to the one before."""
    b = Bench()
    b.fly(20.0)
    b.fly(2.0, wind=(0.0, 0.0))  # touched down, not yet declared landed: the drag reads nothing
    held = b.wind.latest()
    assert math.hypot(held.wind_ne_m_s[0] - WIND[0], held.wind_ne_m_s[1] - WIND[1]) > 0.3  # pulled
    b.set_state(armed=True, landed=True)
    b.fly(0.5, wind=(0.0, 0.0))
    assert b.wind.latest().wind_ne_m_s == pytest.approx(WIND, abs=0.01)


def test_disarmed_in_the_air_is_no_landing_to_undo() -> None:
    b = Bench()
    b.fly(20.0)
    b.fly(2.0, wind=(1.0, 0.0))  # the wind changes: followed
    moved = b.wind.latest().wind_ne_m_s
    b.set_state(armed=False, landed=False)  # a forced disarm in flight: nothing held it
    b.fly(1.5, wind=(1.0, 0.0))
    assert b.wind.latest().wind_ne_m_s == moved


def test_switched_off_it_publishes_nothing() -> None:
    b = Bench(EKF2_DRAG_CTRL=0)
    b.fly(5.0)
    assert b.wind.latest() is None


def test_a_wrong_coefficient_scales_the_wind() -> None:
    """What tuning EKF2_MCOEF means: the wind comes out in proportion true / assumed."""
    b = Bench()
    b.ap.params.set("EKF2_MCOEF", 0.25)
    b.fly(30.0)
    w = b.wind.latest()
    assert w.wind_ne_m_s == pytest.approx((WIND[0] * 0.2 / 0.25, WIND[1] * 0.2 / 0.25), abs=0.02)
