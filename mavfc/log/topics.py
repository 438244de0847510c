"""The one mapping table from bus topics to logged ULog topics.

Where PX4 has a topic for the same quantity, the log uses PX4's topic name, field names, units
and conventions (PX4 ``nav_state`` numbers, thrust along body -z, PWM-like ``actuator_outputs``),
so Flight Review, PlotJuggler layouts and PX4 scripts read our logs unchanged. The remaining
topics keep our own bus names and fields. Each entry says how to turn one bus record into the
flat tuple of field values: this is the only per-sample work the logger does besides packing.

``profile`` is the ``SDLOG_PROFILE`` bit that enables the entry; ``fast`` entries follow
``SDLOG_FAST_HZ``, the others ``SDLOG_SLOW_HZ``.
"""

from __future__ import annotations

import ast
import math
import operator
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavfc.frames import q_from_euler
from mavfc.hal.base import TruthState
from mavfc.log.ulog import Field, Format
from mavfc.msgs import TOPICS, NavState

PROFILE_DEFAULT = 1  # the PX4-named flight topics
PROFILE_HIGH_RATE = 2  # fast topics at the inner-loop rate (for FFTs and step responses)
PROFILE_GROUNDTRUTH = 4  # simulator truth (SIL only)
PROFILE_DEBUG = 8  # our own topics: controller internals, setpoints, sensors

# Our NavState -> PX4 vehicle_status.nav_state (Flight Review colours the plots by it).
PX4_NAV_STATE: dict[int, int] = {
    NavState.MANUAL: 0, NavState.ALTCTL: 1, NavState.POSCTL: 2, NavState.AUTO_MISSION: 3,
    NavState.AUTO_LOITER: 4, NavState.AUTO_RTL: 5, NavState.ACRO: 10, NavState.OFFBOARD: 14,
    NavState.STABILIZED: 15, NavState.AUTO_TAKEOFF: 17, NavState.AUTO_LAND: 18,
    NavState.AUTO_DESCEND: 12, NavState.ORBIT: 21, NavState.AUTO_FOLLOW_TARGET: 19,
}
_NAN8 = (math.nan,) * 8


def fields(spec: str) -> tuple[Field, ...]:
    """``"uint64_t timestamp;float[4] q"`` -> Fields (the F-message syntax)."""
    out = []
    for part in spec.split(";"):
        part = part.strip()
        if not part:
            continue
        t, name = part.split()
        count = 1
        if "[" in t:
            t, n = t[:-1].split("[")
            count = int(n)
        out.append(Field(t, name, count))
    return tuple(out)


Encoder = Callable[[Any], tuple[Any, ...]]
Latest = Callable[[str], Any]


@dataclass(frozen=True)
class LoggedTopic:
    bus_topic: str
    ulog_name: str
    spec: str
    make_encoder: Callable[[Latest], Encoder] | None
    profile: int = PROFILE_DEFAULT
    fast: bool = False
    # The field values as one Python expression over the record ``m`` (names from EXPR_NAMESPACE):
    # compiled into a single packing call, for the topics logged at the fast rate.
    expr: str = ""
    # Or a hand-written emitter: (packer, latest) -> record -> D message.
    make_emitter: Callable[[Callable[..., bytes], Latest], Callable[[Any], bytes]] | None = None
    # Another bus topic the emitter reads: it then receives (record, that topic's latest value),
    # taken by the logger when the record is queued.
    with_topic: str = ""

    def format(self) -> Format:
        return Format(self.ulog_name, fields(self.spec))

    @property
    def record_type(self) -> type:
        """What the logger hands the emitter: the bus topic's record (the bus refuses any other
        type), or the simulator's :class:`TruthState`."""
        return TruthState if self.bus_topic == TRUTH else TOPICS[self.bus_topic]

    def emitter(self, fmt: Format, msg_id: int, latest: Latest, namespace: dict[str, Any]) -> Callable[[Any], bytes]:
        """record -> complete ``D`` message."""
        if self.expr:
            prologue, expr = indexed(self.expr, self.record_type, namespace)
            return fmt.compile(msg_id, expr, namespace, prologue)
        if self.make_emitter is not None:
            return self.make_emitter(fmt.packer(msg_id), latest)
        assert self.make_encoder is not None
        enc, pack = self.make_encoder(latest), fmt.packer(msg_id)
        return lambda m: pack(*enc(m))


