"""Mixer shell: ``actuator_controls`` -> per-motor normalised commands (``actuator_motors``).

Publishes the per-motor commands (``actuator_motors``) and what it could not deliver
(``control_allocator_status``), which the rate and altitude integrators use for anti-windup.
Disarmed it commands zero; armed it never goes below ``MOT_IDLE`` so the props keep spinning.

It does not touch the HAL motor output: :mod:`mavfc.modules.pwm_out` is its one owner (pulse
limits, disarmed pulse, motor test; see there for why the two are split). The mixer stays pure
control allocation in normalised units.
"""

from __future__ import annotations

from mavfc.lib.mixer import Mixer
from mavfc.modules.base import Module, ModuleContext
from mavfc.msgs import ActuatorMotors, ControlAllocatorStatus, new_record
from mavfc.params import Param


class MixerModule(Module):
    NAME = "mixer"
    TRIGGER = "actuator_controls"
    SUBSCRIBES = ("vehicle_control_mode",)
    PUBLISHES = ("actuator_motors", "control_allocator_status")
    PARAMS = (Param("MOT_IDLE", 0.05, 0.0, 0.3, unit="norm", description="Motor idle thrust when armed"),)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._ctl_sub = self.sub("actuator_controls")
        self._mode_sub = self.sub("vehicle_control_mode")
        self._mode_t = self._mode_sub.live  # gyro-rate path: an attribute read, not a call
        self._ctl_t, self._ctl_seen = self._ctl_sub.live, 0  # the trigger, and the generation last handled
        self._motors_pub = self.pub("actuator_motors")
        self._status_pub = self.pub("control_allocator_status")
        self._mixer = Mixer()
        self._mix = self._mixer.mix  # bound once: the gyro-rate path makes one call into the mixer
        self._last_sat: tuple[int, int, int] | None = None  # None: nothing published yet
        self._last_thr_sat = 0

    def on_params(self) -> None:
        self._mixer = Mixer(idle_norm=self.p("MOT_IDLE"))
        self._mix = self._mixer.mix

    def run(self) -> None:
        top = self._ctl_t  # Subscription.update() inlined: new since the last run?
        g = top.generation
        if g == self._ctl_seen:
            return
        self._ctl_seen = g
        c = top.last
        mode = self._mode_t.last
        armed = mode is not None and mode.armed
        motors, sat, thr_sat = self._mix(c.torque_frd_norm, c.thrust_norm, armed)
        now = c.timestamp_us
        t = c.timestamp_sample_us
        self._motors_pub.publish(new_record(ActuatorMotors, (now, t, motors, armed)))
        if sat != self._last_sat or thr_sat != self._last_thr_sat:  # last-value topic: consumers
            self._last_sat = sat  # read latest(), so publishing only changes saves a message per tick
            self._last_thr_sat = thr_sat
            self._status_pub.publish(ControlAllocatorStatus(now, t, sat, thr_sat))
