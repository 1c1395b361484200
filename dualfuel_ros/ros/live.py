"""Watch and steer a running graph in Foxglove: ``dualfuel live`` and ``dualfuel run --live``.

A Foxglove WebSocket server (foxglove-sdk; its public port accepts the subprotocol
``foxglove.sdk.v1`` and the ws-protocol spec's older name ``foxglove.websocket.v1`` for the same
framing, :class:`SubprotocolRelay`) in front of a bridge node that attaches to the graph through
DDS like any other ROS tool:

- every topic of the graph is advertised as a channel named as the ROS topic, with its ROS 2
  message definition (schema encoding ``ros2msg``) and message encoding ``cdr``: the bridge
  forwards the serialized CDR bytes it receives unchanged, so a client decodes exactly the
  values the bag holds and Foxglove's panels read std_msgs natively (a type whose definition is
  unknown is sent as JSON instead, schema-less);
- a topic that appears later (a controller started late) is advertised when the bridge's
  discovery (every :data:`DISCOVERY_PERIOD` s) sees it;
- each cylinder-pressure trace (``.../engine/cylinder_pressure`` and ``..._measured``) has a
  second, plot-friendly JSON channel ``<topic>/plot`` with the crank angles and pressures as
  two arrays (:func:`pressure_plot`), which Foxglove's Plot panel draws as a p-theta curve;
- the ECU's characteristics (``dualfuel_ros.control.characteristics``) are the server's
  parameters: a client's ``setParameters`` is range-checked there and, if valid, published as a
  calibration event on ``ecu/calibration`` with ``"source": "foxglove"``, which the
  characteristic's owner applies from its next cycle and logs on /diagnostics (the publisher
  keeps its history, as the XCP slave's does, so the owner of a later run of ``dualfuel run``
  applies the writes too); a refused write
  is answered with the unchanged value, a status message to the client and a warning on the
  bridge's own /diagnostics entry.

It never slows the ECU (``dualfuel bench --only live`` measures the SOI delays without and
with it):

- ``dualfuel run --live`` runs the bridge in its own process (:class:`LiveProcess`), so it never
  holds the interpreter lock of an ECU node, at the lowest CPU priority (:data:`LIVE_NICE`,
  SCHED_IDLE): on a busy machine the ECU's processes run first;
- with ``dualfuel run --live`` the bridge is no DDS reader of the graph's topics at all
  (:data:`SOURCES` ``stdin``): the run's bag recorder, which reads every topic anyway, hands it
  each message's CDR bytes through the bridge's stdin in one batch after each SOI command
  (:mod:`dualfuel_ros.ros.feed`; non-blocking, so a bridge that lags drops, never delays), so a
  publish on the ECU's path has no reader more than without ``--live`` and no thread of the
  bridge wakes per message; the bridge sends only in the first half of the interval after an
  SOI command (:class:`~dualfuel_ros.ros.feed.SendPacer`): a bridge that got the CPU late
  keeps what it read for after the next SOI, instead of sending it, and having a viewer decode
  it, while the next cycle's window may be open;
- attached to any graph (``dualfuel live``, source ``dds``) the bridge subscribes over DDS only
  to the topics a client has subscribed to (and drops the subscription when the last client
  leaves or unsubscribes): with no client connected the graph's writers have no extra reader,
  with a client only the channels it shows cost the graph anything (one more best-effort
  delivery of the already serialized message);
- its subscriptions are best-effort and volatile, so a DDS writer of the graph never waits for
  it; the server queues at most :data:`BACKLOG` messages per client and drops the oldest for a
  client that reads too slowly or stalls;
- it works after the SOI, not in the IVC -> SOI window the ECU is timed in (the feed's batches;
  with DDS :data:`FORWARD_MODES`, default ``after-soi``): what it receives waits in its DDS
  readers (a node no executor spins) until the cycle's SOI command (``.../engine/soi_cmd``, to
  which it subscribes while a client subscribes to anything) has been seen and
  :data:`DRAIN_DELAY` has passed; then it takes everything, sends it in order with the
  publishers' timestamps, and looks for new topics; the clients then decode out of the window
  too. Without an SOI it forwards every :data:`HOLD_MAX` s;
- no per-message work beyond that: the CDR bytes go out unchanged, and the p-theta message (the
  only per-message work in Python) is made at most every :data:`PLOT_PERIOD` s per trace, from
  every k-th sample (:data:`PLOT_POINTS`).

The SOI subscriptions' callbacks and the timers run in the bridge's executor thread; the
server's own threads (Rust) call :class:`LiveListener`, which queues calibration events and
(un)subscriptions for the executor (:data:`FLUSH_PERIOD`).
"""

from __future__ import annotations

import collections
import functools
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import foxglove
import numpy as np
from foxglove.websocket import Capability, Parameter, StatusLevel
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray, String

