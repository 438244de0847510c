import pytest

from mavfc.bus import Bus
from mavfc.msgs import SensorImu, StatusText, VehicleCommand


def _imu(t: int) -> SensorImu:
    return SensorImu(t, t, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81))


def test_last_value_and_update_semantics():
    bus = Bus()
    pub, sub = bus.publication("sensor_imu"), bus.subscription("sensor_imu")
    assert sub.update() is None and sub.latest() is None
    pub.publish(_imu(1))
    pub.publish(_imu(2))
    # GIVEN two publications WHEN polled THEN only the last is seen, once
    assert sub.update().timestamp_us == 2
    assert sub.update() is None
    assert sub.latest().timestamp_us == 2


def test_queued_topic_keeps_every_message_per_subscriber():
    bus = Bus()
    pub = bus.publication("vehicle_command")
    a, b = bus.subscription("vehicle_command"), bus.subscription("vehicle_command")
    for i in range(3):
        pub.publish(VehicleCommand(i, i, 400 + i))
    assert [c.command for c in a.drain()] == [400, 401, 402]
    assert a.drain() == []
    pub.publish(VehicleCommand(9, 9, 176))
    assert [c.command for c in b.drain()] == [400, 401, 402, 176]


def test_trigger_runs_synchronously_in_order():
    bus = Bus()
    seen = []
    bus.add_trigger("statustext", lambda: seen.append("a"))
    bus.add_trigger("statustext", lambda: seen.append("b"))
    bus.publication("statustext").publish(StatusText(0, 0, 6, "hi"))
    assert seen == ["a", "b"]


def test_wrong_type_and_unknown_topic_refused():
    bus = Bus()
    with pytest.raises(TypeError):
        bus.publication("sensor_imu").publish(StatusText(0, 0, 6, "x"))
    with pytest.raises(KeyError):
        bus.subscription("no_such_topic")
