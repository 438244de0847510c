r"""X-quadcopter mixer with attitude priority and saturation feedback.

Geometry (FRD body axes, seen from above; motor order = the paper's, clockwise from
front-left)::

                 front (+x)
          0 FL (CW)    1 FR (CCW)
                 \    /
                  +--+      -> +y (right)
                 /    \
          3 BL (CCW)   2 BR (CW)

    0 FL (+x, -y)  CW   -> reaction torque -z        1 FR (+x, +y)  CCW  -> reaction torque +z
    2 BR (-x, +y)  CW   -> reaction torque -z        3 BL (-x, -y)  CCW  -> reaction torque +z

Derivation of the signs. A rotor at ``r = (x, y, 0)`` pushes the body with ``F = (0, 0, -T)``
(up, i.e. -z in FRD). Its torque about the centre of mass is

    tau = r x F = (y * Fz - 0, 0 - x * Fz, 0) = (-y T, +x T, 0).

* Roll (+x torque, right side down) grows with thrust on rotors with ``y < 0``: the **left**
  motors FL and BL get ``+r``, the right ones ``-r``.
* Pitch (+y torque, nose up) grows with thrust on rotors with ``x > 0``: the **front** motors FL
  and FR get ``+p``.
* Yaw: a rotor spinning clockwise seen from above has its angular velocity along +z (down, in
  FRD); the air drags it back and the motor's reaction on the frame is along -z. So CW rotors
  (FL, BR) yaw the body nose-left and the CCW ones (FR, BL) nose-right: yaw+ (nose right)
  needs more thrust (hence more drag torque) on **FR and BL**.

Hence::

    m0 = T + r + p - y      (FL)
    m1 = T - r + p + y      (FR)
    m2 = T - r - p - y      (BR)
    m3 = T + r - p + y      (BL)

(The paper prints the same pattern with other signs because it uses other, unstated axes.)
Inputs are normalised: ``torque`` in [-1, 1] per axis (the rate controller's output), ``thrust``
in [0, 1]; outputs are normalised motor commands in ``[idle, 1]``.

Desaturation (attitude priority, after PX4's ``MultirotorMixer`` in air mode):

1. Roll and pitch first. Their differential spans ``2 (|r| + |p|)``. If it fits in
   ``[idle, 1]`` the collective is shifted (up or down) just enough to fit it; otherwise roll and
   pitch are scaled down together (direction kept) to the available span and the collective is
   centred.
2. Yaw last (lowest priority: ~1.5 rad/s^2 of authority on the reference airframe versus ~26 for
   roll/pitch). It gets only the head-room left at that collective and is reduced to fit; it never
   moves the collective and never reduces roll/pitch. Why not let yaw move the collective too:
   a hard yaw command would then sag or lift the vehicle, and yaw is the axis we can least afford
   to trade altitude for.
3. Flags, for the integrators' anti-windup: per axis, the sign of the command when it was not
   fully delivered; thrust +1 when the collective had to move down (top saturated: requested
   thrust not available), -1 when it had to move up (bottom saturated / below idle).

Disarmed gives all zeros (motors stopped), no flags. Non-finite inputs count as 0 (and are
flagged on nothing); NaN never reaches a motor.

Cost: ``mix`` ~0.65 us per call (timeit best-of-5, dev VM; ~0.7 us when desaturating).
"""

from __future__ import annotations

import math

from mavfc.frames import Vec3

__all__ = ["EFFECTIVENESS", "MIX_MATRIX", "Mixer", "ROTOR_POSITIONS_FRD", "ROTOR_SPIN"]

_H = math.sqrt(0.5)

#: Unit-length rotor directions from the centre of mass, FRD (multiply by the arm length).
ROTOR_POSITIONS_FRD: tuple[Vec3, Vec3, Vec3, Vec3] = (
    (_H, -_H, 0.0),   # 0 front-left
    (_H, _H, 0.0),    # 1 front-right
    (-_H, _H, 0.0),   # 2 back-right
    (-_H, -_H, 0.0),  # 3 back-left
)

#: Spin direction seen from above: +1 = clockwise (reaction torque on the frame -z), -1 = CCW.
ROTOR_SPIN: tuple[int, int, int, int] = (1, -1, 1, -1)

#: motor_i = sum_j MIX_MATRIX[i][j] * (roll, pitch, yaw, thrust)[j]  (before desaturation).
MIX_MATRIX: tuple[tuple[float, float, float, float], ...] = (
    (1.0, 1.0, -1.0, 1.0),
    (-1.0, 1.0, 1.0, 1.0),
    (-1.0, -1.0, -1.0, 1.0),
    (1.0, -1.0, 1.0, 1.0),
)