from dualfuel_ros.control import characteristics as chars
from dualfuel_ros.engine.pressure_sensor import grid_from_label
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.nodes.common import CALIBRATION_QOS, AfterSoi, Health
from dualfuel_ros.ros import feed
from dualfuel_ros.ros.bag import TYPESTORE, message_class
from dualfuel_ros.ros.echo import to_plain

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
DISCOVERY_PERIOD = 0.5
"""Seconds between two looks at the graph's topics (new ones are advertised)."""

BACKLOG = 256
"""Messages queued per client before the server drops the oldest (a slow reader)."""

LIVE_NICE = "idle"
"""CPU priority ``dualfuel run --live`` gives the bridge process (``dualfuel live --nice``):
SCHED_IDLE (:func:`lower_priority`; niceness 19 where not allowed), so it runs on what the
graph's processes leave. Measured against niceness 10 with ``dualfuel bench --only live``
(an arrangement of an earlier version, 2026-12-17): lower SOI delays in 5 of 6 paired rounds,
the client receiving as many messages."""

FLUSH_PERIOD = 0.05
"""Seconds between two looks of the executor at what the server's threads queued (calibration
writes, refusals, clients' subscriptions)."""

PLOT_PERIOD = 0.2
"""Least wall seconds between two p-theta messages of one trace (5 per second for a viewer;
every trace is still forwarded on the trace's own channel)."""

HOLD_MAX = 0.5
"""Most wall seconds a received message waits in its DDS reader for the next SOI command
(:data:`FORWARD_MODES` ``after-soi``): a graph that sends no SOI (no driving controller, a
stopped run) is still forwarded, at least every HOLD_MAX s. Longer than an engine cycle at
240 rpm (120 / 240 = 0.5 s), so that with SOIs flowing only an SOI triggers a forward."""

FORWARD_MODES = ("after-soi", "at-once")
"""When the bridge takes what it received and sends it to the clients: ``after-soi`` (the
default) right after each SOI command on ``.../engine/soi_cmd`` (or every :data:`HOLD_MAX` s
without one), so that neither the bridge's Python nor the clients' decoding runs in the IVC ->
SOI window the ECU is timed in; ``at-once`` as each message arrives (a viewer sees it up to one
cycle sooner; the bridge's and the clients' work then falls in the window)."""

DRAIN_DELAY = 0.003
"""Seconds the bridge waits after seeing an SOI command before it forwards (``after-soi``): the
plant receives the same message at the same moment, and its arrival there ends the window the
ECU is timed in; the bridge's work then starts after it, not beside it."""

FEED_BACKLOG = 20000
"""Most messages of the recorder's feed the bridge keeps waiting for its send window
(:meth:`LiveBridge.read_feed`; about 45 s of the one-cylinder benchmark graph at 1500 rpm, 34
messages a cycle), the oldest dropped beyond."""

SOURCES = ("dds", "stdin")
"""Where the bridge gets the graph's messages: ``dds`` (``dualfuel live`` attached to any
graph) its own DDS readers, one per channel a client subscribes to; ``stdin`` (``dualfuel run
--live``) the run's bag recorder, which already reads every topic, writes them to the bridge's
stdin after each SOI (:mod:`dualfuel_ros.ros.feed`), so the graph's publishers have no reader
more than without ``--live``."""

SOI_SUFFIX = "/" + T.SOI_CMD

PLOT_SUFFIX = "/plot"
PRESSURE_TOPICS = (T.CYLINDER_PRESSURE, T.CYLINDER_PRESSURE_MEASURED)

LIVE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
"""The bridge's subscriptions: best effort (no writer ever waits for an acknowledgement from the
bridge) and volatile (live data from now on, not the publishers' 1000-cycle history)."""

PLOT_SCHEMA = {
    "title": "dualfuel_ros/CylinderPressurePlot",
    "type": "object",
    "description": "One cycle's cylinder-pressure trace as two arrays of equal length, for a "
                   "p-theta plot (x: crank_angle[:], y: pressure[:]).",
    "properties": {
        "crank_angle": {"type": "array", "items": {"type": "number"},
                        "description": "crank angle, CAD aTDC"},
        "pressure": {"type": "array", "items": {"type": "number"},
                     "description": "cylinder pressure, bar absolute"},
        "p_max": {"type": "number", "description": "peak pressure of the trace, bar"},
        "theta_p_max": {"type": "number", "description": "crank angle of the peak, CAD aTDC"},
        "cycle": {"type": "integer", "description": "messages of this trace since the bridge "
                                                      "subscribed"},
    },
}


def ros2msg_schema(msgtype: str) -> foxglove.Schema | None:
    r"""Return the Foxglove schema of ROS message type ``msgtype`` (``pkg/msg/Name``).

    The ``ros2msg`` text is the type's definition followed by those of the types it uses, each
    after a ``MSG: pkg/Name`` separator line (the form MCAP files and Foxglove read); None when
    the type is not in the rosbags type store (a client then gets JSON).

    >>> ros2msg_schema("std_msgs/msg/Float64").data
    b'float64 data\n'
    """
    try:
        text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    except Exception:  # an unknown (user) type: sent as JSON instead
        return None
    return foxglove.Schema(name=msgtype, encoding="ros2msg", data=text.encode())


