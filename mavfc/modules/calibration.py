"""Sensor calibration from QGroundControl (MAV_CMD_PREFLIGHT_CALIBRATION), PX4's way.

TRIGGER: none, scheduled at 50 Hz (never on the inner loop: idle, it costs one queue check).
SUBSCRIBES: vehicle_command_accepted (the commander's verdict; nothing else starts a calibration),
sensor_imu, sensor_mag.
PUBLISHES: statustext, the ``[cal] ...`` lines QGroundControl's PX4 plugin turns into its
calibration screens (PX4 ``calibration_messages.h``: ``calibration started: 2 <type>``,
``progress <N>``, ``<side> orientation detected``, ``<side> side done, rotate to a different side``,
``<side> side already completed``, ``calibration done: <type>``, ``calibration failed: <why>``,
``calibration cancelled``).
PARAMS: the calibration results it writes, declared (identically) with the imu and sensors
modules that apply them: ``CAL_GYRO0_*OFF``, ``CAL_ACC0_*OFF/*SCALE``, ``SENS_BOARD_*_OFF``,
``CAL_MAG0_*OFF/*SCALE``.

Which calibration (MAVLink positions, as PX4 reads them): param1 = 1 gyro, param2 = 1 mag,
param5 = 1 accelerometer (six sides), param5 = 2 level horizon; all zero cancels.

Why it reads the corrected topics and undoes the correction: offsets and scales live in the chip
frame (PX4's convention), and the imu / sensors modules publish body-frame data with the current
calibration applied; :meth:`Correction.invert` gives back exactly the chip reading, so no second,
raw topic runs at gyro rate. Results are written all at once, only when the whole procedure
succeeded: a failed or cancelled calibration changes nothing.
"""

from __future__ import annotations

import math
from collections import deque

from mavfc.lib.board_rotation import Vec3
from mavfc.lib.calibration import (
    SIDES,
    CalibrationError,
    Correction,
    accel_six_position,
    detect_side,
    ellipsoid_fit,
    gyro_offsets,
    level_offsets,
    mean_std,
)
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.imu import ACC_CAL_PARAMS, BOARD_ROT, GYRO_CAL_PARAMS, LEVEL_PARAMS, board_corrections, param_vec
from mavfc.modules.sensors import MAG_CAL_PARAMS, MAG_ROT, mag_correction
from mavfc.msgs import CommandId

INFO, CRITICAL = 6, 2
GYRO_SAMPLES = 150  # 3 s at 50 Hz
ACCEL_SIDE_SAMPLES = 50  # 1 s per side
STILL_WINDOW = 25  # 0.5 s of accelerometer to decide the vehicle is at rest
STILL_STD_M_S2 = 0.25
MAG_SIDE_SAMPLES = 30  # distinct directions per side
MAG_MIN_STEP_GAUSS = 0.03  # a sample counts only if the field moved this much since the last one
TIMEOUT_S = 90.0
SENSOR_TIMEOUT_S = 2.0  # no sample from the sensor being calibrated for this long: PX4's "reading sensor"


