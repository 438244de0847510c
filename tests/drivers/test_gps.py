"""GPS receiver driver against the emulated u-blox / MTK receiver: boot configuration and baud
switch, UBX NAV-PVT and NMEA decoding, garbage and checksum errors, silence and reconfiguration."""

import math

import pynmea2
import pytest
from pyubx2 import GET, SET, UBXMessage

from mavfc.clock import LockstepClock
from mavfc.drivers.gps import GpsReceiver, nmea_sentence, ubx_fix_type
from mavfc.hal.base import GpsSample
from sim.chips.gps import EmulatedGpsSerial


def truth_at(t_us):
    t = t_us * 1e-6
    return GpsSample(t_us, 47.397742 + 2e-6 * t, 8.545594 - 1e-6 * t, 488.0 + 0.5 * t,
                     (0.25, -0.4, -0.5), 3, 14, 0.7, 1.1, 488.0 + 0.5 * t + 47.4, 0.035, math.radians(4.2),
                     0.28, 0.44)


def truth(clock):
    return truth_at(clock.now_us())


def make(protocol="ubx", feed=None, **kw):
    clock = LockstepClock()
    port = EmulatedGpsSerial(feed or (lambda: truth(clock)), clock.now_us, protocol)
    return clock, port, GpsReceiver(port, clock=clock, protocol=protocol, **kw)


def run(clock, drv, seconds, step_us=10_000):
    out = []
    for _ in range(int(seconds * 1e6 / step_us)):
        clock.advance_us(step_us)
        s = drv.read()
        if s is not None:
            out.append(s)
    return out


@pytest.mark.parametrize("protocol", ["ubx", "nmea"])
def test_boot_configures_baud_rate_and_messages(protocol):
    clock, port, drv = make(protocol, rate_hz=5.0, baud=115200, boot_baud=9600)
    samples = run(clock, drv, 3.0)
    assert drv.configured and drv.config_attempts == 1
    assert port.receiver_baud == 115200 and port.baudrate == 115200 and port.period_ms == 200
    if protocol == "ubx":
        assert port.nav_pvt and not port.out_nmea  # NAV-PVT on, NMEA off
    assert 13 <= len(samples) <= 15  # 5 Hz
    assert drv.checksum_errors == 0 and drv.parse_errors == 0 and drv.health().healthy


@pytest.mark.parametrize("protocol", ["ubx", "nmea"])
def test_fix_decoded_as_fed(protocol):
    clock, _, drv = make(protocol)
    s = run(clock, drv, 2.0)[-1]
    want = truth_at(s.timestamp_sample_us)  # stamped on arrival: the epoch plus the line's time
    assert s.lat_deg == pytest.approx(want.lat_deg, abs=2e-7) and s.lon_deg == pytest.approx(want.lon_deg, abs=2e-7)
    assert s.alt_amsl_m == pytest.approx(want.alt_amsl_m, abs=0.01)  # 10 ms at 0.5 m/s, at most
    assert s.fix_type == 3 and s.satellites == 14
    vn, ve, vd = s.vel_ned_m_s
    assert (vn, ve) == pytest.approx((0.25, -0.4), abs=2e-3)
    # UBX carries vertical velocity; NMEA has none and the driver differences the altitude
    assert vd == pytest.approx(-0.5, abs=1e-3 if protocol == "ubx" else 0.03)
    assert s.eph_m == pytest.approx(0.7, abs=0.02) and s.epv_m == pytest.approx(1.1, abs=0.02)
    assert clock.now_us() - 200_000 < s.timestamp_sample_us <= clock.now_us()
    # the ellipsoid height: UBX height, NMEA altitude + GGA geoid separation
    assert s.alt_ellipsoid_m - s.alt_amsl_m == pytest.approx(47.4, abs=0.01)
    if protocol == "ubx":  # sAcc / headAcc; NAV-PVT's one DOP (pDOP) is reported as both, like PX4
        assert s.speed_acc_m_s == pytest.approx(0.035, abs=1e-3)
        assert math.degrees(s.heading_acc_rad) == pytest.approx(4.2, abs=1e-3)
        assert s.hdop == s.vdop == pytest.approx(math.hypot(0.28, 0.44), abs=0.01)
    else:  # NMEA has no speed or course accuracy; HDOP from GGA, VDOP from GSA
        assert math.isnan(s.speed_acc_m_s) and math.isnan(s.heading_acc_rad)
        assert (s.hdop, s.vdop) == pytest.approx((0.28, 0.44), abs=0.01)


