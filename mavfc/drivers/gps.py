"""Serial GPS receiver: u-blox UBX NAV-PVT or NMEA 0183 (GGA, RMC, GSA, VTG), configured at boot.

The port is anything pyserial-shaped with a zero timeout (``read(n)``, ``write(b)``,
``in_waiting``, a settable ``baudrate``): ``serial.Serial(dev, timeout=0)`` on the Pi, the
emulated receiver in SIL. ``read()`` never blocks and never raises: it takes what is waiting,
returns the newest fix (or ``None``) and counts everything it had to drop.

Why pyubx2 and pynmea2 parse but this file frames: both libraries' stream readers block on a
``read`` until a message is complete, and a zero-timeout port returns short reads that they treat
as the end of the stream. So this file only finds frame boundaries in its own buffer (UBX sync
``B5 62`` + length, NMEA ``$`` ... ``\\n``) and hands each complete frame to the library, which
checks the checksum and decodes the fields (UBX scaling, NMEA latitude minutes, and so on).

Boot configuration, as PX4's u-blox driver does it: the receiver wakes at its factory rate
(``boot_baud``, 9600) or is still at ``baud`` from a previous run, so for each candidate rate the
driver sends the port change (UBX-CFG-PRT; PMTK251 for NMEA) at that rate, switches itself to
``baud``, sends the rate (UBX-CFG-RATE; PMTK220) and the message selection (UBX-CFG-MSG NAV-PVT
on; PMTK314), and waits ``ack_timeout_s`` on the injected clock for the ACK. No answer: next
candidate. A receiver that falls silent for ``reconfigure_after_s`` (a power cycle puts it back at
9600) is configured again. UBX-CFG-VALSET (generation-9 receivers) is not sent: M8-class receivers,
the usual Pi GPS, ACK the legacy messages, and the M9/M10 still accept them.
"""

from __future__ import annotations

import math
from typing import Any

import pynmea2
from pyubx2 import SET, VALCKSUM, UBXMessage, UBXParseError, UBXReader

from mavfc.hal.base import GpsSample
from mavfc.msgs import DeviceHealth

UBX_SYNC = b"\xb5\x62"
MAX_UBX_PAYLOAD = 1024
MAX_NMEA_LEN = 100  # 82 by the standard; some receivers' proprietary sentences are longer
MAX_BUFFER = 8192
SWITCH_PAUSE_US = 20_000  # the receiver applies a port change after the message; give it time
KNOTS_TO_M_S = 1852.0 / 3600.0
NMEA_UERE_M = 2.5  # HDOP -> eph: NMEA has no accuracy estimate (GST aside); a typical UERE
CANDIDATE_BAUDS = (9600, 38400, 57600, 115200, 230400)
INJECT_BURST_BYTES = 2048  # corrections allowed to wait in the UART's buffer (Linux's holds 4 KiB)
PMTK_OUTPUT = "0,1,1,1,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0"  # GLL off, RMC, VTG, GGA, GSA on, GSV off


def nmea_sentence(body: str) -> bytes:
    """``$BODY*CS\\r\\n`` with the NMEA checksum (pynmea2's)."""
    return f"${body}*{pynmea2.NMEASentence.checksum(body):02X}\r\n".encode("ascii")


def ubx_fix_type(fix_type: int, fix_ok: int, diff: int, carrier: int) -> int:
    """UBX NAV-PVT fixType and flags -> MAVLink GPS_FIX_TYPE."""
    if not fix_ok or fix_type not in (2, 3, 4):
        return 1  # NO_FIX (dead reckoning alone and time-only fixes are not position fixes)
    if fix_type == 2:
        return 2
    return {1: 5, 2: 6}.get(carrier, 4 if diff else 3)