#: Sign of the body torque (roll, pitch, yaw) each motor's *extra* thrust produces, and its
#: collective contribution: rows = (roll, pitch, yaw, thrust), columns = motors 0..3. It is the
#: transpose of :data:`MIX_MATRIX` because the X layout is symmetric; physically roll ~ -y_i,
#: pitch ~ +x_i, yaw ~ -spin_i (see the module docstring).
EFFECTIVENESS: tuple[tuple[float, float, float, float], ...] = (
    (1.0, -1.0, -1.0, 1.0),   # roll  (+x torque): left motors
    (1.0, 1.0, -1.0, -1.0),   # pitch (+y torque): front motors
    (-1.0, 1.0, -1.0, 1.0),   # yaw   (+z torque): CCW motors
    (1.0, 1.0, 1.0, 1.0),     # collective thrust
)

_isfinite = math.isfinite
_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_NO_FLAGS = (0, 0, 0)


def _fin(v: float) -> float:
    return v if _isfinite(v) else 0.0


class Mixer:
    """Normalised torque + thrust -> four motor commands with attitude-priority desaturation."""

    __slots__ = ("_idle",)

    def __init__(self, idle_norm: float = 0.05) -> None:
        self._idle = 0.0
        self.set_idle(idle_norm)

    def set_idle(self, idle_norm: float) -> None:
        """Armed minimum motor command (keeps the props spinning), in [0, 1)."""
        v = float(idle_norm)
        if not 0.0 <= v < 1.0:
            raise ValueError(f"idle_norm must be in [0, 1), got {idle_norm!r}")
        self._idle = v

    @property
    def idle_norm(self) -> float:
        return self._idle

    def mix(self, torque: Vec3, thrust: float, armed: bool = True
            ) -> tuple[tuple[float, float, float, float], tuple[int, int, int], int]:
        if not armed:
            return _ZERO4, _NO_FLAGS, 0
        r, p, y = torque
        t = thrust
        if not _isfinite(r + p + y + t):
            r, p, y, t = _fin(r), _fin(p), _fin(y), _fin(t)
        idle = self._idle
        span = 1.0 - idle
        fr = fp = fy = 0
        # 1. roll/pitch: the differential is +-(|r| + |p|) around the collective
        # |r| + |p| without two builtin calls; only the sign of a zero can differ from abs(), and a
        # zero ``half`` reaches the motors only through ``idle + half`` / ``1 - half`` (the same)
        half = (r if r >= 0.0 else -r) + (p if p >= 0.0 else -p)
        if 2.0 * half > span:
            k = span / (2.0 * half)
            r *= k
            p *= k
            fr = 1 if r > 0.0 else -1 if r < 0.0 else 0
            fp = 1 if p > 0.0 else -1 if p < 0.0 else 0
            half = 0.5 * span
            c = idle + half
        else:
            lo = idle + half
            hi = 1.0 - half
            c = lo if t < lo else (hi if t > hi else t)
        ft = 1 if c < t else (-1 if c > t else 0)
        a = r + p   # m0 without T, yaw
        b = p - r   # m1 without T, yaw
        # m2 = c - a - y, m3 = c - b + y
        # 2. yaw with the head-room left: +y raises m1, m3 and lowers m0, m2
        if y > 0.0:
            # min() of the four head-rooms, unrolled (same first-minimum rule, no builtin call)
            ymax = 1.0 - (c + b)
            v = 1.0 - (c - b)
            if v < ymax:
                ymax = v
            v = (c + a) - idle
            if v < ymax:
                ymax = v
            v = (c - a) - idle
            if v < ymax:
                ymax = v
            if y > ymax:
                y = ymax if ymax > 0.0 else 0.0
                fy = 1
        elif y < 0.0:
            ymax = (c + b) - idle
            v = (c - b) - idle
            if v < ymax:
                ymax = v
            v = 1.0 - (c + a)
            if v < ymax:
                ymax = v
            v = 1.0 - (c - a)
            if v < ymax:
                ymax = v
            if -y > ymax:
                y = -ymax if ymax > 0.0 else 0.0
                fy = -1
        m0 = c + a - y
        m1 = c + b + y
        m2 = c - a - y
        m3 = c - b + y
        # float round-off guard: the algebra above keeps every motor within [idle, 1]
        m0 = idle if m0 < idle else (1.0 if m0 > 1.0 else m0)
        m1 = idle if m1 < idle else (1.0 if m1 > 1.0 else m1)
        m2 = idle if m2 < idle else (1.0 if m2 > 1.0 else m2)
        m3 = idle if m3 < idle else (1.0 if m3 > 1.0 else m3)
        return (m0, m1, m2, m3), (fr, fp, fy), ft


