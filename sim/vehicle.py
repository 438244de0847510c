"""Vehicle constants: load ``sim/vehicles/<name>.toml`` into frozen dataclasses.

The TOML file is the single source of every number (with units and a source comment there); this
module only types them, validates them and derives the quantities the plant and the tests need
(maximum thrust per rotor, hover command, hover rotor speed, ...). Frozen, so one parameter
object can be shared by the plant, the sensors and the tests without anyone mutating it.

Motor order and geometry must match mavfc's mixer: clockwise from front-left seen from above,
0 = front-left (+x, -y), 1 = front-right (+x, +y), 2 = back-right (-x, +y), 3 = back-left (-x, -y).
The loader checks that order so a typo in a TOML file cannot silently swap motors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10 fallback
    import tomli as tomllib  # type: ignore[no-redef]

VEHICLES_DIR = Path(__file__).resolve().parent / "vehicles"


@dataclass(frozen=True)
class ImuParams:
    rate_hz: int
    gyro_noise_density_rad_s_rthz: float
    accel_noise_density_m_s2_rthz: float
    gyro_bias_max_rad_s: float
    accel_bias_max_m_s2: float
    dlpf_cutoff_hz: float  # <= 0 disables the low-pass
    gyro_range_rad_s: float
    accel_range_m_s2: float
    temperature_c: float


@dataclass(frozen=True)
class MagParams:
    rate_hz: int
    noise_gauss: float
    field_intensity_gauss: float
    inclination_deg: float
    declination_deg: float

    @property
    def field_ned_gauss(self) -> tuple[float, float, float]:
        """Earth field in NED: horizontal part toward magnetic north, rotated east by declination."""
        inc = math.radians(self.inclination_deg)
        dec = math.radians(self.declination_deg)
        h = self.field_intensity_gauss * math.cos(inc)
        return (h * math.cos(dec), h * math.sin(dec), self.field_intensity_gauss * math.sin(inc))


@dataclass(frozen=True)
class BaroParams:
    rate_hz: int
    noise_pa: float


@dataclass(frozen=True)
class RangefinderParams:
    """A downward distance sensor (optional ``[rangefinder]`` section of the vehicle file)."""

    rate_hz: int
    min_range_m: float
    max_range_m: float
    noise_m: float  # 1-sigma white noise at short range
    noise_fraction: float  # 1-sigma as a fraction of the distance, where that is larger (long range)
    resolution_m: float  # the output is quantised to this (0: not quantised)
    ground_clearance_m: float  # sensor height above the ground when the vehicle rests on it
    bias_m: float = 0.0  # constant offset of every reading (a residual calibration error)


@dataclass(frozen=True)
class GpsParams:
    rate_hz: int
    latency_s: float
    pos_noise_xy_m: float
    pos_noise_z_m: float
    bias_sigma_xy_m: float
    bias_sigma_z_m: float
    bias_correlation_time_s: float
    vel_noise_xy_m_s: float
    vel_noise_z_m_s: float
    eph_m: float
    epv_m: float
    satellites: int
    fix_type: int


@dataclass(frozen=True)
class BatteryParams:
    cells: int
    capacity_mah: float
    cell_ocv_curve: tuple[tuple[float, float], ...]  # (soc 0..1, volts), increasing soc
    internal_resistance_ohm: float
    avionics_current_a: float
    rate_hz: int
    voltage_noise_v: float
    current_noise_a: float

    def open_circuit_voltage(self, soc: float) -> float:
        """Pack open-circuit voltage at state of charge ``soc`` (clamped to the curve's ends)."""
        curve = self.cell_ocv_curve
        if soc <= curve[0][0]:
            return self.cells * curve[0][1]
        for (s0, v0), (s1, v1) in zip(curve, curve[1:], strict=False):
            if soc <= s1:
                return self.cells * (v0 + (v1 - v0) * (soc - s0) / (s1 - s0))
        return self.cells * curve[-1][1]


@dataclass(frozen=True)
class VehicleParams:
    """Everything the plant and the sensor models need, in SI units."""

    name: str
    mass_kg: float
    ixx_kg_m2: float
    iyy_kg_m2: float
    izz_kg_m2: float
    drag_n_per_m_s: tuple[float, float, float]  # linear fuselage drag per body axis
    motor_constant: float  # N / (rad/s)^2
    moment_constant_m: float  # drag torque = moment_constant * thrust
    time_constant_up_s: float
    time_constant_down_s: float
    omega_max_rad_s: float
    rotor_drag_coefficient: float  # N / ((rad/s) (m/s))
    motor_efficiency: float
    motor_names: tuple[str, str, str, str]
    motor_x_m: tuple[float, float, float, float]
    motor_y_m: tuple[float, float, float, float]
    # +1 for a CCW rotor (reaction torque +z FRD, yaw right), -1 for a CW rotor (yaw left).
    motor_yaw_sign: tuple[float, float, float, float]
    gravity_m_s2: float
    ground_friction: float
    imu: ImuParams
    mag: MagParams
    baro: BaroParams
    gps: GpsParams
    battery: BatteryParams
    rangefinder: RangefinderParams | None = None  # None: the airframe carries none
    # the landing gear's give: the most deceleration the ground contact applies to a descent (m/s^2)
    gear_decel_m_s2: float = 50.0

    # ------------------------------------------------------------------ derived quantities
    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2

    @property
    def t_max_n(self) -> float:
        """Maximum static thrust of one rotor, k * omega_max^2."""
        return self.motor_constant * self.omega_max_rad_s * self.omega_max_rad_s

    @property
    def thrust_to_weight(self) -> float:
        return 4.0 * self.t_max_n / self.weight_n

    @property
    def hover_thrust_norm(self) -> float:
        """Motor command u (normalised thrust, the same for all four) that exactly balances weight."""
        return self.weight_n / (4.0 * self.t_max_n)

    @property
    def hover_omega_rad_s(self) -> float:
        return math.sqrt(self.weight_n / (4.0 * self.motor_constant))

    @property
    def momentum_drag_1_s(self) -> float:
        """Body x/y specific force per m/s of air speed in hover (PX4's ``EKF2_MCOEF``): four rotors'
        drag at the hover speed plus the hull's (the mean of x and y), over the mass."""
        hull = 0.5 * (self.drag_n_per_m_s[0] + self.drag_n_per_m_s[1])
        return (4.0 * self.hover_omega_rad_s * self.rotor_drag_coefficient + hull) / self.mass_kg

    @property
    def max_roll_accel_rad_s2(self) -> float:
        """Roll acceleration with the left pair at full thrust and the total kept at hover."""
        arm = abs(self.motor_y_m[0])
        t_hi = self.t_max_n
        t_lo = max(0.0, self.weight_n / 2.0 - t_hi)
        return 2.0 * arm * (t_hi - t_lo) / self.ixx_kg_m2

    @property
    def max_yaw_accel_rad_s2(self) -> float:
        """Yaw acceleration with the CCW pair at full thrust and the total kept at hover."""
        t_hi = self.t_max_n
        t_lo = max(0.0, self.weight_n / 2.0 - t_hi)
        return 2.0 * self.moment_constant_m * (t_hi - t_lo) / self.izz_kg_m2


# ---------------------------------------------------------------------------- loading


def vehicle_path(name_or_path: str | Path) -> Path:
    """A bare name (``"ardrone"``) means ``sim/vehicles/<name>.toml``; anything else is a path."""
    p = Path(name_or_path)
    if p.suffix != ".toml" and p.parent == Path("."):
        p = VEHICLES_DIR / f"{p.name}.toml"
    if not p.is_file():
        raise FileNotFoundError(f"vehicle file not found: {p}")
    return p


def _check_motor_order(xs: tuple[float, ...], ys: tuple[float, ...]) -> None:
    """Motors must go clockwise (seen from above) starting at front-left, like the mixer's."""
    expected_quadrant = ((1, -1), (1, 1), (-1, 1), (-1, -1))  # signs of (x, y): FL, FR, BR, BL
    for i, (x, y) in enumerate(zip(xs, ys, strict=True)):
        if (math.copysign(1, x), math.copysign(1, y)) != expected_quadrant[i] or x == 0 or y == 0:
            raise ValueError(
                f"motor {i} at (x={x}, y={y}) breaks the mixer order: 0=front-left(+x,-y), "
                "1=front-right(+x,+y), 2=back-right(-x,+y), 3=back-left(-x,-y)"
            )


def params_from_dict(d: dict[str, Any]) -> VehicleParams:
    """Build :class:`VehicleParams` from a parsed TOML document (units converted to SI here)."""
    body, rotor, env = d["body"], d["rotor"], d["environment"]
    motors = d["motor"]
    if len(motors) != 4:
        raise ValueError(f"a quadcopter needs exactly 4 [[motor]] tables, got {len(motors)}")
    xs = tuple(float(m["x_m"]) for m in motors)
    ys = tuple(float(m["y_m"]) for m in motors)
    _check_motor_order(xs, ys)
    signs = []
    for i, m in enumerate(motors):
        direction = str(m["direction"]).lower()
        if direction not in ("cw", "ccw"):
            raise ValueError(f"motor {i}: direction must be 'cw' or 'ccw', got {m['direction']!r}")
        signs.append(1.0 if direction == "ccw" else -1.0)
    g = float(env["gravity_m_s2"])
    imu, mag, baro, gps, bat = d["imu"], d["mag"], d["baro"], d["gps"], d["battery"]
    params = VehicleParams(
        name=str(d.get("name", "vehicle")),
        mass_kg=float(body["mass_kg"]),
        ixx_kg_m2=float(body["ixx_kg_m2"]),
        iyy_kg_m2=float(body["iyy_kg_m2"]),
        izz_kg_m2=float(body["izz_kg_m2"]),
        drag_n_per_m_s=(
            float(body["drag_x_n_per_m_s"]),
            float(body["drag_y_n_per_m_s"]),
            float(body["drag_z_n_per_m_s"]),
        ),
        motor_constant=float(rotor["motor_constant_n_per_rad2_s2"]),
        moment_constant_m=float(rotor["moment_constant_m"]),
        time_constant_up_s=float(rotor["time_constant_up_s"]),
        time_constant_down_s=float(rotor["time_constant_down_s"]),
        omega_max_rad_s=float(rotor["max_rot_velocity_rad_s"]),
        rotor_drag_coefficient=float(rotor["rotor_drag_coefficient"]),
        motor_efficiency=float(rotor["motor_efficiency"]),
        motor_names=tuple(str(m.get("name", f"m{i}")) for i, m in enumerate(motors)),  # type: ignore[arg-type]
        motor_x_m=xs,  # type: ignore[arg-type]
        motor_y_m=ys,  # type: ignore[arg-type]
        motor_yaw_sign=tuple(signs),  # type: ignore[arg-type]
        gravity_m_s2=g,
        ground_friction=float(env["ground_friction"]),
        imu=ImuParams(
            rate_hz=int(imu["rate_hz"]),
            gyro_noise_density_rad_s_rthz=math.radians(float(imu["gyro_noise_density_deg_s_rthz"])),
            accel_noise_density_m_s2_rthz=float(imu["accel_noise_density_ug_rthz"]) * 1e-6 * g,
            gyro_bias_max_rad_s=float(imu["gyro_bias_max_rad_s"]),
            accel_bias_max_m_s2=float(imu["accel_bias_max_m_s2"]),
            dlpf_cutoff_hz=float(imu["dlpf_cutoff_hz"]),
            gyro_range_rad_s=math.radians(float(imu["gyro_range_deg_s"])),
            accel_range_m_s2=float(imu["accel_range_g"]) * g,
            temperature_c=float(imu["temperature_c"]),
        ),
        mag=MagParams(
            rate_hz=int(mag["rate_hz"]),
            noise_gauss=float(mag["noise_gauss"]),
            field_intensity_gauss=float(mag["field_intensity_gauss"]),
            inclination_deg=float(mag["inclination_deg"]),
            declination_deg=float(mag["declination_deg"]),
        ),
        baro=BaroParams(rate_hz=int(baro["rate_hz"]), noise_pa=float(baro["noise_pa"])),
        gps=GpsParams(
            rate_hz=int(gps["rate_hz"]),
            latency_s=float(gps["latency_s"]),
            pos_noise_xy_m=float(gps["pos_noise_xy_m"]),
            pos_noise_z_m=float(gps["pos_noise_z_m"]),
            bias_sigma_xy_m=float(gps["bias_sigma_xy_m"]),
            bias_sigma_z_m=float(gps["bias_sigma_z_m"]),
            bias_correlation_time_s=float(gps["bias_correlation_time_s"]),
            vel_noise_xy_m_s=float(gps["vel_noise_xy_m_s"]),
            vel_noise_z_m_s=float(gps["vel_noise_z_m_s"]),
            eph_m=float(gps["eph_m"]),
            epv_m=float(gps["epv_m"]),
            satellites=int(gps["satellites"]),
            fix_type=int(gps["fix_type"]),
        ),
        battery=BatteryParams(
            cells=int(bat["cells"]),
            capacity_mah=float(bat["capacity_mah"]),
            cell_ocv_curve=tuple((float(s), float(v)) for s, v in bat["cell_ocv_curve"]),
            internal_resistance_ohm=float(bat["internal_resistance_ohm"]),
            avionics_current_a=float(bat["avionics_current_a"]),
            rate_hz=int(bat["rate_hz"]),
            voltage_noise_v=float(bat["voltage_noise_v"]),
            current_noise_a=float(bat["current_noise_a"]),
        ),
        rangefinder=_rangefinder(d.get("rangefinder")),
        gear_decel_m_s2=float(env.get("gear_decel_m_s2", 50.0)),
    )
    _validate(params)
    return params


def _rangefinder(d: dict[str, Any] | None) -> RangefinderParams | None:
    if d is None:
        return None
    r = RangefinderParams(
        rate_hz=int(d["rate_hz"]), min_range_m=float(d["min_range_m"]), max_range_m=float(d["max_range_m"]),
        noise_m=float(d["noise_m"]), noise_fraction=float(d.get("noise_fraction", 0.0)),
        resolution_m=float(d.get("resolution_m", 0.0)), ground_clearance_m=float(d["ground_clearance_m"]),
        bias_m=float(d.get("bias_m", 0.0)))
    if not (0.0 <= r.min_range_m < r.max_range_m) or r.rate_hz <= 0 or r.noise_m < 0.0 or r.resolution_m < 0.0:
        raise ValueError(f"[rangefinder]: need 0 <= min_range_m < max_range_m, rate_hz > 0, noise >= 0: {d}")
    return r


def _validate(p: VehicleParams) -> None:
    positive = {
        "mass_kg": p.mass_kg, "ixx_kg_m2": p.ixx_kg_m2, "iyy_kg_m2": p.iyy_kg_m2,
        "izz_kg_m2": p.izz_kg_m2, "motor_constant": p.motor_constant,
        "time_constant_up_s": p.time_constant_up_s, "time_constant_down_s": p.time_constant_down_s,
        "omega_max_rad_s": p.omega_max_rad_s, "gravity_m_s2": p.gravity_m_s2,
        "motor_efficiency": p.motor_efficiency, "battery.capacity_mah": p.battery.capacity_mah,
    }
    for key, value in positive.items():
        if not value > 0.0:
            raise ValueError(f"{key} must be > 0, got {value}")
    for key, rate in (("imu", p.imu.rate_hz), ("mag", p.mag.rate_hz), ("baro", p.baro.rate_hz),
                      ("gps", p.gps.rate_hz), ("battery", p.battery.rate_hz)):
        if rate <= 0:
            raise ValueError(f"{key}.rate_hz must be > 0, got {rate}")
    socs = [s for s, _ in p.battery.cell_ocv_curve]
    if len(socs) < 2 or socs != sorted(socs) or len(set(socs)) != len(socs):
        raise ValueError("battery.cell_ocv_curve needs >= 2 points with strictly increasing soc")


def _load_dict(name_or_path: str | Path, depth: int = 0) -> dict[str, Any]:
    """The parsed file; ``base = "<vehicle>"`` at its top takes every table of that vehicle and
    replaces (or adds) only the tables this file has, so a variant (the same airframe with one more
    sensor) does not copy, and cannot drift from, the numbers of its base."""
    path = vehicle_path(name_or_path)
    with path.open("rb") as f:
        d = tomllib.load(f)
    base = d.pop("base", None)
    if base is None:
        return d
    if depth > 4:
        raise ValueError(f"{path}: vehicle 'base' chain too deep")
    merged = _load_dict(base if Path(str(base)).suffix != ".toml" else path.parent / str(base), depth + 1)
    merged.update(d)
    return merged


def load_vehicle(name_or_path: str | Path = "ardrone") -> VehicleParams:
    """Load a vehicle by name (``sim/vehicles/<name>.toml``) or by path to a TOML file."""
    return params_from_dict(_load_dict(name_or_path))
