"""plant: the virtual engine as a ROS 2 node.

Each cycle: publish /clock, take the test bench's operating-point demand (or the node's own
parameters), publish what the ECU can measure at IVC, wait for /engine/soi_cmd, run the closed
cycle and publish its results. Lockstep mode runs as fast as the SOI commands come, with a
timeout after which the previous SOI is held; real-time mode is paced by the wall clock at the
engine's cycle period, and a SOI that misses its cycle is held and reported.

With ``cylinders`` N > 1 (:mod:`dualfuel_ros.engine.multicylinder`) each cylinder's per-cycle
signals are under ``cyl<i>/`` (``cyl<i>/engine/ca50``, ..., input ``cyl<i>/engine/soi_cmd``);
engine-wide signals stay where they are. Lockstep waits for every cylinder's SOI, then runs the
cylinders in firing order. Real time steps once per firing (720/N CAD): each cylinder's IVC data
are published at its own firing, and its SOI must arrive before the next firing (120 CAD later
with six cylinders, before its injection); a SOI that misses it is held for that cylinder and
reported (``late_soi``, ``late_soi_cyl<i>`` on /diagnostics; :mod:`dualfuel_ros.nodes.soi_book`
decides which command each injection uses). The next cycle's /clock goes out at the last firing
of a cycle, so that the test bench's demand for it is there when the first cylinder fires.

Run it alone with::

    ros2 run dualfuel_ros plant --ros-args -p mode:=realtime -p speed:=1500.0
"""

from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from dualfuel_ros.engine.commands import PlantCommands
from dualfuel_ros.engine.description import load_engine
from dualfuel_ros.engine.geometry import cycle_period
from dualfuel_ros.engine.limits import LimitWatch
from dualfuel_ros.engine.plant import Demand
from dualfuel_ros.nodes import topics
from dualfuel_ros.nodes.common import (
    COMMAND_SUB_QOS,
    CYCLE_PUB_QOS,
    AfterSoi,
    ArrayBytes,
    CycleGc,
    CycleSubscription,
    Health,
    bool_param,
    clock_bytes,
    declare_limits,
    float_bytes,
    float_param,
    float_value,
    int_param,
    run_node,
    steady_clock,
    str_param,
)
from dualfuel_ros.nodes.cycle_sync import CycleAssembler
from dualfuel_ros.nodes.soi_book import LATE, REJECTED, SoiBook
from dualfuel_ros.plant_settings import PARAMETERS, PlantSettings

MODES = ("lockstep", "realtime")
DEMAND_SOURCES = ("auto", "bench", "parameters")
POLL_PERIOD = 0.01  # s, lockstep supervision timer (start condition, timeouts)