PLOT_POINTS = 360
"""Most points of a p-theta message: every k-th sample of the trace, k = ceil(n / PLOT_POINTS)
(the 1428 samples of 0.2 CAD: every 4th, 0.8 CAD apart), so that the view costs the bridge a
quarter of the JSON; the peak (``p_max``, ``theta_p_max``) is taken from every sample, and the
full trace is on the trace's own channel."""


@functools.lru_cache(maxsize=32)
def _grid(label: str) -> np.ndarray:
    return grid_from_label(label)


def pressure_plot(msg: Float64MultiArray, count: int = 0,
                  points: int = PLOT_POINTS) -> dict | None:
    """Return the plot message of one cylinder-pressure trace, or None for an empty trace.

    The crank grid is read from the layout label (docs/topics.md, ``crank_angle:
    linspace(a, b, n) CAD aTDC; bar``), never assumed. At most ``points`` samples, evenly
    strided (:data:`PLOT_POINTS`); a non-finite pressure is sent as null (JSON has no NaN).

    >>> from std_msgs.msg import MultiArrayDimension
    >>> m = Float64MultiArray(data=[1.0, 3.0, 2.0])
    >>> m.layout.dim = [MultiArrayDimension(label="crank_angle: linspace(-1, 1, 3) CAD aTDC; bar",
    ...                                     size=3, stride=3)]
    >>> pressure_plot(m)
    {'crank_angle': [-1.0, 0.0, 1.0], 'pressure': [1.0, 3.0, 2.0], 'p_max': 3.0, \
'theta_p_max': 0.0, 'cycle': 0}
    """
    values = np.asarray(msg.data, dtype=float)
    if not values.size or not msg.layout.dim:
        return None
    theta = _grid(msg.layout.dim[0].label)
    n = min(values.size, theta.size)
    values, theta = values[:n], theta[:n]
    finite = np.isfinite(values)
    if not finite.any():
        return None
    peak = int(np.argmax(np.where(finite, values, -np.inf)))
    keep = slice(0, n, max(1, math.ceil(n / points)))
    pressure = [v if math.isfinite(v) else None for v in values[keep].tolist()]
    return {"crank_angle": np.round(theta[keep], 4).tolist(), "pressure": pressure,
            "p_max": float(values[peak]), "theta_p_max": round(float(theta[peak]), 4),
            "cycle": count}


def in_graph(topic: str, namespace: str) -> bool:
    """Return whether ``topic`` belongs to the graph under ``namespace`` ("" = every topic).

    The graph's own names are under ``/<namespace>/``; /diagnostics and /rosout are shared by
    every graph of the domain and belong to each.

    >>> [in_graph(t, "rig2") for t in ("/rig2/engine/ca50", "/engine/ca50", "/diagnostics")]
    [True, False, True]
    """
    ns = namespace.strip("/")
    return not ns or topic.startswith(f"/{ns}/") or topic in (T.DIAGNOSTICS, "/rosout")


SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
"""What the public port accepts, in order of preference: foxglove-sdk's own subprotocol, and the
ws-protocol spec's older name (Foxglove Studio 1.x, Lichtblick), whose framing is the same."""


HANDSHAKE_TIMEOUT = 10.0
"""Seconds a client (and the SDK server) may take to send its HTTP upgrade request (answer)."""


def _rewrite_protocol(head: bytes, protocol: str | None) -> tuple[bytes, list[str]]:
    r"""Return ``head`` (HTTP) with Sec-WebSocket-Protocol set to ``protocol``; the ones offered.

    ``protocol`` None leaves the head as it is.

    >>> _rewrite_protocol(b"GET / HTTP/1.1\r\nSec-WebSocket-Protocol: a, b\r\n\r\n", "c")
    (b'GET / HTTP/1.1\r\nSec-WebSocket-Protocol: c\r\n\r\n', ['a', 'b'])
    """
    lines = head.decode("latin-1").split("\r\n")
    offered = []
    for i, line in enumerate(lines):
        name, sep, value = line.partition(":")
        if i and sep and name.strip().lower() == "sec-websocket-protocol":
            offered += [v.strip() for v in value.split(",") if v.strip()]
            if protocol is not None:
                lines[i] = f"Sec-WebSocket-Protocol: {protocol}"
    return "\r\n".join(lines).encode("latin-1"), offered


