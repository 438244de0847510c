"""``mavfc run --config <example> --emulate`` flies takeoff, the paper's square as a mission and
land, driven over MAVLink, and is as accurate as ``mavfc sil`` within a stated margin.

MARGIN_M: the emulated path may be worse than ``mavfc sil`` by at most this much on each metric
(cross-track over the square, position and altitude error in the hold at the last waypoint), and
both must beat the paper's 0.4 m.
"""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from mavfc.app.config import load_config
from mavfc.app.run import VehicleRun
from mavfc.modules.mavlink.config import UdpLinkSpec
from sim.sil_server import SilServer
from tests.app.square_flight import HOME, SquareResult, fly_square
from tests.e2e.conftest import free_udp_port

SPEED = 6.0  # the GCS and the truth samples are on the wall clock: 6x keeps ~330 truth samples a square
MARGIN_M = 0.1
PAPER_M = 0.4
EXAMPLE = Path(__file__).resolve().parents[2] / "mavfc" / "app" / "examples" / "paper-build.toml"


class SimHalEmulation:
    """Stand-in for ``sim.chips.emulation.make_emulation`` while the chip emulators are not merged:
    the simulator's own HAL behind the same factory signature (no drivers exercised)."""

    def __init__(self, hw, *, seed: int, home, rate_hz: int) -> None:  # type: ignore[no-untyped-def]
        from sim.sil import SilConfig, make_simulator

        self.sim = make_simulator(SilConfig(rate_hz=rate_hz, seed=seed, feedback="estimator", home=home))

    def open_i2c(self, bus: int):  # type: ignore[no-untyped-def]
        raise OSError("no I2C in the simulator-HAL stand-in")

    def open_serial(self, device: str, baud: int):  # type: ignore[no-untyped-def]
        raise OSError("no serial in the simulator-HAL stand-in")

    def step_to(self, t_us: int) -> None:
        self.sim.step_to(t_us)

    def truth(self):  # type: ignore[no-untyped-def]
        return self.sim.truth()


def _in_thread(run, stop: threading.Event) -> tuple[threading.Thread, list[BaseException]]:  # type: ignore[no-untyped-def]
    errors: list[BaseException] = []

    def body() -> None:
        try:
            run(None, stop.is_set)
        except BaseException as exc:  # noqa: BLE001
            errors.append(exc)

    t = threading.Thread(target=body, daemon=True)
    t.start()
    return t, errors


def fly_sil(tmp_path: Path) -> SquareResult:
    port = free_udp_port()
    server = SilServer(speed=SPEED, home=HOME, seed=0, state_dir=tmp_path / "sil",
                       links=(UdpLinkSpec(0, ("127.0.0.1", port), "127.0.0.1", profile="onboard"),))
    stop = threading.Event()
    t, errors = _in_thread(server.run, stop)
    try:
        return fly_square(port, SPEED)
    finally:
        stop.set()
        t.join(5)
        server.close()
        assert not errors, errors


def fly_emulated(tmp_path: Path, factory, build=None) -> tuple[SquareResult, VehicleRun]:  # type: ignore[no-untyped-def]
    port = free_udp_port()
    cfg = load_config(EXAMPLE)
    import dataclasses

    cfg = dataclasses.replace(cfg, links=(UdpLinkSpec(0, ("127.0.0.1", port), "127.0.0.1", profile="onboard"),),
                              log_dir=tmp_path / "logs")
    vr = VehicleRun(cfg, emulation_factory=factory, speed=SPEED, seed=0, home=HOME, state_dir=tmp_path / "emu",
                    build=build)
    stop = threading.Event()
    t, errors = _in_thread(vr.run, stop)
    try:
        return fly_square(port, SPEED), vr
    finally:
        stop.set()
        t.join(5)
        vr.close()
        assert not errors, errors


def _check(emu: SquareResult, sil: SquareResult) -> None:
    for r in (emu, sil):
        assert r.reached == [0, 1, 2, 3, 4], r
        assert r.landed_disarmed
        assert r.cross_track_max_m < PAPER_M and r.final_error_max_m < PAPER_M and r.altitude_error_max_m < PAPER_M
    assert emu.cross_track_max_m <= sil.cross_track_max_m + MARGIN_M, (emu, sil)
    assert emu.final_error_max_m <= sil.final_error_max_m + MARGIN_M, (emu, sil)
    assert emu.altitude_error_max_m <= sil.altitude_error_max_m + MARGIN_M, (emu, sil)


