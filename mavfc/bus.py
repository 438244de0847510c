"""Single-threaded publish/subscribe with PX4 uORB semantics.

* A topic holds its **last value**; topics listed in :data:`mavfc.msgs.QUEUED_TOPICS` also keep a
  short queue so no command or acknowledgement is lost between two polls.
* ``Subscription.update()`` returns the message if it is new since this subscriber last looked,
  else ``None``; ``latest()`` returns the last message whatever its age.
* A module may register one **trigger**: a callback run synchronously on every publish of that
  topic. A gyro sample therefore flows IMU -> AHRS -> attitude -> rate -> mixer in one pass with
  no threads, locks or timers between the stages (measured 3.5-4.2 us for a 4-stage chain against
  about 50 us with spikes of milliseconds through thread queues).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from mavfc.msgs import QUEUED_TOPICS, TOPICS

T = TypeVar("T")


class _Topic:
    __slots__ = ("name", "type", "last", "generation", "queue", "callbacks", "bus")

    def __init__(self, name: str, type_: type, queue_len: int, bus: Bus) -> None:
        self.bus = bus
        self.name = name
        self.type = type_
        self.last: Any = None
        self.generation = 0
        self.queue: deque[tuple[int, Any]] | None = deque(maxlen=queue_len) if queue_len > 0 else None
        self.callbacks: list[Callable[[], None]] = []


class Publication(Generic[T]):
    __slots__ = ("_topic", "_type")

    def __init__(self, topic: _Topic) -> None:
        self._topic = topic
        self._type = topic.type

    @property
    def topic(self) -> str:
        return self._topic.name

    def publish(self, msg: T) -> None:
        if type(msg) is not self._type:
            raise TypeError(f"topic {self._topic.name!r} carries {self._type.__name__}, got {type(msg).__name__}")
        t = self._topic
        t.generation += 1
        t.last = msg
        if t.queue is not None:
            t.queue.append((t.generation, msg))
        for cb in t.callbacks:
            try:  # zero-cost when nothing raises; one frame less per module than a wrapper
                cb()
            except Exception as exc:  # noqa: BLE001 - a triggered module must not stop the others
                t.bus.on_error(cb, exc)


class Subscription(Generic[T]):
    __slots__ = ("_topic", "_seen")

    def __init__(self, topic: _Topic) -> None:
        self._topic = topic
        self._seen = 0

    @property
    def topic(self) -> str:
        return self._topic.name

    def updated(self) -> bool:
        return self._topic.generation != self._seen

    def update(self) -> T | None:
        """The last message if it is new to this subscriber, else None."""
        t = self._topic
        if t.generation == self._seen:
            return None
        self._seen = t.generation
        return t.last

    def latest(self) -> T | None:
        return self._topic.last

    @property
    def live(self) -> _Topic:
        """The topic itself, for the gyro-rate modules: ``live.last`` is what :meth:`latest`
        returns, read as an attribute instead of a method call (about 80 ns less per read, and the
        inner loop reads last values nine times per IMU sample). Read-only by contract: only a
        :class:`Publication` writes it. ``live.generation`` counts the topic's publications: a
        triggered module on that path keeps the generation it last handled and compares, which is
        :meth:`update` without the call (one Python call less per stage, five per IMU sample)."""
        return self._topic

    def drain(self) -> list[T]:
        """Every queued message not yet seen by this subscriber, oldest first (queued topics)."""
        t = self._topic
        if t.generation == self._seen:  # the usual case, every tick: nothing new, scan nothing
            return []
        if t.queue is None:
            msg = self.update()
            return [] if msg is None else [msg]
        seen = self._seen
        out = [m for g, m in t.queue if g > seen]
        self._seen = t.generation
        return out


def _reraise(callback: Callable[[], None], exc: Exception) -> None:
    raise exc


class Bus:
    """The topic registry. Unknown topic names are refused so a typo fails at wiring time."""

    def __init__(self) -> None:
        self._topics: dict[str, _Topic] = {}
        # What to do when a trigger callback raises (the Autopilot counts and reports it).
        self.on_error: Callable[[Callable[[], None], Exception], None] = _reraise

    def _get(self, name: str) -> _Topic:
        t = self._topics.get(name)
        if t is None:
            if name not in TOPICS:
                raise KeyError(f"unknown topic {name!r}; declare it in mavfc.msgs.TOPICS")
            t = _Topic(name, TOPICS[name], QUEUED_TOPICS.get(name, 0), self)
            self._topics[name] = t
        return t

    def publication(self, name: str) -> Publication[Any]:
        return Publication(self._get(name))

    def subscription(self, name: str) -> Subscription[Any]:
        return Subscription(self._get(name))

    def add_trigger(self, name: str, callback: Callable[[], None]) -> None:
        self._get(name).callbacks.append(callback)

    def swap_triggers(self, name: str, callbacks: list[Callable[[], None]]) -> list[Callable[[], None]]:
        """Replace the trigger list of ``name`` and return the old one. The loop accounting swaps
        in timed wrappers for one sampled tick, so the inner loop pays nothing on the others."""
        t = self._get(name)
        old, t.callbacks = t.callbacks, callbacks
        return old

    def latest(self, name: str) -> Any:
        return self._get(name).last

    def generation(self, name: str) -> int:
        return self._get(name).generation
