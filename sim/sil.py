"""Software-in-the-loop in one process: the simulator and the autopilot advanced in lockstep.

Every control period: the plant steps ``physics_hz / rate_hz`` physics steps (an integer), the
lockstep clock jumps to the new time, and the autopilot runs one tick, whose mixer output the
plant applies during the next period. Nothing waits on the wall clock, so a run is deterministic
(same seed, same numbers, bit for bit) and as fast as the CPU allows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from mavfc.clock import Clock, LockstepClock
from mavfc.loop import Autopilot
from mavfc.modules.base import Module
from mavfc.params import ParamRegistry
from mavfc.stack import feedback_overrides, flight_modules

from .sitl import Simulator, SimulatorConfig


@dataclass
class SilConfig:
    rate_hz: int = 250  # inner-loop (IMU / control) rate
    physics_hz: int = 1000
    seed: int = 0
    feedback: str = "sensors"  # "truth", "sensors" or "estimator" (mavfc.stack.FEEDBACKS)
    vehicle: str = "ardrone"  # sim/vehicles/<name>.toml or a path ("ardrone_rng": with a rangefinder)
    profile: str = "default"
    integrator: str = "semi_implicit"
    params: dict[str, float] = field(default_factory=dict)
    home: tuple[float, float, float] = (47.397742, 8.545594, 488.0)
    geoid_separation_m: float = 47.4  # ellipsoid minus AMSL height at ``home`` (the GPS's alt_ellipsoid)
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_gust_sigma_m_s: float = 0.0


def make_simulator(cfg: SilConfig) -> Simulator:
    """The plant and sensor models a :class:`SilConfig` describes (shared by ``Sil`` and ``mavfc sil``)."""
    if cfg.physics_hz % cfg.rate_hz:
        raise ValueError(f"physics rate {cfg.physics_hz} Hz must be a multiple of the control rate "
                         f"{cfg.rate_hz} Hz (lockstep needs an integer ratio)")
    lat, lon, alt = cfg.home
    return Simulator(SimulatorConfig(
        vehicle=cfg.vehicle, physics_hz=cfg.physics_hz, imu_hz=cfg.rate_hz, seed=cfg.seed, integrator=cfg.integrator,
        sensor_noise=cfg.feedback != "truth", home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
        geoid_separation_m=cfg.geoid_separation_m,
        wind_ned_m_s=cfg.wind_ned_m_s, wind_gust_sigma_m_s=cfg.wind_gust_sigma_m_s))


def site_params(sim: Simulator) -> dict[str, float]:
    """What an operator sets for the flying site and the airframe: the simulated field's
    declination, the airframe's momentum drag coefficient (EKF2_MCOEF, which an operator tunes from
    a flight as PX4's documentation says; here the simulated airframe's own) and, with a
    rangefinder fitted, its noise from the datasheet (EKF2_RNG_NOISE, EKF2_RNG_SFE), its reading on
    the ground (EKF2_MIN_RNG), and range fusion always on (EKF2_RNG_CTRL 2), PX4's documented
    setting for flat terrain, which the simulated ground is. (With PX4's default, 1 = conditional,
    the range stops above EKF2_RNG_A_VMAX = 1 m/s: the altitude-hold experiment drifts at 2.4 m/s
    in 3 m/s of wind and then holds on the baro.)"""
    out = {"ATT_MAG_DECL": sim.params.mag.declination_deg, "EKF2_MCOEF": round(sim.params.momentum_drag_1_s, 4)}
    rf = sim.params.rangefinder
    if rf is not None:
        out |= {"EKF2_RNG_CTRL": 2, "EKF2_RNG_NOISE": max(0.01, rf.noise_m), "EKF2_RNG_SFE": rf.noise_fraction,
                "EKF2_MIN_RNG": max(0.01, rf.ground_clearance_m)}
    return out


class Sil:
    """The flight stack on the simulator, nothing else (experiments, benchmarks, module tests).
    ``mavfc sil`` is the vehicle app (:mod:`mavfc.app`) on the same simulator instead."""

    def __init__(self, cfg: SilConfig | None = None, extra_modules: Sequence[type[Module]] = (),
                 peer_clock: Clock | None = None, params: ParamRegistry | None = None) -> None:
        self.cfg = cfg = cfg or SilConfig()
        self.sim = make_simulator(cfg)
        self.clock = LockstepClock()
        self._modules = [*flight_modules(cfg.feedback), *extra_modules]
        self._peer_clock = peer_clock
        self.period_us = 1_000_000 // cfg.rate_hz
        self._boot(params)

    def _boot(self, params: ParamRegistry | None) -> None:
        cfg = self.cfg
        overrides = {"IMU_RATE_HZ": cfg.rate_hz, **feedback_overrides(cfg.feedback), **site_params(self.sim),
                     **cfg.params}
        self.ap = Autopilot(self.sim.hal(), self.clock, self._modules, params=params, profile=cfg.profile,
                            param_overrides=overrides, peer_clock=self._peer_clock)
        self.bus = self.ap.bus

    def reboot(self, params: ParamRegistry | None = None) -> None:
        """Restart the autopilot (PREFLIGHT_REBOOT_SHUTDOWN) on the same simulated vehicle: a new
        bus, new modules, parameters from ``params`` (e.g. reloaded from the parameter file)."""
        for m in self.ap.modules:
            close = getattr(m, "close", None)
            if close is not None:
                close()
        self.sim.set_motors((0.0, 0.0, 0.0, 0.0), False)
        self._boot(params)

    @property
    def t_s(self) -> float:
        return self.clock.now_us() * 1e-6

    def step(self) -> None:
        t = self.clock.now_us() + self.period_us
        self.sim.step_to(t)
        self.clock.set_us(t)
        self.ap.tick()

    def run_for(self, seconds: float, each_tick: Callable[[Sil], None] | None = None) -> None:
        n = int(round(seconds * 1e6 / self.period_us))
        sim, clock = self.sim, self.clock
        if each_tick is None and sim.time_us == clock.now_us():
            # What ``step`` does, without re-deriving the step count every tick: the plant and
            # the clock start in lockstep and both advance one control period per tick.
            per, k = self.period_us, self.period_us // sim.physics_period_us
            sim_step, set_us = sim.step, clock.set_us
            t = clock.now_us()
            for _ in range(n):
                t += per
                sim_step(k)
                set_us(t)
                self.ap.tick()
            return
        step = self.step
        if each_tick is None:
            for _ in range(n):
                step()
        else:
            for _ in range(n):
                step()
                each_tick(self)
