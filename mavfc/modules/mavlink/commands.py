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

Key = tuple[int, int, int, int]  # link_id, source system, source component, command


def _same_params(a: VehicleCommand, b: VehicleCommand) -> bool:
    for x, y in ((a.param1, b.param1), (a.param2, b.param2), (a.param3, b.param3), (a.param4, b.param4),
                 (a.param5, b.param5), (a.param6, b.param6), (a.param7, b.param7)):
        if x != y and not (math.isnan(x) and math.isnan(y)):
            return False
    return a.frame == b.frame


@dataclass(slots=True)
class Pending:
    cmd: VehicleCommand
    t_us: int  # wall time it was published (or last IN_PROGRESS)
    silent: bool  # came from a message without an ACK (SET_MODE): consume the answer quietly


# send_ack(link_id, command, result, target_system, target_component, progress, result_param2)
SendAck = Callable[[int, int, int, int, int, int, int], None]


class CommandTracker:
    def __init__(self, publish: Callable[[VehicleCommand], None], send_ack: SendAck,
                 timeout_s: float = 5.0) -> None:
        self._publish = publish
        self._send_ack = send_ack
        self.timeout_us = int(timeout_s * 1e6)
        self._pending: dict[Key, deque[Pending]] = {}
        self.duplicates = 0  # re-sends absorbed while pending
        self.expired = 0  # commands the commander never answered
        self.unmatched_acks = 0  # acks with nothing pending (internal commands, late answers)

    @staticmethod
    def key(cmd: VehicleCommand) -> Key:
        return (cmd.link_id, cmd.source_system, cmd.source_component, cmd.command)

    def submit(self, cmd: VehicleCommand, now_us: int, silent: bool = False) -> bool:
        """Publish ``cmd`` unless an identical copy is already waiting for its answer."""
        q = self._pending.setdefault(self.key(cmd), deque())
        for p in q:
            if _same_params(p.cmd, cmd):
                self.duplicates += 1
                return False
        q.append(Pending(cmd, now_us, silent))
        self._publish(cmd)
        return True

    def pending_count(self) -> int:
        return sum(len(q) for q in self._pending.values())

    def _match(self, ack: VehicleCommandAck) -> tuple[Key, deque[Pending]] | None:
        k = (ack.link_id, ack.target_system, ack.target_component, ack.command)
        q = self._pending.get(k)
        if q:
            return k, q
        # Lenient fallback: an ack that did not copy the source fields still answers the oldest
        # pending command with that id (a commander bug must not leave MAVSDK without an ACK).
        best: tuple[Key, deque[Pending]] | None = None
        for k2, q2 in self._pending.items():
            if k2[3] == ack.command and q2 and (best is None or q2[0].t_us < best[1][0].t_us):
                best = (k2, q2)
        return best

    def on_ack(self, ack: VehicleCommandAck, now_us: int) -> bool:
        """Forward one commander answer. Returns True if a COMMAND_ACK went out."""
        m = self._match(ack)
        if m is None:
            self.unmatched_acks += 1
            return False
        k, q = m
        p = q[0]
        result = int(ack.result)
        if result == CommandResult.IN_PROGRESS:
            p.t_us = now_us
        else:
            q.popleft()
            if not q:
                del self._pending[k]
        if p.silent:
            return False
        self._send_ack(k[0], k[3], result, k[1], k[2], 0, 0)
        return True

    def expire(self, now_us: int) -> None:
        for k in [k for k, q in self._pending.items() if q and now_us - q[0].t_us > self.timeout_us]:
            q = self._pending[k]
            while q and now_us - q[0].t_us > self.timeout_us:
                q.popleft()
                self.expired += 1
            if not q:
                del self._pending[k]
