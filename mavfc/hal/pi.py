"""The Raspberry Pi HAL: the drivers a :class:`~mavfc.hal.config.HardwareConfig` names, opened and
configured, behind :class:`mavfc.hal.base.Hal`.

Why the buses come in as factories (``open_i2c(bus) -> SMBus``, ``open_serial(device, baud)``):
the same function builds the HAL over ``smbus2.SMBus`` / ``serial.Serial`` on the vehicle and
over the emulated buses of ``sim.chips.emulation`` for ``--emulate`` and the tests, so the
emulated flight exercises exactly this wiring.

Policy:

* the IMU and the PWM chip are required: if either is missing or refuses its configuration,
  :class:`~mavfc.drivers.base.DriverError` is raised (after closing what was opened);
* the barometer, magnetometer, GPS and rangefinder are optional: a missing one (driver not installed, chip
  not answering) gives an unhealthy :class:`~mavfc.msgs.DeviceHealth` naming why, and no source,
  so the pre-arm check can refuse with the sensor named;
* ``health()`` reports every configured device; ``shutdown()`` puts every PWM channel at its
  disarmed pulse and then closes the buses and ports (idempotent, and the close happens even if
  the disarm write fails).

The drivers of the slow sensors belong to another part of the project and are imported lazily,
so this file works whether or not they are installed.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from mavfc.drivers.base import Clock, DriverError
from mavfc.drivers.mpu6050 import Mpu6050
from mavfc.drivers.pca9685 import Pca9685
from mavfc.hal.base import Hal
from mavfc.hal.config import HardwareConfig
from mavfc.msgs import DeviceHealth

OpenI2c = Callable[[int], Any]
OpenSerial = Callable[[str, int], Any]

MAG_DRIVERS = {"qmc5883l": ("mavfc.drivers.qmc5883l", "Qmc5883l", 0x0D),
               "hmc5883l": ("mavfc.drivers.hmc5883l", "Hmc5883l", 0x1E)}


def _driver_class(module: str, name: str) -> Any:
    return getattr(importlib.import_module(module), name)


class PiHal:
    """Owns the opened buses and drivers; :meth:`hal` is what the autopilot gets."""

    def __init__(self, hw: HardwareConfig, *, open_i2c: OpenI2c, open_serial: OpenSerial, clock: Clock,
                 max_errors: int = 10) -> None:
        self.hw = hw
        self.clock = clock
        self._open_i2c = open_i2c
        self.buses: dict[int, Any] = {}
        self.ports: list[Any] = []
        self.devices: dict[str, Any] = {}  # name -> driver
        self.missing: dict[str, DeviceHealth] = {}  # name -> why it is not there
        self._shut = False
        try:
            self._required(max_errors)
            self._optional(open_serial)
        except BaseException:
            self._close()
            raise

    def _bus(self, n: int) -> Any:
        if n not in self.buses:
            self.buses[n] = self._open_i2c(n)
        return self.buses[n]

    def _required(self, max_errors: int) -> None:
        hw = self.hw
        imu, pwm = hw.imu, hw.pwm
        if imu.chip != "mpu6050":
            raise DriverError(imu.chip, imu.bus, imu.address, "unsupported IMU chip", seen=imu.chip,
                              expected="mpu6050")
        if pwm.chip != "pca9685":
            raise DriverError(pwm.chip, pwm.bus, pwm.address, "unsupported PWM chip", seen=pwm.chip,
                              expected="pca9685")
        try:
            self.devices["imu"] = Mpu6050(
                self._bus(imu.bus), imu.address, clock=self.clock, sample_rate_hz=imu.sample_rate_hz,
                dlpf_hz=imu.dlpf_hz, gyro_range_dps=imu.gyro_range_dps, accel_range_g=imu.accel_range_g,
                use_fifo=imu.use_fifo, max_errors=max_errors, bus_id=imu.bus,
                # a magnetometer on the IMU's bus may sit behind the MPU's aux bus (GY-86/87)
                i2c_bypass=hw.mag is not None and hw.mag.bus == imu.bus)
        except (ValueError, OSError) as exc:  # a bad setting or a bus that cannot be opened
            raise DriverError(imu.chip, imu.bus, imu.address, str(exc)) from exc
        try:
            self.devices["motors"] = Pca9685(
                self._bus(pwm.bus), pwm.address, clock=self.clock, frequency_hz=pwm.frequency_hz,
                channels=pwm.channels, min_us=pwm.min_us, max_us=pwm.max_us, disarmed_us=pwm.disarmed_us,
                max_errors=max_errors, bus_id=pwm.bus)
        except (ValueError, OSError) as exc:
            raise DriverError(pwm.chip, pwm.bus, pwm.address, str(exc)) from exc

    def _try(self, name: str, chip: str, build: Callable[[], Any]) -> None:
        try:
            self.devices[name] = build()
        except ImportError as exc:
            self.missing[name] = DeviceHealth(name, chip, False, True, False, 0, f"no driver: {exc}")
        except Exception as exc:  # noqa: BLE001 - an optional sensor never stops the boot, whatever it raises
            self.missing[name] = DeviceHealth(name, chip, False, True, False, 0, str(exc) or type(exc).__name__)

    def _optional(self, open_serial: OpenSerial) -> None:
        hw, clock = self.hw, self.clock
        if hw.baro is not None:
            b = hw.baro

            def baro() -> Any:
                cls = _driver_class("mavfc.drivers.bmp280", "Bmp280")
                return cls(self._bus(b.bus), b.address, clock=clock, pressure_oversampling=b.pressure_oversampling,
                           temperature_oversampling=b.temperature_oversampling, iir_coefficient=b.iir_coefficient)

            self._try("baro", b.chip, baro)
        if hw.mag is not None:
            m = hw.mag

            def mag() -> Any:
                if m.chip not in MAG_DRIVERS:
                    raise ValueError(f"unsupported magnetometer chip {m.chip!r} (known: {', '.join(MAG_DRIVERS)})")
                module, name, default_addr = MAG_DRIVERS[m.chip]
                cls = _driver_class(module, name)
                return cls(self._bus(m.bus), m.address if m.address is not None else default_addr, clock=clock)

            self._try("mag", m.chip, mag)
        if hw.gps is not None:
            g = hw.gps

            def gps() -> Any:
                cls = _driver_class("mavfc.drivers.gps", "GpsReceiver")
                port = open_serial(g.device, g.boot_baud)
                self.ports.append(port)
                return cls(port, clock=clock, protocol=g.protocol, rate_hz=g.rate_hz, baud=g.baud,
                           boot_baud=g.boot_baud)

            self._try("gps", g.protocol, gps)
        if hw.rangefinder is not None:
            r = hw.rangefinder

            def rangefinder() -> Any:
                cls = _driver_class("mavfc.drivers.tfmini", "Tfmini")
                port = open_serial(r.device, r.baud)
                self.ports.append(port)
                return cls(port, clock=clock, min_distance_m=r.min_distance_m, max_distance_m=r.max_distance_m,
                           chip=r.chip)

            self._try("rangefinder", r.chip, rangefinder)

    # ------------------------------------------------------------------ the HAL
    def health(self) -> tuple[DeviceHealth, ...]:
        out = []
        for name in ("imu", "motors", "baro", "mag", "gps", "rangefinder"):
            d = self.devices.get(name)
            if d is not None:
                h = getattr(d, "health", None)
                out.append(h() if h is not None else DeviceHealth(name, type(d).__name__.lower(), True, True, True))
            elif name in self.missing:
                out.append(self.missing[name])
        return tuple(out)

    def shutdown(self) -> None:
        """Motors to the disarmed pulse first, then release the buses and ports."""
        if self._shut:
            return
        self._shut = True
        motors = self.devices.get("motors")
        try:
            if motors is not None:
                motors.disarm_all()
        finally:
            self._close()

    def _close(self) -> None:
        for port in self.ports:
            try:
                port.close()
            except Exception:  # noqa: BLE001 - closing must go on for the others
                pass
        for bus in self.buses.values():
            try:
                bus.close()
            except Exception:  # noqa: BLE001
                pass

    def hal(self) -> Hal:
        d = self.devices
        gps = d.get("gps")
        return Hal(imu=d.get("imu"), mag=d.get("mag"), baro=d.get("baro"), gps=gps,
                   rangefinder=d.get("rangefinder"), motors=d.get("motors"), health=self.health, shutdown=self.shutdown,
                   gps_inject=gps.inject if gps is not None else None)


def build_pi_hal(hw: HardwareConfig, *, open_i2c: OpenI2c, open_serial: OpenSerial, clock: Clock,
                 max_errors: int = 10) -> Hal:
    """Open and configure every device ``hw`` names; see the module docstring for the policy."""
    return PiHal(hw, open_i2c=open_i2c, open_serial=open_serial, clock=clock, max_errors=max_errors).hal()


def open_smbus(bus: int) -> Any:
    """The vehicle's ``open_i2c``: ``smbus2.SMBus(bus)`` on ``/dev/i2c-<bus>``."""
    from smbus2 import SMBus

    return SMBus(bus)


def open_uart(device: str, baud: int) -> Any:
    """The vehicle's ``open_serial``: a non-blocking ``serial.Serial`` (the driver polls it)."""
    import serial

    return serial.Serial(device, baud, timeout=0)