@pytest.fixture(scope="module")
def sil_square(tmp_path_factory) -> SquareResult:  # type: ignore[no-untyped-def]
    return fly_sil(tmp_path_factory.mktemp("sil"))


def test_run_path_flies_square_on_sim_hal(tmp_path: Path, sil_square: SquareResult) -> None:
    """The ``mavfc run`` path (config file, VehicleRun, lockstep runner, SIM_STATE) on the
    simulator's HAL: everything but the drivers."""
    made: list[SimHalEmulation] = []

    def factory(hw, **kw):  # type: ignore[no-untyped-def]
        made.append(SimHalEmulation(hw, **kw))
        return made[-1]

    def build(hw, *, open_i2c, open_serial, clock):  # type: ignore[no-untyped-def]
        return made[-1].sim.hal()

    emu, _ = fly_emulated(tmp_path, factory, build=build)
    print(f"\nsil: {sil_square}\nrun (sim HAL): {emu}")
    _check(emu, sil_square)


def _slow_sensor_drivers() -> bool:
    import importlib.util

    return all(importlib.util.find_spec(m) is not None for m in (
        "mavfc.drivers.bmp280", "mavfc.drivers.qmc5883l", "mavfc.drivers.gps", "sim.chips.gps"))


def test_emulated_chips_fly_square_like_sil(tmp_path: Path, sil_square: SquareResult) -> None:
    """``mavfc run --config paper-build.toml --emulate`` exactly: every chip of the paper's build
    behind its driver (MPU-6050, PCA9685, BMP280, QMC5883L, u-blox GPS) on emulated buses, no truth
    in the loop, driven over MAVLink like ``mavfc sil``."""
    emulation = pytest.importorskip("sim.chips.emulation")
    pytest.importorskip("mavfc.hal.pi")
    if not _slow_sensor_drivers():
        pytest.skip("the BMP280 / QMC5883L / GPS drivers and emulators are not on this branch")
    emu, vr = fly_emulated(tmp_path, emulation.make_emulation)
    health = {d.name: d for d in vr.hal.health()}
    print(f"\nsil: {sil_square}\nrun --emulate: {emu}\nhealth: {health}")
    assert all(d.present and d.healthy for d in health.values()), health
    assert health["imu"].chip == "mpu6050" and health["motors"].chip == "pca9685"
    _check(emu, sil_square)


def test_emulated_imu_and_pwm_fly_square_with_mocap_position(tmp_path: Path, sil_square: SquareResult) -> None:
    """The inner loop through the real drivers (MPU-6050 in, PCA9685 out, over emulated I2C), the
    position from the emulation's truth as a motion-capture rig would give it: flies on a branch
    that has only the IMU and PWM drivers."""
    emulation = pytest.importorskip("sim.chips.emulation")
    pi = pytest.importorskip("mavfc.hal.pi")
    from mavfc.hal.config import HardwareConfig

    made: list = []

    def factory(hw, **kw):  # type: ignore[no-untyped-def]
        made.append(emulation.make_emulation(hw, **kw))
        return made[-1]

    def build(hw, **kw):  # type: ignore[no-untyped-def]
        hal = pi.build_pi_hal(hw, **kw)
        hal.truth = made[-1].truth_source
        return hal

    port = free_udp_port()
    cfg = load_config(EXAMPLE)
    import dataclasses

    cfg = dataclasses.replace(cfg, hardware=HardwareConfig(imu=cfg.hardware.imu, pwm=cfg.hardware.pwm),
                              links=(UdpLinkSpec(0, ("127.0.0.1", port), "127.0.0.1", profile="onboard"),),
                              log_dir=None)
    vr = VehicleRun(cfg, emulation_factory=factory, speed=SPEED, seed=0, home=HOME, state_dir=tmp_path / "emu",
                    build=build, feedback="sensors")
    stop = threading.Event()
    t, errors = _in_thread(vr.run, stop)
    try:
        res = fly_square(port, SPEED)
    finally:
        stop.set()
        t.join(5)
        vr.close()
    assert not errors, errors
    print(f"\nsil: {sil_square}\nrun --emulate (IMU + PWM drivers, mocap position): {res}")
    imu = getattr(vr.hal.imu, "source", vr.hal.imu)  # the failure injector's proxy wraps the driver
    assert made[-1].imu_chip is not None and type(imu).__name__ == "Mpu6050"
    _check(res, sil_square)