class CalibrationModule(Module):
    NAME = "calibration"
    TRIGGER = None
    RATE_HZ = 50.0
    SUBSCRIBES = ("vehicle_command_accepted", "sensor_imu", "sensor_mag")
    PUBLISHES = ("statustext",)
    PARAMS = (BOARD_ROT, *LEVEL_PARAMS, *GYRO_CAL_PARAMS, *ACC_CAL_PARAMS, MAG_ROT, *MAG_CAL_PARAMS)

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        self._cmd_sub = self.sub("vehicle_command_accepted")
        self._imu_sub = self.sub("sensor_imu")
        self._mag_sub = self.sub("sensor_mag")
        self.kind: str | None = None  # "gyro", "accel", "level", "mag" while running
        self.last_result: str = ""  # "done: gyro", "failed: ...", "cancelled" (tests, logs)
        self._reset_job()

    def _reset_job(self) -> None:
        self._samples: list[Vec3] = []
        self._window: deque[Vec3] = deque(maxlen=STILL_WINDOW)
        self._side: str | None = None
        self._side_means: dict[str, Vec3] = {}
        self._side_truth: dict[str, Vec3] = {}
        self._mag_points: list[Vec3] = []
        self._mag_side_count = 0
        self._last_mag: Vec3 | None = None
        self._announced_wait = False
        self._progress = -1
        self._started_us = 0
        self._retries = 0
        self._imu_seen_us = self._mag_seen_us = 0

    # ------------------------------------------------------------------ messages
    def _text(self, text: str, severity: int = INFO) -> None:
        self.say(severity, text)

    def _progress_to(self, pct: int) -> None:
        if pct != self._progress:
            self._progress = pct
            self._text(f"[cal] progress <{pct}>")

    def _fail(self, why: str) -> None:
        self._text(f"[cal] calibration failed: {why}", CRITICAL)
        self.last_result = f"failed: {why}"
        self.kind = None

    def _done(self, values: dict[str, float]) -> None:
        results = self.params.set_many(values)
        bad = [r.reason for r in results if not r.ok]
        if bad:  # out of the parameters' range: nothing usable
            self._fail(bad[0][:40])
            return
        self._progress_to(100)
        self._text(f"[cal] calibration done: {self.kind}")
        self.last_result = f"done: {self.kind}"
        self.kind = None

    # ------------------------------------------------------------------ commands
    def run(self) -> None:
        for cmd in self._cmd_sub.drain():
            if cmd.command == CommandId.PREFLIGHT_CALIBRATION:
                self._on_command(cmd)
        if self.kind is None:
            return
        if self.clock.now_us() - self._started_us > TIMEOUT_S * 1e6:
            self._fail("timeout")
            return
        now = self.clock.now_us()
        imu = self._imu_sub.update()
        mag = self._mag_sub.update()
        if imu is not None:
            self._imu_seen_us = now
        if mag is not None:
            self._mag_seen_us = now
        needed = self._mag_seen_us if self.kind == "mag" else self._imu_seen_us
        if now - max(needed, self._started_us) > SENSOR_TIMEOUT_S * 1e6:
            self._fail("reading sensor")
            return
        try:
            if imu is not None:
                gyro_c, acc_c = board_corrections(self.p)
                if self.kind == "gyro":
                    self._gyro_step(gyro_c.invert(imu.gyro_frd_rad_s), imu.accel_frd_m_s2)
                elif self.kind == "accel":
                    self._accel_step(acc_c, imu.accel_frd_m_s2)
                elif self.kind == "level":
                    self._level_step(imu.accel_frd_m_s2)
                elif self.kind == "mag":
                    self._mag_orientation(imu.accel_frd_m_s2)
            if mag is not None and self.kind == "mag":
                self._mag_step(mag_correction(self.p).invert(mag.field_frd_gauss))
        except CalibrationError as exc:
            self._fail(str(exc)[:40])

    def _on_command(self, cmd: object) -> None:
        p = [getattr(cmd, f"param{i}") for i in range(1, 8)]
        p = [0.0 if not math.isfinite(v) else v for v in p]
        if all(v == 0.0 for v in p):
            if self.kind is not None:
                self._text("[cal] calibration cancelled")
                self.last_result = "cancelled"
                self.kind = None
            return
        if self.kind is not None:
            self._text("[cal] calibration failed: already running", CRITICAL)  # the running one goes on
            return
        if p[0] == 1:
            kind = "gyro"
        elif p[1] == 1:
            kind = "mag"
        elif p[4] == 1:
            kind = "accel"
        elif p[4] == 2:
            kind = "level"
        else:
            self._text("[cal] calibration failed: not supported", CRITICAL)
            self.last_result = "failed: not supported"
            return
        self._reset_job()
        self.kind = kind
        self._started_us = self.clock.now_us()
        self._text(f"[cal] calibration started: 2 {kind}")
        if kind in ("accel", "mag"):
            self._text("[cal] pending: back front left right up down")
            self._text("[cal] hold vehicle still on a pending side")

    # ------------------------------------------------------------------ gyro and level
    def _gyro_step(self, gyro_chip: Vec3, accel_body: Vec3) -> None:
        self._window.append(accel_body)
        self._samples.append(gyro_chip)
        if len(self._window) == STILL_WINDOW and max(mean_std(list(self._window))[1]) > STILL_STD_M_S2:
            self._retry("motion detected")
            return
        self._progress_to(int(100 * len(self._samples) / GYRO_SAMPLES) // 5 * 5)
        if len(self._samples) >= GYRO_SAMPLES:
            try:
                off = gyro_offsets(self._samples)
            except CalibrationError as exc:
                self._retry(str(exc))
                return
            self._done({f"CAL_GYRO0_{a}OFF": v for a, v in zip("XYZ", off)})

    def _retry(self, why: str) -> None:
        self._retries += 1
        if self._retries > 3:
            raise CalibrationError(why)
        self._text(f"[cal] {why}, retrying")
        self._samples.clear()
        self._window.clear()

    def _level_step(self, accel_body: Vec3) -> None:
        self._samples.append(accel_body)
        self._progress_to(int(100 * len(self._samples) / GYRO_SAMPLES) // 5 * 5)
        if len(self._samples) >= GYRO_SAMPLES:
            mean, std = mean_std(self._samples)
            if max(std) > STILL_STD_M_S2:
                raise CalibrationError("motion detected")
            new = level_offsets(mean, param_vec(self.p, "SENS_BOARD_{}_OFF"))
            self._done({f"SENS_BOARD_{a}_OFF": v for a, v in zip("XYZ", new)})

    # ------------------------------------------------------------------ six sides
    def _rest_side(self, accel_body: Vec3) -> str | None:
        """The side the vehicle rests on once it has been still for the window, else ``None``."""
        self._window.append(accel_body)
        if len(self._window) < STILL_WINDOW:
            return None
        mean, std = mean_std(list(self._window))
        if max(std) > STILL_STD_M_S2:
            return None
        return detect_side(mean)

    def _accel_step(self, acc_c: Correction, accel_body: Vec3) -> None:
        if self._side is None:
            side = self._rest_side(accel_body)
            if side is None:
                return
            if side in self._side_means:
                if not self._announced_wait:
                    self._text(f"[cal] {side} side already completed")
                    self._announced_wait = True
                return
            self._announced_wait = False
            self._side = side
            self._samples = []
            self._text(f"[cal] {side} orientation detected")
            self._text(f"[cal] Hold still, measuring {side} side")
            return
        side = self._side
        if detect_side(accel_body, 3.0) != side:  # moved off the side: start this side again
            self._text(f"[cal] motion, measuring {side} side again")
            self._side, self._samples = None, []
            self._window.clear()
            return
        self._samples.append(acc_c.invert(accel_body))
        if len(self._samples) < ACCEL_SIDE_SAMPLES:
            return
        self._side_means[side] = mean_std(self._samples)[0]
        self._side_truth[side] = acc_c.invert_rotation(SIDES[side])
        self._side, self._samples = None, []
        self._window.clear()
        self._text(f"[cal] progress <{17 * len(self._side_means)}>")
        self._text(f"[cal] {side} side done, rotate to a different side")
        if len(self._side_means) == 6:
            off, scale = accel_six_position(self._side_means, self._side_truth)
            self._done({**{f"CAL_ACC0_{a}OFF": v for a, v in zip("XYZ", off)},
                        **{f"CAL_ACC0_{a}SCALE": v for a, v in zip("XYZ", scale)}})

    # ------------------------------------------------------------------ magnetometer
    def _mag_orientation(self, accel_body: Vec3) -> None:
        """Which side the vehicle is being turned on (it rotates about the vertical, so only the
        accelerometer's direction, not stillness, decides)."""
        side = detect_side(accel_body, 3.0)
        if side is None or side == self._side:
            return
        if side in self._side_means:
            if not self._announced_wait:
                self._text(f"[cal] {side} side already completed")
                self._announced_wait = True
            self._side = None
            return
        self._announced_wait = False
        self._side = side
        self._mag_side_count = 0
        self._last_mag = None
        self._text(f"[cal] {side} orientation detected")

    def _mag_step(self, field_chip: Vec3) -> None:
        side = self._side
        if side is None or side in self._side_means:
            return
        last = self._last_mag
        if last is not None and math.dist(last, field_chip) < MAG_MIN_STEP_GAUSS:
            return
        self._last_mag = field_chip
        self._mag_points.append(field_chip)
        self._mag_side_count += 1
        done = len(self._side_means)
        self._progress_to(min(99, int((done + self._mag_side_count / MAG_SIDE_SAMPLES) * 100 / 6)))
        if self._mag_side_count < MAG_SIDE_SAMPLES:
            return
        self._side_means[side] = field_chip
        self._side = None
        self._text(f"[cal] {side} side done, rotate to a different side")
        if len(self._side_means) == 6:
            off, scale = ellipsoid_fit(self._mag_points)
            self._done({**{f"CAL_MAG0_{a}OFF": v for a, v in zip("XYZ", off)},
                        **{f"CAL_MAG0_{a}SCALE": v for a, v in zip("XYZ", scale)}})
