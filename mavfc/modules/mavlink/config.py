"""How a MAVLink module is configured: the links it opens and the clocks and stores it is handed.

Why a file of its own: a link is described before its socket or serial port exists (a spec is a
frozen value the CLI, the configuration file and the tests build and compare; ``open()`` makes the
live :class:`~mavfc.modules.mavlink.links.Link` when the Autopilot instantiates the module), and
the CLI, ``mavfc run``'s configuration and the simulator's servers need these values without the
module's protocol machinery. ``sitl_links`` holds PX4 SITL's port numbering, so QGroundControl and
MAVSDK find the vehicle where they find PX4.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mavfc.clock import Clock
from mavfc.modules.mavlink import streams
from mavfc.modules.mavlink.links import Link, SerialLink, UdpLink


class UnixClock:
    """Unix time in microseconds, for SYSTEM_TIME only (peer-facing, never used for control)."""

    def now_us(self) -> int:
        return time.time_ns() // 1000


@dataclass(frozen=True)
class UdpLinkSpec:
    """A UDP endpoint: fixed local ``bind_port`` (0 = any, for tests), default ``remote``."""

    bind_port: int
    remote: tuple[str, int] | None = None
    bind_host: str = "0.0.0.0"
    profile: str = "normal"  # stream profile: normal (GCS) / onboard (API) / serial
    budget_bytes_s: float = 2_000_000.0
    name: str | None = None
    secure: bool = False  # every peer trusted like a cable (datagrams from this host always are)
    require_signing: bool | None = None  # None: MAV_SIGN_CFG decides

    def open(self) -> Link:
        link = UdpLink(self.bind_port, self.remote, self.bind_host, name=self.name, profile=self.profile,
                       budget_bytes_s=self.budget_bytes_s)
        link.secure, link.require_signing = self.secure, self.require_signing
        return link


@dataclass(frozen=True)
class SerialLinkSpec:
    """A serial port; the budget defaults to 80% of baud/10 bytes per second."""

    device: str
    baud: int = 57600
    profile: str = "serial"
    budget_bytes_s: float | None = None
    name: str | None = None
    secure: bool = False  # True for a USB cable; a telemetry radio is not
    require_signing: bool | None = None

    def open(self) -> Link:
        link = SerialLink(self.device, self.baud, name=self.name, profile=self.profile,
                          budget_bytes_s=self.budget_bytes_s)
        link.secure, link.require_signing = self.secure, self.require_signing
        return link


LinkSpec = UdpLinkSpec | SerialLinkSpec


def sitl_links(instance: int = 0, host: str = "127.0.0.1") -> tuple[UdpLinkSpec, UdpLinkSpec]:
    """PX4 SITL's ports: GCS bind 18570+N -> 14550 (QGC); API bind 14580+N -> 14540+N (MAVSDK,
    14549 for instances above 9)."""
    api_remote = 14540 + instance if instance <= 9 else 14549
    return (UdpLinkSpec(18570 + instance, (host, 14550), profile="normal", name=f"gcs{instance}"),
            UdpLinkSpec(14580 + instance, (host, api_remote), profile="onboard", name=f"api{instance}"))


@dataclass(frozen=True)
class MavlinkConfig:
    links: tuple[LinkSpec | Link, ...] = ()
    wall_clock: Clock | None = None  # None: WallClock(); tests pass a LockstepClock
    unix_clock: Clock | None = field(default_factory=UnixClock)  # None: SYSTEM_TIME says "unknown"
    identity: streams.Identity = field(default_factory=streams.Identity)
    # (bus, params, sysid, compid) -> object with handle(msg, reply) -> bool and poll(now_us)
    mission_factory: Callable[..., Any] | None = None
    max_rx_bytes_per_run: int = 65536  # per link
    # Wall time one run may spend reading and dispatching (0: no limit). Under a flood the rest waits
    # in the kernel's buffers (which drop what overflows) instead of taking the inner loop's time.
    rx_budget_s: float = 0.002
    command_timeout_s: float = 5.0
    reject_text_interval_s: float = 2.0  # rate limit of "setpoint refused" STATUSTEXTs
    log_store: Any | None = None  # mavfc.log.store.LogStore served by log download; None = no logs
    ftp: Any | None = None  # mavfc.modules.mavlink.ftp.FtpConfig (served roots); None = no FTP, not announced
    signing_key_path: str | None = None  # where the signing key persists (None: kept in memory only)
