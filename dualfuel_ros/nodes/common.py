"""Plumbing shared by the nodes: QoS, parameter declaration, diagnostics, the main() pattern."""

from __future__ import annotations

import gc
import os
import struct
import sys
from typing import Callable

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions

from dualfuel_ros import interrupts
from dualfuel_ros.model.coefficients import (
    CALIBRATION_FILES,
    DEFAULT_CALIBRATION,
    PARAMETER_NAMES,
    ModelCoefficients,
    load_coefficients,
)
from dualfuel_ros.nodes import topics
from dualfuel_ros.resources import config_path

HISTORY_DEPTH = 1000

CYCLE_PUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Per-cycle publishers: reliable, and transient-local so that a subscriber matched a little late
(a node in another process still starting) still receives every cycle from the first."""

CYCLE_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Per-cycle subscriptions, first half: reliable and transient-local, so a subscription matched
late (a node in another process still starting, a recorder) receives every cycle of the
package's own transient-local publishers from the first. See :class:`CycleSubscription`."""

VOLATILE_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
"""Per-cycle subscriptions, second half: the subscription :class:`CycleSubscription` adds when
a volatile publisher (rclpy's default QoS: reliable, volatile, depth 10) appears on its topic."""

COMMAND_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
"""The plant's engine/soi_cmd input: reliable and volatile, so that any controller, including
one publishing with rclpy's default QoS, can drive the injector (the plant waits for a SOI
publisher before its first cycle and every SOI answers a cycle, so no history is needed)."""


class CycleSubscription:
    """Subscribe to a per-cycle input from any reliable publisher, with transient-local history.

    The input accepts every reliable publisher and still gets the history that transient-local
    ones keep for late joiners.

    Why not one subscription: a transient-local subscription does not match a volatile
    publisher (DDS refuses the pair: "offering incompatible QoS"), and a volatile one does not
    receive the history a transient-local publisher keeps for late joiners. Jazzy's
    ``DurabilityPolicy.BEST_AVAILABLE`` resolves the durability once, when the subscription is
    created, from the publishers discovered at that moment (none discovered: transient-local).
    Measured here (Fast DDS, a transient-local publisher of depth 1000 or an rclpy-default
    publisher, 5 messages published before and 5 after the match; same result in one process
    and across processes; ``test/test_qos_namespaces.py::test_best_available_durability``
    repeats it)::

        publisher          subscription created   matched   received
        transient-local    before the publisher   yes       all 10
        transient-local    after the publisher    yes       all 10
        default (volatile) before the publisher   NO        none
        default (volatile) after the publisher    yes       the 5 published after the match

    So BEST_AVAILABLE would refuse a user's publisher started after our node, the common case
    (``ros2 topic pub`` while the graph runs). Chosen instead: a transient-local subscription
    (:data:`CYCLE_SUB_QOS`) whose "requested incompatible QoS" event creates, the first time a
    volatile publisher is discovered, a second, volatile subscription (:data:`VOLATILE_SUB_QOS`)
    on the same topic. A node with only the package's publishers has one subscription per
    topic, as before. The volatile one also matches the transient-local publishers, so while a
    transient-local publisher is matched its messages are taken from the transient-local
    subscription only and the volatile one's are dropped: every message is delivered once (a
    topic with two publishers at once breaks the one-message-per-cycle contract anyway).
    """

    shared: dict | None = None
    """While a dict (``ros.graph.run_graph`` building its nodes in one process): a raw input of
    a node of this process on the same resolved topic and type as one created before it joins
    that one's subscriptions instead of making its own. Each message is then taken from DDS
    once and handed, in creation order, to every callback (the same bytes), instead of one
    delivery and executor event per node (twelve controllers read ``engine/speed`` with six
    cylinders). Only inputs created before the graph runs share, so none misses the history
    it would have received as a late joiner."""

    def __init__(self, node: Node, msg_type, topic: str, callback: Callable, raw: bool = False):
        self.node, self.msg_type, self.callback, self.raw = node, msg_type, callback, raw
        self.volatile = None
        self.primary = None
        self._callbacks = [callback]
        shared = CycleSubscription.shared if raw else None
        key = None
        if shared is not None:
            key = (id(node.context), node.resolve_topic_name(topic), msg_type)
            first = shared.get(key)
            if first is not None:   # one subscription for the process: join it
                first._callbacks.append(callback)
                self.primary, self.durable = first, first.durable
                return
            shared[key] = self
        self.durable = node.create_subscription(
            msg_type, topic, callback if key is None else self._deliver, CYCLE_SUB_QOS, raw=raw,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible))

    def _deliver(self, msg) -> None:
        for callback in self._callbacks:
            callback(msg)

    @property
    def topic_name(self) -> str:
        """The subscription's fully resolved topic name."""
        return self.durable.topic_name

    def _on_incompatible(self, event) -> None:
        if (self.volatile is not None
                or int(event.last_policy_kind) != int(QoSPolicyKind.DURABILITY)):
            return
        self.node.get_logger().info(f"a volatile publisher appeared on {self.topic_name}: "
                                    "subscribing with volatile durability as well")
        self.volatile = self.node.create_subscription(self.msg_type, self.topic_name,
                                                      self._on_volatile, VOLATILE_SUB_QOS,
                                                      raw=self.raw)

    def _on_volatile(self, msg) -> None:
        if self.durable.get_publisher_count() == 0:
            self._deliver(msg)

    def get_publisher_count(self) -> int:
        """Count the publishers matched to this input.

        Once the volatile subscription exists it matches all of them, so its count is returned.
        """
        if self.primary is not None:
            return self.primary.get_publisher_count()
        if self.volatile is not None:
            return self.volatile.get_publisher_count()
        return self.durable.get_publisher_count()

    def destroy(self) -> None:
        """Destroy both subscriptions (an input that joined another one leaves it)."""
        if self.primary is not None:
            self.primary._callbacks.remove(self.callback)
            return
        for sub in (self.durable, self.volatile):
            if sub is not None:
                self.node.destroy_subscription(sub)


