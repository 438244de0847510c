"""The error-state Kalman filter's state, declared in one place: the base of
:class:`~mavfc.lib.eskf_range.EskfRange` -> :class:`~mavfc.lib.eskf_aids.EskfAids` ->
:class:`~mavfc.lib.eskf.Eskf`, and the tuning (:class:`EskfConfig`).

Why a declared base instead of mixins that use attributes another class creates: the filter is a
compiled kernel (``mavfc/kernels.py``), and mypyc lays a class out as a C struct from its declared
attributes and resolves each method call through one inheritance chain. The aids' and range's
methods call the update machinery that :class:`~mavfc.lib.eskf.Eskf` implements; the stubs below
declare it. Nothing here is run on its own."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mavfc.lib.eskf_math import Quat, Vec3

Row = tuple[tuple[int, float], ...]  # a sparse measurement row: (state index, coefficient)


@dataclass
class EskfConfig:
    """Tuning (the module copies the ``EKF2_*`` parameters here). Noise values are 1-sigma;
    process noises are densities."""

    gyro_noise: float = 5e-4  # rad/s/sqrt(Hz): gyro white noise (+ model error)
    accel_noise: float = 0.005  # m/s^2/sqrt(Hz): accelerometer white noise (+ DLPF lag, vibration), horizontal
    accel_noise_z: float = 0.005  # the same, vertical (sets how far the height trusts the IMU over the baro)
    gyro_bias_noise: float = 1e-5  # rad/s^2/sqrt(Hz): gyro bias random walk
    accel_bias_noise: float = 3e-4  # m/s^3/sqrt(Hz): accelerometer bias random walk
    baro_bias_noise: float = 0.002  # m/s/sqrt(Hz): baro offset random walk
    gps_delay_s: float = 0.12
    gps_pos_noise_m: float = 1.0  # white-noise stand-in for the receiver's slowly wandering bias: weighted low
    gps_vel_noise_m_s: float = 0.03  # Doppler velocity is unbiased: it carries the position between fixes
    gps_vz_noise_m_s: float = 0.06
    gps_alt_noise_m: float = 1.0
    baro_noise_m: float = 0.15
    heading_noise_rad: float = 0.05
    ev_delay_s: float = 0.0
    ev_pos_noise_m: float = 0.1
    ev_yaw_noise_rad: float = 0.05
    ev_vel_noise_m_s: float = 0.1  # vision velocity noise (EKF2_EVV_NOISE, PX4's default)
    fake_pos_noise_m: float = 0.5
    rng_noise_m: float = 0.1  # rangefinder noise (EKF2_RNG_NOISE) ...
    rng_sfe: float = 0.05  # ... plus this fraction of the distance (EKF2_RNG_SFE)
    rng_gate_sigma: float = 5.0
    rng_delay_s: float = 0.005
    rng_cos_max_tilt: float = 0.7071  # beyond 45 deg of tilt the range is not used (PX4's limit)
    gate_sigma: float = 5.0
    reset_timeout_s: float = 2.0
    noaid_timeout_s: float = 5.0
    pred_rate_hz: float = 100.0
    gyro_bias_init: float = 0.004  # rad/s: 1-sigma at start (a calibrated MEMS gyro)
    accel_bias_init: float = 0.02  # m/s^2: 1-sigma at start (a calibrated accelerometer). Horizontally the
    # bias is unobservable until the vehicle turns, so this prior is what the filter believes then


class EskfState:
    """Every attribute of the filter, with its type (set by ``Eskf.configure`` / ``reset`` /
    ``_restart`` and ``EskfRange._range_restart``; documented where they are set)."""

    cfg: EskfConfig
    # tuning, derived in configure()
    _gps_delay_us: int
    _ev_delay_us: int
    _rng_delay_us: int
    _keep_us: int
    _pred_us: int
    _gate2: float
    _reset_us: int
    _noaid_us: int
    _noise2: tuple[float, float, float, float, float, float]
    # counters and reset reports (reset())
    gps_pos_rejects: int
    gps_vel_rejects: int
    gps_alt_rejects: int
    baro_rejects: int
    heading_rejects: int
    ev_rejects: int
    xy_resets: int
    baro_rerefs: int
    xy_reset_counter: int
    z_reset_counter: int
    xy_reset_delta: tuple[float, float]
    z_reset_delta: float
    rng_rejects: int
    rng_redatums: int
    rng_tilt_skips: int
    bad_inputs: int
    divergences: int
    # the nominal state and its bookkeeping (_restart())
    _t_us: int
    _t0_us: int
    _p: list[float]
    _v: list[float]
    _q: Quat
    _bg: list[float]
    _ba: list[float]
    _c: float
    _R: tuple[float, ...]
    _rates: Vec3
    _acc: Vec3
    _s: Vec3
    _sacc: list[float]
    _tacc: float
    _next_pred_us: int
    _Pk: list[float]
    _S1: Vec3
    _S2: Vec3
    _hist_t: list[int]
    _hist: list[tuple[float, Vec3, Vec3, Vec3, Vec3]]
    _aligned: bool
    _h_init: bool
    _v_init: bool
    _baro_init: bool
    _ref_alt: float
    _h_aid_us: int
    _v_aid_us: int
    _gps_pos_ok_us: int
    _baro_ok_us: int
    _fake_next_us: int
    _fake_pos: tuple[float, float] | None
    _baro_acc: list[Any]
    _mag_acc: list[Any]
    _yaw_aligned: bool
    # the range aid (EskfRange._range_restart())
    _rng_datum: float
    _rng_datum_n: int
    _rng_acc: list[Any]
    _rng_ok_us: int
    _rng_aid_us: int
    _rng_hagl: float

    # the update machinery, implemented by Eskf
    def _state_at(self, t_us: int) -> tuple[Vec3, Vec3]:
        raise NotImplementedError

    def _delay(self, t_sample_us: int) -> float:
        raise NotImplementedError

    def _innov(self, H: Row, r: float) -> tuple[list[float], float]:
        raise NotImplementedError

    def _update(self, ph: list[float], s: float, y: float) -> None:
        raise NotImplementedError

    def _inject(self, dx: list[float], k: float = 1.0) -> None:
        raise NotImplementedError

    def _scalar(self, H: Row, r: float, y: float) -> bool:
        raise NotImplementedError

    def _vel_row(self, i: int, T: float) -> Row:
        raise NotImplementedError