class SubprotocolRelay:
    """The server's public port: a relay in front of foxglove-sdk's WebSocket server.

    foxglove-sdk 0.30.3 accepts only ``foxglove.sdk.v1`` and refuses a client that offers only
    ``foxglove.websocket.v1``, the name the ws-protocol spec and older clients use for the same
    framing. The relay accepts either (:data:`SUBPROTOCOLS`) on ``host:port``: it passes the
    client's HTTP upgrade request to the SDK server on loopback ``upstream_port`` with the
    subprotocol renamed to ``foxglove.sdk.v1`` (the WebSocket key, and so the accept hash, are
    unchanged), renames it back in the answer, and from then on copies the bytes both ways
    unchanged: the WebSocket connection is the client's with the SDK server, frame for frame,
    and the relay does no per-frame work (it moves whole socket reads). It holds only the bytes
    in flight: a client that reads slowly stalls its own upstream connection, for which the SDK
    server then drops the oldest messages (:data:`BACKLOG`). A client offering neither name gets
    the SDK server's own answer. It runs an asyncio loop in its own thread.

    Raises
    ------
    RuntimeError
        The port cannot be bound (in use, or ``host`` is not an address of this machine).
    """

    def __init__(self, host: str, port: int, upstream_port: int):
        import asyncio
        import threading
        self.host, self.upstream_port = host, upstream_port
        self.port, self.error, self.server = None, None, None
        self.writers: set = set()
        self.loop = asyncio.new_event_loop()
        self.ready = threading.Event()
        self.thread = threading.Thread(target=self._run, args=(port,), daemon=True,
                                       name="foxglove-relay")
        self.thread.start()
        self.ready.wait(60)
        if self.port is None:
            raise RuntimeError(str(self.error or "the relay did not start"))

    def _run(self, port: int) -> None:
        import asyncio
        asyncio.set_event_loop(self.loop)
        try:
            self.server = self.loop.run_until_complete(
                asyncio.start_server(self._handle, self.host, port))
            self.port = self.server.sockets[0].getsockname()[1]
        except (OSError, ValueError) as exc:
            self.error = exc
        finally:
            self.ready.set()
        if self.server is not None:
            self.loop.run_forever()

    async def _handle(self, reader, writer) -> None:
        import asyncio
        up_writer = None
        self.writers.add(writer)
        try:
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HANDSHAKE_TIMEOUT)
            _, offered = _rewrite_protocol(head, None)
            chosen = next((p for p in SUBPROTOCOLS if p in offered), None)
            if chosen is not None:
                head, _ = _rewrite_protocol(head, SUBPROTOCOLS[0])
            up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self.upstream_port)
            self.writers.add(up_writer)
            up_writer.write(head)
            answer = await asyncio.wait_for(up_reader.readuntil(b"\r\n\r\n"),
                                            HANDSHAKE_TIMEOUT)
            if chosen is not None:
                answer, _ = _rewrite_protocol(answer, chosen)
            writer.write(answer)

            async def pipe(source, sink):
                while data := await source.read(1 << 16):
                    sink.write(data)
                    await sink.drain()

            tasks = [asyncio.create_task(pipe(reader, up_writer)),
                     asyncio.create_task(pipe(up_reader, writer))]
            _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for task in pending:
                task.cancel()
        except (OSError, EOFError, ValueError, asyncio.TimeoutError, asyncio.LimitOverrunError):
            pass  # the client or the server went away, or spoke no HTTP: nobody else is affected
        finally:
            for w in (writer, up_writer):
                if w is not None:
                    self.writers.discard(w)
                    w.close()

    def stop(self) -> None:
        """Close the port and every relayed connection; stop the thread."""
        if self.server is None:
            return

        async def close():
            self.server.close()
            for w in list(self.writers):
                w.close()
            await self.server.wait_closed()
            self.loop.stop()

        self.loop.call_soon_threadsafe(lambda: self.loop.create_task(close()))
        self.thread.join(10)


class LiveListener(foxglove.websocket.ServerListener):
    """The server's callbacks: parameters are the ECU's characteristics.

    Called from the server's threads. The current values are the last event seen on
    ``ecu/calibration`` (from any source: XCP, ``ros2 topic pub``, Foxglove) or the default.
    """

    def __init__(self, bridge: LiveBridge):
        self.bridge = bridge

    def on_subscribe(self, client, channel):
        """Count a client's subscription to ``channel`` (its topic is then read over DDS)."""
        self.bridge.demand(channel.topic, +1)

    def on_unsubscribe(self, client, channel):
        """Count an unsubscription or a client gone (the last one ends the DDS reader)."""
        self.bridge.demand(channel.topic, -1)

    def on_get_parameters(self, client, param_names, request_id=None):
        """Return the named characteristics (all of them for an empty list)."""
        names = param_names or list(chars.CHARACTERISTICS)
        return [Parameter(n, value=float(self.bridge.values[n])) for n in names
                if n in self.bridge.values]

    def on_set_parameters(self, client, parameters, request_id=None):
        """Check each write; queue the valid ones as calibration events; return every value."""
        for p in parameters:
            try:
                value = chars.validate(p.name, p.get_value())
            except (ValueError, TypeError) as exc:
                self.bridge.refuse(f"client {client.id}: {exc}")
                continue
            self.bridge.values[p.name] = value
            self.bridge.submit({"name": p.name, "value": value, "source": "foxglove"})
        return [Parameter(n, value=float(v)) for n, v in self.bridge.values.items()]


