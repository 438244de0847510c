"""MAVSDK's Failure plugin against mavfc in SIL, as against PX4 SITL: the plugin reads
SYS_FAILURE_EN itself (DISABLED while 0, nothing sent); once set, the injected GPS failure takes the
position estimate away (MAVSDK's own health report says so) and OK brings it back. (The vehicle's
own refusal while SYS_FAILURE_EN = 0 is tested in tests/safety.)"""

from __future__ import annotations

import time

import pytest

from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.action import Action, ActionError  # noqa: E402
from mavsdk.plugins.failure import Failure, FailureError, FailureResult, FailureType, FailureUnit  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402
from mavsdk.plugins.telemetry import Telemetry  # noqa: E402


def test_failure_plugin_gps_off_and_back(vehicle: Vehicle) -> None:
    with NativeSession(vehicle.client_port, 10.0) as native:
        tel, param = native.plugin(Telemetry), native.plugin(Param)
        wait_for(lambda: tel.health().is_global_position_ok, 15, "global position ok")
        with pytest.raises(FailureError) as refused:
            native.plugin(Failure).inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        # DENIED: the vehicle refused (SYS_FAILURE_EN = 0); DISABLED: MAVSDK read the parameter first
        # and refused locally, as it does with PX4. Which one depends on which message arrives first.
        assert refused.value.result in (FailureResult.DENIED, FailureResult.DISABLED)
        param.set_param_int("SYS_FAILURE_EN", 1)
        failure = native.plugin(Failure)
        texts = vehicle.server.sil.bus.subscription("statustext")
        deadline = time.monotonic() + 10.0
        while True:  # until the plugin has read the new SYS_FAILURE_EN
            try:
                failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
                break
            except FailureError as exc:
                if exc.result != FailureResult.DISABLED or time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        wait_for(lambda: not tel.health().is_global_position_ok, 15, "GPS unhealthy on SYS_STATUS")
        wait_for(lambda: not vehicle.server.sil.bus.latest("vehicle_local_position").xy_valid, 15,
                 "the estimator gives the position up (5 s without GPS)")
        assert any(t.text == "Failure injected: SENSOR_GPS OFF" for t in texts.drain())
        # with GPS out, MAVSDK's set_gps_global_origin (SET_GPS_GLOBAL_ORIGIN) moves the origin: it
        # returns once GPS_GLOBAL_ORIGIN carries the new one, and get_gps_global_origin reads it back
        act = native.plugin(Action)
        act.set_gps_global_origin(52.52, 13.405, 34.5)
        o = tel.get_gps_global_origin()
        assert (o.latitude_deg, o.longitude_deg, o.altitude_m) == pytest.approx((52.52, 13.405, 34.5), abs=1e-6)
        failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
        wait_for(lambda: tel.health().is_global_position_ok, 15, "global position back")
        # GPS in use again: refused (a STATUSTEXT; MAVSDK times out waiting for the origin it set)
        with pytest.raises(ActionError):
            act.set_gps_global_origin(47.0, 8.0, 400.0)
        assert vehicle.server.sil.bus.latest("vehicle_local_position").ref_lat_deg == pytest.approx(52.52)
