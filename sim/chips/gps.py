"""An emulated serial GPS receiver with the pyserial surface the driver uses (``read``, ``write``,
``in_waiting``, a settable ``baudrate``, ``reset_input_buffer``, ``close``).

It behaves like the receivers a Pi build carries, so the driver's boot configuration is tested
for real:

* ``protocol="ubx"``: a u-blox M8. Factory state: 9600 baud, 1 Hz, NMEA out (RMC, VTG, GGA,
  GSA), NAV-PVT off. It answers UBX-CFG-PRT (baud and output protocols), CFG-RATE and CFG-MSG
  with ACK-ACK (anything else in class CFG with ACK-NAK). The CFG-PRT acknowledgement goes out at
  the old rate, then the port switches, as on the real part.
* ``protocol="nmea"``: a MediaTek (PMTK) receiver: 9600 baud, 1 Hz, NMEA; PMTK251 (baud, no
  reply), PMTK220 (rate) and PMTK314 (sentences) answered ``$PMTK001,<cmd>,3``.
* Both sides of the line have a rate: bytes the host writes at a baud the receiver is not set to
  arrive as garbage and are ignored; bytes the receiver sends at a baud the host is not set to
  reach the host as garbage. Output drains at ``baud / 10`` bytes per second on ``clock_us``, so
  a fast rate at 9600 baud overruns as it would.
* RTCM 3 corrections written to it (RTK / DGPS) are framed and CRC-checked and counted
  (``rtcm_frames``, ``rtcm_bad``); they do not change the solution (no RTK model).

``feed()`` returns the simulator's current GPS solution (:class:`mavfc.hal.base.GpsSample`, as the
GPS model delivers it, latency included), or ``None`` when the receiver has no fix. It is polled
on every port access (keep it cheap): a solution with a new ``timestamp_sample_us`` goes out at
the next due epoch, and the epochs lock onto the model's, so the receiver adds only the line's
time to the model's latency. Messages are generated with pyubx2 and pynmea2, not by hand, and
RTCM 3 frames are checked with pyrtcm's CRC-24Q.
"""

from __future__ import annotations

import datetime as dt
import math
import random
from collections.abc import Callable

import pynmea2
from pyrtcm import calc_crc24q
from pyubx2 import GET, SET, UBXMessage, UBXReader

from mavfc.drivers.gps import KNOTS_TO_M_S, NMEA_UERE_M, nmea_sentence
from mavfc.hal.base import GpsSample

EPOCH = dt.datetime(2026, 12, 15, 12, 0, 0, tzinfo=dt.timezone.utc)
_GPS_EPOCH = dt.datetime(1980, 1, 6, tzinfo=dt.timezone.utc)
TX_BUFFER = 4096  # bytes (u-blox M8: 4 kB per port)


def rtcm3_frame(message: bytes) -> bytes:
    """One RTCM 3 frame around ``message`` (at most 1023 bytes), as a base station sends it: the
    preamble, the 10-bit length, the message and its CRC-24Q (pyrtcm's)."""
    head = bytes((0xD3, (len(message) >> 8) & 0x03, len(message) & 0xFF)) + message
    return head + calc_crc24q(head).to_bytes(3, "big")


