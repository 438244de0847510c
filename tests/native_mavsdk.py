"""One MAVSDK 4.1 (native) ground-station connection for a test, torn down deterministically.

Why: MAVSDK's C library aborts the whole process (not just the test) when a ``Mavsdk`` instance
is destroyed while a plugin made on one of its systems is still alive. ``del m`` at the end of a
test does not prevent that: it is skipped when an assertion fails, and then the failure's traceback
keeps the instance and its plugins alive until the garbage collector frees them, in whatever order
it likes, at any later moment (in some later test). One failing test then killed the whole pytest
run. ``Mavsdk.destroy()`` cannot be relied on for the plugins: it reaches them only through weak
references (to its systems, and theirs to their plugins), which the garbage collector clears before
it runs the finalizers of a cycle's objects. So a :class:`NativeSession` remembers every plugin
made through :meth:`NativeSession.plugin`, and :meth:`NativeSession.close` destroys them, newest
first, and only then the ``Mavsdk`` instance.
Use it as a context manager (or a fixture that closes it), and make every plugin, Telemetry too,
with ``session.plugin(Cls)``, never ``Cls(session.system)``.

``mavsdk`` is imported only when a session connects, so this module imports without it; a test
still calls ``pytest.importorskip("mavsdk")`` (or imports the plugin classes it needs) first.
"""

from __future__ import annotations

from collections.abc import Callable
from types import TracebackType
from typing import Any, TypeVar

P = TypeVar("P")


def _ground_station() -> Any:
    from mavsdk import ComponentType, Configuration, Mavsdk

    return Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))


class NativeSession:
    """A ground-station ``Mavsdk`` listening on ``udpin://127.0.0.1:{port}``, connected to the first
    autopilot within ``timeout`` seconds (asserted), with the plugins made on its system.

    ``mavsdk`` is the instance and ``system`` the autopilot. ``tel`` is None until a caller keeps
    a Telemetry plugin there (the e2e ``native`` fixture does). ``make_mavsdk`` replaces the
    ground-station ``Mavsdk`` factory (for testing this class without MAVSDK).
    """

    def __init__(self, port: int, timeout: float = 10.0, *,
                 make_mavsdk: Callable[[], Any] = _ground_station) -> None:
        self._plugins: list[Any] = []
        self._closed = False
        self.system: Any = None
        self.tel: Any = None
        self.mavsdk: Any = make_mavsdk()
        try:
            self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = self.mavsdk.first_autopilot(timeout)
            assert system is not None and system.is_connected(), \
                f"no autopilot on udpin://127.0.0.1:{port} within {timeout} s"
            self.system = system
        except BaseException as exc:
            self._close_quietly(exc)
            raise

    def plugin(self, cls: Callable[[Any], P]) -> P:
        """``cls(self.system)``, remembered so that :meth:`close` destroys it before the instance."""
        if self._closed:
            raise RuntimeError("NativeSession is closed")
        p = cls(self.system)
        self._plugins.append(p)
        return p

    def close(self) -> None:
        """Destroy the plugins, newest first, then the ``Mavsdk`` instance. Idempotent. Every
        destroy is tried even if one raises; the first such error is raised at the end."""
        errors = self._destroy_all()
        if errors:
            raise errors[0]

    def _destroy_all(self) -> list[BaseException]:
        if self._closed:
            return []
        self._closed = True
        errors: list[BaseException] = []
        plugins, self._plugins = self._plugins, []
        self.tel = None
        for obj in [*reversed(plugins), self.mavsdk]:
            try:
                obj.destroy()
            except Exception as exc:  # noqa: BLE001 - keep going: the instance must still go last
                errors.append(exc)
        return errors

    def _close_quietly(self, exc: BaseException | None = None) -> None:
        """Close while an exception is propagating: a teardown error must not replace it, so it
        is only attached to it as a note."""
        for err in self._destroy_all():
            if exc is not None and hasattr(exc, "add_note"):
                exc.add_note(f"NativeSession.close() also failed: {err!r}")

    def __enter__(self) -> NativeSession:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc is None:
            self.close()
        else:
            self._close_quietly(exc)
