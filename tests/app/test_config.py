"""``mavfc run --config``: the example parses into the typed hardware config; every mistake is
refused with the file, the key and what was expected (exit 2, no traceback)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mavfc.app.command import example_config
from mavfc.app.config import ConfigError, load_config, parse_config
from mavfc.cli import main
from mavfc.hal.config import GpsConfig, ImuConfig, MagConfig, PwmConfig
from mavfc.modules.mavlink.config import SerialLinkSpec, UdpLinkSpec


def test_example_is_the_papers_build(tmp_path: Path) -> None:
    f = tmp_path / "pi.toml"
    f.write_text(example_config())
    c = load_config(f)
    hw = c.hardware
    assert hw.imu == ImuConfig(chip="mpu6050", bus=1, address=0x68)
    assert hw.pwm == PwmConfig(address=0x40, frequency_hz=400, channels=(0, 1, 2, 3))
    assert hw.baro is not None and hw.baro.address == 0x76
    assert hw.mag == MagConfig(chip="qmc5883l", bus=1)
    assert hw.gps == GpsConfig(device="/dev/serial0", baud=115200, boot_baud=9600, protocol="ubx")
    assert c.links[0] == UdpLinkSpec(18570, ("192.168.1.10", 14550), "0.0.0.0", profile="normal", name="gcs")
    assert isinstance(c.links[2], SerialLinkSpec) and (c.links[2].device, c.links[2].baud) == ("/dev/ttyUSB0", 57600)
    assert c.state_dir == tmp_path / "state" and c.log_dir == tmp_path / "logs"  # relative to the file
    assert c.params == {"ATT_MAG_DECL": 3.2}


def test_optional_devices_absent_unless_present() -> None:
    c = parse_config("[imu]\naddress = 0x69\n", "pi.toml")
    assert c.hardware.imu.address == 0x69 and c.hardware.baro is None and c.hardware.mag is None
    assert c.hardware.gps is None and c.links == ()
    assert parse_config("[baro]\n").hardware.baro is not None  # an empty table = the defaults


@pytest.mark.parametrize("text, message", [
    ("[imu]\naddress = 'abc'\n", "pi.toml: [imu] address: expected an integer 0x08..0x77, got 'abc'"),
    ("[imu]\naddress = 0x80\n", "pi.toml: [imu] address: expected an integer 0x08..0x77, got 128"),
    ("[imu]\nadress = 0x69\n", "pi.toml: [imu] adress: unknown key; expected one of chip, bus, address"),
    ("[imu]\ngyro_range_dps = 300\n", "pi.toml: [imu] gyro_range_dps: expected one of 250, 500, 1000, 2000, got 300"),
    ("[imu]\nuse_fifo = 1\n", "pi.toml: [imu] use_fifo: expected true or false, got 1"),
    ("[imu]\nchip = 'icm20602'\n", "pi.toml: [imu] chip: expected one of 'mpu6050', got 'icm20602'"),
    ("[baro]\naddress = 0x68\n", "pi.toml: [baro] address: expected one of 0x76, 0x77, got 104"),
    ("[pwm]\nchannels = [0, 1, 1, 3]\n", "pi.toml: [pwm] channels: expected a list of 4 distinct PCA9685 channels"),
    ("[pwm]\nmin_us = 2000\n", "pi.toml: [pwm] min_us: expected an integer 800..1400, got 2000"),
    ("[pwm]\ndisarmed_us = 1100\n", "pi.toml: [pwm] disarmed_us: expected at most min_us (1000)"),
    ("[gps]\nbaud = 12345\n", "pi.toml: [gps] baud: expected one of 4800, 9600"),
    ("[vehicle]\nrate_hz = 300\n", "pi.toml: [vehicle] rate_hz: expected an integer 50..1000 that divides 1000000"),
    ("[vehicle]\nsysid = 0\n", "pi.toml: [vehicle] sysid: expected an integer 1..254, got 0"),
    ("[vehical]\nsysid = 2\n", "pi.toml: unknown table [vehical]"),
    ("[params]\nATT_MAG_DECL = 'east'\n", "pi.toml: [params] ATT_MAG_DECL: expected a number, got 'east'"),
    ("[[link]]\ntype = 'tcp'\n", "pi.toml: [[link]] #1 type: expected 'udp' or 'serial', got 'tcp'"),
    ("[[link]]\ntype = 'udp'\n", "pi.toml: [[link]] #1 bind: missing"),
    ("[[link]]\ntype = 'udp'\nbind = 14550\nremote = 'nowhere'\n", "pi.toml: [[link]] #1 remote: expected"),
    ("[[link]]\ntype = 'serial'\ndevice = 'x'\nbaud = 56000\n", "pi.toml: [[link]] #1 baud: expected one of"),
    ("[[link]]\ntype = 'serial'\ndevise = '/dev/ttyUSB0'\n", "pi.toml: [[link]] #1 devise: unknown key"),
    ("[imu\n", "pi.toml: not valid TOML"),
])
def test_mistakes_name_file_key_and_expectation(text: str, message: str) -> None:
    with pytest.raises(ConfigError) as e:
        parse_config(text, "pi.toml")
    assert str(e.value).startswith(message), str(e.value)


def test_cli_exit_2_without_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "pi.toml"
    f.write_text("[imu]\naddress = 'abc'\n")
    assert main(["run", "--config", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"mavfc run: {f}: [imu] address: expected an integer 0x08..0x77, got 'abc'"
    assert main(["run", "--config", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml: cannot read" in capsys.readouterr().err
    assert main(["run"]) == 2
    assert "--config FILE.toml is required" in capsys.readouterr().err
    f.write_text(example_config())
    assert main(["run", "--config", str(f), "--speed", "4"]) == 2  # --speed without --emulate
    assert "need --emulate" in capsys.readouterr().err


def test_unknown_param_in_params_table_is_a_config_error(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from tests.app.test_fly_square import SimHalEmulation

    f = tmp_path / "pi.toml"
    f.write_text("[params]\nATT_MAG_DEC = 3.2\n")
    made: list[SimHalEmulation] = []

    def factory(hw, **kw):  # type: ignore[no-untyped-def]
        made.append(SimHalEmulation(hw, **kw))
        return made[-1]

    import mavfc.app.run as run

    monkeypatch.setattr(run, "find_emulation", lambda: factory)
    monkeypatch.setattr(run, "build_pi_hal", lambda hw, **kw: made[-1].sim.hal())
    assert main(["run", "--config", str(f), "--emulate", "--duration", "0.1"]) == 2
    assert "pi.toml: [params] unknown parameter ATT_MAG_DEC" in capsys.readouterr().err


def test_example_config_printed(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--example-config"]) == 0
    out = capsys.readouterr().out
    assert out == example_config() and "[imu]" in out and "/dev/ttyUSB0" in out


def test_emulate_refused_without_the_simulator(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    import mavfc.app.run as run

    monkeypatch.setattr(run, "entry_points", lambda group: [])  # no mavfc.emulators provider installed
    f = tmp_path / "pi.toml"
    f.write_text(example_config())
    assert main(["run", "--config", str(f), "--emulate"]) == 2
    assert capsys.readouterr().err.strip() == "mavfc run --emulate needs the simulator: pip install mavfc-sim"