def _fixed_len(hint: Any) -> int | None:
    """N for ``tuple[float, ...N times]``; None for anything else (``tuple[float, ...]``, scalars)."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) is tuple and args and Ellipsis not in args:
        return len(args)
    return None


def indexed(expr: str, record: type, namespace: dict[str, Any] | None = None) -> tuple[list[str], str]:
    """The table's expression over ``m`` rewritten for speed, with the statements it needs first.

    Records are NamedTuples, so ``m.field`` becomes ``m[i]`` (a subscript instead of a descriptor
    call), and a fixed-length vector spread with ``*m.vec`` is unpacked once into locals that the
    pack call lists one by one (a star in a call makes Python build the argument tuple the slow way).
    A constant tuple of ``namespace`` spread with a star (``*ZEROS12``) is unpacked the same way.
    The bytes are the same (``tests/log/test_topics.py`` compares every entry with the plain
    expression); the logger's cost per sample drops by about a third."""
    names: tuple[str, ...] = record._fields  # type: ignore[attr-defined]
    hints = typing.get_type_hints(record)
    index = {n: i for i, n in enumerate(names)}

    def is_field(node: ast.AST) -> str | None:
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "m"
                and node.attr in index):
            return node.attr
        return None

    class _Subscripts(ast.NodeTransformer):
        def visit_Attribute(self, node: ast.Attribute) -> ast.AST:
            self.generic_visit(node)
            f = is_field(node)
            if f is None:
                return node
            return ast.Subscript(ast.Name("m", ast.Load()), ast.Constant(index[f]), ast.Load())

    tree = ast.parse(f"({expr},)", mode="eval")
    assert isinstance(tree.body, ast.Tuple)
    prologue: dict[str, str] = {}
    out: list[str] = []
    for e in tree.body.elts:
        f = is_field(e.value) if isinstance(e, ast.Starred) else None
        n = _fixed_len(hints[f]) if f is not None else None
        if f is not None and n is not None:
            locals_ = [f"_{f}_{k}" for k in range(n)]
            prologue[f] = f"{', '.join(locals_)}, = m[{index[f]}]"
            out += locals_
            continue
        if (isinstance(e, ast.Starred) and isinstance(e.value, ast.Name)
                and isinstance((namespace or {}).get(e.value.id), tuple)):
            c = e.value.id
            locals_ = [f"_{c}_{k}" for k in range(len((namespace or {})[c]))]
            prologue[c] = f"{', '.join(locals_)}, = {c}"
            out += locals_
            continue
        out.append(ast.unparse(_Subscripts().visit(e)))
    return list(prologue.values()), ", ".join(out)


def expr_namespace(loop_rate_hz: float) -> dict[str, Any]:
    """Constants the table's expressions use."""
    return {"IMU_DT_US": int(round(1e6 / loop_rate_hz)), "ZEROS12": (0.0,) * 12,
            "NAN8": _NAN8, "PX4_NAV_STATE": PX4_NAV_STATE, "yaw_from_q": _yaw_from_q}


