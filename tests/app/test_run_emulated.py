"""``mavfc run --emulate`` through the real drivers on the emulated board: boot, parameters from
the ``[pwm]`` table, reboot re-probing the chips, and the disarmed pulse on every exit."""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import pytest

from mavfc.app.config import load_config, parse_config
from mavfc.app.run import BootError, VehicleRun, run_vehicle
from mavfc.hal.config import HardwareConfig, PwmConfig
from mavfc.msgs import CommandId, VehicleCommand

emulation = pytest.importorskip("sim.chips.emulation")
EXAMPLE = Path(__file__).resolve().parents[2] / "mavfc" / "app" / "examples" / "paper-build.toml"


def _cfg(**pwm: int):  # type: ignore[no-untyped-def]
    cfg = load_config(EXAMPLE)
    hw = HardwareConfig(imu=cfg.hardware.imu, pwm=dataclasses.replace(cfg.hardware.pwm, **pwm))
    return dataclasses.replace(cfg, hardware=hw, links=(), log_dir=None)  # never beside the example file


def _factory(made: list):  # type: ignore[no-untyped-def]
    def factory(hw, **kw):  # type: ignore[no-untyped-def]
        made.append(emulation.make_emulation(hw, **kw))
        return made[-1]

    return factory


def test_pwm_table_sets_the_limits_and_exit_leaves_disarmed_pulses(tmp_path: Path) -> None:
    made: list = []
    vr = run_vehicle(_cfg(min_us=1100, max_us=1900, disarmed_us=950), emulation_factory=_factory(made),
                     speed=math.inf, duration_s=0.5, state_dir=tmp_path)
    p = vr.app.ap.params
    assert [p.get(f"PWM_MAIN_MIN{i}") for i in range(1, 5)] == [1100] * 4
    assert p.get("PWM_MAIN_MAX2") == 1900 and p.get("PWM_MAIN_DIS4") == 950
    chip = made[-1].pwm_chip
    for ch in (0, 1, 2, 3):  # after shutdown: every motor at its disarmed pulse (one count = 0.6 us at 400 Hz)
        assert chip.pulse_us(ch) == pytest.approx(950, abs=1.0)


def test_saved_parameter_wins_over_the_pwm_table(tmp_path: Path) -> None:
    (tmp_path / "params.txt").write_text("PWM_MAIN_MIN1\t1050\n")
    vr = run_vehicle(_cfg(min_us=1100), emulation_factory=_factory([]), speed=math.inf, duration_s=0.1,
                     state_dir=tmp_path)
    assert vr.app.ap.params.get("PWM_MAIN_MIN1") == 1050 and vr.app.ap.params.get("PWM_MAIN_MIN2") == 1100


def test_reboot_reprobes_the_chips(tmp_path: Path) -> None:
    made: list = []
    vr = VehicleRun(_cfg(), emulation_factory=_factory(made), speed=math.inf, state_dir=tmp_path)
    try:
        vr.run(0.3)
        first_hal = vr.hal
        now = vr.clock.now_us()
        vr.app.bus.publication("vehicle_command").publish(VehicleCommand(now, now, CommandId.REBOOT_SHUTDOWN, 1.0))
        deadline = time.monotonic() + 10
        vr.run(None, lambda: vr.app.reboots == 1 or time.monotonic() > deadline)
        assert vr.app.reboots == 1 and vr.hal is not first_hal
        assert made[-1].imu_chip.resets == 2  # the MPU-6050 driver reset and configured the chip again
        vr.run(0.3)
        assert all(d.healthy for d in vr.hal.health())
        assert vr.app.bus.latest("sensor_health") is not None
    finally:
        vr.close()


def test_wrong_imu_address_stops_the_boot_with_the_chip_named(tmp_path: Path) -> None:
    cfg = _cfg()
    hw = dataclasses.replace(cfg.hardware, imu=dataclasses.replace(cfg.hardware.imu, address=0x69))

    class Misplaced:  # the board as wired: the MPU-6050 at 0x68 although the file says 0x69
        def __init__(self, hw, **kw):  # type: ignore[no-untyped-def]
            self._emu = emulation.make_emulation(dataclasses.replace(hw, imu=cfg.hardware.imu), **kw)
            self.clock = self._emu.clock
            self.open_i2c, self.open_serial = self._emu.open_i2c, self._emu.open_serial
            self.step_to, self.truth = self._emu.step_to, self._emu.truth

    with pytest.raises(BootError) as e:
        VehicleRun(dataclasses.replace(cfg, hardware=hw), emulation_factory=Misplaced, state_dir=tmp_path)
    assert "mpu6050" in str(e.value) and "0x69" in str(e.value) and str(EXAMPLE) in str(e.value)


def test_pwm_config_defaults_match_the_parameter_ranges() -> None:
    d = PwmConfig()
    c = parse_config(f"[pwm]\nmin_us = {d.min_us}\nmax_us = {d.max_us}\ndisarmed_us = {d.disarmed_us}\n")
    assert c.hardware.pwm == d


def test_log_dir_adds_the_flight_logger_and_log_download(tmp_path: Path) -> None:
    cfg = dataclasses.replace(_cfg(), log_dir=tmp_path / "logs")
    vr = run_vehicle(cfg, emulation_factory=_factory([]), speed=math.inf, duration_s=0.2, state_dir=tmp_path / "s")
    names = [m.NAME for m in vr.app.ap.modules]
    assert names.index("logger") < names.index("mavlink") and (tmp_path / "logs").is_dir()
    assert vr.app.mav.config.log_store is not None
    assert "logger" not in [m.NAME for m in run_vehicle(_cfg(), emulation_factory=_factory([]), speed=math.inf,
                                                        duration_s=0.1, state_dir=tmp_path / "t").app.ap.modules]


def test_log_dir_override_serves_logs_and_state_over_ftp_and_keeps_the_signing_key(tmp_path: Path) -> None:
    """``mavfc run --log-dir`` wins over ``[vehicle] log_dir``; FTP serves both directories but never
    the signing key (nor its last good copy), which persists in the state directory."""
    cfg = dataclasses.replace(_cfg(), log_dir=tmp_path / "from-config")
    vr = run_vehicle(cfg, emulation_factory=_factory([]), speed=math.inf, duration_s=0.1, state_dir=tmp_path / "s",
                     log_dir=tmp_path / "override")
    mc = vr.app.mav.config
    assert (tmp_path / "override").is_dir() and not (tmp_path / "from-config").exists()
    assert dict(mc.ftp.roots) == {"/fs/microsd/log": tmp_path / "override", "/state": tmp_path / "s"}
    key = tmp_path / "s" / "signing.key"
    assert mc.signing_key_path == str(key) and set(mc.ftp.hidden) == {key, tmp_path / "s" / "signing.key.bak"}
    assert vr.app.mav.signing is not None