class LiveBridge(Node):
    """Bridge between the ROS graph and a Foxglove WebSocket server (see the module docstring).

    Parameters
    ----------
    graph_namespace : str
        The graph's namespace ("" = the default one; every topic of the domain is served).
    port, host : int, str
        Where the server listens (port 0: a free one, see :attr:`port`).
    forward : str
        When received messages go to the clients (:data:`FORWARD_MODES`; with ``source``
        ``stdin`` always after the SOI).
    source : str
        Where the messages come from (:data:`SOURCES`); ``stdin``: call :meth:`read_feed`.
    **kwargs
        Passed to ``rclpy.node.Node`` (e.g. ``context``).
    """

    def __init__(self, graph_namespace: str = "", port: int = DEFAULT_PORT,
                 host: str = DEFAULT_HOST, forward: str = FORWARD_MODES[0],
                 source: str = SOURCES[0], **kwargs):
        if forward not in FORWARD_MODES:
            raise ValueError(f"forward: {forward!r} is not one of {', '.join(FORWARD_MODES)}")
        if source not in SOURCES:
            raise ValueError(f"source: {source!r} is not one of {', '.join(SOURCES)}")
        self.source = source
        ns = graph_namespace.strip("/")
        super().__init__("dualfuel_live", namespace=f"/{ns}", start_parameter_services=False,
                         **kwargs)
        self.graph_namespace = ns
        self.forward_mode = forward
        self.last_drain = time.monotonic()
        # the after-soi readers: a node of the same context that no executor spins
        self.readers = Node("dualfuel_live_readers", namespace=f"/{ns}",
                            start_parameter_services=False, **kwargs)
        self.values = {n: c.default for n, c in chars.CHARACTERISTICS.items()}
        self.events: queue.Queue = queue.Queue()
        self.refused: queue.Queue = queue.Queue()
        self.channels: dict[str, foxglove.Channel] = {}
        self.types: dict[str, tuple] = {}
        self.plots: dict[str, foxglove.Channel] = {}
        self.plot_counts: dict[str, int] = {}
        self.plot_sent: dict[str, float] = {}
        self.subs = {}
        self.wanted: dict[str, int] = {}
        self.demands: queue.Queue = queue.Queue()
        self.forwarded = 0
        self.fox = foxglove.Context()
        self.server = foxglove.start_server(
            name="dualfuel_ros", host="127.0.0.1", port=0, context=self.fox,
            capabilities=[Capability.Parameters], server_listener=LiveListener(self),
            message_backlog_size=BACKLOG)
        try:
            self.relay = SubprotocolRelay(host, port, self.server.port)
        except RuntimeError:
            self.server.stop()
            self.readers.destroy_node()
            raise
        self.port = self.relay.port
        self.pub_calibration = self.create_publisher(String, T.CALIBRATION, CALIBRATION_QOS)
        self.create_subscription(String, T.CALIBRATION, self._on_calibration, 10)
        self.create_timer(FLUSH_PERIOD, self._flush)  # the EventsExecutor has no guard conditions
        self.health = Health(self)
        self.health.set("ok", f"serving ws://{host}:{self.port}", port=self.port)
        self.last_discover = -math.inf
        if source == "dds":
            self.create_timer(DISCOVERY_PERIOD, self._discover_tick)
            self.discover()

    # -- channels -------------------------------------------------------------------------
    def _discover_tick(self) -> None:
        # after-soi with SOIs flowing: the drain after an SOI looks instead (out of the window)
        if not (self.forward_mode == "after-soi"
                and time.monotonic() - self.last_drain < HOLD_MAX):
            self.discover()

    def discover(self) -> None:
        """Advertise and subscribe to every topic of the graph not yet served."""
        self.last_discover = time.monotonic()
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or not types or not in_graph(topic, self.graph_namespace):
                continue
            self._serve(topic, types[0])
        self.health.values.update(channels=str(len(self.channels) + len(self.plots)),
                                  subscribed=str(len(self.subs)), forwarded=str(self.forwarded))

    def _serve(self, topic: str, msgtype: str) -> None:
        schema = ros2msg_schema(msgtype)
        try:
            pytype = message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f"{topic}: type {msgtype} not importable; not served")
            self.channels[topic] = None
            return
        if schema is not None:
            channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                       context=self.fox)
        else:
            channel = foxglove.Channel(topic, context=self.fox)
        self.channels[topic] = channel
        self.types[topic] = (pytype, schema)
        base = topic[len(self.graph_namespace) + 1:] if self.graph_namespace else topic
        is_pressure = any(base.endswith(f"/{p}") or base == f"/{p}" for p in PRESSURE_TOPICS)
        if is_pressure and msgtype == "std_msgs/msg/Float64MultiArray":
            self.plots[topic] = foxglove.Channel(topic + PLOT_SUFFIX, schema=PLOT_SCHEMA,
                                                 context=self.fox)
            self.plot_counts[topic] = 0
            self.plot_sent[topic] = -math.inf
        self.get_logger().info(f"advertised {topic} ({msgtype})"
                               + (f" and {topic}{PLOT_SUFFIX}" if topic in self.plots else ""))
        if self.source == "dds" and self._needed(topic):  # subscribed before it was served
            self._subscribe(topic)

    def _is_soi(self, topic: str) -> bool:
        """Whether ``topic`` is an SOI command of the graph (``.../engine/soi_cmd``)."""
        return topic.endswith(SOI_SUFFIX) or topic == "/" + T.SOI_CMD

    def _subscribe(self, topic: str) -> None:
        """Subscribe to ``topic`` over DDS for its channel(s) (raw CDR bytes).

        ``after-soi``: the subscription sits on :attr:`readers`, a node no executor spins, so
        what arrives waits in the DDS reader until :meth:`drain` takes it; an SOI command
        topic is always spun (its message triggers the drain). ``at-once``: every message is
        sent from its callback.
        """
        pytype, _ = self.types[topic]
        if self.forward_mode == "at-once" or self._is_soi(topic):
            def callback(data: bytes, topic=topic):
                if self.forward_mode == "after-soi":
                    time.sleep(DRAIN_DELAY)  # nothing else waits on this thread
                self._send(topic, data, None)
                if self.forward_mode == "after-soi":
                    self.drain()
            self.subs[topic] = self.create_subscription(pytype, topic, callback, LIVE_QOS,
                                                        raw=True)
        else:
            self.subs[topic] = self.readers.create_subscription(
                pytype, topic, lambda data: None, LIVE_QOS, raw=True)

    def _unsubscribe(self, topic: str) -> None:
        sub = self.subs.pop(topic)
        (self.destroy_subscription if self._is_soi(topic) or self.forward_mode == "at-once"
         else self.readers.destroy_subscription)(sub)

    def drain(self) -> None:
        """Take every message waiting in the unspun readers; send them in order of their stamp.

        Each goes out with its publisher's source timestamp as the log time, so a client's
        time axis is the graph's, not the moment of the drain.
        """
        self.last_drain = time.monotonic()
        batch = []
        for topic, sub in self.subs.items():
            if self._is_soi(topic) or self.forward_mode == "at-once":
                continue
            while True:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    break
                batch.append((got[1].get("source_timestamp", 0), topic, got[0]))
        batch.sort(key=lambda item: item[0])
        for stamp, topic, data in batch:
            self._send(topic, data, stamp or None)
        if self.last_drain - self.last_discover >= DISCOVERY_PERIOD:
            self.discover()

    def _send(self, topic: str, data: bytes, stamp: int | None) -> None:
        """Send one message of ``topic`` (CDR bytes) to its channel, and its p-theta view."""
        pytype, schema = self.types[topic]
        channel = self.channels[topic]
        if self.wanted.get(topic, 0) > 0:
            self.forwarded += 1
            if schema is not None:
                channel.log(bytes(data), log_time=stamp)
            elif channel.has_sinks():
                channel.log(to_plain(deserialize_message(data, pytype)), log_time=stamp)
        plot = self.plots.get(topic)
        if plot is not None:
            self.plot_counts[topic] += 1
            now = time.monotonic()
            if plot.has_sinks() and now - self.plot_sent[topic] >= PLOT_PERIOD:
                out = pressure_plot(deserialize_message(data, pytype), self.plot_counts[topic])
                if out is not None:
                    plot.log(out, log_time=stamp)
                    self.plot_sent[topic] = now

    def demand(self, channel_topic: str, change: int) -> None:
        """Count a client's (un)subscription to a channel; the executor applies it (any thread).

        A ``<topic>/plot`` channel needs ``<topic>``'s DDS subscription.
        """
        topic = channel_topic.removesuffix(PLOT_SUFFIX) if (
            channel_topic.endswith(PLOT_SUFFIX)
            and channel_topic.removesuffix(PLOT_SUFFIX) in self.plots) else channel_topic
        self.demands.put((topic, change))

    def _needed(self, topic: str) -> bool:
        """Return whether ``topic`` needs a DDS reader now.

        It does when a client wants it, or (``after-soi``) when it is an SOI command and a
        client wants anything.
        """
        if self.wanted.get(topic, 0) > 0:
            return True
        return (self.forward_mode == "after-soi" and self._is_soi(topic)
                and any(self.wanted.values()))

    def _apply_demands(self) -> None:
        while not self.demands.empty():
            topic, change = self.demands.get()
            self.wanted[topic] = max(self.wanted.get(topic, 0) + change, 0)
        if self.source != "dds":
            return  # the feed brings every topic; no DDS reader to make or drop
        for topic, channel in self.channels.items():
            if channel is None:
                continue
            if self._needed(topic) and topic not in self.subs:
                self._subscribe(topic)
            elif not self._needed(topic) and topic in self.subs:
                self._unsubscribe(topic)

    # -- the recorder's feed (source stdin) ------------------------------------------------
    def read_feed(self, fd: int) -> None:
        """Serve what the run's recorder writes to ``fd`` until it closes (a thread's loop).

        Each read is one or more batches (the recorder writes one after each SOI command,
        :mod:`dualfuel_ros.ros.feed`); one holding an SOI command waits :data:`DRAIN_DELAY`
        first, as the DDS readers' drain does. Announcements advertise channels at once;
        messages go out in order with the recorder's receive time as log time, but only while
        :class:`~dualfuel_ros.ros.feed.SendPacer` allows (the first half of the SOI interval):
        what is left waits for the next batch. Messages older than
        :data:`~dualfuel_ros.ros.feed.KEEP_INTERVALS` SOI intervals before the latest SOI
        command (a bridge that fell behind, starved of CPU), and beyond :data:`FEED_BACKLOG`
        waiting messages the oldest, are dropped (counted as ``feed_dropped`` on /diagnostics),
        so that a late bridge sends its viewer the latest cycles, not a burst of old ones. The
        executor thread only counts the clients' subscriptions meanwhile, so this thread alone
        changes the channels.
        """
        buf = bytearray()
        pending: collections.deque = collections.deque()
        pacer = feed.SendPacer()
        dropped = 0
        while True:
            try:
                chunk = os.read(fd, 1 << 20)
            except OSError:
                chunk = b""
            buf += chunk
            records = feed.parse(buf)
            soi = False
            for kind, topic, data, stamp in records:
                if kind == feed.ANNOUNCE:
                    if topic not in self.channels and in_graph(topic, self.graph_namespace):
                        self._serve(topic, data.decode())
                elif self.channels.get(topic) is not None:
                    pending.append((topic, data, stamp))
                    if feed.is_soi(topic):
                        pacer.soi(stamp)
                        soi = True
            keep_from = pacer.keep_from()
            while pending and (len(pending) > FEED_BACKLOG or pending[0][2] < keep_from):
                pending.popleft()  # fallen behind: the latest cycles only, no burst of old ones
                dropped += 1
            if soi and chunk:
                time.sleep(DRAIN_DELAY)
            while pending and (not chunk or pacer.may_send()):
                self._send(*pending.popleft())
            self.health.values.update(channels=str(len(self.channels) + len(self.plots)),
                                      forwarded=str(self.forwarded), feed_dropped=str(dropped))
            if not chunk:
                return

    # -- calibration ----------------------------------------------------------------------
    def submit(self, event: dict) -> None:
        """Queue a calibration event for publication by the executor (any thread)."""
        self.events.put(event)

    def refuse(self, message: str) -> None:
        """Report a refused write to the clients and on /diagnostics (any thread)."""
        self.server.publish_status(f"calibration refused: {message}", StatusLevel.Error)
        self.refused.put(message)

    def _flush(self) -> None:
        self._apply_demands()
        if (self.source == "dds" and self.forward_mode == "after-soi"
                and time.monotonic() - self.last_drain > HOLD_MAX):
            self.drain()  # no SOI command for a while: forward what waits anyway
        while not self.events.empty():
            event = self.events.get()
            self.pub_calibration.publish(String(data=chars.event_text(**event)))
            self.get_logger().info(f"calibration write from Foxglove: {event['name']} = "
                                   f"{event['value']:g}")
            self.health.set("ok", f"sent {event['name']} = {event['value']:g} (foxglove)",
                            **{f"calibration.{event['name']}": f"{event['value']:g}"})
        while not self.refused.empty():
            self.health.set("warn", f"calibration refused: {self.refused.get()}")

    def _on_calibration(self, msg: String) -> None:
        try:
            event = chars.parse_event(msg.data)
        except ValueError:
            return  # the owner reports bad events; the server shows the last valid value
        name, value = event.name, event.value
        if self.values.get(name) != value:
            self.values[name] = value
            self.server.publish_parameter_values([Parameter(name, value=float(value))])

    def close(self) -> None:
        """Stop the server (clients are disconnected) and the unspun readers' node."""
        self.relay.stop()
        self.server.stop()
        self.readers.destroy_node()