class PlantNode(Node):
    """The virtual engine node, in lockstep with the SOI commands or paced by the wall clock.

    Its parameters (operating point, sensors, faults, cylinders, timing) are declared with ranges
    and descriptions in ``__init__``; keyword arguments go to :class:`rclpy.node.Node`. Its
    scalar signals go out and come in as serialised std_msgs/Float64 (:func:`float_bytes`, raw
    subscriptions): the same bytes on the wire, without a message object per value. It collects
    garbage when a SOI command has been booked (:class:`CycleGc`), off the IVC-to-SOI path.
    """

    CYCLE_GC = True

    def __init__(self, **kwargs):
        super().__init__("plant", **kwargs)
        self.mode = str_param(self, "mode", "lockstep",
                              "lockstep: as fast as SOI commands arrive; "
                              "realtime: paced by the wall clock", MODES)
        self.soi_timeout = float_param(self, "soi_timeout", 2.0,
                                       "lockstep: wall time to wait for the "
                                       "SOI command before holding the previous one",
                                       0.001, 60.0, "s")
        self.duration = float_param(self, "duration", 0.0,
                                    "simulated time after which the plant stops "
                                    "(0 = run until shut down)", 0.0, 1e6, "s")
        self.demand_source = str_param(self, "demand_source", "auto",
                                       "where the operating point comes "
                                       "from: the test bench's /bench/demand/* topics, "
                                       "the parameters "
                                       "below, or auto (the bench if one is publishing)",
                                       DEMAND_SOURCES)
        self.o2_after_soi = bool_param(self, "o2_after_soi", False, "publish the O2 sensors "
                                       "after the cycle's SOI commands are booked instead of "
                                       "first (for controllers that read the previous cycle's "
                                       "EGR estimate: case key egr_estimate previous_cycle)")
        values = {}
        for p in PARAMETERS:  # the plant settings' parameters, declared from one table
            if p.kind is float:
                values[p.name] = float_param(self, p.name, p.default, p.description, p.lo, p.hi,
                                             p.unit)
            elif p.kind is int:
                values[p.name] = int_param(self, p.name, p.default, p.description, p.lo, p.hi)
            else:
                values[p.name] = str_param(self, p.name, p.default, p.description, p.choices)
        self.settings = PlantSettings.from_parameters(values)
        self.param_demand = self.settings.demand
        self.ca50_source = self.settings.ca50_source
        n = self.settings.cylinders
        self.engine = self.settings.build()
        self.n = n
        self.commands = PlantCommands(self.engine.soi)
        self.book = SoiBook(range(1, n + 1), self.commands)  # which SOI each injection uses

        def cyl(name, c):
            return topics.in_cylinder(name, c, n)

        wide = [t for t in topics.PLANT_CYCLE_INPUTS if t not in topics.PER_CYLINDER]
        self.pub = {t: self.create_publisher(Float64, t, CYCLE_PUB_QOS) for t in wide}
        per_cyl = (topics.P_IVC, topics.T_IVC, topics.X_R, topics.CA50, topics.SOC, topics.IMEP,
                   topics.SOI_APPLIED, *topics.LIMIT_TOPICS.values())
        if self.ca50_source == "sensor":  # else the combustion analyzer publishes it
            per_cyl += (topics.CA50_MEASURED,)
        self.pub_cyl = {c: {t: self.create_publisher(Float64, cyl(t, c), CYCLE_PUB_QOS)
                            for t in per_cyl} for c in range(1, n + 1)}
        # each cylinder's results: (publisher, field of CycleOutputs), in publication order
        fields = (("ca50", topics.CA50), ("ca50_measured", topics.CA50_MEASURED),
                  ("soc", topics.SOC), ("imep", topics.IMEP), ("soi", topics.SOI_APPLIED),
                  *topics.LIMIT_TOPICS.items())
        self._results = {c: tuple((self.pub_cyl[c][t], f) for f, t in fields
                                  if t in self.pub_cyl[c]) for c in range(1, n + 1)}
        self.pub_pressure = {c: self.create_publisher(
            Float64MultiArray, cyl(topics.CYLINDER_PRESSURE, c), CYCLE_PUB_QOS)
            for c in range(1, n + 1)}
        self.pub_measured = {c: self.create_publisher(
            Float64MultiArray, cyl(topics.CYLINDER_PRESSURE_MEASURED, c), CYCLE_PUB_QOS)
            for c in range(1, n + 1)}
        self._measured_dim = {c: MultiArrayDimension(
            label=self.engine.cylinders[c].pressure_sensor.label,
            size=self.engine.cylinders[c].pressure_sensor.angles.size,
            stride=self.engine.cylinders[c].pressure_sensor.angles.size) for c in range(1, n + 1)}
        theta = self.engine.theta
        self._pressure_dim = MultiArrayDimension(
            label=(f"crank_angle: linspace({theta[0]:g}, {theta[-1]:g}, {theta.size}) "
                   f"CAD aTDC; bar"),
            size=theta.size, stride=theta.size)
        # the traces' layouts serialised once: a cycle adds only its values (ArrayBytes)
        self._pressure_bytes = ArrayBytes(self._pressure_dim)
        self._measured_bytes = {c: ArrayBytes(self._measured_dim[c]) for c in range(1, n + 1)}
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, CYCLE_PUB_QOS)
        self.sub_soi = {c: self.create_subscription(
            Float64, cyl(topics.SOI_CMD, c), lambda m, c=c: self._on_soi(c, float_value(m)),
            COMMAND_SUB_QOS, raw=True) for c in range(1, n + 1)}
        self.slot = 0                      # real time: the firing (0..N-1) of the next tick
        self._due = None                   # real time: (cylinder, SOI) closed, cycle not run yet
        self._held = None                  # real time: (cylinder, SOI, results) not published yet
        self._awaited = None               # real time: the cylinder whose IVC data went out last
        self.clock_cycle = -1              # the engine cycle whose /clock went out last
        self._align_ticks = False          # real time: restart the ticks at the first IVC data
        self.inputs = None
        self.demands = CycleAssembler(list(topics.DEMAND.values()))
        self.demand_ready: dict[int, Demand] = {}
        self.sub_demand = [CycleSubscription(self, Float64, t,
                                             lambda m, t=t: self._on_demand(t, float_value(m)),
                                             raw=True)
                           for t in topics.DEMAND.values()]
        self.health = Health(self)
        self.bench = False
        # /diagnostics: the cycles beyond the engine's limits (default: its engine file's)
        self.limit_watch = LimitWatch(declare_limits(self,
                                                     load_engine(self.settings.engine).limits))
        self._limit_level = "ok"
        self.state = "waiting"  # waiting -> need_demand -> need_soi -> ... -> finished
        self.since = time.monotonic()
        self._started_at = 0.0
        self.timer = self.create_timer(POLL_PERIOD, self._poll, clock=steady_clock())
        self.health.set("ok", f"waiting for a SOI publisher on {self.sub_soi[n].topic_name}",
                        state=self.state)

    # -- start ----------------------------------------------------------------------------------
    def _use_bench(self) -> bool:
        if self.demand_source == "auto":
            return self.sub_demand[0].get_publisher_count() > 0
        return self.demand_source == "bench"

    def _ready(self) -> bool:
        if any(sub.get_publisher_count() == 0 for sub in self.sub_soi.values()):
            return False
        if self.demand_source == "bench":
            return all(s.get_publisher_count() > 0 for s in self.sub_demand)
        return True

    def _poll(self) -> None:
        now = time.monotonic()
        if self.state == "waiting":
            if self._ready():
                self.bench = self._use_bench()
                self.get_logger().info(f"starting in {self.mode} mode, operating point from "
                                       f"{'the test bench' if self.bench else 'parameters'}")
                if self.mode == "realtime":
                    self.timer.cancel()
                    self.timer = self.create_timer(self._firing_period(), self._tick,
                                                   clock=steady_clock())
                    self.slot = 1 % self.n  # the clock below starts the cycle: the first firing
                    self._align_ticks = True
                self._started_at = time.perf_counter()
                self._publish_clock()
            return
        if self.mode != "lockstep":
            return
        if self.state == "need_soi" and now - self.since > self.soi_timeout:
            self._finish_all(f"no SOI command within {self.soi_timeout:g} s")
        elif self.state == "need_demand" and now - self.since > self.soi_timeout:
            self.health.set("warn", f"no operating-point demand within {self.soi_timeout:g} s "
                            f"for cycle {self.engine.index}: holding the previous one")
            self._start_cycle(self.engine.demand)

    # -- the cycle ------------------------------------------------------------------------------
    def _send_clock(self, cycle: int, t: float) -> None:
        """Publish /clock: engine cycle ``cycle`` starts at ``t`` (s)."""
        self.pub_clock.publish(clock_bytes(*divmod(int(round(t * 1e9)), 1_000_000_000)))
        self.clock_cycle = cycle

    def _publish_clock(self) -> None:
        """Begin the next cycle: its /clock (unless sent ahead), its demand, then its start."""
        if self.clock_cycle != self.engine.index:
            self._send_clock(self.engine.index, self.engine.time)
        self.state, self.since = "need_demand", time.monotonic()
        if not self.bench:
            self._start_cycle(self.param_demand)
        elif self.engine.index in self.demand_ready:
            self._start_cycle(self.demand_ready.pop(self.engine.index))

    def _on_demand(self, topic: str, value: float) -> None:
        for k, values in self.demands.add(topic, value):
            d = {name: values[t] for name, t in topics.DEMAND.items()}
            demand, problem = self.commands.demand(d, self.engine.demand, k)
            if problem:
                self.health.set("warn", problem)
            self.demand_ready[k] = demand
        if self.state == "need_demand" and self.engine.index in self.demand_ready:
            self._start_cycle(self.demand_ready.pop(self.engine.index))
        elif self.state == "ahead" and self.engine.index in self.demand_ready:
            # real time: computed now, between firings; published at the first firing's tick
            self._start_cycle(self.demand_ready.pop(self.engine.index), publish=False)

    def _start_cycle(self, demand: Demand, publish: bool = True) -> None:
        """Start engine cycle k: publish the engine-wide values and IVC data.

        Each cylinder's IVC data go out now in lockstep, at its own firing in real time (the
        first cylinder's now). Without ``publish`` the cycle is only computed (real time, ahead
        of its first firing: :meth:`_publish_start` at that firing's tick).
        """
        self.inputs = self.engine.start_cycle(demand)
        if publish:
            self._publish_start()
        else:
            self.state = "started_ahead"

    def _publish_start(self) -> None:
        """Publish the started cycle's engine-wide values and (first) IVC data."""
        w = self.inputs
        pub = self.pub
        o2 = ((pub[topics.O2_AMBIENT], float_bytes(w.o2_ambient)),
              (pub[topics.O2_INTAKE], float_bytes(w.o2_intake)),
              (pub[topics.O2_EXHAUST], float_bytes(w.o2_exhaust)))
        if not self.o2_after_soi:
            # the O2 sensors first: the EGR estimator (another process with --processes) starts
            # on its estimate while the rest goes out
            for p, data in o2:
                p.publish(data)
        for topic, value in ((topics.SPEED, w.speed), (topics.PHI_NG, w.phi_ng),
                             (topics.PHI_DI, w.phi_di)):
            pub[topic].publish(float_bytes(value))
        self.state, self.since = "need_soi", time.monotonic()
        if self._align_ticks:
            # real time, the first cycle: its first firing is now (the test bench's demand took
            # its round trip since the clock went out), so the ticks count from here and
            # cylinder 1's first SOI has a whole firing interval, as every later one
            self._align_ticks = False
            self.timer.reset()
        for c in (self.engine.order if self.mode == "lockstep" else self.engine.order[:1]):
            self._publish_ivc(c)
        # what no controller reads (the true EGR, simulation only) and, when the controllers
        # read the previous cycle's EGR estimate, the O2 sensors: after the first booking
        later = [(pub[topics.EGR], float_bytes(w.egr))]
        if self.o2_after_soi:
            later = o2 + tuple(later)
        AfterSoi.run(lambda: [p.publish(data) for p, data in later])

    def _publish_ivc(self, c: int) -> None:
        i = self.inputs.cylinders[c - 1]
        pub = self.pub_cyl[c]
        pub[topics.P_IVC].publish(float_bytes(i.p_ivc))
        pub[topics.T_IVC].publish(float_bytes(i.t_ivc))
        self.book.ivc_published(c, time.perf_counter())
        self._awaited = c
        if CycleGc.owner is self:  # this process's work that no SOI needs waits (AfterSoi)
            AfterSoi.in_flight = True
        # the residual gas fraction (simulation only, no controller reads it): after the booking
        x_r = float_bytes(i.x_r)
        AfterSoi.run(lambda: pub[topics.X_R].publish(x_r))

    def _on_soi(self, c: int, value: float) -> None:
        """Book cylinder ``c``'s command (:class:`SoiBook`: the k-th is for its k-th injection).

        Then collect garbage (:class:`CycleGc`), where the cycle leaves time: in real time after
        each booked command (its delay is measured, its injection not due yet), in lockstep once
        the cycle's commands are all in.
        """
        kind, problem = self.book.command(c, value, time.perf_counter())
        if CycleGc.owner is self:  # booked: the work held back while it was in flight
            AfterSoi.in_flight = any(not self.book.has_command(o) for o in self.book.open)
            AfterSoi.flush()
        if self._due is not None and c == self._awaited:
            self._finish(*self._take_due())  # real time: the cycle closed at this firing
        if self.mode != "lockstep" and self.n > 1 and c == self._awaited == self.engine.order[-1] \
                and kind != LATE and c in self.book.open and self.book.has_command(c) \
                and self.state == "need_soi":
            # the last firing's command is in: nothing can change the SOI its injection uses
            # (SoiBook), so its cycle runs now and the next one starts as soon as its demand is
            # here, instead of both inside the first cylinder's SOI window at the next tick
            self._finish(c, self._close(c, "SOI late"))
            if self.state == "need_soi":
                self.state = "ahead"
                if self.engine.index in self.demand_ready:
                    self._start_cycle(self.demand_ready.pop(self.engine.index), publish=False)
        if self.mode != "lockstep":
            CycleGc.between_cycles(self)
        if kind == REJECTED:
            self.health.set("warn", f"{self._name(c)}{problem}", bad_soi=self.commands.bad_soi)
        if kind == LATE:  # counted when its injection closed without it
            return
        if self.mode == "lockstep" and self.state == "need_soi" and \
                all(self.book.has_command(c) for c in self.engine.order):
            CycleGc.between_cycles(self)
            self._finish_all()

    def _name(self, c: int) -> str:
        return f"cylinder {c}: " if self.n > 1 else ""

    def _close(self, c: int, why: str) -> float:
        """Close cylinder ``c``'s injection: return its SOI; a missing command is reported."""
        soi, late = self.book.close(c)
        if late:
            extra = {f"late_soi_cyl{c}": self.book.late[c]} if self.n > 1 else {}
            self.health.set("warn", f"{self._name(c)}{why} for cycle {self.engine.index}: "
                            f"holding SOI {soi:.1f} CAD", **self.book.counts(), **extra)
        return soi

    def _take_due(self) -> tuple[int, float]:
        due, self._due = self._due, None
        return due

    def _finish_all(self, why: str = "") -> None:
        """Lockstep: every cylinder in firing order, then the next cycle."""
        AfterSoi.flush()
        for c in self.engine.order:
            self._finish(c, self._close(c, why))

    def _finish(self, c: int, soi: float, hold: bool = False) -> None:
        """Run cylinder ``c``'s closed cycle with ``soi``; publish and check its results.

        With ``hold`` the results are kept in :attr:`_held` instead (:meth:`_tick` publishes
        them after the next cylinder's IVC data).
        """
        out = self.engine.finish_cylinder(c, soi)
        self.book.applied(c, out.soi)
        if hold:
            self._held = (c, soi, out)
        else:
            self._report(c, soi, out)
        if self.engine.next_cylinder is None:
            self._end_cycle()

    def _report(self, c: int, soi: float, out) -> None:
        """Publish cylinder ``c``'s results of a cycle and report its limits and faults."""
        for pub, field in self._results[c]:
            pub.publish(float_bytes(getattr(out, field)))
        self.pub_pressure[c].publish(self._pressure_bytes.serialise(out.pressure))
        self.pub_measured[c].publish(self._measured_bytes[c].serialise(out.pressure_measured))
        name = self._name(c)
        level, over = self.limit_watch.check(
            {n: getattr(out, n) for n in topics.LIMIT_TOPICS}, math.isfinite(out.ca50))
        self.health.values.update(self.limit_watch.counts())
        if level != self._limit_level:   # reported on a change of level, counted every cycle
            self._limit_level = level
            if level != "ok":
                self.health.set(level, f"{name}cycle {out.index}: beyond the engine's limits: "
                                f"{over}" + (" (beyond the hard margin)" if level == "error"
                                             else ""))
            elif "beyond the engine's limits" in self.health.message:
                self.health.set("ok", f"{name}cycle {out.index}: inside the engine's limits")
        if out.soi_lost:
            self.health.set("warn", f"{name}cycle {out.index}: SOI command lost before the "
                            f"injector (fault): holding {out.soi:.1f} CAD")
        elif self.health.message.startswith(f"{name}cycle {out.index - 1}: SOI command lost"):
            self.health.set("ok", f"{name}cycle {out.index}: SOI commands reach the injector "
                            "again")
        if out.soi_clamped:
            self.health.set("warn", f"{name}SOI {soi:.2f} outside the injector window: clamped to "
                            f"{out.soi:.1f}")

    def _end_cycle(self) -> None:
        """After the last cylinder of the cycle: finished, or (lockstep) the next cycle."""
        if self.duration > 0.0 and self.engine.time >= self.duration - 1e-9:
            self.state = "finished"
            self.timer.cancel()
            if CycleGc.owner is self:
                AfterSoi.reset()
            wall = time.perf_counter() - self._started_at
            self.health.set("ok",
                            f"finished: {self.engine.index} cycles, {self.engine.time:.3f} s",
                            state="finished", cycles=self.engine.index, wall_s=f"{wall:.6f}",
                            **self.book.counts(), **self._delay_stats())
            return
        self.health.values.update(state="running", cycles=str(self.engine.index),
                                  late_soi=str(self.book.late_soi))
        if self.mode == "lockstep":
            self._publish_clock()

    def _firing_period(self) -> float:
        """Real time: wall seconds between two firings, (120 / speed) / N."""
        return float(cycle_period(self.engine.demand.speed)) / self.n

    def _tick(self) -> None:
        """Real-time mode: step one firing per timer period.

        The injection of the cylinder that fired one period ago closes (with its SOI, or its
        held SOI if the command missed it). At the other firings the firing cylinder's IVC data
        go out first and the closed one's cycle is computed once the firing cylinder's SOI
        command is booked (at the next tick at the latest), so that its SOI window is not spent
        on that (in one process the executor runs one callback at a time); at the last firing
        the next cycle's /clock goes out (the test bench answers it with the next cycle's
        demand); at the first firing of a cycle the last cylinder's cycle (whose residual gas
        the next cycle's charge takes) is computed and the cycle starts.
        """
        if CycleGc.owner is self:
            AfterSoi.in_flight = False
            AfterSoi.flush()
        if self._due is not None:  # the firing cylinder's SOI did not come: run it now
            self._finish(*self._take_due())
        if self.state == "need_demand":  # the bench did not answer in time: hold its last demand
            self._start_cycle(self.engine.demand)
        if self.state in ("ahead", "started_ahead"):  # the cycle's last firing closed it already
            self.slot = 1 % self.n
            self._retime()
            if self.clock_cycle != self.engine.index:   # (sent one firing ahead, normally)
                self._send_clock(self.engine.index, self.engine.time)
            if self.state == "started_ahead":
                self._publish_start()
            else:   # its demand is not here yet: as if the clock had just gone out
                self.state, self.since = "need_demand", time.monotonic()
            return
        if self.state != "need_soi":
            return
        prev = self.engine.order[self.slot - 1]
        soi = self._close(prev, "SOI late") if prev in self.book.open else None
        slot, self.slot = self.slot, (self.slot + 1) % self.n
        if slot != 0:
            self._publish_ivc(self.engine.order[slot])
            if soi is not None:
                self._due = (prev, soi)
            t_next = self.engine.next_time
            if slot == self.n - 1 and (self.duration == 0.0 or t_next < self.duration - 1e-9):
                # the next cycle's clock one firing ahead: the test bench's demand for it is
                # back when it starts, and cylinder 1's window is not spent on that round trip;
                # sent once this firing's SOI is booked (AfterSoi), not inside its window
                k_next = self.engine.index + 1
                AfterSoi.run(lambda: self._send_clock(k_next, t_next))
            return
        if soi is not None:
            # the next cycle's charge needs this closed cycle; its results can wait until the
            # first cylinder's IVC data are out (then, with a SOI in flight, until its booking)
            last = self.duration > 0.0 and self.engine.next_time >= self.duration - 1e-9
            self._finish(prev, soi, hold=self.n > 1 and not last)
        if self.state == "finished":
            return
        self._retime()
        self._publish_clock()
        if self._held is not None:
            held, self._held = self._held, None
            AfterSoi.run(lambda: self._report(*held))

    def _retime(self) -> None:
        """Real time, at a cycle's first firing: the timer's period for this cycle's speed."""
        period = self._firing_period()
        if abs(self.timer.timer_period_ns - period * 1e9) > 1e3:
            self.timer.timer_period_ns = int(period * 1e9)

    def _delay_stats(self) -> dict:
        if not self.book.delays:
            return {}
        d = np.array(self.book.delays) * 1e3
        return {"soi_delay_p50_ms": f"{np.percentile(d, 50):.4f}",
                "soi_delay_p99_ms": f"{np.percentile(d, 99):.4f}",
                "soi_delay_max_ms": f"{d.max():.4f}"}


def main(args=None):
    """Run the plant node until it finishes or is shut down; return the exit status."""
    return run_node(PlantNode, "plant", args)


if __name__ == "__main__":
    raise SystemExit(main())
