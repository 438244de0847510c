"""MAVLink FTP with real clients, in real time (their timeouts are on the wall clock): MAVSDK 4.1's
Ftp plugin and pymavlink 2.4.50's ``mavftp`` (what MAVProxy's ``ftp`` module runs) list, download,
upload, compare by CRC and remove files of the served roots; a path outside them is refused."""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
import time
from pathlib import Path

import pytest

from mavfc.clock import MonotonicClock
from mavfc.hal.base import Hal
from mavfc.loop import Autopilot
from mavfc.modules.mavlink import MavlinkConfig, UdpLinkSpec, make_mavlink_module
from mavfc.modules.mavlink.ftp import FtpConfig, px4_crc32
from tests.native_mavsdk import NativeSession

SIZE = 300_007


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class _Vehicle:
    def __init__(self, bind_port: int, remote: tuple[str, int] | None, cfg: FtpConfig) -> None:
        clock = MonotonicClock()
        link = UdpLinkSpec(bind_port, remote, "127.0.0.1", profile="onboard")
        mv = make_mavlink_module(MavlinkConfig(links=(link,), wall_clock=clock, ftp=cfg))
        self.ap = Autopilot(Hal(), clock, [mv])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return int(self.ap.module("mavlink").links[0].local_port)  # type: ignore[attr-defined]

    def _loop(self) -> None:
        while not self._stop.is_set():
            self.ap.tick()
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.ap.module("mavlink").close()  # type: ignore[attr-defined]


@pytest.fixture
def roots(tmp_path: Path) -> tuple[Path, Path, FtpConfig]:
    logs, state = tmp_path / "logs", tmp_path / "state"
    (logs / "2026-12-15").mkdir(parents=True)
    state.mkdir()
    (logs / "2026-12-15" / "19_42_07.ulg").write_bytes(os.urandom(SIZE))
    (state / "params.txt").write_text("MC_ROLLRATE_P 0.15\n")
    (tmp_path / "secret.txt").write_text("no")
    return logs, state, FtpConfig.for_vehicle(logs, state)


def test_mavsdk_ftp(roots: tuple[Path, Path, FtpConfig], tmp_path: Path) -> None:
    pytest.importorskip("mavsdk")
    from mavsdk.plugins.ftp import FilesystemEntry, Ftp, FtpError, FtpResult

    logs, state, cfg = roots
    port = _free_udp_port()
    # the session closes first (its plugins, then the Mavsdk instance), then the vehicle
    with contextlib.closing(_Vehicle(0, ("127.0.0.1", port), cfg)), NativeSession(port, 5.0) as native:
        ftp = native.plugin(Ftp)
        listing = ftp.list_directory("/fs/microsd/log/2026-12-15")
        assert [(e.name, e.size_bytes, e.entry_type) for e in listing.entries] == [
            ("19_42_07.ulg", SIZE, FilesystemEntry.EntryType.FILE)]
        assert [e.name for e in ftp.list_directory("/").entries] == ["etc", "fs", "state"]  # etc: the metadata

        (logs / "2026-12-15" / "19_40_00.ulg").write_bytes(os.urandom(24_000))
        # burst: streamed within the budget; without: one 239-byte round trip per MAVLink run (100 Hz)
        for burst, name in ((True, "19_42_07.ulg"), (False, "19_40_00.ulg")):
            out = tmp_path / f"dl_{burst}"
            out.mkdir()
            done, results = threading.Event(), []

            def cb(result: FtpResult, _p: object, _ud: object, results: list = results,
                   done: threading.Event = done) -> None:
                if result != FtpResult.NEXT:
                    results.append(result)
                    done.set()

            t0 = time.monotonic()
            ftp.download_async(f"/fs/microsd/log/2026-12-15/{name}", str(out), burst, cb)
            assert done.wait(60), "download did not finish"
            dt = time.monotonic() - t0
            assert results == [FtpResult.SUCCESS]
            assert (out / name).read_bytes() == (logs / "2026-12-15" / name).read_bytes()
            print(f"MAVSDK download (burst={burst}): {(out / name).stat().st_size / 1e3:.0f} kB in {dt:.2f} s")

        up = tmp_path / "mission.plan"
        up.write_bytes(os.urandom(5000))
        done, results = threading.Event(), []

        def ucb(result: FtpResult, _p: object, _ud: object) -> None:
            if result != FtpResult.NEXT:
                results.append(result)
                done.set()

        ftp.upload_async(str(up), "/state", ucb)
        assert done.wait(30)
        assert results == [FtpResult.SUCCESS]
        assert (state / "mission.plan").read_bytes() == up.read_bytes()
        assert ftp.are_files_identical(str(up), "/state/mission.plan") is True
        up.write_bytes(b"different")
        assert ftp.are_files_identical(str(up), "/state/mission.plan") is False
        ftp.remove_file("/state/mission.plan")
        assert not (state / "mission.plan").exists()
        with pytest.raises(FtpError) as e:
            ftp.remove_file("/state/../secret.txt")
        assert e.value.result == FtpResult.FILE_PROTECTED
        assert (tmp_path / "secret.txt").exists()


