"""``dualfuel echo TOPIC``: print a topic's messages as YAML, like ``ros2 topic echo``."""

from __future__ import annotations

import sys

import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from dualfuel_ros.nodes.topics import resolve
from dualfuel_ros.ros.bag import message_class
from dualfuel_ros.ros.context import spin, tool_context

ECHO_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.BEST_AVAILABLE,
                      durability=DurabilityPolicy.VOLATILE)
"""Matches reliable and best-effort publishers; volatile, so it shows new messages only."""


def to_plain(msg):
    """Convert a ROS message to nested dicts/lists of plain Python values.

    Fields keep their declaration order; numpy arrays become lists and a one-byte field (such
    as ``DiagnosticStatus.level``) becomes its number.
    """
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if hasattr(msg, "tolist"):
        return msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [to_plain(v) for v in msg]
    if isinstance(msg, bytes):  # a byte field (e.g. DiagnosticStatus.level) is one number
        return msg[0] if len(msg) == 1 else list(msg)
    return msg


def to_yaml(msg) -> str:
    """Format a message in the block YAML layout of ``ros2 topic echo``."""
    return yaml.safe_dump(to_plain(msg), default_flow_style=False, sort_keys=False,
                          width=1000).rstrip("\n")


def echo(topic: str, count: int | None = None, wait: float = 10.0, stream=None,
         namespace: str = "") -> int:
    """Print messages on ``topic`` until ``count`` are shown or Ctrl-C.

    Parameters
    ----------
    topic : str
        Topic name; a relative one (``engine/ca50``) is resolved in ``namespace`` as
        :func:`dualfuel_ros.nodes.topics.resolve` does.
    count : int, optional
        Number of messages to print; None prints until Ctrl-C.
    wait : float
        Seconds to wait for the topic to appear.
    stream : file-like, optional
        Where the messages go (default stdout).
    namespace : str
        Namespace for a relative ``topic``.

    Returns
    -------
    int
        Process exit status: 0, or 2 when the topic did not appear within ``wait`` s.
    """
    stream = stream or sys.stdout
    topic = resolve(topic, namespace)
    with tool_context() as ctx:
        node = Node("dualfuel_echo", context=ctx, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=ctx)
        try:
            executor.add_node(node)

            def types():
                return dict(node.get_topic_names_and_types()).get(topic)

            if not spin(executor, until=types, duration=wait, period=0.05):
                print(f"dualfuel echo: topic {topic} not found within {wait:g} s "
                      f"(is the graph running on ROS_DOMAIN_ID the same as here?)",
                      file=sys.stderr)
                return 2
            pytype = message_class(types()[0])
            shown = [0]

            def on_msg(msg):
                if count is not None and shown[0] >= count:
                    return
                print(to_yaml(msg), file=stream)
                print("---", file=stream, flush=True)
                shown[0] += 1

            node.create_subscription(pytype, topic, on_msg, ECHO_QOS)
            spin(executor, until=lambda: count is not None and shown[0] >= count)
        finally:
            executor.shutdown()
            node.destroy_node()
    return 0
