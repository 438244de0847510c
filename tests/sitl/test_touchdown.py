"""Landing with the ESKF in the loop: after touchdown the height estimate stays on the ground. Before
the simulator's landing gear gave (``gear_decel_m_s2``) a touchdown stopped within one 1 ms physics
step; the 250 Hz IMU saw that 70 g impulse only in part, and the estimate kept some of the descent
speed and sank 0.08-0.15 m below the ground on these seeds (0.27 m on seed 4 before clipped
accelerometer readings were used), which GLOBAL_POSITION_INT showed as a negative relative altitude
after landing."""

from __future__ import annotations

import math

import pytest

from mavfc.msgs import CommandId
from sim.experiments import Pilot
from sim.sil import Sil, SilConfig


@pytest.mark.parametrize("seed", [0, 1, 3])
def test_the_height_estimate_does_not_sink_through_the_ground_after_landing(seed: int) -> None:
    sil = Sil(SilConfig(feedback="estimator", seed=seed))
    pilot = Pilot(sil)
    sil.run_for(2.0)
    pilot.arm()
    sil.run_for(0.2)
    home = sil.bus.latest("home_position")
    pilot.command(CommandId.TAKEOFF, *[math.nan] * 6, home.alt_amsl_m + 3.0)
    sil.run_for(8.0)
    pilot.command(CommandId.LAND)
    worst = 0.0
    for _ in range(1000):  # 20 s: down at PX4's landing speeds, touch down, auto-disarm
        sil.run_for(0.02)
        lp = sil.bus.latest("vehicle_local_position")
        true_z = sil.sim.truth().position_ned_m[2]
        if true_z > -0.05:  # at or just above the ground
            worst = max(worst, lp.position_ned_m[2] - true_z)
    assert not sil.bus.latest("vehicle_status").armed  # it landed and disarmed
    assert worst < 0.06, worst  # below the ground by at most this (0.002-0.028 m measured)
