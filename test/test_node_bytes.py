"""The nodes' serialised messages (issue 24: no message object per value) are the messages rclpy
would send, the cycle assembly is unchanged by its fast path, and garbage collection is owned
by one node per process; work held back while a SOI is in flight runs after its booking."""

import gc
import itertools
import math
import random
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from dualfuel_ros.nodes.common import (
    AfterSoi,
    ArrayBytes,
    CycleGc,
    clock_bytes,
    clock_value,
    float_bytes,
    float_value,
)
from dualfuel_ros.nodes.cycle_sync import CycleAssembler

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("value", [0.0, -4.25, 1e300, -0.0, math.inf, math.nan, 0.1])
def test_float_bytes_are_rclpys_float64(value):
    raw = float_bytes(value)
    assert raw == serialize_message(Float64(data=value))
    back = deserialize_message(raw, Float64).data
    assert (math.isnan(back) and math.isnan(value)) or back == value
    assert float_value(raw) == back or math.isnan(value)


def test_a_big_endian_float64_is_read_too():
    raw = b"\x00\x00\x00\x00" + struct.pack(">d", -2.5)
    assert float_value(raw) == -2.5


def test_clock_bytes_are_rclpys_clock():
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 12, 345_678_901
    assert clock_bytes(12, 345_678_901) == serialize_message(msg)
    assert clock_value(serialize_message(msg)) == (12, 345_678_901)


PLANT_LABEL = "crank_angle: linspace(-148.5, 137, 1429) CAD aTDC; bar"


@pytest.mark.parametrize("label, n", [("", 0), ("a", 1), ("bar", 7), (PLANT_LABEL, 1429),
                                      ("x" * 5, 3)])
def test_array_bytes_deserialise_to_the_message(label, n):
    dim = MultiArrayDimension(label=label, size=n, stride=n)
    values = np.random.default_rng(n).normal(size=n)
    msg = deserialize_message(ArrayBytes(dim).serialise(values), Float64MultiArray)
    assert msg.layout.dim[0].label == label and msg.layout.dim[0].size == n
    assert msg.layout.data_offset == 0 and np.array_equal(np.asarray(msg.data), values)
    ref = Float64MultiArray()
    ref.layout.dim = [dim]
    ref.data = values.tolist()
    assert len(serialize_message(ref)) == len(ArrayBytes(dim).serialise(values))


def _assemble(arrivals, lags):
    a = CycleAssembler(["/a", "/b", "/c"], lags)
    return [done for topic, value in arrivals for done in a.add(topic, value)]


def test_cycle_assembly_is_the_same_for_every_arrival_order():
    # cycle k is the k-th message of each topic (lag 1: the k-th belongs to cycle k + 1),
    # whatever the order in which the topics' messages arrive
    lags = {"/c": 1}
    cycles = 6
    expected = [(k, {"/a": k, "/b": 10 + k, "/c": None if k == 0 else 99 + k})
                for k in range(cycles)]
    rng = random.Random(3)
    for _ in range(50):
        streams = {"/a": [("/a", k) for k in range(cycles)],
                   "/b": [("/b", 10 + k) for k in range(cycles)],
                   "/c": [("/c", 100 + k) for k in range(cycles - 1)]}
        arrivals = []
        while any(streams.values()):
            t = rng.choice([t for t, s in streams.items() if s])
            arrivals.append(streams[t].pop(0))
        assert _assemble(arrivals, lags) == expected


def test_cycle_assembly_releases_a_cycle_once_its_last_value_is_in():
    a = CycleAssembler(["/a", "/b"])
    assert list(itertools.chain(a.add("/a", 1), a.add("/a", 2), a.add("/a", 3))) == []
    assert a.add("/b", 1) == [(0, {"/a": 1, "/b": 1})]
    assert a.add("/b", 2) == [(1, {"/a": 2, "/b": 2})]


def test_only_the_owner_collects_and_release_restores_automatic_collection():
    owner, other = object(), object()
    try:
        CycleGc.take(owner)
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        before = CycleGc.calls
        CycleGc.between_cycles(other)
        assert CycleGc.calls == before
        CycleGc.between_cycles(owner)
        assert CycleGc.calls == before + 1
        CycleGc.release(other)      # not the owner: nothing changes
        assert not gc.isenabled()
    finally:
        CycleGc.release(owner)
    assert gc.isenabled() and gc.get_freeze_count() == 0 and CycleGc.owner is None


def test_work_waits_while_a_soi_is_in_flight_and_runs_in_order_after_its_booking():
    done = []
    try:
        AfterSoi.run(lambda: done.append("now"))       # nothing in flight: at once
        assert done == ["now"]
        AfterSoi.in_flight = True
        AfterSoi.run(lambda: done.append(1))
        AfterSoi.run(lambda: done.append(2))
        assert done == ["now"]
        AfterSoi.flush()                               # the plant booked the SOI
        assert done == ["now", 1, 2] and AfterSoi.pending == []
        AfterSoi.run(lambda: done.append(3))
        owner = object()
        CycleGc.take(owner)
        CycleGc.release(owner)                         # the end of a run: nothing left behind
        assert done == ["now", 1, 2, 3] and not AfterSoi.in_flight
    finally:
        AfterSoi.reset()


def test_a_heartbeat_held_for_a_whole_period_goes_out_at_the_next_beat():
    """A SOI in flight holds the 1-s heartbeat (AfterSoi); one in flight for a whole period (a
    lockstep controller process still starting) must not silence its node for the monitor."""
    from dualfuel_ros.nodes.common import Health
    sent = []
    health = Health.__new__(Health)              # the timer's logic alone, no node
    health._held = False
    health.publish = lambda: sent.append(len(sent))
    try:
        health._beat()                           # nothing in flight: at once
        assert sent == [0]
        AfterSoi.in_flight = True
        health._beat()                           # held until the booking
        assert sent == [0]
        health._beat()                           # a period later, still in flight: now
        assert sent == [0, 1]
        AfterSoi.flush()                         # the booking sends the held one too
        assert sent == [0, 1, 2] and not health._held
        health._beat()                           # a new period's beat is held again
        assert sent == [0, 1, 2]
    finally:
        AfterSoi.reset()
    assert sent == [0, 1, 2, 3]


@pytest.mark.parametrize("level", [b"\x00", b"\x01", b"\x02", b"\x03"])
@pytest.mark.parametrize("texts, values", [
    (("", "", ""), []),
    (("/plant", "cylinder 3: SOI late for cycle 7: holding SOI -5.0 CAD", "dualfuel_ros"),
     [("cycles", "7"), ("late_soi", "1"), ("soi_delay_p99_ms", "0.8125")]),
    (("/a", "x" * 5, "hw"), [("", ""), ("k" * 3, "v" * 6)]),
    (("/ns/feedforward_controller", "CA50 bounded at 9.00 °CA", "é"), [("mode", "shadow")]),
])
def test_diagnostics_bytes_are_rclpys_diagnostic_array(level, texts, values):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from dualfuel_ros.nodes.common import diagnostics_bytes
    name, message, hardware_id = texts
    msg = DiagnosticArray(status=[DiagnosticStatus(
        level=level, name=name, message=message, hardware_id=hardware_id,
        values=[KeyValue(key=k, value=v) for k, v in values])])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_797_000_000, 123_456_789
    raw = diagnostics_bytes(1_797_000_000, 123_456_789, level, name, message, hardware_id,
                            values)
    # rclpy leaves its alignment padding uninitialised: same length, same message
    assert len(raw) == len(serialize_message(msg))
    assert deserialize_message(raw, DiagnosticArray) == msg

