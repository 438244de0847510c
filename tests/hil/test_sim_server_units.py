"""mavfc-sim's wire encoding at the edges of its fields."""

from __future__ import annotations

from mavfc.hal.base import TruthState
from mavfc.mavlink_dialect import mavlink as M
from sim.hil.server import HilSimServer, SimServerConfig
from sim.hil.transport import TcpServer


class _Spiked:
    """The server's simulator with its truth replaced by one fixed sample."""

    def __init__(self, sim: object, truth: TruthState) -> None:
        self._sim, self._truth = sim, truth

    def truth(self) -> TruthState:
        return self._truth

    def __getattr__(self, name: str) -> object:
        return getattr(self._sim, name)


def test_ground_truth_saturates_int16_fields_instead_of_crashing() -> None:
    """A hard touchdown gives the plant a spike of more than 32 g: HIL_STATE_QUATERNION's mG and
    cm/s fields are int16, and packing them unsaturated raised struct.error and stopped the world."""
    srv = HilSimServer(SimServerConfig(), TcpServer("127.0.0.1", 0), log=lambda m: None)
    try:
        tr = srv.sim.truth()
        spike = TruthState(tr.timestamp_sample_us, tr.position_ned_m, (400.0, -400.0, 0.0), (0.0, 0.0, 500.0),
                           tr.q_wxyz, tr.rates_frd_rad_s, tr.ref_lat_deg, tr.ref_lon_deg, tr.ref_alt_amsl_m)
        srv.sim = _Spiked(srv.sim, spike)  # type: ignore[assignment]  # (a compiled Simulator's methods are fixed)
        msg = srv.truth_message(1_000_000)
        data = msg.pack(M.MAVLink(None, 1, 51))
        back = M.MAVLink(None).decode(bytearray(data))
        assert (back.vx, back.vy, back.zacc) == (32767, -32767, 32767)
        assert back.ind_airspeed == back.true_airspeed == 56569  # 565.7 m/s: inside uint16, unclamped
    finally:
        srv.transport.close()
