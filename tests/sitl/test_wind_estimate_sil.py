"""SIL: the wind estimate against the simulator's wind, with no truth in the loop (seeded).

The simulated airframe has rotor drag and a hull (sim/vehicles/*.toml); the estimator sees only the
IMU, GPS, baro and magnetometer through the estimation strategy. Hovering in a steady wind the
estimate comes within a few percent of it; flying a 30 m leg in still air, the ground speed is not
mistaken for wind. Run with ``-s`` for the numbers."""

from __future__ import annotations

import math

import pytest

from sim.experiments import Pilot, _takeoff_setup
from sim.sil import Sil, SilConfig


def _fly(cfg: SilConfig, seconds: float, goal: tuple[float, float] | None = None,
         each: object = None) -> tuple[Sil, list[tuple[float, float, float]]]:
    sil = Sil(cfg)
    pilot = Pilot(sil)
    sil.run_for(0.5)
    _takeoff_setup(pilot)
    wind = sil.bus.subscription("vehicle_wind")
    n = [0]
    errs: list[tuple[float, float, float]] = []  # (t, |estimate - true wind|, ground speed)

    def tick(s: Sil) -> None:
        n[0] += 1
        if n[0] % 25 == 0:
            pilot.refresh()
        if n[0] % 25 == 0 and (w := wind.latest()) is not None:
            tw = s.sim.wind.value
            v = s.sim.state.velocity_ned
            errs.append((s.t_s, math.hypot(w.wind_ne_m_s[0] - tw[0], w.wind_ne_m_s[1] - tw[1]), math.hypot(v[0], v[1])))

    sil.run_for(10.0, tick)
    if goal is not None:
        pilot.set(position_ned_m=(goal[0], goal[1], -2.0))
    sil.run_for(seconds - 10.0, tick)
    return sil, errs


@pytest.mark.parametrize("feedback", ["eskf", "madgwick"])
def test_hovering_in_a_steady_wind(feedback: str) -> None:
    cfg = SilConfig(feedback=feedback, wind_ned_m_s=(3.0, -1.5, 0.0), seed=4)
    sil, errs = _fly(cfg, 30.0)
    late = [e for t, e, _ in errs if t > 15.0]
    w = sil.bus.latest("vehicle_wind")
    print(f"\n{feedback}: wind estimate {w.wind_ne_m_s[0]:.3f}, {w.wind_ne_m_s[1]:.3f} against 3, -1.5; "
          f"worst error after 15 s {max(late):.3f} m/s; filter sigma {math.sqrt(w.variance_ne_m2_s2[0]):.3f}")
    assert max(late) < 0.25
    assert w.rejected == 0


def test_a_leg_in_still_air_is_not_read_as_wind() -> None:
    cfg = SilConfig(feedback="eskf", seed=2)
    sil, errs = _fly(cfg, 35.0, goal=(30.0, 0.0))
    moving = [e for t, e, v in errs if v > 2.0]
    print(f"\nleg: top ground speed {max(v for _, _, v in errs):.2f} m/s; wind estimate worst while above 2 m/s "
          f"{max(moving):.3f}, at the end {errs[-1][1]:.3f} m/s")
    assert moving, "the leg was not flown at speed"
    assert max(moving) < 0.4 and errs[-1][1] < 0.2


def test_gusts_show_as_variability() -> None:
    calm = _fly(SilConfig(feedback="eskf", wind_ned_m_s=(2.0, 0.0, 0.0), seed=1), 30.0)[0].bus.latest("vehicle_wind")
    gusty = _fly(SilConfig(feedback="eskf", wind_ned_m_s=(2.0, 0.0, 0.0), wind_gust_sigma_m_s=0.8, seed=1),
                 30.0)[0].bus.latest("vehicle_wind")
    print(f"\nvariability: steady {calm.variability_m_s:.3f}, gusts of 0.8 m/s sigma {gusty.variability_m_s:.3f} m/s")
    assert gusty.variability_m_s > 2.5 * calm.variability_m_s
