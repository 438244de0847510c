"""Mixer shell: ``actuator_controls`` -> per-motor commands on the HAL motor output.

Publishes what it sent (``actuator_motors``) and what it could not deliver
(``control_allocator_status``), which the rate and altitude integrators use for anti-windup.
Disarmed it commands zero; armed it never goes below ``MOT_IDLE`` so the props keep spinning.

The output stage follows PX4's control-allocation parameters: ``CA_ROTORn_PX/PY/KM`` say which
output drives which rotor (:func:`mavfc.lib.mixer.output_map`; the defaults are the paper's order,
0 FL, 1 FR, 2 BR, 3 BL, the identity) and ``THR_MDL_FAC`` the ESC's thrust curve. The HAL gets the
outputs in output order; ``actuator_motors`` keeps the mixer order. A geometry the X mix cannot
fly (two rotors in one quadrant, a wrong spin) is refused: the previous map stays, and
``geometry_error`` says why.
"""

from __future__ import annotations

from collections.abc import Callable

from mavfc.lib.mixer import Mixer, OutputStage
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import ActuatorMotors, ControlAllocatorStatus
from mavfc.params import Param

#: The output stage's parameters (PX4 names). Declared by the module that owns the HAL motor
#: output; :func:`output_stage` builds the stage from them.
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


class MixerModule(Module):
    NAME = "mixer"
    TRIGGER = "actuator_controls"
    SUBSCRIBES = ("vehicle_control_mode",)
    PUBLISHES = ("actuator_motors", "control_allocator_status")
    PARAMS = (Param("MOT_IDLE", 0.05, 0.0, 0.3, unit="norm", description="Motor idle thrust when armed"),
              *OUTPUT_PARAMS)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._ctl_sub = self.sub("actuator_controls")
        self._mode_sub = self.sub("vehicle_control_mode")
        self._motors_pub = self.pub("actuator_motors")
        self._status_pub = self.pub("control_allocator_status")
        self._mixer = Mixer()
        self._out = self.hal.motors
        self._last_sat: tuple[object, object] | None = None
        self._stage = OutputStage()
        self.geometry_error = ""

    def on_params(self) -> None:
        self._mixer = Mixer(idle_norm=self.p("MOT_IDLE"))
        try:
            self._stage = output_stage(self.p)
            self.geometry_error = ""
        except ValueError as exc:
            self.geometry_error = str(exc)  # keep the stage the vehicle flies with

    def outputs(self, motors: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        """Mixer order -> output order, through the thrust curve."""
        return self._stage.apply(motors)

    def run(self) -> None:
        c = self._ctl_sub.update()
        if c is None:
            return
        mode = self._mode_sub.latest()
        armed = mode is not None and mode.armed
        motors, sat, thr_sat = self._mixer.mix(c.torque_frd_norm, c.thrust_norm, armed)
        if self._out is not None:
            self._out.write(self.outputs(motors) if armed else motors, armed)
        now = c.timestamp_us
        t = c.timestamp_sample_us
        self._motors_pub.publish(ActuatorMotors(now, t, motors, armed))
        if (sat, thr_sat) != self._last_sat:  # last-value topic: consumers read latest(), so
            self._last_sat = (sat, thr_sat)  # publishing only changes saves a message per tick
            self._status_pub.publish(ControlAllocatorStatus(now, t, sat, thr_sat))