CDR_LE = b"\x00\x01\x00\x00"
"""The encapsulation header of a little-endian CDR message (what Fast DDS and Cyclone write)."""

_F64_LE = struct.Struct("<4sd")
_F64_BE = struct.Struct(">d")
_F64_LE_VALUE = struct.Struct("<d")


def float_bytes(value: float) -> bytes:
    """Return the serialised std_msgs/Float64 carrying ``value`` (CDR, little-endian).

    What ``publisher.publish`` sends for ``Float64(data=value)``, without building and
    converting a message object: a per-cycle publisher publishes these bytes.

    >>> float_bytes(1.5).hex()
    '00010000000000000000f83f'
    """
    return _F64_LE.pack(CDR_LE, value)


def float_value(raw: bytes) -> float:
    """Return the ``data`` of a serialised std_msgs/Float64 (a raw subscription's message).

    Either byte order of CDR (the encapsulation header's second byte: 1 little-, 0 big-endian).

    >>> float_value(float_bytes(-4.25))
    -4.25
    """
    return (_F64_LE_VALUE if raw[1] & 1 else _F64_BE).unpack_from(raw, 4)[0]


_U32 = struct.Struct("<I")
_CLOCK_LE = struct.Struct("<4siI")


def clock_bytes(sec: int, nanosec: int) -> bytes:
    """Return the serialised rosgraph_msgs/Clock of ``sec`` s + ``nanosec`` ns (CDR, LE).

    >>> clock_bytes(5, 7).hex()
    '000100000500000007000000'
    """
    return _CLOCK_LE.pack(CDR_LE, sec, nanosec)


def clock_value(raw: bytes) -> tuple[int, int]:
    """Return (sec, nanosec) of a serialised rosgraph_msgs/Clock, either byte order of CDR.

    >>> clock_value(clock_bytes(5, 7))
    (5, 7)
    """
    return struct.unpack_from("<iI" if raw[1] & 1 else ">iI", raw, 4)


