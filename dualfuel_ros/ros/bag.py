"""Record ROS 2 topics to a rosbag2 (MCAP storage, written by rosbags).

The recorder node of ``dualfuel run`` and ``dualfuel record``.

Messages are written as the serialized CDR they arrive in, so the bag holds exactly what was on
the wire. Time stamps are simulated time: with ``align_cycles`` (a ``dualfuel run``, whose
recorder subscribes before the graph starts and takes the publishers' transient-local history),
the k-th message of a per-cycle topic is stamped with the time of the k-th /clock message, i.e.
its cycle; otherwise (``dualfuel record``, which records from the moment it subscribes) each
message gets the latest /clock time, or the wall clock when nothing publishes /clock.

Topic names in the bag are the absolute names on the wire: a graph run under namespace ``X``
(``dualfuel run --namespace X``) is recorded as ``/X/engine/ca50``, ``/X/clock`` ... and the
recorder keeps only the /diagnostics messages of the nodes under ``/X``, so that a bag holds
nothing of another graph sharing the domain. Readers resolve names with
:func:`dualfuel_ros.nodes.topics.resolve`.

While ``dualfuel run --live``'s bridge runs (:data:`dualfuel_ros.ros.feed.ACTIVE`), the recorder
also hands every message it receives (the same CDR bytes) and every topic it subscribes to to
the bridge (:mod:`dualfuel_ros.ros.feed`), so the bridge needs no DDS reader of its own.
"""

from __future__ import annotations

import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock

from dualfuel_ros.nodes import topics as T
from dualfuel_ros.nodes.common import CycleSubscription, steady_clock
from dualfuel_ros.ros import feed as live_feed

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def message_class(msgtype: str):
    """Import the Python class of a ROS message type name such as ``std_msgs/msg/Float64``."""
    pkg, _, cls = msgtype.split("/")
    return getattr(__import__(f"{pkg}.msg", fromlist=[cls]), cls)


def offered_qos(node: Node, topic: str) -> QoSProfile:
    """Return a subscription QoS that matches every current publisher of ``topic``.

    It is reliable where all of them offer reliability, else best effort, and volatile (messages
    from now on, not the publishers' history).
    """
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                                   for i in infos)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=(ReliabilityPolicy.RELIABLE if reliable
                                   else ReliabilityPolicy.BEST_EFFORT),
                      durability=DurabilityPolicy.VOLATILE)


DISCOVERY_PERIOD = 0.1  # s