def _yaw_from_q(w: float, x: float, y: float, z: float) -> float:
    """``frames.euler_from_q(q)[2]``, the same arithmetic without the roll and pitch."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _const(enc: Encoder) -> Callable[[Latest], Encoder]:
    return lambda _latest: enc


def _att_sp(pack: Callable[..., bytes], _latest: Latest) -> Callable[[Any], bytes]:
    """(setpoint, vehicle_attitude) -> D message: q_d from roll/pitch and the yaw setpoint; with
    yaw-rate-only control (yaw NaN) the current heading stands in, so roll_d / pitch_d stay
    plottable. The attitude is the one published with the setpoint (``with_topic``), not the
    one current when the writer thread packs. The quaternion comes from the compiled frames kernel
    (``q_from_euler``, several times cheaper than the same arithmetic inlined here)."""
    atan2 = math.atan2
    fields_of = operator.attrgetter("timestamp_us", "roll_rad", "pitch_rad", "yaw_rad", "yaw_rate_rad_s",
                                    "thrust_norm")

    def emit(pair: Any) -> bytes:
        m, att = pair
        t, r, p, yaw, rate, thrust = fields_of(m)
        y = yaw
        if y != y:  # NaN
            if att is None:
                y = 0.0
            else:  # euler_from_q's yaw, without its roll and pitch
                w, x, qy, z = att.q_wxyz
                y = atan2(2.0 * (w * z + x * qy), 1.0 - 2.0 * (qy * qy + z * z))
        w, x, qy, z = q_from_euler(r, p, y)
        return pack(t, r, p, yaw, rate, w, x, qy, z, 0.0, 0.0, -thrust)
    return emit


_LPOS_EXPR = ("m.timestamp_us, m.timestamp_sample_us, m.xy_valid, m.z_valid, m.xy_valid, m.z_valid, "
              "*m.position_ned_m, *m.velocity_ned_m_s, *m.acceleration_ned_m_s2, m.heading_rad, "
              "m.ref_lat_deg, m.ref_lon_deg, m.ref_alt_amsl_m")
_GT_LPOS_EXPR = ("m.timestamp_sample_us, m.timestamp_sample_us, True, True, True, True, *m.position_ned_m, "
                 "*m.velocity_ned_m_s, *m.acceleration_ned_m_s2, yaw_from_q(*m.q_wxyz), "
                 "m.ref_lat_deg, m.ref_lon_deg, m.ref_alt_amsl_m")


_LPOS_SPEC = ("uint64_t timestamp;uint64_t timestamp_sample;bool xy_valid;bool z_valid;bool v_xy_valid;"
              "bool v_z_valid;float x;float y;float z;float vx;float vy;float vz;float ax;float ay;float az;"
              "float heading;double ref_lat;double ref_lon;float ref_alt")


def _gps(m: Any) -> tuple[Any, ...]:
    v = m.vel_ned_m_s
    return (m.timestamp_us, m.timestamp_sample_us, m.lat_deg, m.lon_deg, m.alt_amsl_m, m.fix_type, m.satellites,
            m.eph_m, m.epv_m, v[0], v[1], v[2], math.hypot(v[0], v[1]), m.alt_ellipsoid_m, m.speed_acc_m_s,
            m.heading_acc_rad, m.hdop, m.vdop)


def _mc(m: Any) -> tuple[Any, ...]:
    t = m.throttle * 2.0 - 1.0 if math.isfinite(m.throttle) else math.nan
    return (m.timestamp_us, m.timestamp_sample_us, m.roll, m.pitch, m.yaw, t, m.throttle)


TABLE: tuple[LoggedTopic, ...] = (
    # --- PX4 names (Flight Review's plots)
    LoggedTopic("vehicle_attitude", "vehicle_attitude", "uint64_t timestamp;uint64_t timestamp_sample;float[4] q",
                None, fast=True, expr="m.timestamp_us, m.timestamp_sample_us, *m.q_wxyz"),
    LoggedTopic("vehicle_angular_velocity", "vehicle_angular_velocity",
                "uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz", None, fast=True,
                expr="m.timestamp_us, m.timestamp_sample_us, *m.rates_frd_rad_s"),
    LoggedTopic("sensor_imu", "sensor_combined",
                "uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;"
                "int32_t accelerometer_timestamp_relative;float[3] accelerometer_m_s2;"
                "uint32_t accelerometer_integral_dt", None, fast=True,
                expr="m.timestamp_us, *m.gyro_frd_rad_s, IMU_DT_US, 0, *m.accel_frd_m_s2, IMU_DT_US"),
    LoggedTopic("vehicle_rates_setpoint", "vehicle_rates_setpoint",
                "uint64_t timestamp;float roll;float pitch;float yaw;float[3] thrust_body",
                None, fast=True, expr="m.timestamp_us, *m.rates_frd_rad_s, 0.0, 0.0, -m.thrust_norm"),
    LoggedTopic("vehicle_attitude_setpoint", "vehicle_attitude_setpoint",
                "uint64_t timestamp;float roll_body;float pitch_body;float yaw_body;float yaw_sp_move_rate;"
                "float[4] q_d;float[3] thrust_body", None, fast=True, make_emitter=_att_sp,
                with_topic="vehicle_attitude"),
    LoggedTopic("actuator_motors", "actuator_outputs", "uint64_t timestamp;uint32_t noutputs;float[16] output",
                None, fast=True,
                expr="m.timestamp_us, 4, " + ", ".join(f"1000.0 + 1000.0 * m.control[{i}] if m.armed else 900.0"
                                                        for i in range(4)) + ", *ZEROS12"),
    LoggedTopic("actuator_motors", "actuator_motors",
                "uint64_t timestamp;uint64_t timestamp_sample;float[12] control",
                None, profile=PROFILE_DEBUG, fast=True,
                expr="m.timestamp_us, m.timestamp_sample_us, *m.control, *NAN8"),
    LoggedTopic("vehicle_local_position", "vehicle_local_position", _LPOS_SPEC, None, expr=_LPOS_EXPR),
    LoggedTopic("trajectory_setpoint", "vehicle_local_position_setpoint",
                "uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz;float[3] acceleration;"
                "float yaw;float yawspeed", None,
                expr="m.timestamp_us, *m.position_ned_m, *m.velocity_ned_m_s, *m.acceleration_ned_m_s2, m.yaw_rad, "
                     "m.yaw_rate_rad_s"),
    LoggedTopic("vehicle_status", "vehicle_status",
                "uint64_t timestamp;uint64_t armed_time;uint64_t takeoff_time;uint8_t nav_state;"
                "uint8_t arming_state;uint8_t vehicle_type;bool is_vtol;bool failsafe;uint8_t mavfc_nav_state;"
                "bool alt_hold;bool prearm_ok", None,
                expr="m.timestamp_us, m.arming_time_us, m.takeoff_time_us, PX4_NAV_STATE.get(m.nav_state, 0), "
                     "2 if m.armed else 1, 1, False, m.failsafe, int(m.nav_state), m.alt_hold, m.prearm_ok"),
    LoggedTopic("battery_status", "battery_status",
                "uint64_t timestamp;float voltage_v;float current_a;float discharged_mah;float remaining;"
                "uint8_t cell_count;bool connected",
                None, expr="m.timestamp_us, m.voltage_v, m.current_a, m.discharged_mah, m.remaining_frac, "
                           "m.cell_count, True"),
    LoggedTopic("vehicle_land_detected", "vehicle_land_detected",
                "uint64_t timestamp;bool landed;bool ground_contact",
                None, expr="m.timestamp_us, m.landed, m.ground_contact"),
    LoggedTopic("vehicle_control_mode", "vehicle_control_mode",
                "uint64_t timestamp;bool flag_armed;bool flag_control_rates_enabled;"
                "bool flag_control_attitude_enabled;bool flag_control_altitude_enabled;"
                "bool flag_control_position_enabled;bool flag_control_velocity_enabled",
                None, expr="m.timestamp_us, m.armed, m.rates_enabled, m.attitude_enabled, m.altitude_enabled, "
                           "m.position_enabled, m.velocity_enabled"),
    LoggedTopic("sensor_gps", "vehicle_gps_position",
                "uint64_t timestamp;uint64_t timestamp_sample;double latitude_deg;double longitude_deg;"
                "double altitude_msl_m;uint8_t fix_type;uint8_t satellites_used;float eph;float epv;"
                "float vel_n_m_s;float vel_e_m_s;float vel_d_m_s;float vel_m_s;double altitude_ellipsoid_m;"
                "float s_variance_m_s;float c_variance_rad;float hdop;float vdop", _const(_gps)),
    LoggedTopic("sensor_baro", "vehicle_air_data",
                "uint64_t timestamp;uint64_t timestamp_sample;float baro_alt_meter;float baro_temp_celcius;"
                "float baro_pressure_pa",
                None, expr="m.timestamp_us, m.timestamp_sample_us, m.altitude_amsl_m, m.temperature_c, m.pressure_pa"),
    LoggedTopic("vehicle_imu_status", "vehicle_imu_status",  # Flight Review's vibration metrics plot
                "uint64_t timestamp;uint32_t[3] accel_clipping;float accel_vibration_metric;"
                "float gyro_vibration_metric;float gyro_coning_vibration",
                None, expr="m.timestamp_us, *m.accel_clipping, m.accel_vibration_m_s2, m.gyro_vibration_rad_s, "
                           "m.gyro_coning_rad2_s2"),
    LoggedTopic("vehicle_wind", "wind",  # PX4's wind topic (Flight Review, pyulog's wind plots)
                "uint64_t timestamp;uint64_t timestamp_sample;float windspeed_north;float windspeed_east;"
                "float variance_north;float variance_east",
                None, expr="m.timestamp_us, m.timestamp_sample_us, *m.wind_ne_m_s, *m.variance_ne_m2_s2"),
    LoggedTopic("sensor_mag", "vehicle_magnetometer",
                "uint64_t timestamp;uint64_t timestamp_sample;float[3] magnetometer_ga",
                None, expr="m.timestamp_us, m.timestamp_sample_us, *m.field_frd_gauss"),
    LoggedTopic("manual_control_setpoint", "manual_control_setpoint",
                "uint64_t timestamp;uint64_t timestamp_sample;float roll;float pitch;float yaw;float throttle;"
                "float throttle_norm", _const(_mc)),
    LoggedTopic("home_position", "home_position",
                "uint64_t timestamp;double lat;double lon;float alt;float x;float y;float z;float yaw;bool valid_hpos",
                _const(lambda m: (m.timestamp_us, m.lat_deg, m.lon_deg, m.alt_amsl_m, *m.position_ned_m,
                                  m.yaw_rad, m.valid))),
    LoggedTopic("vehicle_thrust_setpoint", "vehicle_thrust_setpoint", "uint64_t timestamp;float[3] xyz",
                _const(lambda m: (m.timestamp_us, 0.0, 0.0, -m.thrust_norm)), profile=PROFILE_DEBUG),
    LoggedTopic("rate_ctrl_status", "rate_ctrl_status",
                "uint64_t timestamp;float rollspeed_integ;float pitchspeed_integ;float yawspeed_integ",
                _const(lambda m: (m.timestamp_us, *m.integrator_frd)), profile=PROFILE_DEBUG),
    LoggedTopic("mission_progress", "mission_result",
                "uint64_t timestamp;int32_t seq_current;int32_t seq_reached;bool finished;uint32_t mission_id",
                _const(lambda m: (m.timestamp_us, m.current_index, m.reached_index, m.finished,
                                  m.mission_id & 0xFFFFFFFF))),
    # --- ground truth (SIL): PX4's *_groundtruth names; these encoders take a hal TruthState
    LoggedTopic("truth", "vehicle_attitude_groundtruth",
                "uint64_t timestamp;uint64_t timestamp_sample;float[4] q",
                None, profile=PROFILE_GROUNDTRUTH, fast=True,
                expr="m.timestamp_sample_us, m.timestamp_sample_us, *m.q_wxyz"),
    LoggedTopic("truth", "vehicle_angular_velocity_groundtruth",
                "uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz",
                None, profile=PROFILE_GROUNDTRUTH, fast=True,
                expr="m.timestamp_sample_us, m.timestamp_sample_us, *m.rates_frd_rad_s"),
    LoggedTopic("truth", "vehicle_local_position_groundtruth", _LPOS_SPEC, None, expr=_GT_LPOS_EXPR,
                profile=PROFILE_GROUNDTRUTH),
    # --- our own names (no PX4 equivalent with the same meaning)
    LoggedTopic("actuator_controls", "actuator_controls", "uint64_t timestamp;uint64_t timestamp_sample;"
                "float[3] torque_frd_norm;float thrust_norm",
                _const(lambda m: (m.timestamp_us, m.timestamp_sample_us, *m.torque_frd_norm, m.thrust_norm)),
                profile=PROFILE_DEBUG, fast=True),
    LoggedTopic("control_allocator_status", "control_allocator_status",
                "uint64_t timestamp;int8_t[3] saturation_frd;int8_t thrust_saturation;"
                "float[3] unallocated_torque_frd",
                _const(lambda m: (m.timestamp_us, *m.saturation_frd, m.thrust_saturation,
                                  *m.unallocated_torque_frd)), profile=PROFILE_DEBUG),
    LoggedTopic("pilot_setpoint", "pilot_setpoint",
                "uint64_t timestamp;float[3] rates_frd_rad_s;float roll_rad;float pitch_rad;float yaw_rad;"
                "float yaw_rate_rad_s;float thrust_norm;float altitude_m;float[3] position_ned_m",
                _const(lambda m: (m.timestamp_us, *m.rates_frd_rad_s, m.roll_rad, m.pitch_rad, m.yaw_rad,
                                  m.yaw_rate_rad_s, m.thrust_norm, m.altitude_m, *m.position_ned_m)),
                profile=PROFILE_DEBUG),
    LoggedTopic("offboard_setpoint", "offboard_setpoint",
                "uint64_t timestamp;uint8_t level;float[3] position_ned_m;float[3] velocity_ned_m_s;"
                "float[3] acceleration_ned_m_s2;float yaw_rad;float yaw_rate_rad_s;float[4] q_wxyz;"
                "float[3] rates_frd_rad_s;float thrust_norm",
                _const(lambda m: (m.timestamp_us, int(m.level), *m.position_ned_m, *m.velocity_ned_m_s,
                                  *m.acceleration_ned_m_s2, m.yaw_rad, m.yaw_rate_rad_s, *m.q_wxyz,
                                  *m.rates_frd_rad_s, m.thrust_norm)), profile=PROFILE_DEBUG),
)


# --- replay (debug profile): the inputs of the estimator and the controllers, every sample, in full
# precision (double, int64), under our own bus names with a ``mavfc_`` prefix (PX4 has topics named
# sensor_gps / sensor_baro with other fields). ``mavfc replay`` decodes them back into the exact bus
# records (``REPLAY_TOPICS`` and :func:`replay_fields`), which is what makes a replay bit-identical.
REPLAY_PREFIX = "mavfc_"
# Bus topic -> when it is re-published in a replay: "tick" = at its own timestamp, before the
# inner loop (scheduled producers that run first in a tick: sensors, commander, land detector);
# "next" = at the first tick after its timestamp (outside inputs: the pilot, MAVLink).
REPLAY_TOPICS: dict[str, str] = {
    "sensor_imu": "tick", "sensor_mag": "tick", "sensor_baro": "tick", "sensor_gps": "tick",
    "vehicle_status": "tick", "vehicle_control_mode": "tick", "vehicle_land_detected": "tick",
    "home_position": "tick", "pilot_setpoint": "next", "manual_control_setpoint": "next",
    "offboard_setpoint": "next", "trajectory_setpoint": "tick",
}


def replay_fields(bus_topic: str) -> list[tuple[str, str, int]]:
    """(record field, ULog type, count) of a bus record, from its type hints: ints (and enums)
    as int64, floats as double, tuples of floats as double arrays (the length of the default)."""
    import typing

    from mavfc.msgs import TOPICS
    cls = TOPICS[bus_topic]
    hints = typing.get_type_hints(cls)
    out = []
    for name in cls._fields:
        h = hints[name]
        if name == "timestamp_us":
            out.append((name, "uint64_t", 1))
        elif h is bool:
            out.append((name, "bool", 1))
        elif isinstance(h, type) and issubclass(h, int):
            out.append((name, "int64_t", 1))
        elif h is float:
            out.append((name, "double", 1))
        else:
            n = len(typing.get_args(h)) if Ellipsis not in typing.get_args(h) else len(cls._field_defaults[name])
            out.append((name, "double", n))
    return out


def _replay_entry(bus_topic: str) -> LoggedTopic:
    flds = replay_fields(bus_topic)
    spec = ";".join(f"{t}[{n}] {f}" if n > 1 else f"{t} {'timestamp' if f == 'timestamp_us' else f}"
                    for f, t, n in flds)
    expr = ", ".join(f"*m.{f}" if n > 1 else (f"int(m.{f})" if t == "int64_t" else f"m.{f}") for f, t, n in flds)
    return LoggedTopic(bus_topic, REPLAY_PREFIX + bus_topic, spec, None, profile=PROFILE_DEBUG, fast=True,
                       expr=expr)


# When each parameter change happened (the P messages carry no time): a change applies from the
# first tick after it, as in the flight.
PARAM_TIME = LoggedTopic("parameter_update", REPLAY_PREFIX + "parameter_update",
                         "uint64_t timestamp;uint64_t timestamp_sample", None, profile=PROFILE_DEBUG, fast=True,
                         expr="m.timestamp_us, m.timestamp_sample_us")
TABLE = TABLE + tuple(_replay_entry(t) for t in REPLAY_TOPICS) + (PARAM_TIME,)

# The pseudo bus topic of the ground-truth entries: the logger reads them from
# ``LoggerConfig.groundtruth`` (the simulator's truth), not from the bus.
TRUTH = "truth"


def bus_topics() -> tuple[str, ...]:
    return tuple(dict.fromkeys(t.bus_topic for t in TABLE if t.bus_topic != TRUTH))