class ArrayBytes:
    """Serialise std_msgs/Float64MultiArray messages of one fixed layout (one dimension).

    The layout's bytes are built once; a message is then those bytes, the length and the
    values' own little-endian bytes (CDR: alignment counted from the end of the 4-byte
    encapsulation header, strings with their NUL, the doubles on 8 bytes), which a subscriber
    deserialises into the message ``Float64MultiArray(layout=..., data=values)``.

    >>> from rclpy.serialization import deserialize_message
    >>> from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    >>> raw = ArrayBytes(MultiArrayDimension(label="bar", size=2, stride=2)).serialise([1., 2.])
    >>> msg = deserialize_message(raw, Float64MultiArray)
    >>> msg.layout.dim[0].label, msg.layout.dim[0].size, list(msg.data)
    ('bar', 2, [1.0, 2.0])
    """

    def __init__(self, dim, data_offset: int = 0):
        label = dim.label.encode() + b"\x00"
        body = bytearray(_U32.pack(1) + _U32.pack(len(label)) + label)
        body += bytes(-len(body) % 4)
        body += struct.pack("<III", dim.size, dim.stride, data_offset)
        self._head = CDR_LE + bytes(body)
        self._pad = bytes(-(len(body) + 4) % 8)   # after the data's length field

    def serialise(self, values) -> bytes:
        """Return the serialised message carrying ``values`` (any float sequence or array)."""
        data = np.ascontiguousarray(values, dtype="<f8")
        return b"".join((self._head, _U32.pack(data.size), self._pad, data.tobytes()))


def _cdr_string(body: bytearray, text: str) -> None:
    """Append a CDR string (4-aligned length with the NUL, UTF-8, the NUL) to ``body``."""
    data = text.encode()
    body += bytes(-len(body) % 4)
    body += _U32.pack(len(data) + 1)
    body += data
    body += b"\x00"


def diagnostics_bytes(sec: int, nanosec: int, level: bytes, name: str, message: str,
                      hardware_id: str, values) -> bytes:
    r"""Return the serialised diagnostic_msgs/DiagnosticArray of one DiagnosticStatus (CDR, LE).

    Header stamp ``sec`` s + ``nanosec`` ns, empty frame_id; ``level`` the status's byte
    (``DiagnosticStatus.OK`` ...), ``values`` (key, value) string pairs in order. What
    ``publisher.publish`` sends for the message built from message objects (a subscriber
    deserialises it into that message), at a fraction of the cost of converting the nested
    message (test/test_node_bytes.py).

    >>> from rclpy.serialization import deserialize_message
    >>> from diagnostic_msgs.msg import DiagnosticArray
    >>> msg = deserialize_message(diagnostics_bytes(3, 4, b"\x01", "/plant", "late", "dualfuel",
    ...                                             [("late_soi", "2")]), DiagnosticArray)
    >>> s = msg.status[0]
    >>> msg.header.stamp.sec, s.level, s.name, s.message, s.values[0].key, s.values[0].value
    (3, b'\x01', '/plant', 'late', 'late_soi', '2')
    """
    body = bytearray(_STAMP.pack(sec, nanosec))
    _cdr_string(body, "")                  # header.frame_id
    body += bytes(-len(body) % 4)
    body += _U32.pack(1)                   # status[]: one DiagnosticStatus
    body += level
    _cdr_string(body, name)
    _cdr_string(body, message)
    _cdr_string(body, hardware_id)
    body += bytes(-len(body) % 4)
    body += _U32.pack(len(values))
    for key, value in values:
        _cdr_string(body, key)
        _cdr_string(body, value)
    return CDR_LE + bytes(body)


_STAMP = struct.Struct("<iI")


class CycleGc:
    """Garbage collection kept off the SOI path: frozen after start-up, collected between cycles.

    Python's cyclic collector otherwise runs whenever allocations cross its thresholds, in
    whatever callback is running, and a full collection walks every object the process holds
    (rclpy, numpy, numba: several hundred thousand). :meth:`take` (after the nodes of a
    process are built) collects once, moves everything that exists to the permanent generation
    (``gc.freeze``) and stops automatic collection; the process's *owner* node then calls
    :meth:`between_cycles` where its cycle leaves time (the plant: when a SOI command has been
    booked), which collects the youngest generation, the middle one every
    :attr:`MIDDLE_EVERY` calls and everything unfrozen every :attr:`FULL_EVERY`.
    :meth:`release` restores automatic collection. One owner per process: in one process the
    plant collects for every node; a node executable whose class sets ``CYCLE_GC = True`` (it
    calls :meth:`between_cycles` every cycle) collects for itself.
    """

    MIDDLE_EVERY = 10
    FULL_EVERY = 100
    owner = None
    calls = 0

    @classmethod
    def take(cls, owner) -> None:
        """Freeze what exists, stop automatic collection; ``owner`` collects from now on."""
        gc.collect()
        gc.freeze()
        gc.disable()
        cls.owner, cls.calls = owner, 0

    @classmethod
    def release(cls, owner) -> None:
        """Give collection back to Python (when ``owner`` still holds it)."""
        if cls.owner is owner:
            cls.owner = None
            AfterSoi.reset()
            gc.unfreeze()
            gc.enable()

    @classmethod
    def between_cycles(cls, node) -> None:
        """Collect, if ``node`` owns the process's collection (see the class docstring)."""
        if cls.owner is not node:
            return
        cls.calls += 1
        gc.collect(2 if cls.calls % cls.FULL_EVERY == 0 else
                   1 if cls.calls % cls.MIDDLE_EVERY == 0 else 0)