# ---------------------------------------------------------------------------- output stage
# The mix above is always computed in the paper's order (0 FL, 1 FR, 2 BR, 3 BL). Which output
# drives which rotor, and how an output maps to thrust, are the airframe's business: PX4 names
# them CA_ROTORn_PX/PY/KM (position, m, FRD; moment coefficient, > 0 for a CCW rotor) and
# THR_MDL_FAC (thrust = (1 - f) u + f u^2 of the output u). These two functions turn those
# parameters into the output stage; they never change the mix itself.

_QUADRANT = ((1, -1), (1, 1), (-1, 1), (-1, -1))  # mixer motors FL, FR, BR, BL: signs of (x, y)


def output_map(px: tuple[float, ...], py: tuple[float, ...], km: tuple[float, ...]) -> tuple[int, int, int, int]:
    """``out[i]`` = the output (CA_ROTOR index) that drives mixer motor ``i``.

    Only the quadrant of each rotor and the sign of its KM are used: the mix is the normalised X
    mix, so the arm lengths do not enter. Raises ValueError (with why) unless the rotors form an X
    with one rotor per quadrant spinning as the mixer assumes (FL and BR clockwise, KM < 0)."""
    if not len(px) == len(py) == len(km) == 4:
        raise ValueError("an X quadcopter needs exactly 4 rotors (CA_ROTOR_COUNT = 4)")
    out = [-1, -1, -1, -1]
    for n in range(4):
        x, y, k = px[n], py[n], km[n]
        if x == 0.0 or y == 0.0 or k == 0.0 or not all(map(math.isfinite, (x, y, k))):
            raise ValueError(f"rotor {n}: PX, PY and KM must be non-zero (an X frame), got {x}, {y}, {k}")
        i = _QUADRANT.index((1 if x > 0 else -1, 1 if y > 0 else -1))
        if out[i] >= 0:
            raise ValueError(f"rotors {out[i]} and {n} are both in the same quadrant")
        spin_cw = k < 0.0
        if spin_cw != (ROTOR_SPIN[i] == 1):
            raise ValueError(f"rotor {n} spins {'CW' if spin_cw else 'CCW'}, the mixer needs "
                             f"{'CW' if ROTOR_SPIN[i] == 1 else 'CCW'} there (FL and BR clockwise)")
        out[i] = n
    return out[0], out[1], out[2], out[3]


def thrust_to_output(thrust: float, fac: float) -> float:
    """The output ``u`` in [0, 1] that gives normalised ``thrust`` when thrust = (1-f) u + f u^2
    (PX4's THR_MDL_FAC; f = 0 is a thrust-linear ESC, f = 1 a thrust-quadratic one)."""
    if fac <= 0.0 or not thrust > 0.0:  # NaN ("no command") passes through unchanged
        return thrust
    a = 1.0 - fac
    u = (-a + math.sqrt(a * a + 4.0 * fac * thrust)) / (2.0 * fac)
    return u if u < 1.0 else 1.0


class OutputStage:
    """Mixer order -> output order, through the thrust curve: what ``pwm_out`` applies to
    ``actuator_motors`` just before the hardware."""

    __slots__ = ("out_map", "fac", "plain")

    def __init__(self, out_map: tuple[int, int, int, int] = (0, 1, 2, 3), fac: float = 0.0) -> None:
        if sorted(out_map) != [0, 1, 2, 3]:
            raise ValueError(f"the output map must be a permutation of 0..3, got {out_map}")
        if not 0.0 <= fac <= 1.0:
            raise ValueError(f"THR_MDL_FAC must be in [0, 1], got {fac}")
        self.out_map = tuple(out_map)
        self.fac = float(fac)
        self.plain = self.out_map == (0, 1, 2, 3) and self.fac == 0.0

    @classmethod
    def from_geometry(cls, px: tuple[float, ...], py: tuple[float, ...], km: tuple[float, ...],
                      fac: float = 0.0) -> OutputStage:
        """From PX4's CA_ROTORn_PX/PY/KM and THR_MDL_FAC; ValueError (why) if the X mix cannot fly it."""
        return cls(output_map(px, py, km), fac)

    def apply(self, motors: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        if self.plain:
            return motors
        out = [0.0, 0.0, 0.0, 0.0]
        fac = self.fac
        for i, n in enumerate(self.out_map):
            out[n] = thrust_to_output(motors[i], fac)
        return out[0], out[1], out[2], out[3]
