"""The MAVLink module: links in, bus messages out; bus topics in, telemetry out.

Configuration (:mod:`mavfc.modules.mavlink.config`: link specs, PX4 SITL's ports, the clocks and
stores). ``Module.__init__`` only receives the context, so the link set is bound to a subclass:
``make_mavlink_module(MavlinkConfig(links=sitl_links(0)))`` (or the shorthand
``MavlinkModule.configure(links=...)``) returns a ``type[Module]`` to hand to ``Autopilot``.
Sockets and ports are opened when the Autopilot instantiates it, so the class itself is
reusable. ``MavlinkModule`` as is has no links (useful in wiring tests).

One ``run()`` (scheduled, ``RATE_HZ``): read every link (non-blocking, bounded in bytes per link
and in wall time per run, ``rx_budget_s``, round-robin so a flood on one link neither takes the
inner loop's time nor starves the others), dispatch through the handler table, forward the
commander's acks, send queued STATUSTEXT, continue parameter downloads, poll the mission protocol,
then send the streams that are due on each link.

Two clocks. The context clock (lockstep in SIL) stamps the data: time_boot_ms, time_usec, command
timestamps. The injected *wall* clock paces everything a real peer sees: stream rates, the link
byte budget, peer and command timeouts, GCS heartbeat age. So ``--speed 10`` still streams
ATTITUDE at 15 Hz to QGroundControl, and tests inject a LockstepClock there to run faster than
real time.

The simulator (or anything else) can put messages on every link from its own component id with
:meth:`MavlinkModule.send_from` (SIM_STATE ground truth).
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from typing import Any, ClassVar

from mavfc.clock import Clock, WallClock
from mavfc.mavlink_dialect import mavlink as M
from mavfc.modules.base import Module, ModuleContext
from mavfc.modules.mavlink import streams
from mavfc.modules.mavlink.commands import CommandTracker
from mavfc.modules.mavlink.config import MavlinkConfig
from mavfc.modules.mavlink.ftp import FtpServer
from mavfc.modules.mavlink.handlers import Incoming
from mavfc.modules.mavlink.links import Link, Priority
from mavfc.modules.mavlink.log_proto import LogProtocol
from mavfc.modules.mavlink.metadata import METADATA_ENCODERS, MetadataFiles
from mavfc.modules.mavlink.metadata import MOUNT as METADATA_MOUNT
from mavfc.modules.mavlink.mission_proto import MissionProtocol as _DefaultMission
from mavfc.modules.mavlink.params_proto import ParamProtocol
from mavfc.modules.mavlink.scheduler import PROFILES, StreamScheduler
from mavfc.modules.mavlink.shell import Shell
from mavfc.modules.mavlink.signing import KeyStore, VehicleSigning
from mavfc.msgs import CommandId, CommandResult, StatusText, TelemetryStatus
from mavfc.params import Param

# --------------------------------------------------------------------------- configuration

RX_CHUNK_BYTES = 512  # read per link per turn: the receive budget is checked between turns


def make_mavlink_module(config: MavlinkConfig) -> type[MavlinkModule]:
    """A MavlinkModule subclass bound to ``config`` (what Autopilot takes)."""
    return type("MavlinkModule", (MavlinkModule,), {"CONFIG": config})


_MISSION_SUBS: tuple[str, ...] = tuple(getattr(_DefaultMission, "SUBSCRIBES", ()))
_MISSION_PUBS: tuple[str, ...] = tuple(getattr(_DefaultMission, "PUBLISHES", ()))
_MISSION_PARAMS: tuple[Param, ...] = tuple(getattr(_DefaultMission, "PARAMS", ()))


def _iparam(name: str, default: int, lo: int, hi: int, desc: str, unit: str = "") -> Param:
    return Param(name, default, lo, hi, type="int", unit=unit, description=desc)


PARAMS: tuple[Param, ...] = (
    _iparam("MAV_SYS_ID", 1, 1, 254, "MAVLink system id (takes effect at restart)"),
    _iparam("MAV_COMP_ID", 1, 1, 254, "MAVLink component id of the autopilot (takes effect at restart)"),
    *(_iparam(f"MAV_{i}_RATE", 0, 0, 10_000_000, f"byte budget of link {i}; 0 = the link's default "
              "(serial: 80% of baud/10)", "B/s") for i in range(4)),
    _iparam("MAV_SIGN_CFG", 0, 0, 2, "message signing: 0 = off, 1 = required except on secure links "
            "(USB, this host), 2 = always required (RADIO_STATUS excepted)"),
    _iparam("SYS_AUTOSTART", 4001, 0, 9_999_999, "airframe id QGroundControl shows (4001 = generic quad)"),
    _iparam("SYS_AUTOCONFIG", 0, 0, 2, "PX4 compatibility: reset-to-airframe-defaults request"),
    _iparam("CAL_GYRO0_ID", 1310988, 0, 2_000_000_000, "gyro device id; non-zero = calibrated (QGC setup)"),
    _iparam("CAL_ACC0_ID", 1310988, 0, 2_000_000_000, "accel device id; non-zero = calibrated (QGC setup)"),
    _iparam("CAL_MAG0_ID", 197388, 0, 2_000_000_000, "mag device id; non-zero = calibrated (QGC setup)"),
    _iparam("CAL_MAG1_ID", 0, 0, 2_000_000_000, "second mag device id (0 = none)"),
    _iparam("CAL_MAG2_ID", 0, 0, 2_000_000_000, "third mag device id (0 = none)"),
    _iparam("COM_RC_IN_MODE", 1, 0, 4, "stick source: 0 RC, 1 MAVLink joystick, 2 both, 3 either, 4 none"),
    _iparam("RC_MAP_ROLL", 1, 0, 18, "RC channel for roll (0 = unassigned)"),
    _iparam("RC_MAP_PITCH", 2, 0, 18, "RC channel for pitch"),
    _iparam("RC_MAP_YAW", 4, 0, 18, "RC channel for yaw"),
    _iparam("RC_MAP_THROTTLE", 3, 0, 18, "RC channel for throttle"),
    _iparam("RC_MAP_FLAPS", 0, 0, 18, "RC channel for flaps"),
    _iparam("RC_MAP_AUX1", 0, 0, 18, "RC channel for aux 1"),
    _iparam("RC_MAP_AUX2", 0, 0, 18, "RC channel for aux 2"),
    *(_iparam(f"COM_FLTMODE{i}", -1, -1, 20, f"flight mode slot {i} (-1 = unassigned)") for i in range(1, 7)),
)


# --------------------------------------------------------------------------- module


class MavlinkModule(Module):
    NAME = "mavlink"
    TRIGGER = None
    RATE_HZ = 100.0
    SUBSCRIBES = tuple(sorted(set(streams.ENCODER_TOPICS) | {"vehicle_command_ack", "statustext",
                                                             "vehicle_local_position", "home_position",
                                                             "vehicle_attitude"} | set(_MISSION_SUBS)))
    PUBLISHES = tuple(dict.fromkeys(("vehicle_command", "manual_control_setpoint", "offboard_setpoint",
                                     "statustext", "telemetry_status", "vehicle_visual_odometry",
                                     "distance_sensor", "follow_target", "gps_inject_data") + _MISSION_PUBS))
    PARAMS = PARAMS + _MISSION_PARAMS
    CONFIG: ClassVar[MavlinkConfig] = MavlinkConfig()

    @classmethod
    def configure(cls, **kwargs: Any) -> type[MavlinkModule]:
        """Shorthand: ``MavlinkModule.configure(links=sitl_links(0))``."""
        return make_mavlink_module(MavlinkConfig(**kwargs))

    def __init__(self, ctx: ModuleContext) -> None:
        super().__init__(ctx)
        cfg = self.CONFIG
        self.config = cfg
        self.wall: Clock = cfg.wall_clock if cfg.wall_clock is not None else WallClock()
        self.sysid = int(self.p("MAV_SYS_ID"))
        self.compid = int(self.p("MAV_COMP_ID"))
        self._subs = {t: self.sub(t) for t in self.SUBSCRIBES}
        self._ack_sub = self.bus.subscription("vehicle_command_ack")
        self._text_sub = self.bus.subscription("statustext")
        self._pubs = {t: self.pub(t) for t in self.PUBLISHES}
        self.handler_errors = 0
        self.encode_errors = 0
        self.rx_budget_hits = 0  # runs that stopped reading at rx_budget_s with input still waiting
        self.gcs_last_heartbeat_us: int | None = None  # wall time of the last GCS heartbeat, any link
        self._next_tstatus_us = 0
        self.gcs_sysid: int | None = None
        self._reject_t: dict[str, int] = {}
        self._text_id = 0
        self._built: dict[int, Any] = {}
        self._last_reached: tuple[int, int] | None = None

        # links
        self.links: list[Link] = []
        self._default_budget: list[tuple[float, float]] = []
        try:
            for i, spec in enumerate(cfg.links):
                link = spec if isinstance(spec, Link) else spec.open()
                link.link_id = i
                link.wall = self.wall
                link.set_identity(self.sysid, self.compid)
                self.links.append(link)
                self._default_budget.append((link.budget_bytes_s, link.burst_bytes))
        except BaseException:
            self.close()
            raise

        # outgoing
        truth = getattr(self.hal, "groundtruth", None)  # a simulator's HAL only (never a vehicle's)
        self.sctx = streams.StreamContext(self._subs, self.clock, cfg.unix_clock, self.sysid, self.compid,
                                          cfg.identity, comm_stats=self._comm_stats, groundtruth=truth)
        # component metadata (QGC's and MAVSDK's parameter descriptions), fetched over FTP: only with FTP
        self.metadata = MetadataFiles(self.params) if cfg.ftp is not None else None
        self.sctx.metadata = self.metadata
        kinds = streams.ENCODERS + (streams.TRUTH_ENCODERS if truth is not None else ()) \
            + (METADATA_ENCODERS if self.metadata is not None else ())
        self.encoders: dict[int, streams.Encoder] = {e.MSG_ID: e(self.sctx) for e in kinds}
        now = self.wall.now_us()
        streamable = set(self.encoders)
        self.schedulers = [StreamScheduler(PROFILES.get(link.profile, PROFILES["normal"]),
                                                   now, streamable) for link in self.links]
        self._change_keys: dict[int, Any] = {}
        self._changing = [e for e in self.encoders.values()
                          if type(e).change_key is not streams.Encoder.change_key]

        # incoming
        self.tracker = CommandTracker(self._pubs["vehicle_command"].publish, self.send_ack, cfg.command_timeout_s)
        self.params_proto = ParamProtocol(self.params, self.sysid, self.compid, self.statustext)
        self.params_proto.set_broadcast(lambda msg, except_id: self.broadcast(msg, except_link=except_id))
        self.log_proto = LogProtocol(cfg.log_store, self.sysid, self.compid)
        self.shell = Shell(self.bus, self.params, self.clock, self.wall)  # SERIAL_CONTROL console
        factory = cfg.mission_factory if cfg.mission_factory is not None else _DefaultMission
        self.mission = factory(self.bus, self.params, self.sysid, self.compid)
        self.sctx.mission = self.mission
        self.sctx.extra_capabilities = int(getattr(self.mission, "capabilities", 0))
        ftp = cfg.ftp.with_root(METADATA_MOUNT, self.metadata.directory, read_only=True) \
            if cfg.ftp is not None and self.metadata is not None else cfg.ftp
        self.ftp = FtpServer(ftp, self.sysid, self.compid)  # MAVLink FTP over the served roots
        if self.ftp.enabled:
            self.sctx.extra_capabilities |= M.MAV_PROTOCOL_CAPABILITY_FTP
        self._replies: dict[int, Callable[[Any], None]] = {}
        unix = cfg.unix_clock
        self.signing = VehicleSigning(KeyStore(cfg.signing_key_path), unix.now_us if unix is not None else None)
        self.signing.attach(self.links)
        if self.signing.problem:
            self.statustext(4, self.signing.problem)
        self.incoming = Incoming(self)
        self.on_params()

    # ------------------------------------------------------------------ Module hooks
    def on_params(self) -> None:
        set_limits = getattr(self.mission, "set_limits", None)  # the default store's own parameters
        if set_limits is not None:
            set_limits(self.p("MIS_DIST_1WP"))
        self.rc_map = (int(self.p("RC_MAP_ROLL")), int(self.p("RC_MAP_PITCH")), int(self.p("RC_MAP_YAW")),
                       int(self.p("RC_MAP_THROTTLE")))
        mode = int(self.p("MAV_SIGN_CFG"))
        if mode != self.signing.mode:
            self.signing.mode = mode
            self.signing.apply()
        for i, link in enumerate(self.links[:4]):
            rate = float(self.params.get(f"MAV_{i}_RATE"))
            base, burst = self._default_budget[i]
            if rate > 0:
                link.set_budget(rate, max(300.0, rate * 0.1))
            else:
                link.set_budget(base, burst)

    def run(self) -> None:
        wall = self.wall.now_us()
        self._built.clear()
        if wall >= self._next_tstatus_us:  # link health for the commander's link-loss failsafe, 10 Hz
            self._next_tstatus_us = wall + 100_000
            now = self.clock.now_us()
            self._pubs["telemetry_status"].publish(TelemetryStatus(
                now, now, self.gcs_last_heartbeat_us is not None, self.gcs_heartbeat_age_s()))
        for link in self.links:
            link.refill(wall)
        self.signing.tick()
        # 1. receive and dispatch
        self._receive(wall)
        # 2. the commander's answers
        for ack in self._ack_sub.drain():
            self.tracker.on_ack(ack, wall)
            if ack.command == CommandId.SET_GLOBAL_ORIGIN and ack.result != CommandResult.ACCEPTED:
                # the spec: GPS_GLOBAL_ORIGIN answers SET_GPS_GLOBAL_ORIGIN "irrespective of whether
                # the origin is changed" (MAVSDK waits for it); an accepted one goes out on the change
                for s in self.schedulers:
                    s.force(M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, wall)
        self.tracker.expire(wall)
        # 3. text for the ground station
        for text in self._text_sub.drain():
            self._send_text(text)
        # 4. parameter downloads, 5. mission protocol timers
        self.params_proto.poll(wall)
        self.log_proto.poll()  # log download bursts, within each link's budget
        self.ftp.poll()  # FTP burst reads, within each link's budget
        self.shell.poll()
        try:
            out = self.mission.poll(wall)
            if out:
                for m in out:
                    self.broadcast(m)
        except Exception:  # noqa: BLE001
            self.handler_errors += 1
        # 6. state changes go out at once (heartbeat on arm/mode change, home, landed state, mission)
        for enc in self._changing:
            key = enc.change_key()
            if key is not None and key != self._change_keys.get(enc.MSG_ID):
                self._change_keys[enc.MSG_ID] = key  # first data counts as a change (home appears)
                for s in self.schedulers:
                    s.force(enc.MSG_ID, wall)
        self._mission_item_reached()
        # 7. periodic streams
        for link, sched in zip(self.links, self.schedulers, strict=True):
            for e in sched.due(wall):
                msg = self.build_message(e.msg_id)
                if msg is not None:
                    prio = Priority.ALWAYS if e.msg_id == M.MAVLINK_MSG_ID_HEARTBEAT else Priority.NORMAL
                    if not link.send(msg, prio) and link.blocked:
                        continue  # over budget: stays due, retried on a later run
                sched.mark_sent(e, wall)

    def _receive(self, wall: int) -> None:
        """Read and dispatch the links in chunks of ``RX_CHUNK_BYTES``, round-robin, until each is
        empty or has given ``max_rx_bytes_per_run``, or the run's ``rx_budget_s`` (wall time) is
        spent. So a flooded link cannot take the inner loop's time (at 250 Hz a tick has 4 ms, and
        a hostile frame costs the link layer 40-50 us to parse on this class of machine) nor starve
        the other links: each gets a chunk before any gets a second. What is left is read next run."""
        cfg = self.config
        deadline = wall + int(cfg.rx_budget_s * 1e6) if cfg.rx_budget_s > 0 else None
        left = {link.link_id: cfg.max_rx_bytes_per_run for link in self.links}
        active = list(self.links)
        while active:
            for link in tuple(active):
                before = link.stats.rx_bytes
                for msg in link.poll(min(RX_CHUNK_BYTES, left[link.link_id])):
                    try:
                        self.incoming.dispatch(link, msg)
                    except Exception:  # noqa: BLE001 - one bad message must not stop the link
                        self.handler_errors += 1
                        if self.handler_errors == 1:
                            traceback.print_exc()
                got = link.stats.rx_bytes - before
                left[link.link_id] -= got
                if got <= 0 or left[link.link_id] <= 0:
                    active.remove(link)
            if deadline is not None and active and self.wall.now_us() >= deadline:
                self.rx_budget_hits += 1
                return

    def _mission_item_reached(self) -> None:
        """MISSION_ITEM_REACHED once per newly reached item (MAVSDK's mission progress and
        ``is_mission_finished`` need it), unless the mission protocol reports progress itself."""
        if getattr(self.mission, "mission_current", None) is not None:
            return
        prog = self._subs["mission_progress"].latest()
        if prog is None:
            return
        key = (prog.mission_id, prog.reached_index)
        if key == self._last_reached:
            return
        self._last_reached = key
        if prog.reached_index >= 0:
            seq = streams.mission_seq(self.sctx, prog.reached_index)
            self.broadcast(M.MAVLink_mission_item_reached_message(seq))

    def close(self) -> None:
        """Close every link (sockets, serial ports)."""
        if hasattr(self, "ftp"):
            self.ftp.close()
        if getattr(self, "metadata", None) is not None:
            self.metadata.close()  # type: ignore[union-attr]
        for link in self.links:
            link.close()

    # ------------------------------------------------------------------ sending
    def build_message(self, msg_id: int) -> Any | None:
        """The current message of an encoder, built at most once per run."""
        if msg_id in self._built:
            return self._built[msg_id]
        enc = self.encoders.get(msg_id)
        msg = None
        if enc is not None:
            try:
                msg = enc.build()
            except Exception:  # noqa: BLE001 - a bad estimate must not stop the other streams
                self.encode_errors += 1
                if self.encode_errors == 1:
                    traceback.print_exc()
        self._built[msg_id] = msg
        return msg

    def broadcast(self, msg: Any, priority: Priority = Priority.ALWAYS, except_link: int = -1) -> int:
        n = 0
        for link in self.links:
            if link.link_id != except_link and link.send(msg, priority):
                n += 1
        return n

    def send_from(self, component_id: int, msg: Any) -> int:
        """Send ``msg`` on every link from our sysid and ``component_id`` (e.g. the simulator's
        SIM_STATE). Best effort: subject to each link's budget. Returns the number of links."""
        n = 0
        for link in self.links:
            if link.send(msg, Priority.NORMAL, compid=component_id):
                n += 1
        return n

    def send_ack(self, link_id: int, command: int, result: int, target_system: int, target_component: int,
                 progress: int = 0, result_param2: int = 0) -> None:
        if 0 <= link_id < len(self.links):
            self.links[link_id].send(M.MAVLink_command_ack_message(
                command & 0xFFFF, int(result), progress, result_param2, target_system, target_component))

    def _send_text(self, t: StatusText) -> None:
        self._text_id = (self._text_id % 0xFFFF) + 1
        for m in streams.statustext_messages(t.severity, t.text, self._text_id):
            self.broadcast(m)

    def statustext(self, severity: int, text: str) -> None:
        """Publish a STATUSTEXT on the bus (it goes out on every link on the next drain)."""
        now = self.clock.now_us()
        self._pubs["statustext"].publish(StatusText(now, now, severity, text))

    # ------------------------------------------------------------------ the handlers' Host interface
    def now_us(self) -> int:
        return self.clock.now_us()

    def wall_us(self) -> int:
        return self.wall.now_us()

    def latest(self, topic: str) -> Any:
        return self._subs[topic].latest()

    def publish(self, topic: str, msg: Any) -> None:
        self._pubs[topic].publish(msg)

    def reject(self, key: str, text: str) -> None:
        now = self.wall.now_us()
        last = self._reject_t.get(key)
        if last is None or now - last >= self.config.reject_text_interval_s * 1e6:
            self._reject_t[key] = now
            self.statustext(4, text)

    def stream_set_interval(self, link: Link, msg_id: int, interval_us: int) -> bool:
        return self.schedulers[link.link_id].set_interval(msg_id, interval_us, self.wall.now_us())

    def stream_interval(self, link: Link, msg_id: int) -> int:
        return self.schedulers[link.link_id].interval_us(msg_id)

    def stream_set_group(self, link: Link, msg_ids: tuple[int, ...], interval_us: int) -> list[int]:
        return self.schedulers[link.link_id].set_group_interval(msg_ids, interval_us, self.wall.now_us())

    def can_supply(self, msg_id: int) -> bool:
        return msg_id in self.encoders

    def mission_handle(self, link: Link, msg: Any) -> bool:
        reply = self._replies.get(link.link_id)
        if reply is None:
            def reply(m: Any, _link: Link = link) -> None:
                _link.send(m)
            self._replies[link.link_id] = reply
        return bool(self.mission.handle(msg, reply))

    def heading_rad(self) -> float:
        return streams.heading_rad(self.sctx)

    def log_handle(self, link: Link, msg: Any) -> bool:
        return self.log_proto.handle(link, msg)

    def ftp_handle(self, link: Link, msg: Any) -> bool:
        return self.ftp.handle(link, msg)

    def shell_handle(self, link: Link, msg: Any) -> bool:
        return self.shell.handle(link, msg)

    def gcs_heartbeat(self, link: Link, msg: Any) -> None:
        now = self.wall.now_us()
        link.gcs_last_heartbeat_us = now
        self.gcs_last_heartbeat_us = now
        self.gcs_sysid = msg.get_srcSystem()

    # ------------------------------------------------------------------ status
    def gcs_heartbeat_age_s(self) -> float:
        """Seconds since the last GCS heartbeat on any link (inf if never): for link-loss logic."""
        if self.gcs_last_heartbeat_us is None:
            return float("inf")
        return (self.wall.now_us() - self.gcs_last_heartbeat_us) * 1e-6

    def _comm_stats(self) -> tuple[int, int]:
        errors = sum(link.stats.rx_errors for link in self.links)
        lost = sum(link.stats.rx_lost for link in self.links)
        got = sum(link.stats.rx_packets for link in self.links)
        return errors, (10000 * lost // (lost + got)) if lost + got else 0

    def link_stats(self) -> dict[str, dict[str, int]]:
        return {link.describe(): link.stats.as_dict() for link in self.links}