class AfterSoi:
    """Work that waits, in one process, until the plant has booked the SOI command in flight.

    In one process every callback runs on one executor thread, in the order its event came in,
    so everything a callback does between a cycle's IVC publication and the plant's booking of
    its SOI command lengthens that SOI's delay. Work that no SOI of this cycle needs (a driving
    controller's ``control/<name>/soi`` and traces after its command, the diagnostics, the
    one-second heartbeats) goes through :meth:`run`: while the process's plant has a SOI in
    flight (:attr:`in_flight`, set by the plant when it publishes IVC data and cleared when the
    commands it waits for are booked) it is queued, and the plant runs the queue
    (:meth:`flush`) right after each booking, in the order it was queued. Otherwise, and in
    every process without a plant (``--processes``), :meth:`run` calls it at once. Only the
    time of these publications moves, never a value or the order of one topic's messages.
    """

    in_flight = False
    pending: list = []

    @classmethod
    def run(cls, fn: Callable[[], None]) -> None:
        """Call ``fn()`` now, or after the booking of the SOI in flight (see the class)."""
        if cls.in_flight:
            cls.pending.append(fn)
        else:
            fn()

    @classmethod
    def flush(cls) -> None:
        """Run the queued work (the plant, after booking a SOI; at a tick; at the end)."""
        todo, cls.pending = cls.pending, []
        for fn in todo:
            fn()

    @classmethod
    def reset(cls) -> None:
        """Run what is queued and stop holding (the end of a run)."""
        cls.in_flight = False
        cls.flush()


DIAGNOSTICS_PERIOD = 1.0
"""Seconds (wall clock) between routine /diagnostics reports; changes are reported at once."""

STEADY = ClockType.STEADY_TIME


def steady_clock() -> Clock:
    """Return a wall (steady) clock for timers that must run while simulated time stands still."""
    return Clock(clock_type=STEADY)


def float_param(node: Node, name: str, default: float, description: str, lo: float, hi: float,
                unit: str = "") -> float:
    """Declare a read-only double parameter with a range and return its value.

    The nodes read their parameters once, at start, so every parameter is declared read-only:
    a run-time ``set`` is refused by rclpy with "parameter is read-only" instead of being
    silently ignored.

    Parameters
    ----------
    node : rclpy.node.Node
        Node that declares the parameter.
    name : str
        Parameter name.
    default : float
        Value when no override (``-p``, ``--params-file``) is given.
    description : str
        Description shown by ``ros2 param describe``; ``unit`` is appended in brackets.
    lo, hi : float
        Allowed range, inclusive; rclpy refuses a value outside it.
    unit : str, optional
        Unit of the value, e.g. ``"deg CA"``.

    Returns
    -------
    float
        The parameter's value, from an override or ``default``.
    """
    desc = ParameterDescriptor(
        description=f"{description}{f' [{unit}]' if unit else ''}", read_only=True,
        floating_point_range=[FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                 step=0.0)])
    return node.declare_parameter(name, float(default), desc).value


def int_param(node: Node, name: str, default: int, description: str, lo: int, hi: int) -> int:
    """Declare a read-only integer parameter with the inclusive range ``lo`` ... ``hi``.

    Returns
    -------
    int
        The parameter's value, from an override or ``default``.
    """
    desc = ParameterDescriptor(description=description, read_only=True,
                               integer_range=[IntegerRange(from_value=int(lo), to_value=int(hi),
                                                           step=1)])
    return node.declare_parameter(name, int(default), desc).value


def bool_param(node: Node, name: str, default: bool, description: str) -> bool:
    """Declare a read-only boolean parameter and return its value (an override or ``default``)."""
    return node.declare_parameter(name, bool(default),
                                  ParameterDescriptor(description=description,
                                                      read_only=True)).value