def lower_priority(nice: int | str) -> str:
    """Lower this process's CPU priority, every thread of it (and so the threads it starts).

    ``nice``: a niceness increment 0-19 (``setpriority`` per thread: Linux applies a niceness to
    one thread), or ``"idle"``: the scheduling policy SCHED_IDLE (Linux, allowed unprivileged),
    below any niceness, so that the process runs only on a core nothing else wants; where that
    is not allowed (another OS, a seccomp filter) niceness 19 instead. Returns what was applied
    (e.g. ``"SCHED_IDLE"``, ``"nice +10"``).
    """
    def tasks():
        try:
            return [int(t) for t in os.listdir("/proc/self/task")]
        except OSError:
            return [0]

    if nice == "idle":
        try:
            for tid in tasks():
                os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
            return "SCHED_IDLE"
        except (AttributeError, OSError):
            nice = 19
    nice = int(nice)
    if not nice:
        return "nice +0"
    try:
        for tid in tasks():
            os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + nice)
    except (AttributeError, OSError):
        os.nice(nice)
    return f"nice +{nice}"


def serve(namespace: str = "", port: int = DEFAULT_PORT, host: str = DEFAULT_HOST,
          duration: float | None = None, stream=None, nice: int | str = 0,
          forward: str = FORWARD_MODES[0], source: str = SOURCES[0]) -> int:
    """Serve the graph under ``namespace`` until Ctrl-C, SIGTERM or ``duration`` s.

    ``forward``: when received messages go to the clients (:data:`FORWARD_MODES`).
    ``source``: where they come from (:data:`SOURCES`; ``stdin``: this process's stdin, fed by
    ``dualfuel run --live``'s recorder).

    ``nice`` lowers this process's CPU priority first (:func:`lower_priority`; :data:`LIVE_NICE`
    from ``dualfuel run --live``). Prints one line ``dualfuel live: serving ws://HOST:PORT ...``
    once the server listens (:class:`LiveProcess` waits for it). Returns the exit status: 0, or 2
    when the port cannot be bound.
    """
    from rclpy.experimental import EventsExecutor

    from dualfuel_ros.ros.context import spin, tool_context

    stream = stream or sys.stdout
    priority = lower_priority(nice)
    with tool_context() as ctx:
        try:
            bridge = LiveBridge(namespace, port=port, host=host, forward=forward,
                                source=source, context=ctx)
        except RuntimeError as exc:
            print(f"dualfuel live: error: cannot serve on {host}:{port}: {exc}", file=sys.stderr)
            return 2
        executor = EventsExecutor(context=ctx)  # per message ~1/3 of SingleThreadedExecutor's
        try:
            executor.add_node(bridge)
            if source == "stdin":
                threading.Thread(target=bridge.read_feed, args=(sys.stdin.fileno(),),
                                 daemon=True).start()
            graph = f"/{namespace.strip('/')}" if namespace.strip("/") else "every topic"
            how = "from the run's recorder" if source == "stdin" else f"forwarding {forward}"
            print(f"dualfuel live: serving ws://{host}:{bridge.port} (graph: {graph}; "
                  f"{priority}, {how}; "
                  f"open it in Foxglove with config/foxglove/dualfuel.json; Ctrl-C to stop)",
                  file=stream, flush=True)
            spin(executor, duration=duration)
        finally:
            bridge.close()
            bridge.destroy_node()
            executor.shutdown()
    return 0


