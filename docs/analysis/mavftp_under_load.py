"""pymavlink's mavftp downloading 300 kB from the vehicle while the process is loaded: the
experiment behind the receive-buffer / stale-FTP-request notes in docs/incoming/gcsface.md.

Load is N busy threads in this process (they take the GIL from both the vehicle's thread and
mavftp, as a loaded full test suite takes the CPU), optionally with mavftp's simulated receive
loss and a receive buffer forced onto the vehicle's UDP socket. One line per run:

    result <FtpError> ok=<file identical> dt=<s> retries=... ops={opcode: requests served} ...

Opcodes: 1 TerminateSession, 2 ResetSessions, 4 OpenFileRO, 5 ReadFile (gap repairs), 15
BurstReadFile. A run that fails ends in RemoteReplyTimeout (73) after 60 s.

    PYTHONPATH=$PWD nice -n 10 python docs/analysis/mavftp_under_load.py [HOGS] [RCVBUF_BYTES]
    env: LOSS=<percent> (mavftp pkt_loss_rx), IDLE=<s> (mavftp idle_detection_time)

Not a test: its numbers depend on the machine's load. Run it from the repository root.
"""

from __future__ import annotations

import collections
import logging
import os
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, "tests/mavlink")
from test_ftp_clients import SIZE, _Vehicle  # noqa: E402

from mavfc.modules.mavlink.ftp import FtpConfig  # noqa: E402


def main() -> None:
    from pymavlink import mavftp, mavutil

    hogs = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    rcvbuf = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    tmp = Path(tempfile.mkdtemp(prefix="mavftp_load_"))
    logs, state = tmp / "logs", tmp / "state"
    (logs / "d").mkdir(parents=True)
    state.mkdir()
    (logs / "d" / "f.ulg").write_bytes(os.urandom(SIZE))
    v = _Vehicle(0, None, FtpConfig.for_vehicle(logs, state))
    mod = v.ap.module("mavlink")
    sock = mod.links[0]._sock
    if rcvbuf:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    print("vehicle SO_RCVBUF", sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))
    ops: collections.Counter[int] = collections.Counter()
    handle = mod.ftp.handle

    def counting(link, msg, handle=handle):  # type: ignore[no-untyped-def]
        ops[bytes(msg.payload)[3]] += 1
        return handle(link, msg)

    mod.ftp.handle = counting
    stop = threading.Event()

    def hog() -> None:
        x = 0
        while not stop.is_set():
            x += 1

    for _ in range(hogs):
        threading.Thread(target=hog, daemon=True).start()
    master = mavutil.mavlink_connection(f"udpout:127.0.0.1:{v.port}", source_system=255, source_component=190)
    try:
        master.mav.heartbeat_send(6, 8, 0, 0, 0)
        assert master.wait_heartbeat(timeout=5) is not None
        logging.getLogger().setLevel(logging.WARNING)
        ftp = mavftp.MAVFTP(master, 1, 1)
        if os.environ.get("LOSS"):
            ftp.cmd_set(["pkt_loss_rx", os.environ["LOSS"]])
        if os.environ.get("IDLE"):
            ftp.cmd_set(["idle_detection_time", os.environ["IDLE"]])
        t0 = time.monotonic()
        ftp.cmd_get(["/fs/microsd/log/d/f.ulg", str(tmp / "got.ulg")])
        ret = ftp.process_ftp_reply("OpenFileRO", timeout=60)
        dt = time.monotonic() - t0
        got = tmp / "got.ulg"
        ok = got.exists() and got.read_bytes() == (logs / "d" / "f.ulg").read_bytes()
        stop.set()
        print(f"result {int(ret.error_code)} ok={ok} dt={dt:.2f}s retries={ftp.read_retries} dups={ftp.duplicates} "
              f"ops={dict(ops)} rx_budget_hits={mod.rx_budget_hits}")
    finally:
        stop.set()
        master.close()
        v.close()


if __name__ == "__main__":
    main()
