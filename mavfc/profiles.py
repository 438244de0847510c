"""Named gain sets. ``default`` is the declared defaults (ours); ``paper`` is the reference paper's
cascade and gains on our physics.

Unit conversion for ``paper``: the paper's PID outputs are rotor speeds (rad/s) added to each motor
(m_i = T +- r +- p +- y). Ours are normalised thrusts per motor, u = thrust / T_max, with
T = k w^2. Linearised about hover, du = 2 w_hover dw / w_max^2 = 2 * 655.9 / 838^2 = 1.868e-3 per
rad/s (ardrone rotors: k = 8.54858e-6 N/(rad/s)^2, w_max = 838 rad/s, 1.5 kg). Both mixers put the
full axis command on every motor with a +-1 sign, so each rate and altitude gain is multiplied by
1.868e-3. The angle loop (rad/s per rad) needs no conversion. The paper does not give the unit of
its position loop's output; we read it as degrees of tilt per metre (radians would command 15 rad
of tilt for one metre of error), stored as ``PAP_XY_*`` in deg/m. The altitude law keeps the hover
thrust as feed-forward (the paper's base rotor speed).
"""

from __future__ import annotations

from mavfc.params import register_profile

W_TO_NORM = 2.0 * 655.9 / 838.0**2  # 1.868e-3 normalised thrust per rad/s of rotor speed

PAPER: dict[str, float] = {
    "MC_ROLLRATE_P": 15.0 * W_TO_NORM, "MC_ROLLRATE_I": 0.1 * W_TO_NORM, "MC_ROLLRATE_D": 0.05 * W_TO_NORM,
    "MC_PITCHRATE_P": 15.0 * W_TO_NORM, "MC_PITCHRATE_I": 0.1 * W_TO_NORM, "MC_PITCHRATE_D": 0.05 * W_TO_NORM,
    "MC_YAWRATE_P": 4.5 * W_TO_NORM, "MC_YAWRATE_I": 0.0, "MC_YAWRATE_D": 0.0,
    "MC_ATT_CTRL": 0,  # Euler-angle P, as the paper
    "MC_ROLL_P": 2.5, "MC_PITCH_P": 2.5, "MC_YAW_P": 0.0,  # the paper controls yaw rate only
    "MPC_POS_CTRL": 0, "MPC_ALT_CTRL": 0,
    "PAP_XY_P": 15.0, "PAP_XY_I": 0.0, "PAP_XY_D": 4.0,
    "PAP_Z_P": 1000.0 * W_TO_NORM, "PAP_Z_I": 3.5 * W_TO_NORM, "PAP_Z_D": 300.0 * W_TO_NORM,
}

register_profile("paper", PAPER)