def test_restart_with_receiver_already_switched_to_the_fast_baud():
    clock, port, drv = make("ubx")
    run(clock, drv, 1.0)
    again = GpsReceiver(port, clock=clock, protocol="ubx")  # autopilot reboot: receiver stays at 115200
    assert len(run(clock, again, 2.0)) >= 9 and again.configured


def test_receiver_power_cycle_is_noticed_and_reconfigured():
    clock, port, drv = make("ubx", reconfigure_after_s=1.0, stale_after_s=0.5)
    run(clock, drv, 1.0)
    fresh = EmulatedGpsSerial(lambda: truth(clock), clock.now_us, "ubx")  # factory state: 9600 baud, NMEA
    fresh.baudrate = port.baudrate
    drv.port = fresh
    run(clock, drv, 0.9)
    assert not drv.health().healthy  # noise at the wrong rate: no fix
    samples = run(clock, drv, 2.0)
    assert samples and drv.configured and drv.config_attempts >= 2 and drv.health().healthy


def test_wrong_baud_bytes_are_garbage_both_ways():
    clock = LockstepClock()
    port = EmulatedGpsSerial(lambda: truth(clock), clock.now_us, "ubx")
    port.baudrate = 115200  # host at the wrong rate: receiver still at 9600
    port.write(UBXMessage("CFG", "CFG-RATE", 1, measRate=100, navRate=1, timeRef=1).serialize())
    assert port.garbage_in > 0 and port.period_ms == 1000
    clock.advance_us(2_100_000)
    junk = port.read(port.in_waiting)
    assert junk and b"$GN" not in junk  # NMEA sent at 9600 is noise at 115200


def test_no_receiver_unhealthy_and_cycles_baud_rates():
    clock = LockstepClock()
    port = EmulatedGpsSerial(lambda: None, clock.now_us, "ubx")
    port.protocol = "none"  # a device that answers nothing (wrong device on the UART)
    drv = GpsReceiver(port, clock=clock, ack_timeout_s=0.2)
    run(clock, drv, 1.5)
    h = drv.health()
    assert not h.healthy and "no answer" in h.reason and drv.config_attempts >= 5


def test_no_fix_reported_as_no_fix():
    clock, _, drv = make("ubx", feed=lambda: None)
    samples = run(clock, drv, 1.5)
    assert samples and all(s.fix_type == 1 for s in samples)
    clock, _, drv = make("nmea", feed=lambda: None)
    assert run(clock, drv, 1.5) == []  # GGA with quality 0: nothing to report
    assert "no fix" in drv.health().reason


class _Scripted:
    """A port that hands out scripted bytes in small pieces."""

    def __init__(self, data, chunk=7):
        self.data, self.chunk, self.baudrate, self.written = bytearray(data), chunk, 9600, []

    @property
    def in_waiting(self):
        return min(len(self.data), self.chunk)

    def read(self, n):
        out = bytes(self.data[:n])
        del self.data[:n]
        return out

    def write(self, b):
        self.written.append(bytes(b))


def _pvt(lat, lon):
    return UBXMessage("NAV", "NAV-PVT", GET, lat=lat, lon=lon, hMSL=500000, fixType=3, gnssFixOk=1, numSV=9,
                      hAcc=900, vAcc=1500).serialize()