class BagRecorder(Node):
    """Subscribes to the selected topics as they appear and writes them to ``bag_path``.

    ``topics`` and the keys of ``known_types`` may be relative: they are resolved in the
    recorder's namespace (the node's ``namespace``, and the /clock remapping of
    :func:`dualfuel_ros.nodes.topics.resolve`). ``per_cycle``: the topics stamped by cycle
    with ``align_cycles``, resolved likewise (default: those of a one-cylinder graph,
    :data:`~dualfuel_ros.nodes.topics.PER_CYCLE`).
    """

    def __init__(self, bag_path, topics=None, align_cycles=False, known_types=None,
                 node_name="dualfuel_recorder", announce=None, per_cycle=None, **kwargs):
        super().__init__(node_name, **kwargs)
        ns = self.get_namespace()
        self.namespace = "" if ns == "/" else ns
        self.clock_topic = T.resolve(T.CLOCK, self.namespace)
        self.per_cycle = {T.resolve(t, self.namespace)
                          for t in (T.PER_CYCLE if per_cycle is None else per_cycle)}
        self.bag_path = Path(bag_path)
        if self.bag_path.exists():
            raise ValueError(f"bag {self.bag_path} already exists; choose another -o or remove it")
        self.bag_path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.bag_path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.selection = None if topics is None else {T.resolve(t, self.namespace) for t in topics}
        self.align = align_cycles
        self.connections = {}
        self.types: dict[str, str] = {}
        self.subs = {}
        self.counts: dict[str, int] = {}
        self.clock_times: list[int] = []
        self.pending: dict[str, list] = {}
        self.before_clock: list[tuple[str, bytes]] = []
        self.skipped: set[str] = set()
        self.closed = False
        self.announce = announce
        self.feed = live_feed.ACTIVE  # dualfuel run --live: each message to the bridge too
        for name, msgtype in (known_types or {}).items():
            name = T.resolve(name, self.namespace)
            self._subscribe(name, msgtype, per_cycle=name in self.per_cycle)
        self._discover()
        self.timer = self.create_timer(DISCOVERY_PERIOD, self._discover, clock=steady_clock())

    def _discover(self):
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or name in self.skipped:
                continue
            if self.selection is not None and name not in self.selection:
                continue
            if self.namespace and not (name.startswith(f"{self.namespace}/")
                                       or name == T.DIAGNOSTICS):
                continue  # a namespaced recorder keeps to its own graph
            self._subscribe(name, types[0])

    def _subscribe(self, name: str, msgtype: str, per_cycle: bool = False) -> None:
        if msgtype not in TYPESTORE.types:
            self.skipped.add(name)
            self.get_logger().warning(f"not recording {name}: no message definition for {msgtype}")
            return
        try:
            pytype = message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self.skipped.add(name)
            self.get_logger().warning(f"not recording {name}: cannot import {msgtype}")
            return
        self.types[name] = msgtype
        self.counts[name] = 0
        if self.feed is not None:
            self.feed.announce(name, msgtype)
        if self.announce:
            self.announce(f"subscribed to {name} ({msgtype})")
        callback = lambda raw, n=name: self._on(n, raw)  # noqa: E731
        events = name == T.resolve(T.CALIBRATION, self.namespace)
        if per_cycle or events:  # the publishers' whole history, and any volatile publisher too
            self.subs[name] = CycleSubscription(self, pytype, name, callback, raw=True)
        else:
            self.subs[name] = self.create_subscription(pytype, name, callback,
                                                       offered_qos(self, name), raw=True)

    def _write(self, name: str, stamp: int, raw) -> None:
        """Write one message to the bag.

        A topic's connection is added with its first message, so topics that never carry data
        do not appear in the bag.
        """
        if name not in self.connections:
            self.connections[name] = self.writer.add_connection(name, self.types[name],
                                                                typestore=TYPESTORE)
        self.writer.write(self.connections[name], stamp, raw)

    def missing(self) -> list[str]:
        """List the selected topics not seen yet."""
        return sorted((self.selection or set()) - set(self.subs))

    def _now_ns(self) -> int | None:
        """Return the time to stamp a message with, in ns.

        That is the latest simulated time; None while a /clock is published but none has
        arrived yet; the wall clock in a graph without /clock.
        """
        if self.clock_times:
            return self.clock_times[-1]
        if self.count_publishers(self.clock_topic) > 0:
            return None
        return time.time_ns()

    def _on(self, name: str, raw: bytes):
        if self.closed:
            return
        if name == T.DIAGNOSTICS and self.namespace and not self._own_diagnostics(raw):
            return
        if self.feed is not None:
            self.feed.put(name, raw)
        k = self.counts[name]
        self.counts[name] = k + 1
        if name == self.clock_topic:
            c = deserialize_message(raw, Clock).clock
            self.clock_times.append(c.sec * 1_000_000_000 + c.nanosec)
            self._write(name, self.clock_times[-1], raw)
            self._flush_pending()
            for other, data in self.before_clock:
                self._write(other, self.clock_times[0], data)
            self.before_clock.clear()
            return
        if self.align and name in self.per_cycle:
            if k < len(self.clock_times):
                self._write(name, self.clock_times[k], raw)
            else:
                self.pending.setdefault(name, []).append((k, raw))
            return
        stamp = self._now_ns()
        if stamp is None:
            self.before_clock.append((name, raw))
        else:
            self._write(name, stamp, raw)

    def _own_diagnostics(self, raw: bytes) -> bool:
        """Whether a /diagnostics message comes from a node in the recorder's namespace."""
        status = deserialize_message(raw, DiagnosticArray).status
        return bool(status) and all(s.name.startswith(f"{self.namespace}/") for s in status)

    def _flush_pending(self):
        for name, items in self.pending.items():
            while items and items[0][0] < len(self.clock_times):
                k, raw = items.pop(0)
                self._write(name, self.clock_times[k], raw)

    def close(self):
        """Write what is still pending (stamped with the last known time) and close the bag."""
        if self.closed:
            return
        self.closed = True
        if self.feed is not None:
            self.feed.flush()
        last = self.clock_times[-1] if self.clock_times else time.time_ns()
        for name, items in self.pending.items():
            for k, raw in items:
                self._write(name, last, raw)
        for name, raw in self.before_clock:
            self._write(name, last, raw)
        self.pending.clear()
        self.before_clock.clear()
        self.writer.close()


def read_bag(path, topics=None) -> dict[str, list[tuple[int, object]]]:
    """Read a bag back: {topic: [(stamp_ns, message), ...]} in stamp order."""
    from rosbags.rosbag2 import Reader

    out: dict[str, list] = {}
    with Reader(path) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, stamp, raw in reader.messages(connections=conns):
            out.setdefault(conn.topic, []).append(
                (stamp, TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
    return out
