"""Commands in flight between a MAVLink sender and the commander: one COMMAND_ACK per command.

Incoming COMMAND_LONG/INT become :class:`~mavfc.msgs.VehicleCommand` on the bus; the commander
answers on ``vehicle_command_ack``; this tracker turns each answer into exactly one COMMAND_ACK on
the link the command came from, addressed to its sender.

MAVSDK re-sends a command every 0.5 s (up to 4 times) until it sees the ACK. A re-send that
arrives while the first copy is still pending is *not* published again, so the commander sees it
once and one ACK answers all copies; a re-send after the ACK went out is a new command and gets
its own ACK (the first ACK may have been lost). IN_PROGRESS keeps the entry pending until the
final result. Entries the commander never answers expire after ``timeout_s`` (wall time).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from mavfc.msgs import CommandResult, VehicleCommand, VehicleCommandAck

Key = tuple[int, int, int, int]  # link_id, source system, source component, wire command id
WireParams = tuple[float, ...]  # the seven params and the frame as they arrived


def _same_params(a: WireParams, b: WireParams) -> bool:
    return all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b, strict=True))


@dataclass(slots=True)
class Pending:
    key: Key
    wire: WireParams
    request_id: int
    t_us: int  # wall time it was published (or last IN_PROGRESS)
    silent: bool  # came from a message without an ACK (SET_MODE): consume the answer quietly


# send_ack(link_id, command, result, target_system, target_component, progress, result_param2)
SendAck = Callable[[int, int, int, int, int, int, int], None]


class CommandTracker:
    """Pending commands keyed by their sender and wire id; each carries a ``request_id`` that the
    commander copies into its ack, so the answer finds its COMMAND_ACK without the bus ever seeing
    a wire number."""

    def __init__(self, publish: Callable[[VehicleCommand], None], send_ack: SendAck,
                 timeout_s: float = 5.0) -> None:
        self._publish = publish
        self._send_ack = send_ack
        self.timeout_us = int(timeout_s * 1e6)
        self._pending: dict[Key, deque[Pending]] = {}
        self._by_request: dict[int, Pending] = {}
        self._next_request = 1
        self.duplicates = 0  # re-sends absorbed while pending
        self.expired = 0  # commands the commander never answered
        self.unmatched_acks = 0  # acks with nothing pending (internal commands, late answers)

    def submit(self, wire_command: int, wire: WireParams, cmd: VehicleCommand, now_us: int,
               silent: bool = False) -> bool:
        """Publish ``cmd`` unless an identical copy is already waiting for its answer."""
        key = (cmd.link_id, cmd.source_system, cmd.source_component, wire_command)
        q = self._pending.setdefault(key, deque())
        for p in q:
            if _same_params(p.wire, wire):
                self.duplicates += 1
                return False
        rid = self._next_request
        self._next_request += 1
        p = Pending(key, wire, rid, now_us, silent)
        q.append(p)
        self._by_request[rid] = p
        self._publish(cmd._replace(request_id=rid))
        return True

    def pending_count(self) -> int:
        return len(self._by_request)

    def _drop(self, p: Pending) -> None:
        self._by_request.pop(p.request_id, None)
        q = self._pending.get(p.key)
        if q is not None:
            try:
                q.remove(p)
            except ValueError:
                pass
            if not q:
                del self._pending[p.key]

    def on_ack(self, ack: VehicleCommandAck, now_us: int) -> bool:
        """Forward one commander answer. Returns True if a COMMAND_ACK went out."""
        p = self._by_request.get(ack.request_id)
        if p is None:
            self.unmatched_acks += 1
            return False
        result = int(ack.result)
        if result == CommandResult.IN_PROGRESS:
            p.t_us = now_us
        else:
            self._drop(p)
        if p.silent:
            return False
        link_id, sysid, compid, wire_command = p.key
        self._send_ack(link_id, wire_command, result, sysid, compid, 0, 0)
        return True

    def expire(self, now_us: int) -> None:
        for p in [p for p in self._by_request.values() if now_us - p.t_us > self.timeout_us]:
            self._drop(p)
            self.expired += 1
