"""Lockstep SIL adapter: the plant and sensor models behind mavfc's HAL.

The caller owns the clock. Each control tick it calls ``sim.step_to(now_us)`` (the physics
advances in whole fixed steps up to ``now_us``) and then runs the autopilot, which polls the HAL
sources and writes the motor output. Because nothing here reads the wall clock, a run is
deterministic and goes as fast as the CPU allows (architecture-anchors section 14).

Every HAL source returns the newest sample not yet returned, or ``None`` (the HAL contract),
with ``timestamp_sample_us`` on the simulator clock. A sensor samples only at exact multiples
of its own period; all periods must be whole multiples of the physics period so the schedule is
exact and integer (checked in the constructor).

Typical use::

    sim = Simulator(SimulatorConfig(seed=1))
    hal = sim.hal()
    for k in range(1, 1001):
        sim.step_to(k * 4000)          # 250 Hz autopilot over 1 kHz physics
        autopilot.tick(hal)            # reads hal.imu ..., writes hal.motors
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

from mavfc.hal.base import (
    BaroSample,
    BatterySample,
    GpsSample,
    Hal,
    ImuSample,
    MagSample,
    RangeSample,
    TruthState,
)
from mavfc.msgs import DeviceHealth

from .dynamics import Dynamics, QuadState, Wind, rotor_power_w
from .sensors import BaroModel, BatteryModel, GpsModel, ImuModel, MagModel, RangefinderModel
from .vehicle import VehicleParams, load_vehicle

Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]
T = TypeVar("T")

US_PER_S = 1_000_000
RTCM_KEEP = 65536  # bytes of GPS corrections the simulator keeps for inspection
_new_record = tuple.__new__
_ZERO4: Vec4 = (0.0, 0.0, 0.0, 0.0)
_SIM_DEVICES = ("imu", "mag", "baro", "gps", "motors")
_SIM_HEALTH = tuple(DeviceHealth(name, "sim", True, True, True) for name in _SIM_DEVICES)
_SIM_HEALTH_RNG = _SIM_HEALTH + (DeviceHealth("rangefinder", "sim", True, True, True),)


@dataclass(frozen=True)
class SimulatorConfig:
    """How to build a :class:`Simulator`. Sensor rates other than the IMU's come from the vehicle
    file (change them there, or pass modified ``VehicleParams`` to the Simulator)."""

    vehicle: str | Path = "ardrone"  # name in sim/vehicles/ or a path to a .toml
    physics_hz: int = 1000
    imu_hz: int | None = None  # None -> the vehicle file's [imu] rate_hz, capped at physics_hz
    seed: int = 0
    home_lat_deg: float = 47.397742  # PX4 SITL's default home (Zurich)
    home_lon_deg: float = 8.545594
    home_alt_m: float = 488.0  # AMSL (above the geoid)
    # Ellipsoid height minus AMSL at the site (geoid undulation), what a receiver's ellipsoid height
    # differs by: about +47.4 m in Zurich (EGM96). Set it for another --home.
    geoid_separation_m: float = 47.4
    wind_ned_m_s: Vec3 = (0.0, 0.0, 0.0)  # mean air velocity NED
    wind_gust_sigma_m_s: float | Vec3 = 0.0  # per-axis gust standard deviation
    wind_gust_tau_s: float = 2.0  # gust correlation time
    integrator: str = "rk4"  # "rk4" or "semi_implicit"
    sensor_noise: bool = True  # False: every sensor is truth-grade (no noise, no bias)
    gps_stamp_measurement_time: bool = False  # False: GPS samples stamped on arrival (like hardware)


class _LatestSource(Generic[T]):
    """A HAL source: hands out the newest sample once."""

    __slots__ = ("_sample",)

    def __init__(self) -> None:
        self._sample: T | None = None

    def read(self) -> T | None:
        s = self._sample
        self._sample = None
        return s


class _TruthSource:
    """Ground truth, built lazily on read (cheap when nobody looks)."""

    __slots__ = ("_sim", "_fresh")

    def __init__(self, sim: Simulator) -> None:
        self._sim = sim
        self._fresh = False

    def read(self) -> TruthState | None:
        if not self._fresh:
            return None
        self._fresh = False
        return self._sim.truth()


class _MotorSink:
    __slots__ = ("_sim",)

    def __init__(self, sim: Simulator) -> None:
        self._sim = sim

    def write(self, control: tuple[float, float, float, float], armed: bool) -> None:
        # Hot path (every control tick): the mixer hands a 4-tuple of floats, so skip the
        # validation that ``Simulator.set_motors`` does for other callers. The plant still treats
        # non-finite commands as 0.
        if len(control) != 4:
            raise ValueError(f"expected 4 motor commands, got {len(control)}")
        sim = self._sim
        sim.armed = armed
        sim._cmd = control if armed else _ZERO4


def _period_us(name: str, rate_hz: float, physics_period_us: int) -> int:
    if rate_hz <= 0 or US_PER_S % rate_hz != 0:
        raise ValueError(f"{name} rate {rate_hz} Hz does not give a whole number of microseconds")
    period = int(US_PER_S // rate_hz)
    if period % physics_period_us != 0:
        raise ValueError(
            f"{name} period {period} us is not a whole multiple of the physics period "
            f"{physics_period_us} us: choose a rate that divides the physics rate"
        )
    return period


class Simulator:
    """Plant + sensors + HAL, advanced in lockstep by :meth:`step_to`.

    ``params`` overrides the vehicle file named in the config (for tests that tweak constants
    with ``dataclasses.replace``).
    """

    def __init__(self, config: SimulatorConfig | None = None, params: VehicleParams | None = None) -> None:
        cfg = config or SimulatorConfig()
        self.config = cfg
        self.params = p = params if params is not None else load_vehicle(cfg.vehicle)
        if cfg.physics_hz <= 0 or US_PER_S % cfg.physics_hz != 0:
            raise ValueError(
                f"physics_hz={cfg.physics_hz} does not divide 1 s into whole microseconds "
                "(use e.g. 250, 500, 1000, 2000, 4000)"
            )
        self.physics_period_us = dt_us = US_PER_S // cfg.physics_hz
        self.dt_s = dt_us / US_PER_S
        # default: the vehicle file's IMU rate, but never faster than the physics can sample
        imu_hz = cfg.imu_hz if cfg.imu_hz is not None else min(p.imu.rate_hz, cfg.physics_hz)
        self.imu_period_us = _period_us("imu", imu_hz, dt_us)
        self.mag_period_us = _period_us("mag", p.mag.rate_hz, dt_us)
        self.baro_period_us = _period_us("baro", p.baro.rate_hz, dt_us)
        self.gps_period_us = _period_us("gps", p.gps.rate_hz, dt_us)
        self.battery_period_us = _period_us("battery", p.battery.rate_hz, dt_us)
        rf = p.rangefinder
        self.rangefinder_period_us = _period_us("rangefinder", rf.rate_hz, dt_us) if rf is not None else 0
        # the slow sensors are checked only on this common grid
        self._slow_period_us = math.gcd(self.mag_period_us, self.baro_period_us, self.gps_period_us,
                                        self.battery_period_us, self.rangefinder_period_us)

        self.dynamics = Dynamics(p, cfg.integrator)  # type: ignore[arg-type]  # frozen fields are read-only; the plant only reads
        self.wind = Wind(cfg.wind_ned_m_s, cfg.wind_gust_sigma_m_s, cfg.wind_gust_tau_s, seed=cfg.seed)
        noise, seed = cfg.sensor_noise, cfg.seed
        self.imu = ImuModel(p.imu, cfg.physics_hz, imu_hz, seed, noise)
        self.mag = MagModel(p.mag, seed, noise)
        self.baro = BaroModel(p.baro, seed, noise)
        self.gps = GpsModel(p.gps, cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m, seed, noise,
                            cfg.gps_stamp_measurement_time, cfg.geoid_separation_m)
        self.battery = BatteryModel(p.battery, p.motor_efficiency, seed, noise)
        self.rangefinder = RangefinderModel(rf, seed, noise) if rf is not None else None

        self._imu_src: _LatestSource[ImuSample] = _LatestSource()
        self._mag_src: _LatestSource[MagSample] = _LatestSource()
        self._baro_src: _LatestSource[BaroSample] = _LatestSource()
        self._gps_src: _LatestSource[GpsSample] = _LatestSource()
        self._bat_src: _LatestSource[BatterySample] = _LatestSource()
        self._rng_src: _LatestSource[RangeSample] = _LatestSource()
        self._truth_src = _TruthSource(self)
        self._hal = Hal(imu=self._imu_src, mag=self._mag_src, baro=self._baro_src, gps=self._gps_src,
                        rangefinder=self._rng_src if rf is not None else None, truth=self._truth_src,
                        battery=self._bat_src, motors=_MotorSink(self), health=self.health,
                        groundtruth=self.truth, gps_inject=self.gps_inject)
        self.gps_rtcm = bytearray()  # the corrections the receiver was sent (the last RTCM_KEEP bytes)
        self.gps_rtcm_bytes = 0

        self._t_us = 0
        self._cmd: Vec4 = _ZERO4
        # semi-implicit: runs of physics steps between sensor events in one plant-kernel call
        # (False: the one-step reference loop, which the fused one must match bit for bit)
        self.fused_loop = True
        run = self.dynamics._run
        # what the fused loop needs, fetched once per call (the models are never replaced)
        self._fused_ctx = None if run is None else (
            run, dt_us, self.dt_s, self.wind, self.imu, self.imu._alpha, self.imu_period_us,
            self._slow_period_us, self.gps._queue, self._imu_src)
        self.armed = False
        self.state = QuadState()
        self.reset()

    # ---------------------------------------------------------------- public API
    @property
    def time_us(self) -> int:
        return self._t_us

    def hal(self) -> Hal:
        """The HAL this simulator implements (the same object on every call)."""
        return self._hal

    def health(self) -> tuple[DeviceHealth, ...]:
        """The HAL's health callable: every simulated device is present and healthy (the models
        cannot fail; fault injection belongs to the chip emulators)."""
        return _SIM_HEALTH if self.rangefinder is None else _SIM_HEALTH_RNG

    def set_motors(self, control: Sequence[float], armed: bool) -> None:
        """Per-motor normalised thrust in [0, 1] (mixer order). Disarmed -> every command 0, so the
        rotors spin down with their lag. Non-finite commands are treated as 0 by the plant."""
        if len(control) != 4:
            raise ValueError(f"expected 4 motor commands, got {len(control)}")
        self.armed = bool(armed)
        self._cmd = (float(control[0]), float(control[1]), float(control[2]), float(control[3])) \
            if armed else _ZERO4

    @property
    def motor_command(self) -> Vec4:
        """The command the plant is currently given (zeros while disarmed)."""
        return self._cmd

    def gps_inject(self, data: bytes) -> int:
        """RTCM corrections for the simulated receiver (``Hal.gps_inject``): kept for a test or a
        tool to read. They do not change the fix: there is no RTK model."""
        self.gps_rtcm += data
        if len(self.gps_rtcm) > RTCM_KEEP:
            del self.gps_rtcm[:-RTCM_KEEP]
        self.gps_rtcm_bytes += len(data)
        return len(data)

    def reset(self, position_ned: Vec3 = (0.0, 0.0, 0.0), yaw_rad: float = 0.0, *,
              velocity_ned: Vec3 = (0.0, 0.0, 0.0), rotor_speed_rad_s: float = 0.0) -> None:
        """Put the vehicle at ``position_ned`` (z = 0 is on the ground), level, with heading
        ``yaw_rad``. Time, the random streams, the sensor biases and the battery charge carry
        on (build a new Simulator for a full restart); filters and pending samples are cleared.
        ``rotor_speed_rad_s`` = ``params.hover_omega_rad_s`` starts in exact hover trim."""
        q = (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))
        w = float(rotor_speed_rad_s)
        self.state = QuadState(position_ned, velocity_ned, q, (0.0, 0.0, 0.0), (w, w, w, w))
        on_ground = self.state.position_ned[2] >= 0.0
        # what the accelerometer feels right now: resting on the ground, or the trim/fall state
        if on_ground:
            self.state.position_ned = (self.state.position_ned[0], self.state.position_ned[1], 0.0)
            self.dynamics.last_accel_ned = (0.0, 0.0, 0.0)
        else:
            thrust = 4.0 * self.params.motor_constant * w * w
            self.dynamics.last_accel_ned = (0.0, 0.0, self.params.gravity_m_s2 - thrust / self.params.mass_kg)
        self.dynamics.on_ground = on_ground
        self.imu.reset()
        self.gps.reset_queue()
        for src in (self._imu_src, self._mag_src, self._baro_src, self._gps_src, self._bat_src, self._rng_src):
            src._sample = None
        self._truth_src._fresh = True

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps."""
        ctx = self._fused_ctx
        if ctx is None or not self.fused_loop or not self.imu._init:
            if ctx is None or not self.fused_loop:
                self._step_each(n)
                return
            if n > 0:  # the DLPF's first update seeds it (ImuModel.update_accel): one-step loop
                self._step_each(1)
                n -= 1
        run, dt_us, dt, wind, imu, alpha, imu_p, slow_p, gps_queue, imu_src = ctx
        gust = wind.step if wind._gusty else None
        mean = wind.mean_ned
        st = self.state
        cmd = self._cmd  # the autopilot does not run inside this loop: the command is fixed
        t = self._t_us
        if n == 1:  # a lockstep tick at the physics rate: no run to measure out
            imu._f, imu._w = run(st, cmd, dt, mean, 1, gust, alpha, imu._f, imu._w)  # type: ignore[misc]  # alpha >= 0: (f, w)
            self._t_us = t = t + dt_us
            if t % imu_p == 0:
                imu_src._sample = imu.sample(t)
            if t % slow_p == 0:
                self._slow_sensors(t)
            if gps_queue and gps_queue[0][0] <= t:
                self._gps_src._sample = self.gps.poll(t)
            self._truth_src._fresh = True
            return
        # Whole runs of physics steps between sensor events go to the plant kernel in one call
        # (state in its locals, the IMU DLPF fused in); the events are then served in the order
        # the one-step loop serves them: IMU sample, slow sensors, GPS delivery.
        while n > 0:
            k = n
            ki = (imu_p - t % imu_p) // dt_us
            if ki < k:
                k = ki
            ks = (slow_p - t % slow_p) // dt_us
            if ks < k:
                k = ks
            if gps_queue:  # the first step at or after the queued sample's due time
                kg = (gps_queue[0][0] - t + dt_us - 1) // dt_us
                if kg < k:
                    k = kg if kg > 0 else 1
            imu._f, imu._w = run(st, cmd, dt, mean, k, gust, alpha, imu._f, imu._w)  # type: ignore[misc]
            t += k * dt_us
            n -= k
            if k == ki:
                imu_src._sample = imu.sample(t)
            if k == ks:
                self._slow_sensors(t)
            if gps_queue and gps_queue[0][0] <= t:
                self._gps_src._sample = self.gps.poll(t)
        self._t_us = t
        self._truth_src._fresh = True

    def _step_each(self, n: int) -> None:
        """The one-step reference loop: plant step, IMU DLPF, then the due sensors, per physics
        step. RK4 runs here; the semi-implicit plant runs the fused loop of :meth:`step`, which
        must stay bit-identical to this (``fused_loop = False`` selects this one for the test)."""
        dt_us, dt = self.physics_period_us, self.dt_s
        dyn_step = self.dynamics._step_fn
        wind = self.wind
        gusty = wind._gusty
        imu = self.imu
        imu_p = self.imu_period_us
        other_p = self._slow_period_us
        gps_queue = self.gps._queue
        g = self.params.gravity_m_s2
        st = self.state
        t = self._t_us
        dyn = self.dynamics
        cmd = self._cmd
        imu_update = imu.update_accel
        for _ in range(n):
            w = wind.step(dt) if gusty else wind.mean_ned
            dyn_step(st, cmd, dt, w)
            t += dt_us
            imu_update(dyn.last_accel_ned, g, st.q_wxyz, st.rates_frd)
            if t % imu_p == 0:
                self._imu_src._sample = imu.sample(t)
            if t % other_p == 0:
                self._slow_sensors(t)
            if gps_queue and gps_queue[0][0] <= t:
                self._gps_src._sample = self.gps.poll(t)
        self._t_us = t
        self._truth_src._fresh = True

    def step_to(self, t_us: int) -> None:
        """Advance the physics to exactly ``t_us`` (microseconds of sim time).

        ``t_us`` must not be in the past and must lie on the physics grid (a whole number of
        physics periods from now): lockstep means an integer physics-to-control ratio."""
        t_us = int(t_us)
        if t_us < self._t_us:
            raise ValueError(f"step_to({t_us}) is before the current sim time {self._t_us} us")
        n, rem = divmod(t_us - self._t_us, self.physics_period_us)
        if rem:
            raise ValueError(
                f"step_to({t_us}): {t_us - self._t_us} us is not a whole number of physics periods "
                f"({self.physics_period_us} us at {self.config.physics_hz} Hz); the control period must "
                "be a multiple of the physics period"
            )
        if n:
            self.step(n)

    def truth(self) -> TruthState:
        """Ground truth now (what ``hal().truth`` returns); the reference fields carry the home
        point, the geodetic origin of the NED frame."""
        s, c = self.state, self.config
        # every field given, so the C tuple constructor builds the same record as TruthState(...)
        return _new_record(TruthState, (self._t_us, s.position_ned, s.velocity_ned, self.dynamics.last_accel_ned,
                                        s.q_wxyz, s.rates_frd, c.home_lat_deg, c.home_lon_deg, c.home_alt_m))

    @property
    def on_ground(self) -> bool:
        return self.dynamics.on_ground

    # ---------------------------------------------------------------- internals
    def _slow_sensors(self, t: int) -> None:
        st = self.state
        if t % self.mag_period_us == 0:
            self._mag_src._sample = self.mag.sample(t, st.q_wxyz)
        if t % self.baro_period_us == 0:
            self._baro_src._sample = self.baro.sample(t, self.config.home_alt_m - st.position_ned[2])
        if t % self.gps_period_us == 0:
            self.gps.measure(t, st.position_ned, st.velocity_ned)
        if self.rangefinder is not None and t % self.rangefinder_period_us == 0:
            self._rng_src._sample = self.rangefinder.sample(t, st.position_ned[2], st.q_wxyz)
        if t % self.battery_period_us == 0:
            self._bat_src._sample = self.battery.sample(
                t, rotor_power_w(self.params, st.omega), self.battery_period_us / US_PER_S)  # type: ignore[arg-type]


def run_open_loop(
    sim: Simulator,
    command: Vec4 | Callable[[float], Vec4],
    duration_s: float,
    *,
    armed: bool = True,
    record_every_us: int | None = None,
) -> list[TruthState]:
    """Fly ``sim`` open loop for ``duration_s`` and return the truth trajectory.

    ``command`` is a fixed 4-tuple or a function of sim time in seconds, re-evaluated every
    physics step. Truth is recorded every ``record_every_us`` (default: every physics step),
    starting with the initial state."""
    dt_us = sim.physics_period_us
    every = record_every_us or dt_us
    if every % dt_us:
        raise ValueError("record_every_us must be a multiple of the physics period")
    n = int(round(duration_s * US_PER_S / dt_us))
    fixed = None if callable(command) else tuple(command)
    out = [sim.truth()]
    if fixed is not None:
        sim.set_motors(fixed, armed)  # type: ignore[arg-type]
    t0 = sim.time_us
    for _ in range(n):
        if fixed is None:
            sim.set_motors(command((sim.time_us) / US_PER_S), armed)  # type: ignore[operator]
        sim.step(1)
        if (sim.time_us - t0) % every == 0:
            out.append(sim.truth())
    return out