class EmulatedGpsSerial:
    def __init__(self, feed: Callable[[], GpsSample | None], clock_us: Callable[[], int], protocol: str = "ubx",
                 *, factory_baud: int = 9600, seed: int = 0) -> None:
        if protocol not in ("ubx", "nmea"):
            raise ValueError(f"protocol must be 'ubx' or 'nmea', got {protocol!r}")
        self.feed = feed
        self.clock_us = clock_us
        self.protocol = protocol
        self.timeout = 0
        self.baudrate = factory_baud  # the host side's setting (pyserial attribute)
        self.receiver_baud = factory_baud
        self.period_ms = 1000
        self.out_nmea = True
        self.out_ubx = protocol == "ubx"
        self.nav_pvt = False
        self.nmea_sentences = {"RMC", "VTG", "GGA", "GSA"}
        self._rx = bytearray()  # host -> receiver, waiting to be parsed
        self.rtcm_frames = 0  # RTCM 3 corrections received whole (a u-blox takes them on UART1 in)
        self.rtcm_bad = 0  # RTCM 3 frames with a bad CRC (a lost fragment), dropped as the receiver does
        self._tx: list[tuple[int, bytes]] = []  # (baud it is sent at, bytes) receiver -> host, not yet on the wire
        self._host = bytearray()  # bytes that reached the host's UART
        self._tx_credit = 0.0
        self._last_us = clock_us()
        self._next_epoch_us = self._last_us + self.period_ms * 1000
        self._rng = random.Random(f"emulated-gps:{seed}")
        self._last_fix_stamp: int | None = None
        self._seen_stamp: int | None = None  # newest solution the feed has shown, and since when
        self._seen_us = self._last_us
        self.garbage_in = 0  # bytes written at the wrong baud
        self.tx_overruns = 0  # messages dropped because the line is too slow for the output
        self.epochs = 0
        self.acks = 0
        self.naks = 0
        self.closed = False

    # ------------------------------------------------------------------ pyserial surface
    @property
    def in_waiting(self) -> int:
        self._pump()
        return len(self._host)

    def read(self, size: int = 1) -> bytes:
        self._pump()
        out = bytes(self._host[:size])
        del self._host[:size]
        return out

    def write(self, data: bytes) -> int:
        if self.closed:
            raise OSError("port closed")
        self._pump()
        if self.baudrate != self.receiver_baud:
            self.garbage_in += len(data)
        else:
            self._rx += data
            self._handle_input()
        return len(data)

    def reset_input_buffer(self) -> None:
        self._pump()
        self._host.clear()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    # ------------------------------------------------------------------ time
    def _pump(self) -> None:
        now = self.clock_us()
        if now >= self._next_epoch_us:
            self._epoch(now)
        else:
            self._watch_feed(now)
        elapsed = now - self._last_us
        self._last_us = now
        self._tx_credit = min(self._tx_credit + elapsed * 1e-6 * self.receiver_baud / 10.0, 4096.0)
        while self._tx and self._tx_credit >= 1.0:
            baud, chunk = self._tx[0]
            n = min(len(chunk), int(self._tx_credit))
            part, rest = chunk[:n], chunk[n:]
            self._tx_credit -= n
            if baud == self.baudrate:
                self._host += part
            else:  # a UART at the wrong rate decodes noise
                self._host += bytes(self._rng.randrange(256) for _ in part)
            if rest:
                self._tx[0] = (baud, rest)
            else:
                self._tx.pop(0)
        if len(self._host) > 65536:  # the host's kernel buffer overflows: oldest bytes lost
            del self._host[:-65536]

    def _watch_feed(self, now: int) -> None:
        """Between epochs: note when the model's next solution appears (for the epoch phase)."""
        fix = self.feed()
        stamp = None if fix is None else fix.timestamp_sample_us
        if stamp != self._seen_stamp:
            self._seen_stamp, self._seen_us = stamp, now

    def _send(self, data: bytes) -> None:
        if sum(len(c) for _, c in self._tx) + len(data) > TX_BUFFER:
            self.tx_overruns += 1  # the receiver's transmit buffer is full: the message is lost
            return
        self._tx.append((self.receiver_baud, data))

    # ------------------------------------------------------------------ configuration input
    def _handle_input(self) -> None:
        buf = self._rx
        while buf:
            if buf[0] == 0xD3:  # RTCM 3: preamble, 10-bit length, message, CRC-24Q
                if len(buf) < 3:
                    return
                end = 3 + (((buf[1] & 0x03) << 8) | buf[2]) + 3
                if len(buf) < end:
                    return
                frame = bytes(buf[:end])
                del buf[:end]
                if calc_crc24q(frame[:-3]) == int.from_bytes(frame[-3:], "big"):
                    self.rtcm_frames += 1
                else:
                    self.rtcm_bad += 1
            elif buf[0] == 0xB5 and (len(buf) < 2 or buf[1] == 0x62):
                if len(buf) < 6:
                    return
                end = 8 + (buf[4] | (buf[5] << 8))
                if len(buf) < end:
                    return
                frame = bytes(buf[:end])
                del buf[:end]
                self._on_ubx(frame)
            elif buf[0] == 0x24:
                nl = buf.find(b"\n")
                if nl < 0:
                    return
                line = bytes(buf[:nl]).strip()
                del buf[:nl + 1]
                self._on_nmea(line)
            else:
                del buf[0]

    def _ack(self, cls_id: int, msg_id: int, ok: bool) -> None:
        self.acks += ok
        self.naks += not ok
        self._send(UBXMessage("ACK", "ACK-ACK" if ok else "ACK-NAK", GET, clsID=cls_id, msgID=msg_id).serialize())

    def _on_ubx(self, frame: bytes) -> None:
        if self.protocol != "ubx":
            return
        try:
            msg = UBXReader.parse(frame, msgmode=SET)
        except Exception:  # noqa: BLE001 - a bad frame is ignored, as the receiver does
            return
        cls_id, msg_id = frame[2], frame[3]
        if cls_id != 0x06:
            return
        ident = msg.identity
        if ident == "CFG-PRT" and msg.portID == 1:
            self._ack(cls_id, msg_id, True)  # at the old rate, then switch
            self.receiver_baud = int(msg.baudRate)
            self.out_ubx, self.out_nmea = bool(msg.outUBX), bool(msg.outNMEA)
        elif ident == "CFG-RATE" and 25 <= msg.measRate <= 10000:
            self.period_ms = int(msg.measRate)
            self._next_epoch_us = self._last_us + self.period_ms * 1000
            self._ack(cls_id, msg_id, True)
        elif ident == "CFG-MSG":
            if (msg.msgClass, msg.msgID) == (0x01, 0x07):
                self.nav_pvt = bool(msg.rateUART1)
            self._ack(cls_id, msg_id, True)
        else:
            self._ack(cls_id, msg_id, False)

    def _on_nmea(self, line: bytes) -> None:
        if self.protocol != "nmea":
            return
        try:
            msg = pynmea2.parse(line.decode("ascii"), check=True)
        except (UnicodeDecodeError, pynmea2.ParseError, ValueError):
            return
        if not isinstance(msg, pynmea2.ProprietarySentence) or msg.manufacturer != "MTK" or not msg.data:
            return
        cmd, args = msg.data[0], msg.data[1:]
        if cmd == "251" and args:
            self.receiver_baud = int(args[0])  # MTK switches without a reply
        elif cmd == "220" and args and 100 <= int(args[0]) <= 10000:
            self.period_ms = int(args[0])
            self._next_epoch_us = self._last_us + self.period_ms * 1000
            self._send(nmea_sentence("PMTK001,220,3"))
        elif cmd == "314" and len(args) >= 5:
            names = ("GLL", "RMC", "VTG", "GGA", "GSA")
            self.nmea_sentences = {n for n, a in zip(names, args) if a != "0"}
            self._send(nmea_sentence("PMTK001,314,3"))
        else:
            self._send(nmea_sentence(f"PMTK001,{cmd},1"))  # unsupported

    # ------------------------------------------------------------------ output
    def _epoch(self, t_us: int) -> None:
        """An epoch is due. The solution goes out when the simulator's GPS model has a new one, and
        the next epoch is scheduled one period after that solution *appeared* (so the output locks
        onto the model's own epochs and the receiver adds only the line's time to the model's
        latency, which is what the estimator is told). No new solution within a period: the last
        one is repeated, as a receiver coasts."""
        fix = self.feed()
        period = self.period_ms * 1000
        stamp = None if fix is None else fix.timestamp_sample_us
        if stamp != self._seen_stamp:
            self._seen_stamp, self._seen_us = stamp, t_us
        if fix is not None and stamp == self._last_fix_stamp and t_us - self._next_epoch_us < period:
            return  # nothing new yet: wait for it
        self._last_fix_stamp = stamp
        waited = t_us - self._seen_us if fix is not None else 0
        self._next_epoch_us = t_us + period - min(waited, period // 2)
        self.epochs += 1
        utc = EPOCH + dt.timedelta(microseconds=t_us)
        if self.out_ubx and self.nav_pvt:
            self._send(self._nav_pvt(fix, utc))
        if self.out_nmea:
            for s in self._nmea_epoch(fix, utc):
                self._send(s)

    @staticmethod
    def _nav_pvt(fix: GpsSample | None, utc: dt.datetime) -> bytes:
        itow = int(((utc - _GPS_EPOCH).total_seconds() % 604800) * 1000)
        common = dict(iTOW=itow, year=utc.year, month=utc.month, day=utc.day, hour=utc.hour, min=utc.minute,
                      second=utc.second, validDate=1, validTime=1, nano=utc.microsecond * 1000)
        if fix is None or fix.fix_type < 2:
            return UBXMessage("NAV", "NAV-PVT", GET, fixType=0, gnssFixOk=0, hAcc=99_000_000, vAcc=99_000_000,
                              **common).serialize()
        vn, ve, vd = fix.vel_ned_m_s
        fix_type = 2 if fix.fix_type == 2 else 3
        ellipsoid = fix.alt_ellipsoid_m if math.isfinite(fix.alt_ellipsoid_m) else fix.alt_amsl_m
        s_acc = fix.speed_acc_m_s if math.isfinite(fix.speed_acc_m_s) else 0.3
        head_acc = math.degrees(fix.heading_acc_rad) if math.isfinite(fix.heading_acc_rad) else 50.0
        pdop = math.hypot(fix.hdop, fix.vdop) if math.isfinite(fix.hdop + fix.vdop) else 1.2
        return UBXMessage(
            "NAV", "NAV-PVT", GET, fixType=fix_type, gnssFixOk=1, diffSoln=int(fix.fix_type >= 4),
            carrSoln={5: 1, 6: 2}.get(fix.fix_type, 0), numSV=fix.satellites, lat=fix.lat_deg, lon=fix.lon_deg,
            height=int(round(ellipsoid * 1000)), hMSL=int(round(fix.alt_amsl_m * 1000)),
            hAcc=int(round(fix.eph_m * 1000)), vAcc=int(round(fix.epv_m * 1000)),
            velN=int(round(vn * 1000)), velE=int(round(ve * 1000)), velD=int(round(vd * 1000)),
            gSpeed=int(round(math.hypot(vn, ve) * 1000)), headMot=math.degrees(math.atan2(ve, vn)) % 360.0,
            sAcc=int(round(s_acc * 1000)), headAcc=min(head_acc, 180.0), pDOP=min(pdop, 99.0),
            **common).serialize()

    def _nmea_epoch(self, fix: GpsSample | None, utc: dt.datetime) -> list[bytes]:
        hms = utc.strftime("%H%M%S") + f".{utc.microsecond // 10000:02d}"
        ok = fix is not None and fix.fix_type >= 2
        if ok:
            assert fix is not None
            lat, lon = fix.lat_deg, fix.lon_deg
            la = f"{int(abs(lat)):02d}{(abs(lat) % 1.0) * 60.0:010.7f}", "N" if lat >= 0 else "S"
            lo = f"{int(abs(lon)):03d}{(abs(lon) % 1.0) * 60.0:010.7f}", "E" if lon >= 0 else "W"
            vn, ve, _ = fix.vel_ned_m_s
            knots = math.hypot(vn, ve) / KNOTS_TO_M_S
            course = f"{math.degrees(math.atan2(ve, vn)) % 360.0:.2f}"
            quality = {4: "2", 5: "5", 6: "4"}.get(fix.fix_type, "1")
            hdop = fix.hdop if math.isfinite(fix.hdop) else fix.eph_m / NMEA_UERE_M
            vdop = fix.vdop if math.isfinite(fix.vdop) else fix.epv_m / NMEA_UERE_M
            sats, mode, alt = f"{fix.satellites:02d}", str(min(fix.fix_type, 3)), f"{fix.alt_amsl_m:.3f}"
            sep = fix.alt_ellipsoid_m - fix.alt_amsl_m
            geoid = f"{sep:.1f}" if math.isfinite(sep) else ""
        else:
            la = lo = ("", "")
            knots, course, quality, hdop, vdop, sats, mode, alt = 0.0, "", "0", 99.99, 99.99, "00", "1", ""
            geoid = ""
        out: list[tuple[str, tuple[str, ...]]] = []
        date = utc.strftime("%d%m%y")
        if "RMC" in self.nmea_sentences:
            out.append(("RMC", (hms, "A" if ok else "V", *la, *lo, f"{knots:.3f}" if ok else "", course, date,
                                "", "", "A" if ok else "N")))
        if "VTG" in self.nmea_sentences:
            out.append(("VTG", (course, "T", "", "M", f"{knots:.3f}" if ok else "", "N",
                                f"{knots * 1.852:.3f}" if ok else "", "K", "A" if ok else "N")))
        if "GGA" in self.nmea_sentences:
            out.append(("GGA", (hms, *la, *lo, quality, sats, f"{hdop:.2f}", alt, "M", geoid, "M", "", "")))
        if "GSA" in self.nmea_sentences:
            prns = [f"{i + 1:02d}" for i in range(min(fix.satellites, 12))] if ok and fix else []
            prns += [""] * (12 - len(prns))
            out.append(("GSA", ("A", mode, *prns, f"{math.hypot(hdop, vdop):.2f}", f"{hdop:.2f}", f"{vdop:.2f}")))
        return [(_talker(kind, fields) + "\r\n").encode("ascii") for kind, fields in out]


def _talker(kind: str, fields: tuple[str, ...]) -> str:
    """One GN-talker sentence rendered (with its checksum) by pynmea2."""
    cls = {"RMC": pynmea2.RMC, "VTG": pynmea2.VTG, "GGA": pynmea2.GGA, "GSA": pynmea2.GSA}[kind]
    return str(cls("GN", kind, fields))
