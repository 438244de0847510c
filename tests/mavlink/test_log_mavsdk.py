"""Log download with MAVSDK's LogFiles plugin (mavsdk 4.1 native, in process): the downloaded file
equals the one on disk byte for byte; erase removes the logs. Real time (MAVSDK's timeouts are on
the wall clock): the MAVLink module ticks at 100 Hz in a thread."""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from mavfc.clock import MonotonicClock
from mavfc.hal.base import Hal
from mavfc.log.store import LogStore
from mavfc.loop import Autopilot
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from tests.native_mavsdk import NativeSession

SIZE = 3_000_017


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class _Vehicle:
    def __init__(self, client_port: int, log_dir: Path) -> None:
        clock = MonotonicClock()
        mv = make_mavlink_module(MavlinkConfig(
            links=(UdpLinkSpec(0, ("127.0.0.1", client_port), "127.0.0.1", profile="onboard"),),
            wall_clock=clock, log_store=LogStore(log_dir)))
        self.ap = Autopilot(Hal(), clock, [mv])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.ap.tick()
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.ap.module("mavlink").close()  # type: ignore[attr-defined]


@pytest.fixture
def setup(tmp_path: Path) -> Iterator[tuple[int, Path]]:
    log_dir = tmp_path / "logs"
    p = log_dir / "2026-12-15" / "19_42_07.ulg"
    p.parent.mkdir(parents=True)
    p.write_bytes(os.urandom(SIZE))
    (log_dir / "2026-12-15" / "19_40_00.ulg").write_bytes(os.urandom(5000))
    port = _free_udp_port()
    v = _Vehicle(port, log_dir)
    yield port, log_dir
    v.close()


def test_mavsdk_log_files_download_and_erase(setup: tuple[int, Path], tmp_path: Path) -> None:
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.log_files import LogFiles, LogFilesResult

    port, log_dir = setup
    with NativeSession(port, 5.0) as native:
        lf = native.plugin(LogFiles)
        entries = lf.get_entries()
        assert [(e.id, e.size_bytes) for e in entries] == [(0, 5000), (1, SIZE)]
        assert entries[1].date.startswith("2026-12-15T19:42:07")
        done = threading.Event()
        results: list[LogFilesResult] = []

        def cb(result: LogFilesResult, progress: object, _ud: object) -> None:
            if result != LogFilesResult.NEXT:
                results.append(result)
                done.set()

        out = tmp_path / "downloaded.ulg"
        t0 = time.monotonic()
        lf.download_log_file_async(entries[1], str(out), cb)
        assert done.wait(60), "download did not finish"
        elapsed = time.monotonic() - t0
        assert results == [LogFilesResult.SUCCESS]
        assert out.read_bytes() == (log_dir / "2026-12-15" / "19_42_07.ulg").read_bytes()
        print(f"MAVSDK LogFiles: {SIZE / 1e6:.1f} MB in {elapsed:.2f} s ({SIZE / elapsed / 1e6:.2f} MB/s)")
        lf.erase_all_log_files()
        deadline = time.monotonic() + 5
        while list(log_dir.rglob("*.ulg")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert list(log_dir.rglob("*.ulg")) == []
