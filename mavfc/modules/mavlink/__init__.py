"""MAVLink interface of mavfc: links, streams, incoming handlers, parameter protocol.

Typical wiring (SITL, PX4 ports)::

    from mavfc.modules.mavlink import MavlinkConfig, make_mavlink_module, sitl_links
    Mavlink = make_mavlink_module(MavlinkConfig(links=sitl_links(instance)))
    ap = Autopilot(hal, clock, [..., Mavlink], param_overrides={"MAV_SYS_ID": instance + 1})
"""

from mavfc.modules.mavlink.config import MavlinkConfig, SerialLinkSpec, UdpLinkSpec, UnixClock, sitl_links
from mavfc.modules.mavlink.links import Link, LinkStats, Priority, SerialLink, UdpLink
from mavfc.modules.mavlink.modes import decode_do_set_mode, nav_state_from_px4, px4_custom_mode
from mavfc.modules.mavlink.module import MavlinkModule, make_mavlink_module

__all__ = [
    "Link", "LinkStats", "Priority", "SerialLink", "UdpLink",
    "MavlinkConfig", "MavlinkModule", "SerialLinkSpec", "UdpLinkSpec", "UnixClock",
    "make_mavlink_module", "sitl_links",
    "decode_do_set_mode", "nav_state_from_px4", "px4_custom_mode",
]
