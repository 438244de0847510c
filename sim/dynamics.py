"""The plant: a 6-DOF rigid-body quadcopter with four lagged rotors, and nothing else.

Pure physics. It imports nothing from ``mavfc`` and contains no controller: it takes per-motor
normalised thrust commands and returns the next state. The autopilot's own loops are what the
simulator exists to test, so none of them may hide in here (architecture-anchors section 14).

Conventions: world NED, body FRD, Hamilton quaternion ``(w, x, y, z)`` rotating body -> world.
The ground is the plane z = 0 (z > 0 is below ground).

Why plain floats and closures: one 17-state vehicle is far too small for numpy to pay off (a
numpy step is 15-30x slower, perf-anchors P3). The per-step code is therefore written as
closures over the constants (closure-cell lookups are as cheap as locals, attribute lookups are
not) with every vector spelled out as scalars.

Model
-----
* Motor command ``u`` in [0, 1] is normalised thrust. The ESC is thrust-linear, so the rotor
  speed set-point is ``omega_sp = omega_max * sqrt(u)`` and the steady thrust is ``u * T_max``.
  Rotor speed follows a first-order lag with separate up/down time constants, discretised
  exactly (``omega += (omega_sp - omega) * (1 - exp(-dt / tau))``); because ``omega_sp`` is held
  over a step the approach is monotonic, so the time constant cannot switch inside a step and
  the analytic solution is exact at any sub-step, which RK4 uses at its half step.
* Per rotor: thrust ``k omega^2`` along -z body; reaction (drag) torque
  ``moment_constant * thrust`` about z with the sign of the spin (CW rotor -> -z); rotor drag
  ``-|omega| * rotor_drag * v_perp`` (rotors_simulator's model, v_perp = body x-y part of the
  air-relative velocity). Roll/pitch moments from the rotor positions.
* Linear fuselage drag per body axis on the air-relative velocity; gravity; the gyroscopic
  (Euler) term ``omega x I omega`` for a diagonal inertia.
* Not modelled (documented simplifications): rotor inertia (spin-up reaction torque and rotor
  gyroscopic moments), rotor-drag moments (rotors lie in the body x-y plane, and the forces are
  equal for equal rotor speeds), rotors_simulator's tiny rolling moment, blade flapping, ground
  effect, battery-voltage-limited thrust.
* Ground contact at z = 0: touching or resting on the ground clamps z to 0, kills downward
  velocity, applies Coulomb friction to the horizontal velocity (and holds position exactly
  once it sticks, so a resting vehicle cannot drift), levels the attitude keeping the heading it
  had at the start of the step (the ground holds yaw too) and zeroes the body rates. Net upward
  thrust lifts the vehicle off on the next step. This is a landing skid, not a tipping model: a
  vehicle cannot flip on the ground.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterable
from typing import Protocol

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Vec4 = tuple[float, float, float, float]

INTEGRATORS = ("semi_implicit", "rk4")
# [assume] how fast the landing gear rocks a tilted touchdown level: 3 rad/s takes a 3.6 deg hover
# tilt (3 m/s of wind) out in 21 ms, which the IMU's 42 Hz filter passes most of.
LEVEL_RATE_RAD_S = 3.0
_sqrt, _log, _cos, _sin, _TWO_PI = math.sqrt, math.log, math.cos, math.sin, math.tau  # random.TWOPI


class PlantParams(Protocol):
    """What the plant reads from :class:`sim.vehicle.VehicleParams` (kept structural so this
    module does not need to import the loader)."""

    mass_kg: float
    ixx_kg_m2: float
    iyy_kg_m2: float
    izz_kg_m2: float
    drag_n_per_m_s: tuple[float, float, float]
    motor_constant: float
    moment_constant_m: float
    time_constant_up_s: float
    time_constant_down_s: float
    omega_max_rad_s: float
    rotor_drag_coefficient: float
    motor_x_m: tuple[float, float, float, float]
    motor_y_m: tuple[float, float, float, float]
    motor_yaw_sign: tuple[float, float, float, float]
    gravity_m_s2: float
    ground_friction: float
    gear_decel_m_s2: float


class QuadState:
    """The 17 states: position/velocity NED, attitude quaternion, body rates FRD, rotor speeds.

    A small mutable object of tuples: ``Dynamics.step`` replaces the tuples in place, which is
    cheaper than building a new object per step, and tuples keep each vector atomic (a reader
    never sees a half-updated vector).
    """

    __slots__ = ("position_ned", "velocity_ned", "q_wxyz", "rates_frd", "omega")

    def __init__(
        self,
        position_ned: Iterable[float] = (0.0, 0.0, 0.0),
        velocity_ned: Iterable[float] = (0.0, 0.0, 0.0),
        q_wxyz: Iterable[float] = (1.0, 0.0, 0.0, 0.0),
        rates_frd: Iterable[float] = (0.0, 0.0, 0.0),
        omega: Iterable[float] = (0.0, 0.0, 0.0, 0.0),
    ) -> None:
        px, py, pz = position_ned
        vx, vy, vz = velocity_ned
        qw, qx, qy, qz = q_wxyz
        wx, wy, wz = rates_frd
        o0, o1, o2, o3 = omega
        self.position_ned: Vec3 = (float(px), float(py), float(pz))
        self.velocity_ned: Vec3 = (float(vx), float(vy), float(vz))
        self.q_wxyz: Quat = (float(qw), float(qx), float(qy), float(qz))
        self.rates_frd: Vec3 = (float(wx), float(wy), float(wz))
        self.omega: Vec4 = (float(o0), float(o1), float(o2), float(o3))

    def copy(self) -> QuadState:
        return QuadState(self.position_ned, self.velocity_ned, self.q_wxyz, self.rates_frd, self.omega)

    def as_tuple(self) -> tuple[float, ...]:
        """All 17 states flat, for logging and bit-exact comparisons."""
        return self.position_ned + self.velocity_ned + self.q_wxyz + self.rates_frd + self.omega

    def __repr__(self) -> str:
        return (
            f"QuadState(position_ned={self.position_ned}, velocity_ned={self.velocity_ned}, "
            f"q_wxyz={self.q_wxyz}, rates_frd={self.rates_frd}, omega={self.omega})"
        )


class Wind:
    """Mean wind plus a seeded gust process, in NED (m/s, the velocity of the air).

    Gusts are a first-order Gauss-Markov process per axis (the first-order shaping filter of the
    Dryden model with a fixed correlation time ``tau = L / V``): stationary standard deviation
    ``gust_sigma_m_s`` and correlation time ``gust_tau_s``, discretised exactly, so the gust
    statistics do not depend on the step size. With zero sigma no random numbers are drawn.
    """

    def __init__(
        self,
        mean_ned: Vec3 = (0.0, 0.0, 0.0),
        gust_sigma_m_s: Vec3 | float = 0.0,
        gust_tau_s: float = 2.0,
        seed: int | str = 0,
    ) -> None:
        if isinstance(gust_sigma_m_s, (int, float)):
            gust_sigma_m_s = (float(gust_sigma_m_s),) * 3
        if gust_tau_s <= 0.0:
            raise ValueError("gust_tau_s must be > 0")
        self.mean_ned: Vec3 = tuple(float(v) for v in mean_ned)  # type: ignore[assignment]
        self.gust_sigma_m_s: Vec3 = tuple(float(v) for v in gust_sigma_m_s)  # type: ignore[assignment]
        self.gust_tau_s = float(gust_tau_s)
        self._seed = seed
        self._gusty = any(s > 0.0 for s in self.gust_sigma_m_s)
        self.reset()

    def reset(self) -> None:
        self._rng = random.Random(f"mavfc-sim:{self._seed}:wind")  # same naming as sim.sensors
        self._g = (0.0, 0.0, 0.0)
        self._dt = -1.0
        self._a = 0.0
        self._b = (0.0, 0.0, 0.0)
        self.value: Vec3 = self.mean_ned

    def step(self, dt: float) -> Vec3:
        """Advance the gust process by ``dt`` and return the wind velocity NED."""
        if not self._gusty:
            return self.mean_ned
        if dt != self._dt:
            self._dt = dt
            self._a = a = math.exp(-dt / self.gust_tau_s)
            k = math.sqrt(1.0 - a * a)
            self._b = (self.gust_sigma_m_s[0] * k, self.gust_sigma_m_s[1] * k, self.gust_sigma_m_s[2] * k)
        a, (b0, b1, b2), rng = self._a, self._b, self._rng
        # Three rng.gauss(0.0, 1.0) written out (every physics step): its Box-Muller pairs, its
        # cached second value in gauss_next, its mu + z * sigma = 0.0 + z (tested against gauss).
        rnd = rng.random
        z = rng.gauss_next  # type: ignore[attr-defined]  # random.Random's own cache, as gauss() keeps it
        if z is None:
            x2pi = rnd() * _TWO_PI
            g2rad = _sqrt(-2.0 * _log(1.0 - rnd()))
            n0 = _cos(x2pi) * g2rad
            n1 = _sin(x2pi) * g2rad
            x2pi = rnd() * _TWO_PI
            g2rad = _sqrt(-2.0 * _log(1.0 - rnd()))
            n2 = _cos(x2pi) * g2rad
            rng.gauss_next = _sin(x2pi) * g2rad  # type: ignore[attr-defined]
        else:
            n0 = z
            x2pi = rnd() * _TWO_PI
            g2rad = _sqrt(-2.0 * _log(1.0 - rnd()))
            n1 = _cos(x2pi) * g2rad
            n2 = _sin(x2pi) * g2rad
            rng.gauss_next = None  # type: ignore[attr-defined]
        g0, g1, g2 = self._g
        g0 = a * g0 + b0 * (0.0 + n0)
        g1 = a * g1 + b1 * (0.0 + n1)
        g2 = a * g2 + b2 * (0.0 + n2)
        self._g = (g0, g1, g2)
        m = self.mean_ned
        self.value = (m[0] + g0, m[1] + g1, m[2] + g2)
        return self.value


StepFn = Callable[..., object]  # (state, cmd, dt, wind): RK4's step, or the semi-implicit run
SemiImplicitRun = Callable[..., "tuple[Vec3, Vec3] | None"]


class Dynamics:
    """Advance a :class:`QuadState` by one fixed step under per-motor commands.

    ``integrator``: ``"rk4"`` (classic 4th order, the accurate reference) or ``"semi_implicit"``
    (symplectic Euler: velocities first, then positions and attitude from the new velocities;
    attitude by the exact exponential map of the new body rate; about 5x cheaper).

    After each step: ``last_accel_ned`` is the mean acceleration over the step as the state
    actually moved, *including* the ground reaction, so ``last_accel_ned - g`` is what an
    accelerometer feels (``specific_force_ned``) on the ground as in the air. ``on_ground`` says
    whether the ground constraint was active; ``last_thrust_n`` is the total rotor thrust.
    """

    def __init__(self, params: PlantParams, integrator: str = "rk4") -> None:
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        self.params = params
        self.integrator = integrator
        self.last_accel_ned: Vec3 = (0.0, 0.0, 0.0)
        self.on_ground = False
        self.last_thrust_n = 0.0
        self._g = float(params.gravity_m_s2)
        self._alpha_cache: tuple[float, float, float, float, float] = (-1.0, 0.0, 0.0, 0.0, 0.0)
        # the semi-implicit kernel also advances n steps in one call (``Simulator.step`` uses it)
        self._run: SemiImplicitRun | None = None if integrator == "rk4" else self._make_semi_implicit()
        self._step_fn: StepFn = self._make_rk4() if self._run is None else self._run

    # ---------------------------------------------------------------- public API
    def step(self, state: QuadState, motor_cmd: Vec4, dt: float,
             wind_ned: Vec3 = (0.0, 0.0, 0.0)) -> QuadState:
        """Advance ``state`` in place by ``dt`` seconds and return it.

        ``motor_cmd`` is per-motor normalised thrust (mixer order), clamped to [0, 1]; NaN -> 0.
        ``wind_ned`` is the air velocity, held over the step.
        """
        self._step_fn(state, motor_cmd, dt, wind_ned)
        return state

    @property
    def specific_force_ned(self) -> Vec3:
        """What an ideal accelerometer measures, in NED: acceleration minus gravity."""
        a = self.last_accel_ned
        return (a[0], a[1], a[2] - self._g)

    def motor_alphas(self, dt: float) -> tuple[float, float, float, float]:
        """Exact lag factors ``exp(-dt/tau)`` for (up, down, up at dt/2, down at dt/2), cached."""
        c = self._alpha_cache
        if c[0] != dt:
            p = self.params
            c = (dt,
                 math.exp(-dt / p.time_constant_up_s), math.exp(-dt / p.time_constant_down_s),
                 math.exp(-0.5 * dt / p.time_constant_up_s), math.exp(-0.5 * dt / p.time_constant_down_s))
            self._alpha_cache = c
        return c[1], c[2], c[3], c[4]

    def hover_state(self, position_ned: Vec3 = (0.0, 0.0, -1.0), yaw_rad: float = 0.0) -> QuadState:
        """A state in exact trim: level, at rest, every rotor at hover speed."""
        p = self.params
        w_h = math.sqrt(p.mass_kg * p.gravity_m_s2 / (4.0 * p.motor_constant))
        q = (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))
        return QuadState(position_ned, (0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0), (w_h, w_h, w_h, w_h))

    # ---------------------------------------------------------------- shared pieces
    def _constants(self) -> tuple[float, ...]:
        p = self.params
        return (
            1.0 / p.mass_kg, p.ixx_kg_m2, p.iyy_kg_m2, p.izz_kg_m2,
            p.drag_n_per_m_s[0], p.drag_n_per_m_s[1], p.drag_n_per_m_s[2],
            p.motor_constant, p.moment_constant_m, p.omega_max_rad_s, p.rotor_drag_coefficient,
            *p.motor_x_m, *p.motor_y_m, *p.motor_yaw_sign, p.gravity_m_s2, p.ground_friction,
        )

    def _make_ground(self) -> Callable[..., tuple[float, ...]]:
        """Ground constraint, applied after an integrator step that ended at or below z = 0
        while moving down (or resting). Returns the corrected (p, v, q, w) as 13 floats.

        The landing gear gives: the contact takes at most ``gear_decel_m_s2`` (50 m/s^2, 5 g) of
        speed a second off a descent, less what the weight adds back (a 0.7 m/s touchdown stops in
        17 ms, over about 6 mm of gear travel that is not modelled as height), rather than all of
        it in one physics step. Why: a stop within 1 ms is a 70 g impulse that
        the 250 Hz IMU, behind its 42 Hz filter, sees only in part (and clips at 16 g), so the
        estimator kept up to 0.3 m/s of the descent and its height sank 0.1-0.3 m through the
        ground after landing. At rest nothing changes (the contact then cancels one step of
        gravity, far below the limit)."""
        g = self._g
        mu = float(self.params.ground_friction)
        inv_m = 1.0 / self.params.mass_kg
        gear = float(getattr(self.params, "gear_decel_m_s2", math.inf))

        def ground(px: float, py: float, vx: float, vy: float, vz: float, qw: float, qx: float, qy: float,
                   qz: float, px0: float, py0: float, thrust: float, dt: float) -> tuple[float, ...]:
            # (qw, qx, qy, qz) is the attitude at the *start* of the step: the ground holds heading
            # as well as position, so yaw torque on a resting vehicle cannot creep it around.
            # Coulomb friction with the normal force the ground actually carries.
            normal_acc = g - thrust * inv_m
            dv = mu * normal_acc * dt if normal_acc > 0.0 else 0.0
            vh = math.sqrt(vx * vx + vy * vy)
            if vh <= dv:
                vx = vy = 0.0
                px, py = px0, py0  # stuck: hold position exactly (no creeping)
            elif dv > 0.0:
                s = (vh - dv) / vh
                vx *= s
                vy *= s
            wx = wy = wz = 0.0
            if qx != 0.0 or qy != 0.0:
                # A tilted touchdown rocks level about the horizontal axis that takes the body z axis
                # to the vertical, at up to LEVEL_RATE_RAD_S, with the body rate the gyro then reads.
                # (Snapped level in one step, the rotation was invisible to the IMU, so the estimate
                # kept the hover's tilt: after a landing in 3 m/s of wind it read 0.5 m/s^2 and slid.)
                r02 = 2.0 * (qx * qz + qw * qy)
                r12 = 2.0 * (qy * qz - qw * qx)
                r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
                sin_t = math.sqrt(r02 * r02 + r12 * r12)
                if sin_t < 1e-9:  # level but for rounding: as it is, heading kept
                    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
                    qw, qx, qy, qz = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
                else:
                    ux, uy = r12 / sin_t, -r02 / sin_t  # the world axis (horizontal): z_b x down
                    a = min(math.atan2(sin_t, r22), LEVEL_RATE_RAD_S * dt)
                    # the body rate of that rotation, R^T u a / dt
                    r00, r10 = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + qw * qz)
                    r01, r11 = 2.0 * (qx * qy - qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz)
                    k = a / dt
                    wx, wy, wz = (r00 * ux + r10 * uy) * k, (r01 * ux + r11 * uy) * k, (r02 * ux + r12 * uy) * k
                    c, sn = math.cos(0.5 * a), math.sin(0.5 * a)
                    ex, ey = ux * sn, uy * sn  # q <- (c, ex, ey, 0) (x) q
                    qw, qx, qy, qz = (c * qw - ex * qx - ey * qy, c * qx + ex * qw + ey * qz,
                                      c * qy - ex * qz + ey * qw, c * qz + ex * qy - ey * qx)
                    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
                    qw, qx, qy, qz = qw * n, qx * n, qy * n, qz * n
            dvz = gear * dt
            vz = vz - dvz if vz > dvz else 0.0  # the gear's give (see the docstring above)
            return (px, py, 0.0, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz)

        return ground

    # ---------------------------------------------------------------- semi-implicit Euler
    def _make_semi_implicit(self) -> SemiImplicitRun:
        """The semi-implicit kernel ``run(st, cmd, dt, wind, n=1, gust=None, alpha=-1.0, f, w)``:
        ``n`` steps under one held command, state in locals, written back once at the end (per-step
        attribute traffic and calls cost as much as half the arithmetic). ``gust`` (``Wind.step``),
        when given, gives the air velocity before every step instead of ``wind``. ``alpha >= 0``
        also runs the IMU DLPF on the body specific force ``f`` and rate ``w`` after every step with
        :meth:`sim.sensors.ImuModel.update_accel`'s operations in its order, returning ``(f, w)``.
        Every floating-point result is the one-step code's (command-only set-points and ``1/dt``
        hoisted); ``tests/sim/test_sim_sitl.py`` checks fused against one-step bit for bit."""
        (inv_m, ixx, iyy, izz, dxc, dyc, dzc, kf, km, omax, crd,
         x0, x1, x2, x3, y0, y1, y2, y3, s0, s1, s2, s3, g, _mu) = self._constants()
        ax_c, ay_c, az_c = (izz - iyy) / ixx, (ixx - izz) / iyy, (iyy - ixx) / izz
        inv_ix, inv_iy, inv_iz = 1.0 / ixx, 1.0 / iyy, 1.0 / izz
        kms0, kms1, kms2, kms3 = km * s0, km * s1, km * s2, km * s3
        sqrt, sin, cos = math.sqrt, math.sin, math.cos
        alphas = self.motor_alphas
        ground = self._make_ground()
        dyn = self
        cache = (math.nan, 0.0, 0.0, 0.0, 0.0)  # (dt, alphas): the method call only when dt changes
        zero3 = (0.0, 0.0, 0.0)

        def run(st: QuadState, cmd: Vec4, dt: float, wind: Vec3, n: int = 1,
                gust: Callable[[float], Vec3] | None = None, alpha: float = -1.0,
                f: Vec3 = zero3, w: Vec3 = zero3) -> tuple[Vec3, Vec3] | None:
            nonlocal cache
            if cache[0] != dt:
                cache = (dt, *alphas(dt))
            _, a_up, a_dn, h_up, h_dn = cache
            # rotor speed set-points: the command is held, so once per call
            u0, u1, u2, u3 = cmd
            sp0 = omax * sqrt(u0 if u0 < 1.0 else 1.0) if u0 > 0.0 else 0.0
            sp1 = omax * sqrt(u1 if u1 < 1.0 else 1.0) if u1 > 0.0 else 0.0
            sp2 = omax * sqrt(u2 if u2 < 1.0 else 1.0) if u2 > 0.0 else 0.0
            sp3 = omax * sqrt(u3 if u3 < 1.0 else 1.0) if u3 > 0.0 else 0.0
            o0, o1, o2, o3 = st.omega
            px, py, pz = st.position_ned
            vx, vy, vz = st.velocity_ned
            qw, qx, qy, qz = st.q_wxyz
            wx, wy, wz = st.rates_frd
            wnx, wny, wnz = wind
            filt = alpha >= 0.0
            f0, f1, f2 = f
            g0, g1, g2 = w
            inv_dt = 1.0 / dt
            on_ground = False
            thrust = vx0 = vy0 = vz0 = 0.0
            for _ in range(n):
                if gust is not None:
                    wnx, wny, wnz = gust(dt)
                # --- motors: exact first-order lag; forces use the mid-step speed (2nd order)
                d = o0 - sp0
                if d < 0.0:
                    m0 = sp0 + d * h_up
                    o0 = sp0 + d * a_up
                else:
                    m0 = sp0 + d * h_dn
                    o0 = sp0 + d * a_dn
                d = o1 - sp1
                if d < 0.0:
                    m1 = sp1 + d * h_up
                    o1 = sp1 + d * a_up
                else:
                    m1 = sp1 + d * h_dn
                    o1 = sp1 + d * a_dn
                d = o2 - sp2
                if d < 0.0:
                    m2 = sp2 + d * h_up
                    o2 = sp2 + d * a_up
                else:
                    m2 = sp2 + d * h_dn
                    o2 = sp2 + d * a_dn
                d = o3 - sp3
                if d < 0.0:
                    m3 = sp3 + d * h_up
                    o3 = sp3 + d * a_up
                else:
                    m3 = sp3 + d * h_dn
                    o3 = sp3 + d * a_dn
                t0, t1, t2, t3 = kf * m0 * m0, kf * m1 * m1, kf * m2 * m2, kf * m3 * m3
                thrust = t0 + t1 + t2 + t3
                tx = -(y0 * t0 + y1 * t1 + y2 * t2 + y3 * t3)
                ty = x0 * t0 + x1 * t1 + x2 * t2 + x3 * t3
                tz = kms0 * t0 + kms1 * t1 + kms2 * t2 + kms3 * t3
                cr = crd * (m0 + m1 + m2 + m3)
                # --- translational: air velocity in body, body forces, back to world
                # (each quaternion product once: the same values the one-step form computes twice)
                qxx, qyy, qzz = qx * qx, qy * qy, qz * qz
                qxy, qxz, qyz = qx * qy, qx * qz, qy * qz
                qwx, qwy, qwz = qw * qx, qw * qy, qw * qz
                r00 = 1.0 - 2.0 * (qyy + qzz)
                r01 = 2.0 * (qxy - qwz)
                r02 = 2.0 * (qxz + qwy)
                r10 = 2.0 * (qxy + qwz)
                r11 = 1.0 - 2.0 * (qxx + qzz)
                r12 = 2.0 * (qyz - qwx)
                r20 = 2.0 * (qxz - qwy)
                r21 = 2.0 * (qyz + qwx)
                r22 = 1.0 - 2.0 * (qxx + qyy)
                ex, ey, ez = vx - wnx, vy - wny, vz - wnz
                bx = r00 * ex + r10 * ey + r20 * ez
                by = r01 * ex + r11 * ey + r21 * ez
                bz = r02 * ex + r12 * ey + r22 * ez
                fx = -(cr + dxc) * bx
                fy = -(cr + dyc) * by
                fz = -thrust - dzc * bz
                vx0, vy0, vz0 = vx, vy, vz
                vx += (r00 * fx + r01 * fy + r02 * fz) * inv_m * dt
                vy += (r10 * fx + r11 * fy + r12 * fz) * inv_m * dt
                vz += ((r20 * fx + r21 * fy + r22 * fz) * inv_m + g) * dt
                # --- rotational: Euler's equations, then the exact rotation for the new rate
                wx, wy, wz = (wx + (tx * inv_ix - ax_c * wy * wz) * dt,
                              wy + (ty * inv_iy - ay_c * wz * wx) * dt,
                              wz + (tz * inv_iz - az_c * wx * wy) * dt)
                px0, py0 = px, py
                qw0, qx0, qy0, qz0 = qw, qx, qy, qz
                px += vx * dt
                py += vy * dt
                pz += vz * dt
                rn = sqrt(wx * wx + wy * wy + wz * wz)
                if rn > 1e-12:
                    half = 0.5 * rn * dt
                    c = cos(half)
                    s = sin(half) / rn
                    ex, ey, ez = wx * s, wy * s, wz * s
                    # (statements, not a 4-tuple: same values, no tuple built and unpacked)
                    nw = qw * c - qx * ex - qy * ey - qz * ez
                    nx = qw * ex + qx * c + qy * ez - qz * ey
                    ny = qw * ey - qx * ez + qy * c + qz * ex
                    qz = qw * ez + qx * ey - qy * ex + qz * c
                    qw, qx, qy = nw, nx, ny
                    inv = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
                    qw = qw * inv
                    qx = qx * inv
                    qy = qy * inv
                    qz = qz * inv
                if pz >= 0.0 and vz >= 0.0:
                    t_end = kf * (o0 * o0 + o1 * o1 + o2 * o2 + o3 * o3)
                    (px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz) = ground(
                        px, py, vx, vy, vz, qw0, qx0, qy0, qz0, px0, py0, t_end, dt)
                    on_ground = True
                else:
                    on_ground = False
                if filt:
                    # the IMU DLPF (ImuModel.update_accel): specific force = accel - g, into body
                    ax = (vx - vx0) * inv_dt
                    ay = (vy - vy0) * inv_dt
                    az = (vz - vz0) * inv_dt - g
                    # rotate_inv with the conjugate's negated parts folded into the differences:
                    # (-a)*b - (-c)*d is c*d - a*b exactly in IEEE arithmetic, so no negations
                    tx = 2.0 * (qz * ay - qy * az)
                    ty = 2.0 * (qx * az - qz * ax)
                    tz = 2.0 * (qy * ax - qx * ay)
                    f0 += alpha * (ax + qw * tx + (qz * ty - qy * tz) - f0)
                    f1 += alpha * (ay + qw * ty + (qx * tz - qz * tx) - f1)
                    f2 += alpha * (az + qw * tz + (qy * tx - qx * ty) - f2)
                    g0 += alpha * (wx - g0)
                    g1 += alpha * (wy - g1)
                    g2 += alpha * (wz - g2)
            st.position_ned = (px, py, pz)
            st.velocity_ned = (vx, vy, vz)
            st.q_wxyz = (qw, qx, qy, qz)
            st.rates_frd = (wx, wy, wz)
            st.omega = (o0, o1, o2, o3)
            if n > 0:
                dyn.on_ground = on_ground
                dyn.last_accel_ned = ((vx - vx0) * inv_dt, (vy - vy0) * inv_dt, (vz - vz0) * inv_dt)
                dyn.last_thrust_n = thrust
            return ((f0, f1, f2), (g0, g1, g2)) if filt else None

        return run

    # ---------------------------------------------------------------- RK4
    def _make_rk4(self) -> StepFn:
        (inv_m, ixx, iyy, izz, dxc, dyc, dzc, kf, km, omax, crd,
         x0, x1, x2, x3, y0, y1, y2, y3, s0, s1, s2, s3, g, _mu) = self._constants()
        ax_c, ay_c, az_c = (izz - iyy) / ixx, (ixx - izz) / iyy, (iyy - ixx) / izz
        inv_ix, inv_iy, inv_iz = 1.0 / ixx, 1.0 / iyy, 1.0 / izz
        kms0, kms1, kms2, kms3 = km * s0, km * s1, km * s2, km * s3
        sqrt = math.sqrt
        alphas = self.motor_alphas
        ground = self._make_ground()
        dyn = self

        def rotor_wrench(m0: float, m1: float, m2: float, m3: float) -> tuple[float, ...]:
            """(total thrust, roll/pitch/yaw angular accelerations from the rotors, rotor-drag gain)."""
            t0, t1, t2, t3 = kf * m0 * m0, kf * m1 * m1, kf * m2 * m2, kf * m3 * m3
            return (t0 + t1 + t2 + t3,
                    -(y0 * t0 + y1 * t1 + y2 * t2 + y3 * t3) * inv_ix,
                    (x0 * t0 + x1 * t1 + x2 * t2 + x3 * t3) * inv_iy,
                    (kms0 * t0 + kms1 * t1 + kms2 * t2 + kms3 * t3) * inv_iz,
                    crd * (m0 + m1 + m2 + m3))

        def deriv(vx: float, vy: float, vz: float, qw: float, qx: float, qy: float, qz: float,
                  wx: float, wy: float, wz: float, wrench: tuple[float, ...],
                  wnx: float, wny: float, wnz: float) -> tuple[float, ...]:
            thrust, ax_t, ay_t, az_t, cr = wrench
            r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
            r01 = 2.0 * (qx * qy - qw * qz)
            r02 = 2.0 * (qx * qz + qw * qy)
            r10 = 2.0 * (qx * qy + qw * qz)
            r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
            r12 = 2.0 * (qy * qz - qw * qx)
            r20 = 2.0 * (qx * qz - qw * qy)
            r21 = 2.0 * (qy * qz + qw * qx)
            r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
            ex, ey, ez = vx - wnx, vy - wny, vz - wnz
            bx = r00 * ex + r10 * ey + r20 * ez
            by = r01 * ex + r11 * ey + r21 * ez
            bz = r02 * ex + r12 * ey + r22 * ez
            fx = -(cr + dxc) * bx
            fy = -(cr + dyc) * by
            fz = -thrust - dzc * bz
            return (
                (r00 * fx + r01 * fy + r02 * fz) * inv_m,
                (r10 * fx + r11 * fy + r12 * fz) * inv_m,
                (r20 * fx + r21 * fy + r22 * fz) * inv_m + g,
                0.5 * (-qx * wx - qy * wy - qz * wz),
                0.5 * (qw * wx + qy * wz - qz * wy),
                0.5 * (qw * wy - qx * wz + qz * wx),
                0.5 * (qw * wz + qx * wy - qy * wx),
                ax_t - ax_c * wy * wz,
                ay_t - ay_c * wz * wx,
                az_t - az_c * wx * wy,
            )

        def step(st: QuadState, cmd: Vec4, dt: float, wind: Vec3) -> None:
            a_up, a_dn, h_up, h_dn = alphas(dt)
            o0, o1, o2, o3 = st.omega
            u0, u1, u2, u3 = cmd
            w_start = rotor_wrench(o0, o1, o2, o3)
            # motors: exact solution at dt/2 and dt (monotonic approach, so tau is fixed per step)
            sp = omax * sqrt(u0 if u0 < 1.0 else 1.0) if u0 > 0.0 else 0.0
            d = o0 - sp
            m0 = sp + d * (h_up if d < 0.0 else h_dn)
            o0 = sp + d * (a_up if d < 0.0 else a_dn)
            sp = omax * sqrt(u1 if u1 < 1.0 else 1.0) if u1 > 0.0 else 0.0
            d = o1 - sp
            m1 = sp + d * (h_up if d < 0.0 else h_dn)
            o1 = sp + d * (a_up if d < 0.0 else a_dn)
            sp = omax * sqrt(u2 if u2 < 1.0 else 1.0) if u2 > 0.0 else 0.0
            d = o2 - sp
            m2 = sp + d * (h_up if d < 0.0 else h_dn)
            o2 = sp + d * (a_up if d < 0.0 else a_dn)
            sp = omax * sqrt(u3 if u3 < 1.0 else 1.0) if u3 > 0.0 else 0.0
            d = o3 - sp
            m3 = sp + d * (h_up if d < 0.0 else h_dn)
            o3 = sp + d * (a_up if d < 0.0 else a_dn)
            w_mid = rotor_wrench(m0, m1, m2, m3)
            w_end = rotor_wrench(o0, o1, o2, o3)
            wnx, wny, wnz = wind

            px, py, pz = st.position_ned
            vx, vy, vz = st.velocity_ned
            qw, qx, qy, qz = st.q_wxyz
            wx, wy, wz = st.rates_frd
            h = 0.5 * dt
            k1 = deriv(vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, w_start, wnx, wny, wnz)
            v2x, v2y, v2z = vx + h * k1[0], vy + h * k1[1], vz + h * k1[2]
            k2 = deriv(v2x, v2y, v2z,
                       qw + h * k1[3], qx + h * k1[4], qy + h * k1[5], qz + h * k1[6],
                       wx + h * k1[7], wy + h * k1[8], wz + h * k1[9], w_mid, wnx, wny, wnz)
            v3x, v3y, v3z = vx + h * k2[0], vy + h * k2[1], vz + h * k2[2]
            k3 = deriv(v3x, v3y, v3z,
                       qw + h * k2[3], qx + h * k2[4], qy + h * k2[5], qz + h * k2[6],
                       wx + h * k2[7], wy + h * k2[8], wz + h * k2[9], w_mid, wnx, wny, wnz)
            v4x, v4y, v4z = vx + dt * k3[0], vy + dt * k3[1], vz + dt * k3[2]
            k4 = deriv(v4x, v4y, v4z,
                       qw + dt * k3[3], qx + dt * k3[4], qy + dt * k3[5], qz + dt * k3[6],
                       wx + dt * k3[7], wy + dt * k3[8], wz + dt * k3[9], w_end, wnx, wny, wnz)
            s = dt / 6.0
            px0, py0 = px, py
            qw0, qx0, qy0, qz0 = qw, qx, qy, qz
            px += s * (vx + 2.0 * (v2x + v3x) + v4x)
            py += s * (vy + 2.0 * (v2y + v3y) + v4y)
            pz += s * (vz + 2.0 * (v2z + v3z) + v4z)
            vx0, vy0, vz0 = vx, vy, vz
            vx += s * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
            vy += s * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
            vz += s * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
            qw += s * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
            qx += s * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
            qy += s * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
            qz += s * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
            wx += s * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7])
            wy += s * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8])
            wz += s * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9])
            inv = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
            if pz >= 0.0 and vz >= 0.0:
                (px, py, pz, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz) = ground(
                    px, py, vx, vy, vz, qw0, qx0, qy0, qz0, px0, py0, w_end[0], dt)
                dyn.on_ground = True
            else:
                dyn.on_ground = False
            st.position_ned = (px, py, pz)
            st.velocity_ned = (vx, vy, vz)
            st.q_wxyz = (qw, qx, qy, qz)
            st.rates_frd = (wx, wy, wz)
            st.omega = (o0, o1, o2, o3)
            inv_dt = 1.0 / dt
            dyn.last_accel_ned = ((vx - vx0) * inv_dt, (vy - vy0) * inv_dt, (vz - vz0) * inv_dt)
            dyn.last_thrust_n = w_mid[0]

        return step


def rotor_power_w(params: PlantParams, omega: Vec4) -> float:
    """Mechanical shaft power of the four rotors, sum of Q * omega (for the battery model)."""
    c = params.moment_constant_m * params.motor_constant
    o0, o1, o2, o3 = omega
    return c * (o0 * o0 * abs(o0) + o1 * o1 * abs(o1) + o2 * o2 * abs(o2) + o3 * o3 * abs(o3))
