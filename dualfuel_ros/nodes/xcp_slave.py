"""xcp_slave: the graph's side of the XCP slave (``dualfuel run CASE --xcp [HOST:]PORT``).

A node of the orchestrating process (in one process and with ``--processes``): it subscribes to
every topic the A2L's MEASUREMENTs name (:mod:`dualfuel_ros.mcd.a2l`), assembles each engine cycle
from
the k-th message of every topic, puts it into the slave's memory image when it is complete (the
plant's end-of-cycle outputs :data:`CYCLE_END` are in) and fires the XCP event channels (channel 0
per cycle; with N cylinders channel i per firing of cylinder i) with the cycle's simulated time as
the DAQ timestamp, so a DAQ sample holds one cycle's values. It turns a master's DOWNLOAD to a
characteristic into a calibration event on ``ecu/calibration`` (source ``xcp``), which the
characteristic's owner applies from its next cycle. Calibration events of other tools are mirrored
into the slave's memory, so a master reads back what is in force. The protocol itself is
:mod:`dualfuel_ros.mcd.xcp` (no ROS).
"""

from __future__ import annotations

import math

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from dualfuel_ros.control.characteristics import CHARACTERISTICS, event_text, parse_event
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.nodes.common import CALIBRATION_QOS, CycleSubscription, Health
from dualfuel_ros.simtime import clock_seconds

CYCLE_END = (T.CA50, T.SOC, T.IMEP, T.SOI_APPLIED)
"""The plant's outputs at the end of a cylinder's cycle: when the k-th message of each (for a
cylinder) is in, its firing of cycle k is complete."""


class XcpSlaveNode(Node):
    """Connect an :class:`~dualfuel_ros.mcd.xcp.XcpTcpServer` to the graph (module docstring).

    ``server``: the running :class:`~dualfuel_ros.mcd.xcp.XcpTcpServer` (it outlives the node).
    """

    def __init__(self, server, **kwargs):
        super().__init__("xcp_slave", **kwargs)
        self.server = server
        self.slave = server.slave
        ecu = self.slave.ecu
        self.health = Health(self)
        self.clock_times: list[int] = []
        self.series: dict[str, list] = {}  # topic -> [index of values[0], values]
        self.names: dict[str, tuple] = {}
        self.subs = []
        for m in ecu.measurements:
            if m.topic != T.CLOCK:
                self.names[m.topic] = self.names.get(m.topic, ()) + (m.name,)
        self.subs.append(CycleSubscription(self, Clock, T.CLOCK, self._on_clock))
        for topic in self.names:
            self.series[topic] = [0, []]
            self.subs.append(CycleSubscription(self, Float64, topic,
                                               lambda msg, t=topic: self._on(t, msg)))
        n = ecu.cylinders
        self.cylinder_topics = {c: [m.topic for m in ecu.measurements if m.cylinder == c]
                                for c in range(1, n + 1)}
        self.wide_topics = [m.topic for m in ecu.measurements
                            if m.cylinder == 0 and m.topic != T.CLOCK]
        self.required = {c: [T.in_cylinder(t, c, n) for t in CYCLE_END] for c in range(1, n + 1)}
        self.fired = {c: 0 for c in range(1, n + 1)}
        self.cycles = 0
        self.pub = self.create_publisher(String, T.CALIBRATION, CALIBRATION_QOS)
        self.events = CycleSubscription(self, String, T.CALIBRATION, self._on_calibration)
        self.slave.on_write = self._on_write
        for name in CHARACTERISTICS:  # what a master wrote in an earlier graph stays in force
            value = self.slave.characteristic(name)
            if value != CHARACTERISTICS[name].default:
                self.pub.publish(String(data=event_text(name, value, "xcp")))
        self.health.set("ok", f"XCP on TCP{' and UDP' if server.udp else ''} at "
                        f"{server.host}:{server.port}",
                        port=server.port, host=server.host)

    def _on_clock(self, msg: Clock) -> None:
        t = clock_seconds(msg.clock.sec, msg.clock.nanosec)
        self.clock_times.append(int(round(t * 1e6)))
        self._advance()

    def _on(self, topic: str, msg: Float64) -> None:
        self.series[topic][1].append(msg.data)
        self._advance()

    def _count(self, topic: str) -> int:
        base, values = self.series[topic]
        return base + len(values)

    def _load(self, topics, k: int) -> None:
        """Put the k-th message of each of ``topics`` (those that have one) into the image."""
        for topic in topics:
            base, values = self.series[topic]
            if base <= k < base + len(values):
                for name in self.names[topic]:
                    self.slave.set_measurement(name, values[k - base])

    def _advance(self) -> None:
        """Fire the event channels of every cycle (firing) whose messages are all in.

        Cylinder c's firing of cycle k is complete when the k-th message of each of its
        :data:`CYCLE_END` topics and the k-th /clock have arrived; the memory image then holds
        cycle k's values (the k-th message of every topic) when the DAQ lists are sampled.
        """
        clocks = len(self.clock_times)
        multi = len(self.fired) > 1
        for c, k in self.fired.items():
            while k < clocks and all(self._count(t) > k for t in self.required[c]):
                self._load(self.wide_topics, k)
                self._load(self.cylinder_topics[c], k)
                if multi:
                    self.server.event(c, self.clock_times[k])
                k += 1
            self.fired[c] = k
        while self.cycles < min(self.fired.values()):
            k = self.cycles
            self._load(self.wide_topics, k)
            for c in self.fired:
                self._load(self.cylinder_topics[c], k)
            self.slave.set_measurement("Time", self.clock_times[k] / 1e6)
            self.slave.set_measurement("Cycle", float(k))
            self.server.event(0, self.clock_times[k])
            self.cycles = k + 1
        if self.cycles and self.cycles % 256 == 0:
            self._trim(self.cycles - 1)
        self.health.values.update(cycles=str(self.cycles), writes=str(self.slave.writes),
                                  refused=str(self.slave.refused),
                                  dropped_daq=str(self.server.dropped),
                                  master=self._master())

    def _master(self) -> str:
        peer = self.server.peer or self.server.udp_peer
        return "" if peer is None else f"{peer[0]}:{peer[1]}"

    def _trim(self, keep_from: int) -> None:
        """Forget the messages of the cycles before ``keep_from`` (all are in the image)."""
        for series in self.series.values():
            base, values = series
            drop = max(0, min(len(values), keep_from - base))
            if drop:
                series[0], series[1] = base + drop, values[drop:]

    def _on_write(self, name: str, value: float) -> None:
        """Publish a master's write (called from the server thread; rclpy publish is safe)."""
        self.pub.publish(String(data=event_text(name, value, "xcp")))
        self.get_logger().info(f"XCP write: {name} = {value:g} {CHARACTERISTICS[name].unit}")

    def _on_calibration(self, msg: String) -> None:
        try:
            event = parse_event(msg.data)
        except ValueError:
            return  # the owner (or the test bench) reports it
        if math.isfinite(event.value):
            self.slave.set_characteristic(event.name, event.value)

    def destroy_node(self):
        """Detach from the slave (a master's writes are not published any more) and destroy."""
        if self.slave.on_write == self._on_write:
            self.slave.on_write = None
        return super().destroy_node()