READY_TIMEOUT = 60.0
"""Seconds the bridge process may take to import and bind its port."""


class LiveProcess:
    """``dualfuel live`` in its own process, for ``dualfuel run --live``: a context manager.

    Entering starts it at CPU priority ``nice`` (:data:`LIVE_NICE`) and waits until its server
    listens (:attr:`port` is then the port
    bound, also for port 0); leaving stops it with SIGINT. Its output goes to ``log``.
    ``source`` ``stdin`` (the default, :data:`SOURCES`): while it runs, every bag recorder this
    process creates (``dualfuel run``'s) feeds the bridge through its stdin
    (:data:`dualfuel_ros.ros.feed.ACTIVE`); ``dds``: the bridge reads the topics itself.

    Raises
    ------
    RuntimeError
        The process exited or did not report its server within :data:`READY_TIMEOUT` s (the
        last line of its log, e.g. a port in use, is in the message).
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST, namespace: str = "",
                 log: Path | str = "live.log", nice: int | str = LIVE_NICE,
                 forward: str = FORWARD_MODES[0], source: str = "stdin"):
        if source not in SOURCES:
            raise ValueError(f"source: {source!r} is not one of {', '.join(SOURCES)}")
        self.requested, self.host, self.namespace, self.nice = port, host, namespace, nice
        self.forward, self.source = forward, source
        self.feed = None
        self.log_path = Path(log)
        self.proc = None
        self.port = None

    def __enter__(self) -> LiveProcess:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, "w")
        cmd = [sys.executable, "-m", "dualfuel_ros.cli", "live", "--port", str(self.requested),
               "--host", self.host, "--nice", str(self.nice), "--forward", self.forward,
               "--source", self.source]
        if self.namespace.strip("/"):
            cmd += ["--namespace", self.namespace.strip("/")]
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=(subprocess.PIPE if self.source == "stdin"
                                            else subprocess.DEVNULL),
                                     start_new_session=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        deadline = time.monotonic() + READY_TIMEOUT
        while self.port is None:
            text = self.log_path.read_text()
            for line in text.splitlines():
                if line.startswith("dualfuel live: serving ws://"):
                    self.port = int(line.split()[3].rsplit(":", 1)[1].rstrip("/"))
                    self.url = line.split()[3]
            if self.port is not None:
                break
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.__exit__(None, None, None)
                last = text.strip().splitlines()[-1:] or ["no output"]
                raise RuntimeError(f"the Foxglove server did not start: {last[0]} "
                                   f"(log: {self.log_path})")
            time.sleep(0.05)
        if self.source == "stdin":
            self.feed = feed.ACTIVE = feed.FeedWriter(self.proc.stdin.fileno(),
                                                      defer=AfterSoi.run)
        return self

    def __exit__(self, *exc) -> None:
        if self.feed is not None:
            if feed.ACTIVE is self.feed:
                feed.ACTIVE = None
            self.feed.flush()
            self.feed = None
        if self.proc is not None and self.proc.stdin is not None:
            self.proc.stdin.close()  # end of the feed
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
