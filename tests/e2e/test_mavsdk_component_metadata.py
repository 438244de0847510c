"""MAVSDK 4.1 (native) ``component_metadata`` against ``mavfc sil``: the component information
protocol as QGroundControl uses it with PX4 (COMPONENT_METADATA, then the general and parameter
metadata files over MAVLink FTP, xz-compressed), so a ground station shows our parameters with
their descriptions, units and ranges."""

from __future__ import annotations

import json
import threading

import pytest

from tests.e2e.conftest import Vehicle, wait_for
from tests.native_mavsdk import NativeSession

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.plugins.component_metadata import ComponentMetadata, MetadataType  # noqa: E402

pytestmark = pytest.mark.e2e


def test_parameter_metadata_is_fetched_and_describes_every_parameter(vehicle: Vehicle,
                                                                     native: NativeSession) -> None:
    cm = native.plugin(ComponentMetadata)
    done = threading.Event()
    updates: list[tuple[int, int]] = []

    def on_update(update, _user_data) -> None:  # type: ignore[no-untyped-def]
        updates.append((update.compid, int(update.type)))
        if update.type == MetadataType.ALL_COMPLETED:
            done.set()

    cm.subscribe_metadata_available(on_update)
    try:
        cm.request_autopilot_component()
        wait_for(done.is_set, 20, "component metadata: all types completed")
        doc = json.loads(cm.get_metadata(1, MetadataType.PARAMETER).json_metadata)
    finally:
        # The plugin holds a callback subscription, so it is freed only by the cyclic garbage
        # collector, at any later moment; if the Mavsdk instance went first, that unsubscribe would
        # abort the process (seen once, in a later test). Destroy both now, plugin first (the
        # native fixture's teardown would too, only later).
        native.close()
    assert (1, int(MetadataType.PARAMETER)) in updates
    by_name = {p["name"]: p for p in doc["parameters"]}
    registry = vehicle.server.sil.ap.params
    assert set(by_name) == set(registry.names())  # every parameter the vehicle has, nothing else
    cruise = by_name["MPC_XY_CRUISE"]
    decl = registry.declaration("MPC_XY_CRUISE")
    assert cruise["type"] == "Float" and cruise["units"] == "m/s"
    assert (cruise["min"], cruise["max"], cruise["default"]) == (decl.min, decl.max, decl.default)
    assert cruise["shortDesc"] and cruise["group"] == "MPC"
    assert by_name["FLW_TGT_ALT_M"]["type"] == "Int32" and by_name["MAV_SYS_ID"]["rebootRequired"] is True