def str_param(node: Node, name: str, default: str, description: str, choices=None) -> str:
    """Declare a read-only string parameter, optionally limited to ``choices``.

    The choices are appended to the description.

    Returns
    -------
    str
        The parameter's value, from an override or ``default``.

    Raises
    ------
    ValueError
        If ``choices`` is given and the value is not one of them.
    """
    text = description + (f" (one of: {', '.join(choices)})" if choices else "")
    value = node.declare_parameter(name, default,
                                   ParameterDescriptor(description=text, read_only=True)).value
    if choices and value not in choices:
        raise ValueError(f"parameter {name}={value!r} must be one of {', '.join(choices)}")
    return value


COEFFICIENT_RANGES = {
    "c1": (-1.0, 1.0), "c2": (1e-9, 1.0), "c3": (-5.0, 5.0), "c4": (-5.0, 5.0),
    "c5": (0.0, 1e6), "c6": (-5.0, 5.0), "c8": (-10.0, 10.0), "c9": (-5.0, 5.0),
    "c10": (-5.0, 5.0), "c11": (0.0, 100.0), "k_c": (1.0001, 2.0), "x_r_mean": (0.0, 0.5),
}
"""Ranges of the model-coefficient parameters: generous, but excluding values for which Eqn 22
is meaningless (k_c <= 1, negative burn term)."""


def declare_model_coefficients(node: Node, default: str = "") -> ModelCoefficients:
    """Declare ``calibration`` and c1 ... c11, k_c, x_r_mean as parameters.

    The coefficients default to the named set's ``config/params/<file>`` (``-p
    calibration:=table2``; see CALIBRATION_FILES; ``default`` names the set when none is given,
    "" = DEFAULT_CALIBRATION); single ones can be overridden with ``-p c5:=...`` or a
    ``--params-file``.
    """
    name = str_param(node, "calibration", default or DEFAULT_CALIBRATION,
                     "coefficient set the c1 ... x_r_mean defaults come from: operating = fitted "
                     "over the range the engine reaches, table2 = over the paper's Table 2 box, "
                     "paper = Table 3",
                     tuple(CALIBRATION_FILES))
    defaults = load_coefficients(config_path("params", CALIBRATION_FILES[name]))
    values = {}
    for name in PARAMETER_NAMES:
        lo, hi = COEFFICIENT_RANGES[name]
        values[name] = float_param(node, name, getattr(defaults, name),
                                   f"CA50 model coefficient {name} (Eqn 22; Table 3 layout, "
                                   "bar, K, rpm)",
                                   lo, hi)
    return ModelCoefficients(**values)


class Health:
    """Report a node's health on /diagnostics.

    Level, message and key values are published on change and every
    :data:`DIAGNOSTICS_PERIOD` seconds (wall clock).
    """

    LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
              "error": DiagnosticStatus.ERROR, "stale": DiagnosticStatus.STALE}

    def __init__(self, node: Node, hardware_id: str = "dualfuel_ros"):
        self.node = node
        self.hardware_id = hardware_id
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.level, self.message = "ok", "starting"
        self.values: dict[str, str] = {}
        self._name = node.get_fully_qualified_name()
        self._held = False   # a heartbeat waits for the booking of a SOI in flight
        self.timer = node.create_timer(DIAGNOSTICS_PERIOD, self._beat, clock=steady_clock())

    def _beat(self) -> None:
        """Publish the heartbeat now, or after the booking of a SOI in flight (AfterSoi).

        A heartbeat still held from the last period goes out now: a SOI in flight for a whole
        period is no real-time window to keep clear (in lockstep, a controller process still
        starting), and a held heartbeat would make its node look hung to the graph's monitor.
        """
        if self._held:
            self.publish()
            return
        self._held = True
        AfterSoi.run(self._publish_held)

    def _publish_held(self) -> None:
        self._held = False
        self.publish()

    def set(self, level: str, message: str, **values) -> None:
        """Set the health and add key values; publish at once when level or message changed.

        A change to ``warn`` or ``error`` is also logged as a warning.

        Parameters
        ----------
        level : {"ok", "warn", "error", "stale"}
            Diagnostic level.
        message : str
            One-line status message.
        **values
            Key values to add or update (converted with ``str``); earlier keys are kept.
        """
        changed = (level, message) != (self.level, self.message)
        self.level, self.message = level, message
        self.values.update({k: str(v) for k, v in values.items()})
        if changed:
            if level in ("warn", "error"):
                self.node.get_logger().warning(message)
            self.publish()

    def publish(self) -> None:
        """Publish the current health as one DiagnosticStatus, stamped with the node's clock.

        Serialised by hand (:func:`diagnostics_bytes`): the same bytes as the message object.
        """
        sec, nanosec = divmod(self.node.get_clock().now().nanoseconds, 1_000_000_000)
        self.pub.publish(diagnostics_bytes(sec, nanosec, self.LEVELS[self.level], self._name,
                                           self.message, self.hardware_id,
                                           sorted(self.values.items())))


