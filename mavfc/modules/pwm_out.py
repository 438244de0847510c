"""PWM output: the one module that owns the motor output (``hal.motors``), its per-channel pulse
limits and the motor test.

Why a module of its own and not the mixer (PX4 splits them the same way: control allocator vs
``pwm_out``): the mixer is pure control maths in normalised units and runs only when the control
chain runs; the output has hardware concerns the mixer must not know about (pulse widths per
ESC, the disarmed pulse) and a duty the control chain cannot guarantee: a motor test runs while
disarmed and must stop on its timeout even if the IMU, and with it the whole chain, has stopped.
So this module is *scheduled* at the inner-loop rate (``IMU_RATE_HZ``) and is last in the stack:
within a tick it runs after the IMU pass that made this tick's ``actuator_motors``, so flying
adds no latency, and its own clock check ends a motor test on time whatever else happens.

TRIGGER: none (scheduled at ``IMU_RATE_HZ``)
SUBSCRIBES: actuator_motors (what to output), vehicle_status (armed), vehicle_command_accepted
    (MOTOR_TEST / ACTUATOR_TEST, already decided by the commander)
PUBLISHES: statustext (motor test start / stop / refusal, bad pulse limits, and a critical one
    when armed with no new motor commands for 0.2 s: the ESCs then hold the last command, which
    the commander's failsafes, not this module, must resolve)
PARAMS: PWM_MAIN_MIN1..4, PWM_MAIN_MAX1..4, PWM_MAIN_DIS1..4 (PX4 names, microseconds, per motor
    in mixer order), pushed to the output with ``set_pulse_limits`` when it has one (the PCA9685;
    the simulator's output is normalised and has no pulses); the output stage CA_ROTOR_COUNT,
    CA_ROTOR0..3_PX/PY/KM, THR_MDL_FAC (PX4's control-allocation names): which output drives which
    rotor and the ESC's thrust curve (:class:`mavfc.lib.mixer.OutputStage`), applied to the flight
    commands only. The defaults (the paper's order, linear) change nothing; HIL towards a simulator
    in PX4's motor order sets them. A geometry the X mix cannot fly is refused: the stage in use
    stays and ``geometry_error`` says why. (On the Pi, ``[pwm] channels`` already maps motors to
    PCA9685 channels.)

Motor test (acted on only when the commander accepted it, and never while armed):
``MOTOR_TEST`` param1 = motor 1..4, param2 = throttle type (0 percent, 1 PWM microseconds),
param3 = value, param4 = timeout s; ``ACTUATOR_TEST`` param1 = value in [-1, 1] (NaN or < 0 =
stop: these motors are not reversible), param2 = timeout s, param5 = output function (101 =
motor 1 ... 104 = motor 4). Timeouts are capped at 3 s, as PX4 does; GCSs resend to keep a test
going. Arming stops every test at once. The other motors stay at their disarmed pulse. One motor
per command: MOTOR_TEST's motor count and order (param5, param6) are not used.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from mavfc.hal.config import PwmConfig
from mavfc.lib.mixer import OutputStage
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.imu import IMU_RATE
from mavfc.msgs import CommandId, VehicleCommandAccepted
from mavfc.params import Param

N_MOTORS = 4
MAX_TEST_S = 3.0
ACTUATOR_FUNCTION_MOTOR1 = 101
THROTTLE_PERCENT, THROTTLE_PWM = 0, 1
STALE_US = 200_000  # armed and no new actuator_motors for this long: tell the pilot


#: The output stage's parameters (PX4 names); :func:`output_stage` builds the stage from them.
OUTPUT_PARAMS = (
    Param("CA_ROTOR_COUNT", 4, 4, 4, "int", "", "Number of rotors (an X quadcopter: 4)"),
    Param("THR_MDL_FAC", 0.0, 0.0, 1.0, unit="", description="Thrust curve of the output: thrust = "
          "(1-f) u + f u^2 (0: thrust-linear ESC, as our plant and jMAVSim; 1: thrust quadratic)"),
    *(Param(f"CA_ROTOR{n}_{axis}", v, -10.0, 10.0, unit=u, description=d)
      for n, (px, py, km) in enumerate(((0.127, -0.127, -0.016), (0.127, 0.127, 0.016),
                                          (-0.127, 0.127, -0.016), (-0.127, -0.127, 0.016)))
      for axis, v, u, d in (("PX", px, "m", f"Rotor {n} position, forward (FRD x)"),
                            ("PY", py, "m", f"Rotor {n} position, right (FRD y)"),
                            ("KM", km, "m", f"Rotor {n} moment coefficient: > 0 CCW, < 0 CW (seen "
                             "from above)"))),
)


def output_stage(p: Callable[[str], float]) -> OutputStage:
    """The stage the parameters describe (``p`` reads a parameter); ValueError says why not."""
    geo = [tuple(float(p(f"CA_ROTOR{n}_{a}")) for n in range(4)) for a in ("PX", "PY", "KM")]
    return OutputStage.from_geometry(geo[0], geo[1], geo[2], float(p("THR_MDL_FAC")))


def _limit_params() -> tuple[Param, ...]:
    out = []
    for i in range(1, N_MOTORS + 1):
        out += [Param(f"PWM_MAIN_MIN{i}", 1000, 800, 1400, "int", "us", f"Motor {i}: pulse at zero thrust (armed)"),
                Param(f"PWM_MAIN_MAX{i}", 2000, 1600, 2200, "int", "us", f"Motor {i}: pulse at full thrust"),
                Param(f"PWM_MAIN_DIS{i}", 900, 0, 2200, "int", "us",
                      f"Motor {i}: pulse when disarmed (0 = no pulse)")]
    return tuple(out)


def pwm_param_overrides(pwm: PwmConfig) -> dict[str, float]:
    """The PWM_MAIN_* values a hardware config's ``[pwm]`` table implies (for the app to apply as
    parameter defaults)."""
    out: dict[str, float] = {}
    for i in range(1, N_MOTORS + 1):
        out[f"PWM_MAIN_MIN{i}"] = pwm.min_us
        out[f"PWM_MAIN_MAX{i}"] = pwm.max_us
        out[f"PWM_MAIN_DIS{i}"] = pwm.disarmed_us
    return out


class PwmOutModule(Module):
    NAME = "pwm_out"
    TRIGGER = None
    RATE_PARAM = "IMU_RATE_HZ"
    SUBSCRIBES = ("actuator_motors", "vehicle_status", "vehicle_command_accepted")
    PUBLISHES = ("statustext",)
    PARAMS = (IMU_RATE, *_limit_params(), *OUTPUT_PARAMS)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._motors_sub = self.sub("actuator_motors")
        self._status_sub = self.sub("vehicle_status")
        self._cmd_sub = self.sub("vehicle_command_accepted")
        self._out = self.hal.motors
        self._tests: dict[int, tuple[float, int]] = {}  # motor index -> (thrust_norm, end_us)
        self._limits: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]] | None = None
        self._stale = False
        self._stage = OutputStage()
        self.geometry_error = ""

    def _text(self, severity: int, text: str) -> None:
        self.say(severity, text[:50])

    def on_params(self) -> None:
        p = self.p
        try:
            self._stage = output_stage(p)
            self.geometry_error = ""
        except ValueError as exc:
            self.geometry_error = str(exc)  # keep the stage the vehicle flies with
        lo = tuple(float(p(f"PWM_MAIN_MIN{i}")) for i in range(1, N_MOTORS + 1))
        hi = tuple(float(p(f"PWM_MAIN_MAX{i}")) for i in range(1, N_MOTORS + 1))
        dis = tuple(float(p(f"PWM_MAIN_DIS{i}")) for i in range(1, N_MOTORS + 1))
        if (lo, hi, dis) == self._limits:
            return
        setter = getattr(self._out, "set_pulse_limits", None)
        if setter is not None:
            try:
                setter(lo, hi, dis)
            except ValueError as exc:  # the output keeps its previous limits
                self._text(3, f"PWM limits refused: {exc}")
                return
        self._limits = (lo, hi, dis)

    # ------------------------------------------------------------------ motor test
    def _start_test(self, motor: int, u: float, timeout_s: float, now: int) -> None:
        if not 0 <= motor < N_MOTORS:
            self._text(4, f"motor test: no motor {motor + 1}")
            return
        if not (math.isfinite(u) and math.isfinite(timeout_s)) or timeout_s <= 0.0 or u < 0.0:
            if self._tests.pop(motor, None) is not None:
                self._text(6, f"motor test: motor {motor + 1} stopped")
            return
        u = min(1.0, u)
        end = now + int(min(timeout_s, MAX_TEST_S) * 1e6)
        if motor not in self._tests:
            self._text(6, f"motor test: motor {motor + 1} at {u * 100:.0f}%")
        self._tests[motor] = (u, end)

    def _on_command(self, c: VehicleCommandAccepted, now: int, armed: bool) -> None:
        if c.command not in (CommandId.MOTOR_TEST, CommandId.ACTUATOR_TEST):
            return
        if armed:
            self._text(4, "motor test refused: armed")
            return
        if c.command == CommandId.MOTOR_TEST:
            if not math.isfinite(c.param1):
                return
            motor = int(c.param1) - 1
            if c.param2 == THROTTLE_PWM and self._limits is not None and 0 <= motor < N_MOTORS:
                lo, hi = self._limits[0][motor], self._limits[1][motor]
                u = (c.param3 - lo) / (hi - lo)
            elif c.param2 == THROTTLE_PERCENT:
                u = c.param3 / 100.0
            else:
                self._text(4, "motor test: throttle type unsupported")
                return
            self._start_test(motor, max(0.0, u) if math.isfinite(u) else u, c.param4, now)
        else:
            if not math.isfinite(c.param5):
                return
            motor = int(c.param5) - ACTUATOR_FUNCTION_MOTOR1
            u = c.param1 if math.isfinite(c.param1) else -1.0  # NaN = stop
            self._start_test(motor, u, c.param2, now)

    @property
    def testing(self) -> dict[int, tuple[float, int]]:
        return dict(self._tests)

    # ------------------------------------------------------------------ output
    def run(self) -> None:
        now = self.clock.now_us()
        st = self._status_sub.latest()
        m = self._motors_sub.latest()
        armed = (st is not None and st.armed) or (m is not None and m.armed)
        for c in self._cmd_sub.drain():
            self._on_command(c, now, armed)
        tests = self._tests
        if tests:
            if armed:
                tests.clear()
                self._text(4, "motor test stopped: armed")
            else:
                for k in [k for k, (_, end) in tests.items() if now >= end]:
                    del tests[k]
                    self._text(6, f"motor test: motor {k + 1} done")
        out = self._out
        if out is None:
            return
        if tests:
            out.write(tuple(tests[i][0] if i in tests else math.nan for i in range(N_MOTORS)), True)
        elif m is not None:
            out.write(self._stage.apply(m.control) if m.armed else m.control, m.armed)
            if m.armed and now - m.timestamp_us > STALE_US:
                if not self._stale:  # the chain stopped (IMU lost?): the ESCs hold the last command
                    self._stale = True
                    self._text(2, f"pwm_out: no motor commands for {STALE_US // 1000} ms")
            else:
                self._stale = False
        else:
            out.write((0.0, 0.0, 0.0, 0.0), False)
