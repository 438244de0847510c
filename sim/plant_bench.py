"""Speed and accuracy of the plant and sensor models (``python -m sim.plant_bench``).

Not part of the hot path and not run by the tests (timings on a shared VM vary by +-40 %,
perf-anchors preamble); the tests import :func:`manoeuvre_command` and :func:`fly` so that the
accuracy test and this report use the same manoeuvre. Targets (perf-anchors P1, P2, P6, A17):
<= ~5 us per semi-implicit step, <= ~25 us per RK4 step at dt = 1 ms, <= ~8 us per IMU sample.
"""

from __future__ import annotations

import math
import statistics
import timeit
from collections.abc import Callable

from .dynamics import Dynamics, QuadState
from .sitl import Simulator, SimulatorConfig
from .vehicle import VehicleParams, load_vehicle

Vec4 = tuple[float, float, float, float]


def manoeuvre_command(params: VehicleParams) -> Callable[[float], Vec4]:
    """2 s open-loop asymmetric-throttle manoeuvre (climb, roll, pitch and yaw at once, then a
    different mix); it covers about 3.1 m from hover trim, like perf-anchors P6's 2.9 m."""
    uh, a = params.hover_thrust_norm, 0.02
    first = (uh * (1.05 + a), uh * 1.05, uh * (1.05 - a), uh * 1.05)
    second = (uh * (1.0 - a / 2), uh * 1.03, uh * (1.0 + a / 2), uh * 1.0)

    def cmd(t: float) -> Vec4:
        return first if t < 1.0 else second

    return cmd


def fly(params: VehicleParams, integrator: str, dt: float, duration_s: float = 2.0,
        command: Callable[[float], Vec4] | None = None) -> QuadState:
    """Integrate the manoeuvre from hover trim at z = -10 m and return the final state."""
    cmd = command or manoeuvre_command(params)
    dyn = Dynamics(params, integrator)
    st = dyn.hover_state((0.0, 0.0, -10.0))
    for k in range(int(round(duration_s / dt))):
        dyn.step(st, cmd(k * dt), dt)
    return st


def integration_errors(params: VehicleParams | None = None) -> dict[str, dict[str, float]]:
    """Error of each integrator at dt = 1 ms against RK4 at 0.1 ms after the 2 s manoeuvre."""
    p = params or load_vehicle()
    ref = fly(p, "rk4", 1e-4)
    travelled = math.dist(ref.position_ned, (0.0, 0.0, -10.0))
    out: dict[str, dict[str, float]] = {}
    for integ in ("rk4", "semi_implicit"):
        s = fly(p, integ, 1e-3)
        out[integ] = {
            "position_m": math.dist(s.position_ned, ref.position_ned),
            "velocity_m_s": math.dist(s.velocity_ned, ref.velocity_ned),
            "attitude_rad": 2.0 * math.asin(min(1.0, math.dist(s.q_wxyz, ref.q_wxyz) / 2.0)),
            "travelled_m": travelled,
        }
    return out


def _median_us(fn: Callable[[], object], number: int, rounds: int) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=rounds)) / number * 1e6


def step_cost_us(integrator: str, number: int = 20000, rounds: int = 7) -> float:
    """Median wall time of one ``Dynamics.step`` at dt = 1 ms (hover with a small asymmetry)."""
    p = load_vehicle()
    dyn = Dynamics(p, integrator)
    st = dyn.hover_state((0.0, 0.0, -1000.0))
    u = p.hover_thrust_norm
    cmd = (u * 1.001, u, u * 0.999, u)
    step = dyn.step

    def one() -> None:
        step(st, cmd, 0.001)

    return _median_us(one, number, rounds)


def sim_step_cost_us(integrator: str, imu_hz: int = 1000, steps: int = 20000, rounds: int = 5,
                     per_call: int | None = None) -> float:
    """Median wall time per physics step of ``Simulator.step`` (plant + wind + all sensors).

    ``per_call`` steps per ``step`` call, as a lockstep SIL calls it once per control tick (4 at
    250 Hz control over 1 kHz physics, 1 at 1 kHz); None: all ``steps`` in one call."""
    times = []
    for _ in range(rounds):
        sim = Simulator(SimulatorConfig(integrator=integrator, imu_hz=imu_hz, seed=1))
        sim.reset((0.0, 0.0, -1000.0), rotor_speed_rad_s=sim.params.hover_omega_rad_s)
        u = sim.params.hover_thrust_norm
        sim.set_motors((u, u, u, u), True)
        k = per_call or steps
        calls = max(1, steps // k)

        def run(s: Simulator = sim, k: int = k, calls: int = calls) -> None:
            step = s.step
            for _ in range(calls):
                step(k)

        times.append(timeit.timeit(run, number=1) / (k * calls) * 1e6)
    return statistics.median(times)


def imu_sample_cost_us(number: int = 20000, rounds: int = 7) -> float:
    """Median wall time of one noisy IMU sample (bias + 6 Gaussians + range check + record)."""
    sim = Simulator(SimulatorConfig(seed=1))
    imu = sim.imu
    return _median_us(lambda: imu.sample(1000), number, rounds)


def main() -> None:
    for integ in ("semi_implicit", "rk4"):
        print(f"Dynamics.step {integ:>13}: {step_cost_us(integ):6.2f} us   "
              f"Simulator.step (IMU 1 kHz, all sensors): {sim_step_cost_us(integ):6.2f} us")
    for imu_hz, k in ((250, 4), (1000, 1)):
        print(f"Simulator.step({k}) per physics step, semi_implicit, IMU {imu_hz} Hz (a SIL tick at "
              f"{1000 // k} Hz control): {sim_step_cost_us('semi_implicit', imu_hz, per_call=k):6.2f} us")
    print(f"IMU sample: {imu_sample_cost_us():.2f} us")
    for integ, e in integration_errors().items():
        print(f"{integ:>13} @1 ms vs RK4 @0.1 ms over {e['travelled_m']:.2f} m: "
              f"position {e['position_m']:.3e} m, velocity {e['velocity_m_s']:.3e} m/s, "
              f"attitude {e['attitude_rad']:.3e} rad")


if __name__ == "__main__":
    main()