def test_ubx_garbage_bad_checksum_and_split_frames_are_survived():
    good1, good2 = _pvt(47.1, 8.1), _pvt(47.2, 8.2)
    bad = bytearray(_pvt(10.0, 10.0))
    bad[-1] ^= 0xFF
    stream = b"\x00\xff\xb5\x00garbage" + good1 + bytes(bad) + b"\xb5\x62\x01\x07\xff\xff" + good2
    clock, port = LockstepClock(), _Scripted(b"")
    drv = GpsReceiver(port, clock=clock)
    clock.advance_us(100_000)
    drv.read()  # past the boot configuration's switch, which drains the input once
    port.data += stream
    got = []
    for _ in range(200):
        clock.advance_us(1000)
        s = drv.read()
        if s is not None:
            got.append(s)
    assert [round(s.lat_deg, 6) for s in got] == [47.1, 47.2]
    assert drv.checksum_errors == 1 and drv.garbage_bytes >= 10
    assert got[0].eph_m == pytest.approx(0.9) and got[0].epv_m == pytest.approx(1.5)


def test_nmea_garbage_and_checksum_errors_counted_never_raised():
    gga = "GNGGA,120000.00,4723.8645200,N,00832.7356400,E,1,10,0.40,488.000,M,0.0,M,,"
    good = nmea_sentence(gga)
    bad = good.replace(b"488.000", b"489.000")  # checksum no longer matches
    no_cs = b"$" + gga.encode() + b"\r\n"
    nonsense = b"$GNGGA,xx,yy,zz*00\r\n" + b"$\xff\xfe*12\r\n" + b"$" + b"A" * 150 + b"\r\n"
    clock, port = LockstepClock(), _Scripted(b"", chunk=13)
    drv = GpsReceiver(port, clock=clock, protocol="nmea")
    clock.advance_us(100_000)
    drv.read()  # past the boot configuration's switch, which drains the input once
    port.data += b"\x00\x01" + bad + no_cs + nonsense + good
    got = []
    for _ in range(300):
        clock.advance_us(1000)
        s = drv.read()
        if s is not None:
            got.append(s)
    assert len(got) == 1 and got[0].lat_deg == pytest.approx(47 + 23.86452 / 60, abs=1e-9)
    assert got[0].alt_amsl_m == 488.0 and got[0].satellites == 10
    assert drv.checksum_errors >= 3 and drv.garbage_bytes > 100


def test_pmtk_and_ubx_sentences_built_with_valid_checksums():
    s = nmea_sentence("PMTK220,200")
    assert s == b"$PMTK220,200*2C\r\n"
    assert pynmea2.parse(s.decode().strip(), check=True)


def test_ubx_fix_type_mapping():
    assert ubx_fix_type(3, 1, 0, 0) == 3 and ubx_fix_type(2, 1, 0, 0) == 2
    assert ubx_fix_type(3, 0, 0, 0) == 1  # gnssFixOK clear: not a fix
    assert ubx_fix_type(1, 1, 0, 0) == 1  # dead reckoning only
    assert ubx_fix_type(3, 1, 1, 0) == 4 and ubx_fix_type(3, 1, 1, 2) == 6 and ubx_fix_type(4, 1, 0, 1) == 5


def test_bad_arguments_refused():
    clock = LockstepClock()
    with pytest.raises(ValueError):
        GpsReceiver(_Scripted(b""), clock=clock, protocol="sirf")
    with pytest.raises(ValueError):
        GpsReceiver(_Scripted(b""), clock=clock, rate_hz=100.0)


def test_serial_oserror_mid_flight_is_counted_not_raised():
    clock, port, drv = make("ubx")
    run(clock, drv, 1.0)

    def broken(n=1):
        raise OSError(5, "Input/output error")

    port.read = broken
    assert run(clock, drv, 0.5) == []
    assert drv.io_errors > 0 and drv.health().errors >= drv.io_errors


def test_too_much_output_for_9600_baud_overruns_the_receiver_buffer():
    clock = LockstepClock()
    port = EmulatedGpsSerial(lambda: truth(clock), clock.now_us, "nmea")
    drv = GpsReceiver(port, clock=clock, protocol="nmea", rate_hz=10.0, baud=9600)  # ~3 kB/s into 960 B/s
    samples = run(clock, drv, 10.0)
    assert port.tx_overruns > 0 and len(samples) < 60  # far fewer than the 100 fixes asked for


