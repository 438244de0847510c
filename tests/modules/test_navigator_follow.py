"""Follow Me (AUTO.FOLLOW_TARGET) in the navigator, alone on a bus with an ideal vehicle on its
setpoint: waiting for a target, following one that reports once a second, holding when it goes
silent and following again when it is back, the three height references, and the heading."""

from __future__ import annotations

import math

import pytest

from mavfc.clock import LockstepClock
from mavfc.frames import local_ned_to_global, q_from_euler
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.nav_follow import TARGET_TIMEOUT_S
from mavfc.modules.navigator import NavigatorModule
from mavfc.msgs import FollowTarget, NavState, VehicleAttitude, VehicleLocalPosition, VehicleStatus

REF = (47.0, 8.0, 400.0)


class Rig:
    def __init__(self, params: dict[str, float] | None = None, dist_bottom: float = math.nan) -> None:
        p = {"FLW_TGT_DST": 5.0, **(params or {})}
        self.ap = Autopilot(Hal(), LockstepClock(), [NavigatorModule], param_overrides=p)
        self.bus = self.ap.bus
        self.bus.publication("vehicle_status").publish(VehicleStatus(0, 0, True, NavState.AUTO_FOLLOW_TARGET, False))
        self.texts = self.bus.subscription("statustext")
        self.t = 0
        self.pos = (0.0, 0.0, -3.0)
        self.dist_bottom = dist_bottom

    def report(self, n: float, e: float, alt_amsl: float = math.nan) -> None:
        lat, lon, _ = local_ned_to_global((n, e, 0.0), *REF)
        self.bus.publication("follow_target").publish(FollowTarget(self.t, self.t, lat, lon, alt_amsl))

    def step(self):  # type: ignore[no-untyped-def]
        """One 10 ms step; the vehicle is where its setpoint was."""
        self.t += 10_000
        self.ap.clock.set_us(self.t)
        yaw = sp.yaw_rad if (sp := self.bus.latest("trajectory_setpoint")) is not None and sp.yaw_rad == sp.yaw_rad \
            else 0.0  # the vehicle faces where it was told to
        self.bus.publication("vehicle_attitude").publish(VehicleAttitude(self.t, self.t, q_from_euler(0.0, 0.0, yaw)))
        self.bus.publication("vehicle_local_position").publish(VehicleLocalPosition(
            self.t, self.t, self.pos, (0.0, 0.0, 0.0), ref_lat_deg=REF[0], ref_lon_deg=REF[1], ref_alt_amsl_m=REF[2],
            dist_bottom_m=self.dist_bottom, dist_bottom_valid=self.dist_bottom == self.dist_bottom))
        sp = self.bus.latest("trajectory_setpoint")
        self.pos = tuple(p if p == p else q for p, q in zip(sp.position_ned_m, self.pos))
        return sp

    def walk(self, seconds: float, start_e: float, speed: float, t0_s: float) -> float:
        """The target walks east 10 m north of home, reporting once a second; returns its east."""
        e = start_e
        for _ in range(int(seconds * 100)):
            t_s = self.t * 1e-6
            e = start_e + speed * (t_s - t0_s)
            if self.t % 1_000_000 == 0:
                self.report(10.0, e)
            self.step()
        return e

    def said(self, words: str) -> bool:
        return any(words in m.text for m in self.texts.drain())


def test_without_a_target_it_holds_where_it_is_and_says_it_waits() -> None:
    rig = Rig()
    rig.report(50.0, 50.0)  # a report from before the mode: not a target
    for _ in range(300):
        sp = rig.step()
    assert sp.position_ned_m == pytest.approx((0.0, 0.0, -3.0)) and rig.said("waiting for the target")


def test_it_follows_behind_then_holds_when_the_target_is_silent_and_follows_again() -> None:
    rig = Rig()
    rig.step()
    e = rig.walk(30.0, 0.0, 2.0, 0.01)
    assert rig.said("following the target")
    sp = rig.step()
    n, ee, d = sp.position_ned_m
    assert math.hypot(n - 10.0, ee - (e - 5.0)) < 0.1  # 5 m behind an east-walking target
    assert d == pytest.approx(-8.0)  # FLW_TGT_HT above home (home at 0 here)
    assert sp.velocity_ned_m_s[1] == pytest.approx(2.0, abs=0.05)
    assert sp.yaw_rad == pytest.approx(math.pi / 2, abs=math.radians(2))  # facing the target
    # silent: it carries on for the timeout, then stops (within MPC_ACC_HOR) and holds
    t_quiet = rig.t
    stopped_at = None
    for _ in range(1000):
        sp = rig.step()
        if stopped_at is None and math.hypot(*sp.velocity_ned_m_s[:2]) < 1e-6:
            stopped_at = rig.t
    assert rig.said("target lost, holding")
    assert stopped_at is not None and (stopped_at - t_quiet) * 1e-6 < TARGET_TIMEOUT_S + 2.0 / 3.0 + 0.1
    held = sp.position_ned_m
    for _ in range(200):
        sp = rig.step()
    assert sp.position_ned_m == held
    # the target is back, 20 m further: followed again
    rig.walk(20.0, e + 20.0, 0.0, 0.0)
    sp = rig.step()
    assert rig.said("following the target")
    assert math.hypot(sp.position_ned_m[0] - 10.0, sp.position_ned_m[1] - (e + 15.0)) < 0.2


def test_a_target_far_away_is_approached_within_the_limits() -> None:
    rig = Rig({"MPC_XY_CRUISE": 4.0, "MPC_ACC_HOR": 2.0})
    rig.report(10.0, 40.0)
    prev = rig.step().velocity_ned_m_s
    peak_v = peak_a = 0.0
    for _ in range(3000):
        if rig.t % 1_000_000 == 0:
            rig.report(10.0, 40.0)
        sp = rig.step()
        v = sp.velocity_ned_m_s
        peak_v = max(peak_v, math.hypot(v[0], v[1]))
        peak_a = max(peak_a, math.hypot(v[0] - prev[0], v[1] - prev[1]) / 0.01)
        prev = v
    assert peak_v <= 4.0 + 1e-9 and peak_a <= 2.0 + 1e-6
    # it came straight in from the south-west: the follow point is where it was heading from
    n, e, _ = sp.position_ned_m
    assert math.hypot(n - 10.0, e - 40.0) == pytest.approx(5.0, abs=0.05)


def test_height_above_the_target_and_above_the_ground() -> None:
    track = Rig({"FLW_TGT_ALT_M": 2, "FLW_TGT_HT": 10.0})
    for _ in range(1500):
        if track.t % 1_000_000 == 0:
            track.report(10.0, 0.0, REF[2] + 4.0)  # the target stands 4 m above home
        sp = track.step()
    assert sp.position_ned_m[2] == pytest.approx(-14.0, abs=1e-6)
    terrain = Rig({"FLW_TGT_ALT_M": 1, "FLW_TGT_HT": 10.0}, dist_bottom=3.0)  # 3 m above the ground here
    terrain.step()
    terrain.report(10.0, 0.0)
    for _ in range(100):
        sp = terrain.step()
    assert sp.position_ned_m[2] < -3.0  # climbing towards 10 m above the ground, at MPC_Z_V_AUTO_DN
    assert sp.position_ned_m[2] == pytest.approx(-3.0 - 1.5 * 1.0, abs=0.05)