def test_pymavlink_mavftp(roots: tuple[Path, Path, FtpConfig], tmp_path: Path) -> None:
    from pymavlink import mavftp, mavutil

    logs, state, cfg = roots
    v = _Vehicle(0, None, cfg)
    master = mavutil.mavlink_connection(f"udpout:127.0.0.1:{v.port}", source_system=255, source_component=190)
    try:
        master.mav.heartbeat_send(6, 8, 0, 0, 0)
        assert master.wait_heartbeat(timeout=5) is not None
        logging.getLogger().setLevel(logging.WARNING)
        ftp = mavftp.MAVFTP(master, 1, 1)
        # The one-reply operations (list, crc, mkdir, rename, rm) end on mavftp's idle detection:
        # each waits out idle_detection_time after its reply. For them it is shortened to 1.5 s
        # (above read_retry_time, 1 s, as mavftp requires); the transfers below keep the default.
        ftp.ftp_settings.idle_detection_time = 1.5
        ret = ftp.cmd_list(["/"])
        assert ret.error_code == mavftp.FtpError.Success
        assert sorted(e.name for e in ftp.list_result) == ["etc", "fs", "state"]  # etc: the metadata
        ret = ftp.cmd_list(["/fs/microsd/log/2026-12-15"])
        assert [(e.name, e.size_b) for e in ftp.list_result] == [("19_42_07.ulg", SIZE)]

        # The transfers keep mavftp's own idle_detection_time (3.7 s): it also fails a download when
        # it has *sent* nothing for that long, which is why the vehicle ends a burst every
        # BURST_MAX_FRAMES frames (the client then asks for the next). A shortened 1.2 s was
        # outlasted by one 200-frame burst in a loaded clean-clone CI run (RemoteReplyTimeout);
        # users run with the default.
        ftp.ftp_settings.idle_detection_time = 3.7
        local = tmp_path / "got.ulg"
        t0 = time.monotonic()
        ftp.cmd_get(["/fs/microsd/log/2026-12-15/19_42_07.ulg", str(local)])
        ret = ftp.process_ftp_reply("OpenFileRO", timeout=60)
        dt = time.monotonic() - t0
        assert ret.error_code == mavftp.FtpError.Success
        assert local.read_bytes() == (logs / "2026-12-15" / "19_42_07.ulg").read_bytes()
        print(f"mavftp get: {SIZE / 1e3:.0f} kB in {dt:.2f} s")

        src = tmp_path / "up.bin"
        src.write_bytes(os.urandom(4000))
        ftp.cmd_put([str(src), "/state/up.bin"])
        ret = ftp.process_ftp_reply("CreateFile", timeout=30)
        assert ret.error_code == mavftp.FtpError.Success
        assert (state / "up.bin").read_bytes() == src.read_bytes()
        ftp.ftp_settings.idle_detection_time = 1.5
        assert ftp.cmd_crc(["/state/up.bin"]).error_code == mavftp.FtpError.Success
        assert px4_crc32(src.read_bytes()) == px4_crc32((state / "up.bin").read_bytes())
        assert ftp.cmd_mkdir(["/state/sub"]).error_code == mavftp.FtpError.Success
        assert ftp.cmd_rename(["/state/up.bin", "/state/sub/up.bin"]).error_code == mavftp.FtpError.Success
        assert ftp.cmd_rm(["/state/sub/up.bin"]).error_code == mavftp.FtpError.Success
        assert ftp.cmd_rmdir(["/state/sub"]).error_code == mavftp.FtpError.Success
        assert not (state / "sub").exists()
        ret = ftp.cmd_rm(["/state/../secret.txt"])
        assert ret.error_code == mavftp.FtpError.FileProtected
        assert (tmp_path / "secret.txt").exists()
    finally:
        master.close()
        v.close()