def test_port_change_first_then_the_rest_after_a_pause_at_the_new_baud():
    bauds = []

    class Recording(_Scripted):
        baudrate = property(lambda self: bauds[-1] if bauds else 9600, lambda self, b: bauds.append(b))

    clock, port = LockstepClock(), Recording(b"")
    bauds.clear()  # the constructor's own setting
    drv = GpsReceiver(port, clock=clock, baud=115200, boot_baud=9600)
    assert [w[2:4] for w in port.written] == [b"\x06\x00"] and bauds == [9600]  # CFG-PRT at 9600
    clock.advance_us(20_000)
    drv.read()
    assert bauds == [9600]  # its 28 bytes take 29 ms on the wire at 9600 baud: not yet
    clock.advance_us(20_000)
    drv.read()
    assert bauds == [9600, 115200] and len(port.written) == 1  # switched; the receiver is switching too
    clock.advance_us(20_000)
    drv.read()
    assert [w[2:4] for w in port.written[1:]] == [b"\x06\x08", b"\x06\x01"]  # CFG-RATE, CFG-MSG at 115200


# --------------------------------------------------------------------------- in the loop


class _Latest:
    """Feed for an emulator: the simulator's newest sample of one sensor, held between samples."""

    def __init__(self, source, convert):
        self.source, self.convert, self.last = source, convert, None

    def __call__(self):
        s = self.source.read()
        if s is not None:
            self.last = s
        return None if self.last is None else self.convert(self.last)


def _fly_estimator(protocol):
    """The estimator SIL flight (takeoff to 2 m, a 2 m x 2 m step), with or without the slow sensors
    going through these drivers and their emulators; returns the estimate's horizontal and vertical
    error RMS over the second half."""
    from mavfc.drivers.bmp280 import Bmp280
    from mavfc.drivers.qmc5883l import Qmc5883l
    from mavfc.msgs import NavState
    from sim.chips.bmp280 import Bmp280Chip
    from sim.chips.i2c import EmulatedI2CBus
    from sim.chips.qmc5883l import Qmc5883lChip
    from sim.experiments import Pilot
    from sim.sil import Sil, SilConfig

    sil = Sil(SilConfig(feedback="estimator", seed=0))
    sim, hal, clock = sil.sim, sil.sim.hal(), sil.clock
    drivers = ()
    if protocol is not None:
        bus = EmulatedI2CBus()
        bus.attach(0x76, Bmp280Chip(_Latest(sim._baro_src, lambda b: (b.pressure_pa, b.temperature_c)), clock.now_us))
        bus.attach(0x0D, Qmc5883lChip(_Latest(sim._mag_src, lambda m: m.field_frd_gauss), clock.now_us))
        port = EmulatedGpsSerial(_Latest(sim._gps_src, lambda g: g), clock.now_us, protocol)
        hal.baro = Bmp280(bus, clock=clock, sleep=lambda s: None)
        hal.mag = Qmc5883l(bus, clock=clock, sleep=lambda s: None)
        hal.gps = GpsReceiver(port, clock=clock, protocol=protocol, rate_hz=10.0)
        drivers = (hal.baro, hal.mag, hal.gps)
    pilot = Pilot(sil)
    lpos = sil.bus.subscription("vehicle_local_position")
    errors = []

    def run(seconds):
        for k in range(int(seconds * 250)):
            sil.step()
            if k % 25 == 0:
                pilot.refresh()
            m = lpos.update()
            if m is not None and sil.t_s > 9.0:
                p = sim.state.position_ned
                errors.append((math.hypot(p[0] - m.position_ned_m[0], p[1] - m.position_ned_m[1]),
                               p[2] - m.position_ned_m[2]))

    run(0.5)
    pilot.set(position_ned_m=(0.0, 0.0, -2.0), yaw_rad=0.0)
    pilot.mode(NavState.POSCTL)
    pilot.arm()
    run(8.0)
    pilot.set(position_ned_m=(2.0, 2.0, -2.0))
    run(10.0)
    rms = [math.sqrt(sum(e[i] ** 2 for e in errors) / len(errors)) for i in (0, 1)]
    return rms, [d.health() for d in drivers]