CALIBRATION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Publishers of ``ecu/calibration`` events: reliable, and transient-local so that an owner
started after a write (a node process still starting, the next controller's graph of a
``dualfuel run``) still applies the last 100 writes."""


class CalibrationInput:
    """A node's input of calibration events (topic ``ecu/calibration``, std_msgs/String JSON).

    The node applies the characteristics ``names`` (:data:`dualfuel_ros.control.
    characteristics.CHARACTERISTICS` entries whose ``owner`` it is): a write to one of them is
    checked (:func:`~dualfuel_ros.control.characteristics.parse_event`) and kept pending; the
    node calls :meth:`apply` at the start of each cycle, which makes the pending writes
    effective from that cycle and reports each on /diagnostics (status ``<node>/calibration``,
    level OK, the value and its source) and in the node's log. A write it refuses (out of range,
    not finite, not JSON, unknown name) is reported at once with level WARN and the reason; it
    never raises. With ``catch_all`` the node also reports events for characteristics that no
    node owns (unknown names, malformed JSON): the test bench does, so that every bad event is
    answered once; writes to characteristics owned by other nodes are left to them.

    The current values are :attr:`state` (``input.state["CA50_ref_offset"]``).
    """

    def __init__(self, node: Node, names, catch_all: bool = False):
        from std_msgs.msg import String

        from dualfuel_ros.control.characteristics import CalibrationState
        self.node = node
        self.state = CalibrationState(list(names))
        self.catch_all = catch_all
        self.rejected = 0
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.sub = CycleSubscription(node, String, topics.CALIBRATION, self._on_event)

    def _on_event(self, msg) -> None:
        from dualfuel_ros.control.characteristics import CHARACTERISTICS, parse_event
        text = msg.data
        try:
            name = _event_name(text)
            if name is not None and not self.state.owns(name) and name in CHARACTERISTICS:
                return  # another node's characteristic
            if name is None or name not in CHARACTERISTICS:
                if not self.catch_all:
                    return
            event = parse_event(text)
            self.state.submit(event)
        except ValueError as exc:
            self.rejected += 1
            self.report("warn", f"calibration event refused: {exc}", event=text[:200],
                        rejected=self.rejected)

    def apply(self, cycle: int | None = None, time_s: float | None = None) -> list:
        """Make the pending writes effective from this cycle; report and return them."""
        done = self.state.apply()
        for event in done:
            unit = _unit(event.name)
            when = (f" from cycle {cycle}" if cycle is not None else "") + \
                (f" (t = {time_s:.3f} s)" if time_s is not None else "")
            self.report("ok", f"calibration {event.name} = {event.value:g} {unit} "
                        f"(source {event.source or 'unknown'}){when}",
                        name=event.name, value=repr(event.value), source=event.source,
                        cycle="" if cycle is None else cycle)
        return done

    def report(self, level: str, message: str, **values) -> None:
        """Publish one status ``<node>/calibration`` on /diagnostics and log it."""
        if level == "ok":
            self.node.get_logger().info(message)
        else:
            self.node.get_logger().warning(message)
        sec, nanosec = divmod(self.node.get_clock().now().nanoseconds, 1_000_000_000)
        self.pub.publish(diagnostics_bytes(
            sec, nanosec, Health.LEVELS[level],
            f"{self.node.get_fully_qualified_name()}/calibration", message, "dualfuel_ros",
            [(k, str(v)) for k, v in sorted(values.items())]))


def _event_name(text) -> str | None:
    """Return the ``name`` of a calibration event's JSON text, or None if it has none."""
    import json
    try:
        doc = json.loads(text) if isinstance(text, str) and len(text) < 4096 else None
    except (ValueError, RecursionError):
        return None
    name = doc.get("name") if isinstance(doc, dict) else None
    return name if isinstance(name, str) else None


