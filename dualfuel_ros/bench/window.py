"""What runs between a cycle's IVC publication and the booking of its SOI, in one process.

``python -m dualfuel_ros.bench.window [--seconds S] [--speed RPM] [--cylinders N]
[--egr-estimate previous_cycle]`` runs the
bench's real-time case (:func:`dualfuel_ros.bench.benchmark.bench_case`: feedforward driving,
adaptive in shadow mode) through the graph in one process on the EventsExecutor, with every
subscription and timer callback timed (wall clock and the thread's CPU time) and the plant's
IVC publications and SOI bookings stamped (:class:`~dualfuel_ros.nodes.soi_book.SoiBook`). Each
cylinder's window runs from its IVC publication to the booking of its next command. It prints
the windows' median and 99th percentile, and per callback how often it ran inside a window and
what it cost there: the SOI's critical path and what else shared its thread. A measurement,
not a test: the timing wrapper adds about a microsecond per callback.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections import defaultdict

import numpy as np


@contextlib.contextmanager
def timed_callbacks():
    """Time every callback of the nodes created inside; stamp IVC publications and bookings.

    Yields ``(log, ivc, booked)``: ``log`` gets ``(start, end, cpu, label)`` per callback
    (``label`` = ``<node><-<topic>`` or ``<node>:timer``), ``ivc`` and ``booked`` get
    ``(time, cylinder)`` (``time.perf_counter`` seconds).
    """
    import rclpy.node

    from dualfuel_ros.nodes import soi_book

    log, ivc, booked = [], [], []
    clock, cpu = time.perf_counter, time.thread_time

    def timed(callback, label):
        def run(*args):
            t0, c0 = clock(), cpu()
            out = callback(*args)
            log.append((t0, clock(), cpu() - c0, label))
            return out
        return run

    node_cls, book_cls = rclpy.node.Node, soi_book.SoiBook
    saved = (node_cls.create_subscription, node_cls.create_timer, book_cls.ivc_published,
             book_cls.command)
    sub, timer, published, command = saved

    def create_subscription(self, msg_type, topic, callback, qos, **kwargs):
        return sub(self, msg_type, topic, timed(callback, f"{self.get_name()}<-{topic}"), qos,
                   **kwargs)

    def create_timer(self, period, callback, *args, **kwargs):
        return timer(self, period, timed(callback, f"{self.get_name()}:timer"), *args, **kwargs)

    def ivc_published(self, c, now):
        ivc.append((now, c))
        return published(self, c, now)

    def booking(self, c, value, now):
        booked.append((now, c))
        return command(self, c, value, now)

    node_cls.create_subscription, node_cls.create_timer = create_subscription, create_timer
    book_cls.ivc_published, book_cls.command = ivc_published, booking
    try:
        yield log, ivc, booked
    finally:
        (node_cls.create_subscription, node_cls.create_timer, book_cls.ivc_published,
         book_cls.command) = saved


def windows(log, ivc, booked, skip: int = 5) -> dict:
    """Assign the callbacks to the SOI windows they started in.

    A window of cylinder c runs from an IVC publication of c to c's next booking; the first
    ``skip`` IVC publications (start-up) are left out. Returns ``delays_ms`` (one per window
    with a booking), ``callbacks``: label -> ``{"per_window", "wall_us", "cpu_us"}`` (runs
    per window, median wall and CPU time of a run inside a window), and per cylinder
    (``cylinders``: c -> ``{"delays_ms", "lead_ms"}``) its windows' delays and, for IVC data
    published by a plant timer tick (real time), how long that tick ran before it published
    them (``lead_ms``: time taken from the SOI's deadline, the next tick, before the window
    opens). ``window_cpu_us``: per window, the CPU time of the callbacks that started in it;
    ``cpu_per_firing_us``: the CPU time of every callback from the first counted IVC
    publication on, per IVC publication (a firing).

    >>> w = windows([(0.0, 0.5, 0.4, "a"), (1.1, 1.2, 0.1, "b"), (3.0, 3.5, 0.5, "c")],
    ...             [(1.0, 1)], [(2.0, 1)], skip=0)
    >>> w["delays_ms"], sorted(w["callbacks"])
    ([1000.0], ['b'])
    """
    log = sorted(log)
    ticks = [(start, end) for start, end, _, label in log if label == "plant:timer"]
    runs = defaultdict(list)
    delays, window_cpu = [], []
    cylinders = defaultdict(lambda: {"delays_ms": [], "lead_ms": []})
    for t_ivc, c in ivc[skip:]:
        tick = next((start for start, end in ticks if start <= t_ivc <= end), None)
        if tick is not None:
            cylinders[c]["lead_ms"].append((t_ivc - tick) * 1e3)
        t_soi = next((t for t, b in booked if b == c and t > t_ivc), None)
        if t_soi is None:
            continue
        delays.append((t_soi - t_ivc) * 1e3)
        cylinders[c]["delays_ms"].append(delays[-1])
        in_window = 0.0
        for start, end, cpu, label in log:
            if t_ivc <= start < t_soi:
                runs[label].append((end - start, cpu))
                in_window += cpu
        window_cpu.append(in_window * 1e6)
    n = max(len(delays), 1)
    firings = ivc[skip:]
    t_first = firings[0][0] if firings else 0.0
    cpu_total = sum(cpu for start, _, cpu, _ in log if start >= t_first)
    return {"delays_ms": delays, "cylinders": dict(sorted(cylinders.items())),
            "window_cpu_us": window_cpu,
            "cpu_per_firing_us": cpu_total * 1e6 / max(len(firings), 1),
            "callbacks": {label: {"per_window": len(r) / n,
                                  "wall_us": float(np.median([w for w, _ in r])) * 1e6,
                                  "cpu_us": float(np.median([c for _, c in r])) * 1e6}
                          for label, r in runs.items()}}


def measure(seconds: float, speed: float, cylinders: int,
            egr_estimate: str = "this_cycle") -> dict:
    """Run the bench's real-time case with :func:`timed_callbacks`; return :func:`windows`.

    ``egr_estimate``: the case key (``previous_cycle``: the controllers read the previous
    cycle's EGR estimate, the O2 sensors go out after the booking).
    """
    from dualfuel_ros.bench.benchmark import bench_case, graph
    with timed_callbacks() as (log, ivc, booked):
        status = graph(bench_case(seconds, speed, cylinders, egr_estimate), realtime=True)
    return {"run": status, **windows(log, ivc, booked)}


def report(w: dict) -> str:
    """Render :func:`measure`'s result: the windows, then the callbacks by time in them."""
    d = np.array(w["delays_ms"]) if w["delays_ms"] else np.array([np.nan])
    run = w["run"]
    lines = [f"{len(w['delays_ms'])} windows (IVC publication -> SOI booked): p50 "
             f"{np.median(d):.3f} ms, p99 {np.percentile(d, 99):.3f} ms, max {d.max():.3f} ms; "
             f"late SOIs {run['late_soi']} in {run['cycles']} cycles",
             f"CPU of the callbacks: {np.median(w.get('window_cpu_us') or [np.nan]):.0f} us "
             f"per window (median), {w.get('cpu_per_firing_us', np.nan):.0f} us per firing"]
    for c, per in w.get("cylinders", {}).items():
        if len(w["cylinders"]) > 1 or per["lead_ms"]:
            dc = np.array(per["delays_ms"] or [np.nan])
            lead = np.array(per["lead_ms"] or [np.nan])
            lines.append(f"  cylinder {c}: window p50 {np.median(dc):.3f} ms, p99 "
                         f"{np.percentile(dc, 99):.3f} ms; its tick ran {np.median(lead):.3f} ms "
                         f"(median, max {lead.max():.3f}) before publishing its IVC data")
    lines += [f"{'callback':58s} {'per window':>10s} {'wall us':>9s} {'cpu us':>8s}"]
    rows = sorted(w["callbacks"].items(), key=lambda kv: -kv[1]["per_window"] * kv[1]["wall_us"])
    for label, r in rows:
        lines.append(f"{label:58s} {r['per_window']:10.2f} {r['wall_us']:9.1f} "
                     f"{r['cpu_us']:8.1f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    """Measure and print the SOI windows (see the module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m dualfuel_ros.bench.window",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="wall seconds (default 8)")
    parser.add_argument("--speed", type=float, default=1500.0, help="rpm (default 1500)")
    parser.add_argument("--cylinders", type=int, default=1, choices=(1, 6))
    parser.add_argument("--egr-estimate", default="this_cycle",
                        choices=("this_cycle", "previous_cycle"),
                        help="the case key egr_estimate (default this_cycle)")
    args = parser.parse_args(argv)
    if not (1.0 <= args.seconds <= 600.0 and 300.0 <= args.speed <= 4000.0):
        parser.error("--seconds must be in [1, 600] and --speed in [300, 4000]")
    print(report(measure(args.seconds, args.speed, args.cylinders, args.egr_estimate)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