def test_estimator_flies_on_these_drivers_nearly_as_on_the_simulator_hal():
    """Stamping matters: a baro stamped at the read (175 ms late with the IIR) or a GPS epoch
    drifting behind the model's tripled the horizontal error before they were fixed."""
    (h0, v0), _ = _fly_estimator(None)
    (h, v), health = _fly_estimator("ubx")
    assert all(d.healthy for d in health), health
    assert h < h0 + 0.015 and v < v0 + 0.01, ((h, v), (h0, v0))


def test_nmea_2d_fix_and_dgps_quality_map_to_mavlink_fix_types():
    clock = LockstepClock()
    fix = {"t": 2}
    port = EmulatedGpsSerial(lambda: truth(clock)._replace(fix_type=fix["t"]), clock.now_us, "nmea")
    drv = GpsReceiver(port, clock=clock, protocol="nmea")
    assert {s.fix_type for s in run(clock, drv, 2.0)[3:]} == {2}  # GSA mode 2 -> 2D
    fix["t"] = 4
    assert run(clock, drv, 1.0)[-1].fix_type == 4  # GGA quality 2 (DGPS) -> GPS_FIX_TYPE_DGPS


def test_rtcm_corrections_reach_the_receiver_and_the_fixes_go_on():
    """GPS_RTCM_DATA's bytes, written as they came: the receiver (RTCM 3 input enabled by CFG-PRT,
    as PX4 does) frames and checks them; a frame that lost a fragment fails its CRC there; UBX
    configuration and fixes are unaffected."""
    import random

    from pyrtcm import calc_crc24q
    from pyubx2 import UBXReader

    from sim.chips.gps import rtcm3_frame

    assert calc_crc24q(b"123456789") == 0xCDE703  # the CRC-24Q check value (the emulator's CRC)
    clock, port, drv = make("ubx", rate_hz=5.0, baud=115200, boot_baud=9600)
    run(clock, drv, 2.0)
    assert drv.configured
    rng = random.Random(2)
    frames = [rtcm3_frame(bytes(rng.randrange(256) for _ in range(n))) for n in (19, 300, 600)]
    stream = b"".join(frames)
    for i in range(0, len(stream), 180):  # as GPS_RTCM_DATA fragments arrive
        assert drv.inject(stream[i:i + 180]) == len(stream[i:i + 180])
    broken = rtcm3_frame(bytes(40))
    drv.inject(broken[:20] + broken[30:])  # a fragment lost: 10 bytes short, eating into the next frame
    drv.inject(rtcm3_frame(b"\x3e\xd0") * 3)  # the first of these is eaten, the rest resynchronise
    samples = run(clock, drv, 2.0)
    assert (port.rtcm_frames, port.rtcm_bad) == (3 + 1, 1)
    assert drv.injected_bytes == len(stream) + (46 - 10) + 3 * 8
    assert 9 <= len(samples) <= 11 and drv.checksum_errors == 0
    # CFG-PRT turns RTCM 3 input on (PX4's driver does too), beside UBX and NMEA
    recording = _Scripted(b"")
    GpsReceiver(recording, clock=LockstepClock(), protocol="ubx")
    prt = UBXReader.parse(recording.written[0], msgmode=SET)
    assert (prt.identity, prt.inUBX, prt.inNMEA, prt.inRTCM3) == ("CFG-PRT", 1, 1, 1)


def test_corrections_beyond_what_the_line_carries_are_dropped_not_queued():
    """A receiver left at 9600 baud carries 960 B/s: a 2 kB/s corrections stream must not fill the
    UART buffer (a write into a full one blocks the control loop). What does not fit is dropped,
    whole messages, and counted."""
    clock, port, drv = make("ubx", rate_hz=1.0, baud=9600, boot_baud=9600)
    run(clock, drv, 1.0)
    sent = 0
    for _ in range(50):  # 5 s of 2 kB/s, in 200-byte messages at 10 Hz
        clock.advance_us(100_000)
        drv.inject(bytes(200))
        sent += 200
        drv.read()
    assert drv.injected_bytes + drv.injected_dropped == sent
    assert drv.injected_bytes <= 2048 + 960 * 5 + 200  # the burst and the line's rate
    assert drv.injected_dropped > 3000