def _unit(name: str) -> str:
    from dualfuel_ros.control.characteristics import CHARACTERISTICS
    return CHARACTERISTICS[name].unit


NODE_EXECUTOR = "events"
"""Executor of a node executable: ``events`` (rclpy's EventsExecutor) or ``single`` (the
SingleThreadedExecutor, as ``rclpy.spin``). ``dualfuel bench`` measures the graph with
``--processes`` with both (``graph_processes`` and ``graph_processes_single``); the
EventsExecutor runs it about twice as fast."""


def spin(node: Node, kind: str | None = None) -> None:
    """Spin ``node`` until its context shuts down.

    With the executor ``kind`` (default :data:`NODE_EXECUTOR`; the environment variable
    DUALFUEL_NODE_EXECUTOR overrides it).
    """
    kind = kind or os.environ.get("DUALFUEL_NODE_EXECUTOR", NODE_EXECUTOR)
    if kind not in ("events", "single"):
        raise ValueError(f"DUALFUEL_NODE_EXECUTOR={kind!r} must be events or single")
    if kind == "single":
        executor = SingleThreadedExecutor(context=node.context)
    else:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor(context=node.context)
    from rclpy.task import Future
    never = Future()
    try:
        executor.add_node(node)
        # 0.1-s spins in a loop: EventsExecutor.spin() of rclpy 7.1 does not return when the
        # context shuts down; a Ctrl-C or SIGTERM noted meanwhile (run_node installs no rclpy
        # handler) is raised as KeyboardInterrupt when a spin returns, between callbacks, and
        # the context is shut down only after that, never under a running callback
        while node.context.ok():
            interrupts.spin_until(executor, never, 0.1)
    finally:
        executor.shutdown()


def run_node(factory: Callable[..., Node], name: str, args=None) -> int:
    """Run a node as demo_nodes_py's main() does: init, spin, catch Ctrl-C and external shutdown.

    A parameter outside its declared range or of the wrong type, or any other invalid
    configuration, ends the node with one line on stderr and exit status 2.

    Parameters
    ----------
    factory : callable
        Builds the node (called after ``rclpy.init``).
    name : str
        Executable name used in error messages.
    args : list of str, optional
        Command-line arguments passed to ``rclpy.init`` (``--ros-args ...``).

    Returns
    -------
    int
        Exit status: 0, or 2 for an invalid configuration.
    """
    # Ctrl-C / SIGTERM are only noted (interrupts.install) and raised when a spin returns; rclpy's
    # own handler is not installed: it shuts the context down from the signal handler, under a
    # callback that may be running (a node once segfaulted creating a subscription on that
    # shut-down context on Ctrl-C)
    interrupts.install(always_defer=True)
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # rcl failures arrive as RCLError, which rclpy does not export; its base class RuntimeError
    # is public (rclpy's Context.init raises RuntimeError itself for other start-up errors)
    except RuntimeError as exc:  # e.g. a --params-file that is not valid YAML
        print(f"{name}: error: cannot start: {exc}", file=sys.stderr)
        return 2
    node = None
    try:
        if not interrupts.requested():
            node = factory()
            if getattr(node, "CYCLE_GC", False):  # it collects between its cycles
                CycleGc.take(node)
            spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:  # rcl's RCLError among them
        # the context was shut down while the node was being built
        if not interrupts.requested():
            raise
    except (InvalidParameterValueException, InvalidParameterTypeException, ValueError) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            CycleGc.release(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def declare_limits(node: Node, defaults: dict | None = None) -> dict:
    """Declare the engine's limits as read-only parameters and return them.

    ``limits.p_max`` (bar), ``limits.dp_max`` (bar/CAD), ``limits.ringing_intensity`` (MW/m^2);
    defaults ``defaults`` (an engine file's), else the Table 1 engine's (``engine.limits``).
    """
    from dualfuel_ros.engine import limits as lim

    defaults = defaults or lim.DEFAULT_LIMITS
    return {name: float_param(node, f"limits.{name}", defaults[name],
                              f"engine limit: {name}", *lim.LIMIT_RANGES[name],
                              lim.LIMIT_UNITS[name])
            for name in lim.LIMIT_NAMES}