class GpsReceiver:
    """One receiver on one serial port. ``protocol`` is ``"ubx"`` or ``"nmea"``."""

    def __init__(self, port: Any, *, clock: Any, protocol: str = "ubx", rate_hz: float = 5.0, baud: int = 115200,
                 boot_baud: int = 9600, ack_timeout_s: float = 0.5, stale_after_s: float = 2.0,
                 reconfigure_after_s: float = 5.0, name: str = "gps") -> None:
        if protocol not in ("ubx", "nmea"):
            raise ValueError(f"GPS protocol must be 'ubx' or 'nmea', got {protocol!r}")
        if not 0.1 <= rate_hz <= 25.0:
            raise ValueError(f"GPS rate_hz must be in [0.1, 25], got {rate_hz}")
        self.port = port
        self.clock = clock
        self.protocol = protocol
        self.rate_hz = rate_hz
        self.baud = baud
        self.name = name
        self._bauds = tuple(dict.fromkeys((boot_baud, baud, *CANDIDATE_BAUDS)))
        self._ack_timeout_us = int(ack_timeout_s * 1e6)
        self._stale_us = int(stale_after_s * 1e6)
        self._reconfigure_us = int(reconfigure_after_s * 1e6)
        self._buf = bytearray()
        # counters (health, bench, tests)
        self.garbage_bytes = 0
        self.checksum_errors = 0
        self.parse_errors = 0
        self.messages = 0
        self.fixes = 0
        self.naks = 0
        self.config_attempts = 0
        self.io_errors = 0
        self.injected_bytes = 0  # RTCM corrections written (inject)
        self.injected_dropped = 0  # ... and dropped: more than the line carries
        self._inject_credit = float(INJECT_BURST_BYTES)
        self._inject_t_us = -1
        # configuration state
        self.configured = False
        self._candidate = -1
        self._deadline_us = 0
        self._config_due_us: int | None = None
        self._switch_due_us: int | None = None
        self._pending_acks: set[tuple[int, int]] = set()
        self._last_fix_us: int | None = None
        self._last_msg_us = clock.now_us()
        # NMEA epoch assembly
        self._vel_ne: tuple[float, float] | None = None
        self._gsa_mode = 0
        self._vdop = math.nan
        self._last_alt: tuple[float, float] | None = None  # (utc seconds of day, altitude)
        self._start_attempt()

    # ------------------------------------------------------------------ configuration
    def _write(self, data: bytes) -> bool:
        try:
            self.port.write(data)
        except OSError:
            self.io_errors += 1
            return False
        return True

    def inject(self, data: bytes) -> int:
        """RTK/DGPS corrections (RTCM 3) to the receiver, which takes them on the same UART input
        (CFG-PRT enables RTCM 3 in, as PX4's driver does); the bytes written. An NMEA receiver is
        sent them too: one that has no correction input ignores them.

        Never more than the line carries: a byte budget refilled at ``baud / 10`` bytes a second
        (at most INJECT_BURST_BYTES waiting) drops a message that does not fit, whole, and counts
        it. Why: this runs in the control loop, and a write into a full UART buffer blocks (a
        stream of 2 kB/s into a receiver left at 9600 baud would fill Linux's 4 KiB in 4 s)."""
        if not data:
            return 0
        now = self.clock.now_us()
        if self._inject_t_us >= 0:
            baud = getattr(self.port, "baudrate", self.baud) or self.baud
            self._inject_credit = min(INJECT_BURST_BYTES,
                                      self._inject_credit + (now - self._inject_t_us) * 1e-6 * baud / 10.0)
        self._inject_t_us = now
        if len(data) > self._inject_credit:
            self.injected_dropped += len(data)
            return 0
        if not self._write(data):
            return 0
        self._inject_credit -= len(data)
        self.injected_bytes += len(data)
        return len(data)

    def _start_attempt(self) -> None:
        """Step 1 of an attempt: the port change, sent at the candidate rate. Step 2 (our own
        switch to ``baud``) waits until those bytes are on the wire, step 3 (:meth:`_send_config`)
        another ``SWITCH_PAUSE_US`` for the receiver to change its rate: timed on the injected
        clock, never by blocking (``flush()`` at 9600 baud would stall the loop for 30 ms)."""
        self._candidate = (self._candidate + 1) % len(self._bauds)
        self.config_attempts += 1
        self.configured = False
        candidate = self._bauds[self._candidate]
        self._set_baud(candidate)
        if self.protocol == "ubx":
            msg = UBXMessage("CFG", "CFG-PRT", SET, portID=1, charLen=3, parity=4, nStopBits=0,
                             baudRate=self.baud, inUBX=1, inNMEA=1, inRTCM3=1, outUBX=1, outNMEA=0).serialize()
        else:
            msg = nmea_sentence(f"PMTK251,{self.baud}")
        self._write(msg)
        now = self.clock.now_us()
        self._switch_due_us = now + len(msg) * 10 * 1_000_000 // candidate + 2_000
        self._config_due_us = None
        self._pending_acks = set()
        self._deadline_us = self._switch_due_us + SWITCH_PAUSE_US + self._ack_timeout_us

    def _switch(self, now: int) -> None:
        """Step 2: our side to the new rate; what arrived at the old one is noise now."""
        self._switch_due_us = None
        self._set_baud(self.baud)
        self._drain_input()
        self._config_due_us = now + SWITCH_PAUSE_US

    def _set_baud(self, baud: int) -> None:
        try:
            self.port.baudrate = baud
        except (OSError, ValueError):
            self.io_errors += 1

    def _send_config(self) -> None:
        """Step 3, at the new rate: navigation rate and message selection, then wait for the ACKs."""
        self._config_due_us = None
        period_ms = int(round(1000.0 / self.rate_hz))
        if self.protocol == "ubx":
            self._write(UBXMessage("CFG", "CFG-RATE", SET, measRate=period_ms, navRate=1, timeRef=1).serialize())
            self._write(UBXMessage("CFG", "CFG-MSG", SET, msgClass=0x01, msgID=0x07, rateUART1=1).serialize())
            self._pending_acks = {(0x06, 0x08), (0x06, 0x01)}
        else:
            self._write(nmea_sentence(f"PMTK220,{period_ms}"))
            self._write(nmea_sentence(f"PMTK314,{PMTK_OUTPUT}"))
            self._pending_acks = {(220, 0), (314, 0)}

    def _drain_input(self) -> None:
        try:
            n = self.port.in_waiting
            if n:
                self.garbage_bytes += len(self.port.read(n))
        except OSError:
            self.io_errors += 1
        self._buf.clear()

    def _ack(self, key: tuple[int, int], ok: bool) -> None:
        if key not in self._pending_acks:
            return
        self._pending_acks.discard(key)
        if not ok:
            self.naks += 1
        if not self._pending_acks:
            self.configured = True

    # ------------------------------------------------------------------ polling
    def read(self) -> GpsSample | None:
        now = self.clock.now_us()
        try:
            n = self.port.in_waiting
            data = self.port.read(min(n, 4096)) if n else b""
        except OSError:
            self.io_errors += 1
            data = b""
        newest: GpsSample | None = None
        if self._switch_due_us is not None and now >= self._switch_due_us:
            self._switch(now)
        if self._config_due_us is not None and now >= self._config_due_us:
            self._send_config()
        if data:
            self._buf += data
            newest = self._parse(now)
        if not self.configured and self._switch_due_us is None and self._config_due_us is None \
                and now >= self._deadline_us:
            if self._last_fix_us is not None and now - self._last_fix_us < self._stale_us:
                self.configured = True  # fixes flow although nothing was acknowledged (NMEA-only receiver)
            else:
                self._start_attempt()
        elif self.configured and now - self._last_msg_us > self._reconfigure_us:
            self._last_msg_us = now
            self._candidate = -1  # silence most likely means a power cycle: factory rate first
            self._start_attempt()
        return newest

    def _parse(self, now: int) -> GpsSample | None:
        buf = self._buf
        newest = None
        i = 0
        while i < len(buf):
            b = buf[i]
            if b == 0xB5:
                if i + 6 > len(buf):
                    break
                if buf[i + 1] != 0x62:
                    i += 1
                    self.garbage_bytes += 1
                    continue
                length = buf[i + 4] | (buf[i + 5] << 8)
                if length > MAX_UBX_PAYLOAD:
                    i += 2
                    self.garbage_bytes += 2
                    continue
                end = i + 8 + length
                if end > len(buf):
                    break
                frame = bytes(buf[i:end])
                try:
                    msg = UBXReader.parse(frame, validate=VALCKSUM)
                except UBXParseError as exc:
                    if "checksum" in str(exc).lower():
                        self.checksum_errors += 1
                    else:
                        self.parse_errors += 1
                    i += 2  # resynchronise inside the bad frame
                    continue
                except Exception:  # noqa: BLE001 - a library decode error must never stop the vehicle
                    self.parse_errors += 1
                    i += 2
                    continue
                i = end
                try:
                    sample = self._on_ubx(msg, now)
                except (ValueError, TypeError, AttributeError):  # a field missing or of the wrong type
                    self.parse_errors += 1
                    sample = None
            elif b == 0x24:  # '$'
                nl = buf.find(b"\n", i, i + MAX_NMEA_LEN)
                if nl < 0:
                    if len(buf) - i >= MAX_NMEA_LEN:
                        i += 1
                        self.garbage_bytes += 1
                        continue
                    break
                line = bytes(buf[i:nl]).strip()
                i = nl + 1
                sample = self._on_nmea_line(line, now)
            else:
                i += 1
                self.garbage_bytes += 1
                continue
            if sample is not None:
                newest = sample
        del buf[:i]
        if len(buf) > MAX_BUFFER:
            self.garbage_bytes += len(buf)
            buf.clear()
        return newest

    # ------------------------------------------------------------------ UBX
    def _on_ubx(self, msg: Any, now: int) -> GpsSample | None:
        self.messages += 1
        self._last_msg_us = now
        ident = msg.identity
        if ident in ("ACK-ACK", "ACK-NAK"):
            self._ack((msg.clsID, msg.msgID), ident == "ACK-ACK")
            return None
        if ident != "NAV-PVT":
            return None
        fix = ubx_fix_type(msg.fixType, msg.gnssFixOk, msg.diffSoln, msg.carrSoln)
        if getattr(msg, "invalidLlh", 0):
            fix = 1
        # NAV-PVT has one DOP (position); PX4's u-blox driver reports it as both hdop and vdop too
        pdop = float(msg.pDOP)
        sample = GpsSample(now, float(msg.lat), float(msg.lon), msg.hMSL * 1e-3,
                           (msg.velN * 1e-3, msg.velE * 1e-3, msg.velD * 1e-3), fix, int(msg.numSV),
                           msg.hAcc * 1e-3, msg.vAcc * 1e-3, msg.height * 1e-3, msg.sAcc * 1e-3,
                           math.radians(float(msg.headAcc)), pdop, pdop)
        return self._accept(sample, now)

    def _accept(self, sample: GpsSample, now: int) -> GpsSample:
        self.fixes += 1
        self._last_fix_us = now
        return sample

    # ------------------------------------------------------------------ NMEA
    def _on_nmea_line(self, line: bytes, now: int) -> GpsSample | None:
        try:
            text = line.decode("ascii")
            msg = pynmea2.parse(text, check=True)
        except pynmea2.ChecksumError:
            self.checksum_errors += 1
            return None
        except (UnicodeDecodeError, pynmea2.ParseError, ValueError, TypeError, AttributeError):
            self.parse_errors += 1
            return None
        self.messages += 1
        self._last_msg_us = now
        try:
            return self._on_nmea(msg, now)
        except (ValueError, TypeError, AttributeError):  # a field that parses as the wrong type
            self.parse_errors += 1
            return None

    def _on_nmea(self, msg: Any, now: int) -> GpsSample | None:
        if isinstance(msg, pynmea2.ProprietarySentence):
            if msg.manufacturer == "MTK" and len(msg.data) >= 3 and msg.data[0] == "001":  # PMTK001,cmd,flag
                self._ack((int(msg.data[1]), 0), msg.data[2] == "3")
            return None
        kind = getattr(msg, "sentence_type", "")
        if kind == "RMC":
            if msg.status == "A" and msg.spd_over_grnd not in (None, ""):
                self._set_velocity(float(msg.spd_over_grnd) * KNOTS_TO_M_S, msg.true_course)
            return None
        if kind == "VTG":
            if msg.spd_over_grnd_kts not in (None, ""):
                self._set_velocity(float(msg.spd_over_grnd_kts) * KNOTS_TO_M_S, msg.true_track)
            return None
        if kind == "GSA":
            self._gsa_mode = int(msg.mode_fix_type or 0)
            self._vdop = float(msg.vdop) if msg.vdop else math.nan
            return None
        if kind != "GGA":
            return None
        quality = int(msg.gps_qual or 0)
        if quality == 0 or not msg.lat or not msg.lon or msg.altitude is None:
            return None
        alt = float(msg.altitude)
        hdop = float(msg.horizontal_dil) if msg.horizontal_dil else math.nan
        t = msg.timestamp
        tod = t.hour * 3600 + t.minute * 60 + t.second + t.microsecond * 1e-6 if t is not None else math.nan
        vd = 0.0
        if self._last_alt is not None and math.isfinite(tod):
            dt = (tod - self._last_alt[0]) % 86400.0
            if 0.0 < dt <= 2.0:
                vd = -(alt - self._last_alt[1]) / dt  # NMEA has no vertical velocity: from altitude steps
        self._last_alt = (tod, alt)
        vn, ve = self._vel_ne if self._vel_ne is not None else (math.nan, math.nan)
        self._vel_ne = None  # one epoch's velocity is used once
        fix = {1: 3, 2: 4, 4: 6, 5: 5}.get(quality, 1)  # 6 = dead reckoning -> no fix
        if fix == 3 and self._gsa_mode == 2:
            fix = 2
        vdop = self._vdop
        sep = float(msg.geo_sep) if msg.geo_sep not in (None, "") else math.nan  # geoid above the ellipsoid
        sample = GpsSample(now, float(msg.latitude), float(msg.longitude), alt, (vn, ve, vd), fix,
                           int(msg.num_sats or 0), hdop * NMEA_UERE_M,
                           (vdop if math.isfinite(vdop) else 1.5 * hdop) * NMEA_UERE_M, alt + sep, math.nan,
                           math.nan, hdop, vdop)
        return self._accept(sample, now)

    def _set_velocity(self, speed_m_s: float, course: Any) -> None:
        if course in (None, ""):
            if speed_m_s == 0.0:
                self._vel_ne = (0.0, 0.0)
            return
        c = math.radians(float(course))
        self._vel_ne = (speed_m_s * math.cos(c), speed_m_s * math.sin(c))

    # ------------------------------------------------------------------ health
    def health(self) -> DeviceHealth:
        now = self.clock.now_us()
        chip = "ublox" if self.protocol == "ubx" else "nmea"
        present = self.messages > 0
        if not self.configured:
            reason = f"GPS: no answer to the configuration at {self._bauds[self._candidate]} baud"
        elif self._last_fix_us is None or now - self._last_fix_us > self._stale_us:
            reason = "GPS: no fix data for %.1f s" % (self._stale_us / 1e6)
        else:
            reason = ""
        errors = self.checksum_errors + self.parse_errors + self.io_errors
        return DeviceHealth(self.name, chip, present, True, not reason, errors, reason)

