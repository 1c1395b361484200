"""Inputs of the nodes of one process on one topic share one subscription (issue 24: one DDS
delivery per message in one process, fanned out to every node's callback)."""

import time

import pytest
from std_msgs.msg import Float64

from dualfuel_ros.nodes.common import float_bytes, float_value

pytestmark = pytest.mark.graph


def test_inputs_of_one_process_on_one_topic_share_a_subscription_and_each_gets_every_message():
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    from dualfuel_ros.nodes.common import CYCLE_PUB_QOS, CycleSubscription
    ctx = Context()
    rclpy.init(context=ctx)
    nodes, exe = [], EventsExecutor(context=ctx)
    got = {name: [] for name in ("a", "b", "c", "late")}
    try:
        CycleSubscription.shared = {}
        nodes = [Node(f"share_{n}", context=ctx) for n in ("a", "b", "c")]
        subs = [CycleSubscription(node, Float64, "/share_probe", got[n].append, raw=True)
                for node, n in zip(nodes, ("a", "b", "c"))]
        other = CycleSubscription(nodes[0], Float64, "/share_other", lambda m: None, raw=True)
        CycleSubscription.shared = None
        late = CycleSubscription(nodes[1], Float64, "/share_probe", got["late"].append, raw=True)
        assert subs[1].primary is subs[0] and subs[2].primary is subs[0]
        assert other.primary is None and late.primary is None   # other topic; after building
        assert len(list(nodes[1].subscriptions)) == 1 and not list(nodes[2].subscriptions)
        pub = nodes[2].create_publisher(Float64, "/share_probe", CYCLE_PUB_QOS)
        for node in nodes:
            exe.add_node(node)
        for i in range(5):
            pub.publish(float_bytes(float(i)))
        deadline = time.monotonic() + 20.0
        while any(len(v) < 5 for v in got.values()) and time.monotonic() < deadline:
            exe.spin_once(timeout_sec=0.05)
        for name in got:
            assert [float_value(m) for m in got[name]] == [0.0, 1.0, 2.0, 3.0, 4.0], name
        assert subs[2].get_publisher_count() == 1 and subs[2].topic_name == "/share_probe"
        subs[1].destroy()   # leaves the shared one: the others still get every message
        pub.publish(float_bytes(5.0))
        deadline = time.monotonic() + 20.0
        while len(got["c"]) < 6 and time.monotonic() < deadline:
            exe.spin_once(timeout_sec=0.05)
        assert [len(got[n]) for n in ("a", "b", "c")] == [6, 5, 6]
    finally:
        CycleSubscription.shared = None
        exe.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
