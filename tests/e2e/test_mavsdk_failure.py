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
        failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
        wait_for(lambda: tel.health().is_global_position_ok, 15, "global position back")
