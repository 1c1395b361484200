"""``dualfuel bench``: how fast the virtual engine and the node network run, measured in one run.

Benchmarks, not tests: nothing here asserts a time. Each figure is printed beside its target
with the ratio measured in this run; the table is also saved as JSON.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import platform
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from dualfuel_ros.cases import load_case, materialise
from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine import heat_release as hr
from dualfuel_ros.engine import kernel
from dualfuel_ros.engine.geometry import cycle_period
from dualfuel_ros.engine.kernel import closed_cycle
from dualfuel_ros.engine.plant import Demand, Engine
from dualfuel_ros.resources import config_path
from dualfuel_ros.ros.graph import run_graph
from dualfuel_ros.sim.loop import run_loop

FIRING_INTERVAL_MS = 120.0 / 1500.0 / 6 * 1e3  # 13.3 ms: six cylinders at 1500 rpm
CYCLE_MS_1500 = 120.0 / 1500.0 * 1e3           # 80 ms
TARGETS = {
    "plant_single": 10000.0, "graph_inprocess": 1000.0, "graph_processes": 300.0,
    # issue 24: p99 SOI delay at 1500 rpm <= 25 % of the six-cylinder firing interval
    "realtime_p99_ms": 0.25 * FIRING_INTERVAL_MS, "realtime_late": 0, "main_job_s": 120.0,
    "analyzer_us_per_cycle": 150.0,
    "sweep_speedup": 1.7, "sweep_1000_s": 300.0,
    "six_cylinder_lockstep_x_realtime": 25.0,
    "graph_message_over_hop": 2.0,  # issue 24: the graph's us per message <= 2x a bare hop
    "plant_over_kernel": 1.25, "plant_of_floor": 0.4,
}


def _rate(n, seconds):
    return n / seconds if seconds > 0 else float("inf")


def best_of(measure, repeats: int = 3) -> float:
    """Return the highest of ``repeats`` rates measured by ``measure()``.

    On a shared machine the slower blocks measure the neighbours, not the code.
    """
    return max(measure() for _ in range(repeats))


def plant_single(cycles: int) -> float:
    """Crank-resolved cycles per second, one cycle at a time (Engine.run_cycle)."""
    engine = Engine(Demand())
    for _ in range(5):
        engine.run_cycle(-4.0)
    t0 = time.perf_counter()
    for _ in range(cycles):
        engine.run_cycle(-4.0)
    return _rate(cycles, time.perf_counter() - t0)


def plant_single_numpy(cycles: int) -> float:
    """Measure :func:`plant_single` with the numpy reference closed cycle.

    The numbers before the compiled kernel, measured in the same run.
    """
    with kernel.implementation("numpy"):
        return plant_single(cycles)


def kernel_compile_times() -> dict:
    """Measure the compiled kernel's first-run compile time and its load time from the cache.

    Each in a fresh process (the first with an empty numba cache), the way a user's first and
    second run see it.
    """
    code = ("import json, time\n"
            "t0 = time.perf_counter()\n"
            "from dualfuel_ros.engine import kernel\n"
            "info = kernel.kernel_info()\n"
            "info['import_and_compile_s'] = time.perf_counter() - t0\n"
            "print(json.dumps(info))\n")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [json.loads(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                          capture_output=True, text=True).stdout.splitlines()[-1])
                for _ in range(2)]
    first, second = runs
    return {"kernel": first["kernel"], "first_run_compile_s": first["compile_s"],
            "cached_load_s": second["compile_s"], "cached_load_hits": second.get("cache_hits", 0),
            "reason": first.get("reason", "")}


def kernel_alone_us(repeats: int = 200) -> float:
    """Measure one closed cycle in the kernel alone, us (best of blocks).

    The plant's charge and SOI, without gas exchange, sensors or Python bookkeeping.
    """
    engine = Engine(Demand())
    for _ in range(3):
        engine.run_cycle(-4.0)
    engine.start_cycle()
    comp = engine.cylinders[1].composition()
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeats):
            closed_cycle(comp.charge, -4.0, engine.geometry, engine.theta)
        best = min(best, (time.perf_counter() - t0) / repeats * 1e6)
    engine.finish_cycle(-4.0)
    return best


def plant_breakdown(blocks: int = 200, cycles: int = 5) -> dict:
    """Measure the plant's cycle and the kernel alone in interleaved blocks, and where it goes.

    Interleaved, so that the ratio plant / kernel alone is measured under the same load, in
    many short blocks (best block of each, us per cycle: on a loaded machine a short block is
    more often one that no other process interrupted; ``plant_over_kernel_median`` is the
    median of the blocks' ratios, each plant block over the kernel block right after it). The
    parts of the compiled cycle, each timed alone in the same rounds (:func:`_plant_parts`) and
    called as the plant calls it (the compiled functions' entry points for its argument types):
    the kernel's march
    (``march_us``, without :func:`closed_cycle`'s Python wrapper); the plant's one compiled
    call after the SOI (:func:`kernel._plant_cycle`: the march, then the limits, the pressure
    sensor's reading and the residual gas) without and with the sensor's random draws (its
    offset step and one standard normal per sample: numpy's PCG64 stream and ziggurat,
    compiled); their differences are the compiled work after the march (``after_march_us``)
    and the draws (``sensor_draws_us``); ``compose_us`` is the compiled work at IVC and
    ``python_us`` the rest of the cycle (objects, sensors, air path, argument passing).
    """
    engine = Engine(Demand())
    for _ in range(5):
        engine.run_cycle(-4.0)
    alone = Engine(Demand())
    for _ in range(3):
        alone.run_cycle(-4.0)
    alone.start_cycle()
    charge = alone.cylinders[1].composition().charge

    def block(fn, n=cycles):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t0) / n * 1e6

    run = lambda: engine.run_cycle(-4.0)  # noqa: E731
    closed = lambda: closed_cycle(charge, -4.0, alone.geometry, alone.theta)  # noqa: E731
    parts = _plant_parts() if kernel.fused() else {}
    blocks_of = {name: [] for name in ("plant", "kernel", *parts)}
    for _ in range(blocks):  # every block of a round under the same load
        blocks_of["plant"].append(block(run))
        blocks_of["kernel"].append(block(closed))
        for name, fn in parts.items():
            blocks_of[name].append(block(fn))
    plant_us, kernel_us = min(blocks_of["plant"]), min(blocks_of["kernel"])
    out = {"plant_us": plant_us, "kernel_alone_us": kernel_us,
           "plant_over_kernel": plant_us / kernel_us,
           "plant_over_kernel_median": float(np.median(np.divide(blocks_of["plant"],
                                                                 blocks_of["kernel"]))),
           "fused": kernel.fused()}
    if not parts:
        return out
    t = {name: min(blocks_of[name]) for name in parts}
    out["march_us"] = t["march_us"]
    out["sensor_draws_us"] = max(t["cycle_us"] - t["cycle_without_draws_us"], 0.0)
    out["after_march_us"] = max(t["cycle_without_draws_us"] - t["march_us"], 0.0)
    out["compose_us"] = t["compose_us"]
    out["python_us"] = plant_us - t["cycle_us"] - t["compose_us"]
    return out


def _plant_parts() -> dict:
    """Return the compiled parts of the plant's cycle as :func:`plant_breakdown` times them.

    Called as the plant calls them (their entry points for its argument types) on a started
    cycle of an engine of their own: the march alone, the plant's compiled call after the SOI
    with and without the pressure sensor's draws (a sensor with its own stream), the compiled
    work at IVC.
    """
    from dualfuel_ros.engine import gas_exchange as gx
    from dualfuel_ros.engine.pressure_sensor import PressureSensor
    engine = Engine(Demand())
    for _ in range(3):
        engine.run_cycle(-4.0)
    engine.start_cycle()
    cyl = engine.cylinders[1]
    f = cyl.fast
    c = f.comp[:10, 0].tolist()
    p, p_meas = np.empty(f.k), np.empty(f.j)
    sensor = PressureSensor(cyl.pressure_sensor.spec, engine.theta, 99)
    eff = (float(gx.egr_cooler_effectiveness(0.25, 1200.0, 3.0)),
           float(gx.induction_effectiveness(1200.0, 3.0)))
    buf = f.buf.copy()  # the compose part's own buffer (the cycle parts keep the charge)
    empty = np.zeros(0, dtype=np.uint64)
    march_args = (*f.rows, c[0], c[1], c[2] * c[3], *c[4:], -4.0, 1.0, 1.0, f.t_wall,
                  f.wall_scale, kernel.CORRECTIONS, p, *f.traces)
    march = kernel.compiled_entry(kernel._march, march_args)
    cycle, compose = f.cycle, f.compose

    def after_soi(st):
        return lambda: cycle(f.buf, sensor.plan, st(), p, p_meas, -4.0, 1.0, 1.0,
                             kernel.CORRECTIONS, 0.0, 1200.0, 3.0, 380.0)

    return {
        "march_us": lambda: march(*march_args),
        "cycle_us": after_soi(sensor.pcg_state),
        "cycle_without_draws_us": after_soi(lambda: empty),
        "compose_us": lambda: compose(
            buf, f.k, f.j, 3.0, 300.0, 1200.0, 0.4, 0.4, 0.25, 0.1, 2e-4, 800.0, 0.1, 290.0,
            True, *eff),
    }


def _op_loops():
    """Compile one loop per operation (exp, log, sqrt, division, multiply-add).

    Each sums that operation over an array; None without numba.
    """
    if kernel.kernel_name() != "numba":
        return None
    from numba import njit

    def loop(op):
        @njit(cache=False)
        def run(a, reps):
            s = 0.0
            for _ in range(reps):
                for x in a:
                    s += op(x)
            return s
        return run

    ops = {"exp": lambda x: math.exp(-x), "log": lambda x: math.log(x),
           "sqrt": lambda x: math.sqrt(x), "div": lambda x: 1.0 / x,
           "flop": lambda x: x * 1.0001}
    return {name: loop(njit(fn)) for name, fn in ops.items()}


def operation_costs_ns() -> dict | None:
    """Measure the throughput cost of compiled exp, log, sqrt, division and multiply-add, ns.

    Best of 5 blocks on this machine; the accumulating add is included.
    """
    loops = _op_loops()
    if loops is None:
        return None
    a = np.linspace(0.5, 5.0, 1429)
    out = {}
    for name, run in loops.items():
        run(a, 1)
        best = math.inf
        for _ in range(5):
            t0 = time.perf_counter()
            run(a, 50)
            best = min(best, time.perf_counter() - t0)
        out[name] = best / (50 * a.size) * 1e9
    return out


def solver_operation_count(res, theta, soi: float) -> dict:
    """Count the operations of the kernel's closed cycle (the plant's variant) for one cycle.

    Counted the way :func:`kernel._march` executes them (its three passes; the divisions by
    loop constants are multiplications by a reciprocal computed once, fastmath ``arcp``): per
    motored step 2 square roots, 1 division (p = m R T / V) and about 30 other flops; per step
    that starts before SOI one exp and one division (methane's Arrhenius factor, vectorised),
    per step from SOI to SOC a log, an exp and 4 divisions (the pilot's rate, the SOI's share of
    the step), about 25 flops; per fired step 2 square roots, 1 division, about 65 flops
    (Woschni's combustion term by a division-free series) and one exp per Wiebe phase until its
    exponential underflows.
    """
    n = theta.size - 1
    step = float(np.mean(np.diff(theta)))
    soc = float(res.soc[0])
    i_soc = int(np.searchsorted(theta, soc)) if math.isfinite(soc) else n
    n_fired = n - i_soc
    n_pilot = max(int((soc - soi) / step), 0) if math.isfinite(soc) else 0
    n_ng = min(int(np.searchsorted(theta[:-1], soi)), n)  # steps starting before SOI
    beyond = kernel._EXP_UNDERFLOW / hr.WIEBE_A
    z_p = float(hr.PREMIXED_DURATION) * beyond ** (1.0 / kernel._M_P)
    z_d = float(res.burn_duration_diffusion[0]) * beyond ** (1.0 / kernel._M_D)
    n_wiebe = min(n_fired, int(z_p / step)) + min(n_fired, int(z_d / step))
    return {"exp": n_ng + n_pilot + n_wiebe, "log": n_pilot, "sqrt": 2 * (n + n_fired),
            "div": n + n_ng + 4 * n_pilot + n_fired,
            "flop": 30 * n + 25 * i_soc + 65 * n_fired + 2 * n}


def solver_limit(costs_ns: dict | None) -> dict:
    """Estimate the kernel's floor from its operation count and this machine's cost per op.

    The time if every operation ran at full throughput with nothing waiting on the step before.
    """
    engine = Engine(Demand())
    for _ in range(3):
        engine.run_cycle(-4.0)
    engine.start_cycle()
    comp = engine.cylinders[1].composition()
    res = closed_cycle(comp.charge, -4.0, engine.geometry, engine.theta)
    engine.finish_cycle(-4.0)
    counts = solver_operation_count(res, engine.theta, -4.0)
    out = {"operations": counts}
    if costs_ns:
        # the floor counts the operations that cannot overlap much in a sequential march (the
        # special functions and divisions); the flops run beside them on the other ports
        out["cost_ns"] = costs_ns
        out["limit_us"] = sum(counts[k] * costs_ns[k] for k in counts if k != "flop") * 1e-3
        out["limit_cycles_per_s"] = 1e6 / out["limit_us"]
    return out


def plant_vectorised(points: int, repeats: int) -> float:
    """Crank-resolved cycles per second with ``points`` operating points per call."""
    rng = np.random.default_rng(0)
    comp = gx.trapped_charge(rng.uniform(2.85, 4.37, points), rng.uniform(372, 409, points),
                             rng.uniform(1200, 1500, points), rng.uniform(0.2, 0.5, points),
                             rng.uniform(0.2, 0.7, points), rng.uniform(0.0, 0.5, points),
                             0.08, 2e-4, 0.08, True)
    soi = rng.uniform(-20, -10, points)
    closed_cycle(comp.charge, soi)
    t0 = time.perf_counter()
    for _ in range(repeats):
        closed_cycle(comp.charge, soi)
    return _rate(points * repeats, time.perf_counter() - t0)


def analyzer_us_per_cycle(cycles: int) -> float:
    """Measure the combustion analyzer's step on measured fired traces, microseconds per cycle.

    ``control.analyzer.AnalyzerStep`` as the node calls it: pegging fit, filter, gross heat
    release with both passes, burn angles, IMEP, peaks and checks; the compression-curve
    estimate is made beforehand on the two motored cycles, as in a run.
    """
    from dualfuel_ros.control.analyzer import AnalyzerStep
    engine = Engine(Demand())
    runs = [engine.run_cycle(-4.0) for _ in range(2 + 20)]
    label = engine.pressure_sensor.label
    step = AnalyzerStep()
    for k, (i, o) in enumerate(runs[:3]):
        step.step(k, label, o.pressure_measured, i.p_ivc, i.t_ivc, i.speed, i.phi_di, i.phi_ng)
    fired = [(o.pressure_measured, i.p_ivc, i.t_ivc, i.speed, i.phi_di, i.phi_ng)
             for i, o in runs[2:]]
    t0 = time.perf_counter()
    for k in range(cycles):
        step.step(k, label, *fired[k % len(fired)])
    return (time.perf_counter() - t0) / cycles * 1e6


def analyzer_reference_us_per_cycle(cycles: int) -> float:
    """Measure :func:`analyzer_us_per_cycle` on the analysis' numpy reference, us per cycle.

    ``DUALFUEL_ANALYZER_KERNEL=numpy`` instead of the compiled loops (control/analysis_kernel.py).
    """
    from dualfuel_ros.control import analysis_kernel
    old = os.environ.get(analysis_kernel.KERNEL_ENV)
    os.environ[analysis_kernel.KERNEL_ENV] = "numpy"
    analysis_kernel.kernels.cache_clear()
    try:
        return analyzer_us_per_cycle(cycles)
    finally:
        if old is None:
            os.environ.pop(analysis_kernel.KERNEL_ENV)
        else:
            os.environ[analysis_kernel.KERNEL_ENV] = old
        analysis_kernel.kernels.cache_clear()


def loop_without_ros(case, cycles: int) -> float:
    """Measure the graph's work without DDS (sim/loop.py), cycles per second.

    Schedule, plant, EGR estimator, the feedforward controller driving and the adaptive one in
    shadow mode, for ``cycles`` cycles.
    """
    period = float(cycle_period(case.initial["speed"]))
    case = dataclasses.replace(case, duration=cycles * period)
    t0 = time.perf_counter()
    run = run_loop(case, "feedforward")
    return _rate(len(run.traces["time"]), time.perf_counter() - t0)


def sweep_scaling(scenario_count: int, duration: float = 10.0, worker_counts=(1, 2)) -> dict:
    """Measure sweep throughput on an embedded LocalCluster of 1 and of 2 worker processes.

    Scenarios per second (a scenario = every controller in the loop without DDS): the same
    ``scenario_count`` scenarios of config/sweeps/monte_carlo.yaml (``duration`` s each), timed
    from submission to the last result, after a warm-up task per worker (cluster start-up
    excluded).
    """
    from distributed import wait

    from dualfuel_ros.sweep.files import parse_sweep, scenarios
    from dualfuel_ros.sweep.run import dask_client, run_scenario
    path = config_path("sweeps", "monte_carlo.yaml")
    doc = {**yaml.safe_load(path.read_text()), "scenarios": scenario_count, "duration": duration}
    todo = list(scenarios(parse_sweep(doc, str(path))))
    warm = [dataclasses.replace(todo[0], case_doc={**todo[0].case_doc, "duration": 0.3,
                                                   "changes": []})]
    out = {"scenarios": len(todo), "scenario_seconds": duration}
    for n in worker_counts:
        with dask_client(workers=n) as client:
            wait(client.map(run_scenario, warm * n, pure=False))
            t0 = time.perf_counter()
            wait(client.map(run_scenario, todo, pure=False))
            out[f"workers_{n}_per_s"] = _rate(len(todo), time.perf_counter() - t0)
    out["speedup_2_over_1"] = out["workers_2_per_s"] / out["workers_1_per_s"]
    out["projected_1000_s"] = 1000.0 / out["workers_2_per_s"]
    return out


def graph(case, record: bool = False, **kwargs) -> dict:
    """One lockstep (or real-time) run of the graph; the plant's own timing.

    Without a recorder unless ``record`` (as ``dualfuel run`` records).
    """
    with tempfile.TemporaryDirectory() as tmp:
        run = run_graph(materialise(case, tmp), "feedforward", Path(tmp) / "bag", record=record,
                        log_dir=Path(tmp), **kwargs)
    st = run.plant_status
    wall = float(st.get("wall_s", run.wall_seconds))
    return {"cycles": run.cycles, "wall_s": wall, "cycles_per_s": _rate(run.cycles, wall),
            "late_soi": int(st.get("late_soi", 0)),
            **{k: float(v) for k, v in st.items() if k.startswith("soi_delay_")}}


def rclpy_hop_us(messages: int = 2000, repeats: int = 3) -> float:
    """Measure one bare rclpy hop, us: a std_msgs/Float64 publish -> its callback, one process.

    One node publishes, its own subscription's callback (on rclpy's EventsExecutor, spun in C++
    by ``spin_until_future_complete``) publishes the next message: ``messages`` hops in a chain,
    with the graph's per-cycle QoS (reliable, transient-local, depth 1000) and a message object
    per hop, as a node without this package's shortcuts does. Best (lowest) of ``repeats``
    chains: the reference the graph's cost per message is compared with in the same run.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    from std_msgs.msg import Float64

    from dualfuel_ros.nodes.common import CYCLE_PUB_QOS, CYCLE_SUB_QOS
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("dualfuel_bench_hop", context=ctx)
    topic = f"/dualfuel_bench_hop_{os.getpid()}"
    pub = node.create_publisher(Float64, topic, CYCLE_PUB_QOS)
    state = {"n": 0, "done": Future()}

    def on_message(msg):
        state["n"] += 1
        if state["n"] >= messages:
            state["done"].set_result(True)
            return
        pub.publish(Float64(data=msg.data + 1.0))

    node.create_subscription(Float64, topic, on_message, CYCLE_SUB_QOS)
    exe = EventsExecutor(context=ctx)
    exe.add_node(node)
    best = math.inf
    try:
        for _ in range(repeats):
            state.update(n=0, done=Future())
            t0 = time.perf_counter()
            pub.publish(Float64(data=0.0))
            exe.spin_until_future_complete(state["done"], timeout_sec=60.0)
            if state["n"] >= messages:
                best = min(best, (time.perf_counter() - t0) / messages * 1e6)
    finally:
        exe.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return best


def messages_per_cycle(case) -> int:
    """Count the per-cycle messages of ``case``'s graph with the feedforward driving.

    The topics a complete bag holds (``ros.graph.expected_topics``): one message per topic per
    cycle.
    """
    from dualfuel_ros.ros.graph import expected_topics, graph_nodes
    return len(expected_topics(graph_nodes(case, "feedforward"), "feedforward", case.cylinders,
                               case.limits is not None))


def per_message_us(g: dict, loop_cycles_per_s: float, messages: int) -> float:
    """Return the graph's cost per message, us: its time per cycle beyond the loop without ROS.

    (1/graph - 1/loop) / messages per cycle, from rates measured in the same run.
    """
    return (1.0 / g["cycles_per_s"] - 1.0 / loop_cycles_per_s) * 1e6 / messages


def best_graph(measure, repeats: int = 2) -> dict:
    """Return the fastest of ``repeats`` graph runs ``measure()`` (by cycles per second)."""
    return max((measure() for _ in range(repeats)), key=lambda g: g["cycles_per_s"])


class WatchingClient:
    """A Foxglove client (:mod:`dualfuel_ros.bench.watch`) subscribed to every channel.

    A context manager: entering connects (retrying until the server listens); leaving
    disconnects and fills :attr:`messages`, :attr:`channels`, :attr:`cpu_s`.

    With ``in_process=False`` (a user's Foxglove) it is its own process; with ``True`` a thread
    of the benchmark's process, beside the in-process graph, competing for its interpreter lock
    (the arrangement measured before the client moved out; kept to show that cause).
    """

    def __init__(self, port: int, in_process: bool = False):
        import threading
        self.port, self.in_process = port, in_process
        self.messages, self.channels, self.cpu_s = 0, 0, float("nan")
        self._counts: dict = {}
        self._stop = threading.Event()
        self._thread = self._proc = None

    def __enter__(self):
        import threading
        if self.in_process:
            self._thread = threading.Thread(target=self._main, daemon=True)
            self._thread.start()
        else:
            self._proc = subprocess.Popen([sys.executable, "-m", "dualfuel_ros.bench.watch",
                                           str(self.port)], stdout=subprocess.PIPE,
                                          stdin=subprocess.DEVNULL, text=True)
        return self

    def __exit__(self, *exc):
        if self._thread is not None:
            self._stop.set()
            self._thread.join(10)
        else:
            self._proc.send_signal(signal.SIGINT)
            try:
                out, _ = self._proc.communicate(timeout=20)
                self._counts = json.loads(out.strip().splitlines()[-1])
            except (subprocess.TimeoutExpired, ValueError, IndexError):
                self._proc.kill()
                self._proc.communicate()
        self.messages = int(self._counts.get("messages", 0))
        self.channels = int(self._counts.get("channels", 0))
        self.cpu_s = float(self._counts.get("cpu_s", float("nan")))

    def _main(self):
        import asyncio

        from dualfuel_ros.bench.watch import session

        async def run():
            stop = asyncio.Event()

            async def watch_flag():
                while not self._stop.is_set():
                    await asyncio.sleep(0.1)
                stop.set()

            flag = asyncio.create_task(watch_flag())
            await session(self.port, stop, self._counts)
            await flag
        asyncio.run(run())


def _cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system, every thread) process ``pid`` has used so far; nan if gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


LIVE_ARRANGEMENTS = {
    "without": "the recorded graph alone (dualfuel run without --live)",
    "client": "dualfuel live and a Foxglove client in its own process at nice 0 (the target)",
    "server": "dualfuel live beside it (own process, SCHED_IDLE, fed by the recorder), no client",
    "client_dds": "the same, the server reading the topics over DDS itself (--source dds, "
                  "after the SOI), not fed by the recorder",
    "client_in_process": "dualfuel live and the client as a thread of the graph's process",
}
"""What :func:`realtime_with_live` runs in each round (in-process graph, recorded as ``dualfuel
run`` records it: the recorder is what feeds the server). The client
(:mod:`dualfuel_ros.bench.watch`, subscribed to every channel) stands for a user's Foxglove: it
runs at the benchmark's own niceness (0), as a browser would, not lowered. ``without`` and
``client`` (the target's pair) run next to each other in every round."""

LIVE_STATISTIC = (
    "each ratio is the median over the rounds of that round's paired ratio (the arrangement's "
    "p50 or p99 over that of the graph alone, run in the same round; the order of a round "
    "reversed every other round), so that a change of the machine's load, which moves both "
    "runs of a round alike, cancels, and one round hit by a burst of other work does not decide "
    "the verdict; each p50 / p99 is one run's percentile of its on-time SOI delays")
"""How :func:`live_verdict` decides, printed with it. Chosen before measuring (issue 23 item 4),
for validity: the runs are blocked in rounds because the load of a shared machine drifts; a
pooled percentile over all rounds would let the round with the most load decide the tail of an
arrangement, and a ratio of medians would not use the pairing."""


def live_order(processes: bool = True) -> list[str]:
    """Return the arrangements of one round of :func:`realtime_with_live`, in order.

    :data:`LIVE_ARRANGEMENTS`, then with ``processes`` ``processes_without`` and
    ``processes_client`` (every ECU node its own process), each pair next to each other.

    >>> live_order(False)
    ['without', 'client', 'server', 'client_dds', 'client_in_process']
    """
    return list(LIVE_ARRANGEMENTS) + (["processes_without", "processes_client"] if processes
                                      else [])


def _live_baseline(arrangement: str) -> str:
    """Return the arrangement ``arrangement`` is compared with: the graph alone, run alike."""
    return "processes_without" if arrangement.startswith("processes_") else "without"


def _live_run(case, arrangement: str, processes: bool = False) -> dict:
    from dualfuel_ros.ros.live import LiveProcess
    load = os.getloadavg()[0]
    if arrangement == "without":
        out = graph(case, realtime=True, processes=processes, record=True)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            source = "dds" if arrangement == "client_dds" else "stdin"
            with LiveProcess(0, log=Path(tmp) / "live.log", source=source) as server:
                cpu0 = _cpu_seconds(server.proc.pid)
                client = (WatchingClient(server.port, arrangement == "client_in_process")
                          if arrangement != "server" else contextlib.nullcontext())
                t0 = time.monotonic()
                with client:
                    out = graph(case, realtime=True, processes=processes, record=True)
                wall = time.monotonic() - t0
                out["server_cpu_share"] = (_cpu_seconds(server.proc.pid) - cpu0) / wall
        if arrangement != "server":
            out.update(client_messages=client.messages, client_channels=client.channels)
            if not client.in_process:
                out["client_cpu_share"] = client.cpu_s / wall
    out["load_average"] = round((load + os.getloadavg()[0]) / 2, 2)
    return out


def live_summary(runs: dict[str, list]) -> dict:
    """Return the medians and the paired ratios of :func:`realtime_with_live`'s ``runs``.

    ``runs[arrangement][k]``: the figures of round ``k``. Returns ``median[a][q]`` (the median
    over the rounds of p50 / p99, ms), ``paired[a][q]`` (each round's ratio to the same round's
    :func:`_live_baseline`) and ``ratio[a][q]`` (the median of ``paired``: the verdict's
    statistic, :data:`LIVE_STATISTIC`). A round without a figure (no on-time SOI) is left out.

    >>> s = live_summary({"without": [{"soi_delay_p50_ms": 1.0, "soi_delay_p99_ms": 2.0},
    ...                               {"soi_delay_p50_ms": 2.0, "soi_delay_p99_ms": 4.0}],
    ...                   "client": [{"soi_delay_p50_ms": 1.1, "soi_delay_p99_ms": 3.0},
    ...                              {"soi_delay_p50_ms": 2.0, "soi_delay_p99_ms": 4.0}]})
    >>> s["paired"]["client"]["p99"], round(s["ratio"]["client"]["p99"], 3)
    ([1.5, 1.0], 1.25)
    """
    median, paired, ratio = {}, {}, {}
    for arrangement, rs in runs.items():
        base = runs.get(_live_baseline(arrangement), [])
        median[arrangement], paired[arrangement], ratio[arrangement] = {}, {}, {}
        for q in ("p50", "p99"):
            key = f"soi_delay_{q}_ms"
            got = [r[key] for r in rs if key in r]
            if got:
                median[arrangement][q] = float(np.median(got))
            pairs = [r[key] / b[key] for r, b in zip(rs, base) if key in r and key in b]
            if pairs:
                paired[arrangement][q] = pairs
                ratio[arrangement][q] = float(np.median(pairs))
    return {"median": median, "paired": paired, "ratio": ratio}


def realtime_with_live(seconds: float, rounds: int = 2, processes: bool = True) -> dict:
    """SOI delays in real time at 1500 rpm without and with the Foxglove server and a client.

    ``rounds`` times the arrangements of :func:`live_order` (:data:`LIVE_ARRANGEMENTS`; with
    ``processes`` also ``without`` and ``client`` with ``--processes``, every ECU node its own
    process), in reverse order every other round, so that a change of the machine's load falls
    on all of them alike. Returns each run's figures (``runs[arrangement]``: one per round), the
    medians over the rounds, each round's paired ratios and their medians (:func:`live_summary`;
    ``ratio["client"]`` is the target's, :data:`LIVE_STATISTIC`). Each run also holds the live
    server's and the client process's CPU use (fraction of one core over the run) and the load
    average during it.
    """
    case = bench_case(seconds, speed=1500.0)
    order = live_order(processes)
    runs: dict[str, list] = {a: [] for a in order}
    for k in range(rounds):
        for arrangement in (order if k % 2 == 0 else order[::-1]):
            plain = arrangement.removeprefix("processes_")
            runs[arrangement].append(_live_run(case, plain, processes=plain != arrangement))
    return {"seconds": seconds, "rounds": rounds, "runs": runs, **live_summary(runs),
            "statistic": LIVE_STATISTIC}


def graph_with_node_executor(case, kind: str) -> dict:
    """:func:`graph` with ``--processes`` and the node executables on executor ``kind``."""
    saved = os.environ.get("DUALFUEL_NODE_EXECUTOR")
    os.environ["DUALFUEL_NODE_EXECUTOR"] = kind
    try:
        return graph(case, processes=True)
    finally:
        if saved is None:
            del os.environ["DUALFUEL_NODE_EXECUTOR"]
        else:
            os.environ["DUALFUEL_NODE_EXECUTOR"] = saved


def bench_case(duration: float, speed: float = 1200.0, cylinders: int = 1,
               egr_estimate: str = "this_cycle"):
    """Return case 1's first operating point at ``speed`` for ``duration`` s.

    Feedforward drives, adaptive in shadow mode; ``cylinders`` > 1 with the default deviations
    (one controller pair per cylinder); ``egr_estimate`` the case key.
    """
    case = load_case(config_path("cases", "case1.yaml"))
    initial = {**case.initial, "speed": speed}
    return dataclasses.replace(case, duration=duration, changes=(), initial=initial, shadow=True,
                               cylinders=cylinders, controllers=("adaptive", "feedforward"),
                               egr_estimate=egr_estimate)


REALTIME_EGR_ESTIMATE = "previous_cycle"
"""The case key ``egr_estimate`` of the real-time runs (``realtime_1500``,
``six_cylinder_realtime_*``): the controllers read the previous cycle's EGR estimate, as an ECU
uses its continuously updated one, so the O2 sensors, the estimator and its publication are off
the IVC-to-SOI path. The default path (``this_cycle``, the paper's) is measured beside them
(``realtime_1500_this_cycle``, ``six_cylinder_realtime_2400_this_cycle``)."""

THIS_CYCLE_SHARE = 4
"""The full bench's default-path real-time runs take 1/4 of the cycles of the headline runs
(--quick: the same)."""

SIX_CYLINDER_REALTIME_S = {1500.0: 60.0, 2400.0: 10000 * 120.0 / 2400.0}
"""Wall seconds of the six-cylinder real-time runs: 60 s at 1500 rpm, and 10 000 engine cycles
(500 s) at 2400 rpm, the performance targets' durations."""


def six_cylinders(quick: bool, say) -> dict:
    """Measure six cylinders: lockstep, and real time at 1500 and 2400 rpm.

    Lockstep engine cycles/s in one process (compared with the one-cylinder :func:`graph`);
    real time: late SOIs and SOI delays.
    """
    out = {}
    say("six cylinders, lockstep, one process")
    out["six_cylinder_lockstep"] = graph(bench_case(2.0 if quick else 40.0, cylinders=6))
    say("six cylinders, the same loop without ROS (best of 3)")
    out["six_cylinder_loop_without_ros"] = best_of(
        lambda: loop_without_ros(bench_case(1.0, cylinders=6), 20 if quick else 100))
    for speed, seconds in SIX_CYLINDER_REALTIME_S.items():
        seconds = 1.0 if quick else seconds
        say(f"six cylinders, real time at {speed:.0f} rpm, {seconds:.0f} s, egr_estimate "
            f"{REALTIME_EGR_ESTIMATE}")
        out[f"six_cylinder_realtime_{speed:.0f}"] = graph(
            bench_case(seconds, speed, 6, REALTIME_EGR_ESTIMATE), realtime=True)
    seconds = 1.0 if quick else SIX_CYLINDER_REALTIME_S[2400.0] / THIS_CYCLE_SHARE
    say(f"six cylinders, real time at 2400 rpm, {seconds:.0f} s, egr_estimate this_cycle")
    out["six_cylinder_realtime_2400_this_cycle"] = graph(bench_case(seconds, 2400.0, 6),
                                                         realtime=True)
    return out


LIVE_ROUNDS = 5
"""Rounds of ``dualfuel bench --only live`` (the full bench: :data:`LIVE_ROUNDS_FULL`, --quick
1): enough for a median of paired ratios that one disturbed round does not move."""

LIVE_ROUNDS_FULL = 4
"""Rounds of the live part of the full ``dualfuel bench`` (500 cycles each)."""


def run_live(out_path, cycles: int, progress=None, rounds: int = LIVE_ROUNDS) -> dict:
    """Measure :func:`realtime_with_live` alone (``dualfuel bench --only live``); save as JSON."""
    say = progress.say if progress else (lambda text: None)
    results = {"machine": f"{platform.machine()}, {platform.python_implementation()} "
                          f"{platform.python_version()}, {os.cpu_count()} cores",
               "load_average": " ".join(f"{x:.1f}" for x in os.getloadavg())}
    say(f"real time at 1500 rpm, {cycles} cycles, without and with --live and a subscribed "
        "Foxglove client")
    results["realtime_live"] = realtime_with_live(cycles * CYCLE_MS_1500 / 1000.0, rounds)
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    Path(out_path).write_text(json.dumps(results, indent=2))
    return results


def run_plant(out_path, quick: bool = False, progress=None) -> dict:
    """Measure only the plant's figures of :func:`run` (``dualfuel bench --only plant``).

    The plant one cycle at a time, the kernel alone, its operation-count floor and
    :func:`plant_breakdown`; saved as JSON like :func:`run`'s (the same keys).
    """
    say = progress.say if progress else (lambda text: None)
    results = {"machine": f"{platform.machine()}, {platform.python_implementation()} "
                          f"{platform.python_version()}", "quick": quick,
               "kernel": {"kernel": kernel.kernel_name(), "in_this_process": kernel.kernel_info()}}
    say(f"plant, one cycle at a time, {kernel.kernel_name()} kernel (best of 3)")
    results["plant_single"] = best_of(lambda: plant_single(300 if quick else 2000))
    say("closed-cycle kernel alone, and its operation-count limit")
    results["kernel_alone_us"] = kernel_alone_us()
    results["solver_limit"] = solver_limit(operation_costs_ns())
    say("plant's cycle and the kernel alone, interleaved, and the parts of the cycle")
    results["plant_breakdown"] = plant_breakdown()
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    Path(out_path).write_text(json.dumps(results, indent=2))
    return results


def run_analyzer(out_path, quick: bool = False, progress=None) -> dict:
    """Measure only the combustion analyzer's figures of :func:`run` (``--only analyzer``).

    The plant one cycle at a time (the ratio's denominator), then the compiled analyzer and its
    numpy reference in alternation (best of 3 rounds each, so that a change of the machine's
    load falls on both), with the load average; saved as JSON with :func:`run`'s keys.
    """
    say = progress.say if progress else (lambda text: None)
    results = {"machine": f"{platform.machine()}, {platform.python_implementation()} "
                          f"{platform.python_version()}, {os.cpu_count()} cores", "quick": quick,
               "load_average": " ".join(f"{x:.1f}" for x in os.getloadavg())}
    say(f"plant, one cycle at a time, {kernel.kernel_name()} kernel (best of 3)")
    results["plant_single"] = best_of(lambda: plant_single(300 if quick else 2000))
    say("combustion analyzer, compiled and numpy reference in alternation (best of 3 each)")
    compiled, reference = [], []
    for _ in range(3):
        compiled.append(analyzer_us_per_cycle(500 if quick else 5000))
        reference.append(analyzer_reference_us_per_cycle(500 if quick else 2000))
    results["analyzer_us_per_cycle"] = min(compiled)
    results["analyzer_reference_us_per_cycle"] = min(reference)
    results["analyzer_plant_ratio"] = results["analyzer_us_per_cycle"] * results[
        "plant_single"] / 1e6
    results["load_average_after"] = " ".join(f"{x:.1f}" for x in os.getloadavg())
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    Path(out_path).write_text(json.dumps(results, indent=2))
    return results


def analyzer_rows(r: dict) -> list[tuple]:
    """Rows of :func:`table` for the combustion analyzer (issue 20: <= 150 us per cycle)."""
    if "analyzer_us_per_cycle" not in r:
        return []
    us = r["analyzer_us_per_cycle"]
    rows = [("combustion analyzer, us per cycle", f"{us:.0f}",
             f"<= {TARGETS['analyzer_us_per_cycle']:.0f}",
             "met" if us <= TARGETS["analyzer_us_per_cycle"] else
             f"missed: {TARGETS['analyzer_us_per_cycle'] / us:.2f} of target")]
    plant_us = 1e6 / r["plant_single"]
    rows.append(("combustion analyzer / plant's cycle (one cylinder)",
                 f"{us / plant_us:.2f}", "-", f"plant {plant_us:.0f} us per cycle"))
    if "analyzer_reference_us_per_cycle" in r:
        ref = r["analyzer_reference_us_per_cycle"]
        rows.append(("combustion analyzer, numpy reference, us per cycle", f"{ref:.0f}", "-",
                     f"compiled {ref / us:.2f}x faster"))
    return rows


def analyzer_table(r: dict) -> str:
    """Render ``dualfuel bench --only analyzer`` (:func:`run_analyzer`) as a table."""
    rows = [("quantity", "measured", "target", "verdict"), *analyzer_rows(r)]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [" | ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    return "\n".join(lines + ["", f"load average {r['load_average']} (before), "
                              f"{r['load_average_after']} (after)"])


def plant_rows(r: dict) -> list[tuple]:
    """Rows of :func:`table` for the plant's two ratios (issue 24 item 1).

    Plant time per cycle / kernel alone (<= 1.25) and the kernel's operation-count floor /
    plant time per cycle (>= 0.4), both from :func:`plant_breakdown`'s interleaved blocks.
    """
    b = r.get("plant_breakdown")
    if not b:
        return []
    median = b.get("plant_over_kernel_median")
    rows = [("plant's time per cycle / kernel alone (interleaved, us)",
             f"{b['plant_over_kernel']:.2f} ({b['plant_us']:.0f} / {b['kernel_alone_us']:.0f})"
             + (f", median of blocks {median:.2f}" if median is not None else ""),
             f"<= {TARGETS['plant_over_kernel']:g}",
             "met" if b["plant_over_kernel"] <= TARGETS["plant_over_kernel"] else
             f"missed: {TARGETS['plant_over_kernel'] / b['plant_over_kernel']:.2f} of target")]
    lim = r.get("solver_limit", {})
    if "limit_us" in lim:
        of_floor = lim["limit_us"] / b["plant_us"]
        rows.append(("plant's share of the operation-count floor (floor / plant time)",
                     f"{of_floor:.2f} ({lim['limit_us']:.0f} / {b['plant_us']:.0f} us)",
                     f">= {TARGETS['plant_of_floor']:g}",
                     "met" if of_floor >= TARGETS["plant_of_floor"] else
                     f"missed: {of_floor / TARGETS['plant_of_floor']:.2f} of target"))
    return rows


def plant_table(r: dict) -> str:
    """Render ``dualfuel bench --only plant`` (:func:`run_plant`) as a table with its reasons."""
    rows = [("quantity", "measured", "target", "verdict"),
            ("plant, crank-resolved cycles/s, one at a time", f"{r['plant_single']:.0f}",
             f">= {TARGETS['plant_single']:.0f}",
             "met" if r["plant_single"] >= TARGETS["plant_single"] else
             f"missed: {r['plant_single'] / TARGETS['plant_single']:.2f} of target"),
            *plant_rows(r)]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [" | ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    return "\n".join(lines + ["", "Why (from this run's numbers):", f"- {_plant_reason(r)}"])


def run(out_path, quick: bool = False, realtime_cycles: int | None = None, progress=None) -> dict:
    """Measure every benchmark of ``dualfuel bench`` in this run and save them as JSON.

    Parameters
    ----------
    out_path : str or pathlib.Path
        JSON file written (its folder is created); without ``quick`` the main job's report goes
        to the folder ``report`` beside it.
    quick : bool, optional
        Fewer cycles and no main-job run (about a minute instead of ~15).
    realtime_cycles : int, optional
        Cycles of the real-time measurement at 1500 rpm; default 10000, 250 with ``quick``.
    progress : dualfuel_ros.ros.progress.Progress, optional
        Receives one line per measurement.

    Returns
    -------
    dict
        The measured figures (rates in cycles/s, times in s, memory in MB), as saved.
    """
    say = progress.say if progress else (lambda text: None)
    n_plant = 300 if quick else 2000
    results = {"machine": f"{platform.machine()}, {platform.python_implementation()} "
                          f"{platform.python_version()}", "quick": quick}
    say("compiled kernel: first-run compile and cached load, each in a fresh process")
    results["kernel"] = {**kernel_compile_times(), "in_this_process": kernel.kernel_info()}
    say(f"plant, one cycle at a time, {kernel.kernel_name()} kernel (best of 3)")
    results["plant_single"] = best_of(lambda: plant_single(n_plant))
    say("plant, one cycle at a time, numpy reference (best of 3)")
    results["plant_single_numpy"] = best_of(lambda: plant_single_numpy(max(n_plant // 10, 30)))
    say("closed-cycle kernel alone, and its operation-count limit")
    results["kernel_alone_us"] = kernel_alone_us()
    results["solver_limit"] = solver_limit(operation_costs_ns())
    say("plant's cycle and the kernel alone, interleaved, and the parts of the cycle")
    results["plant_breakdown"] = plant_breakdown()
    say("plant, vectorised over 256 operating points (best of 3)")
    results["plant_vectorised_256"] = best_of(lambda: plant_vectorised(256, 2 if quick else 8))
    say("combustion analyzer, one measured cycle at a time (best of 3)")
    results["analyzer_us_per_cycle"] = min(analyzer_us_per_cycle(500 if quick else 5000)
                                           for _ in range(3))
    results["analyzer_plant_ratio"] = results["analyzer_us_per_cycle"] * results[
        "plant_single"] / 1e6  # analyzer time / the plant's time per cycle
    results["analyzer_reference_us_per_cycle"] = min(
        analyzer_reference_us_per_cycle(500 if quick else 2000) for _ in range(3))
    loop_cycles = 200 if quick else 1000
    case = bench_case(loop_cycles * 0.1)
    say("closed loop without ROS (best of 3)")
    results["loop_without_ros"] = best_of(lambda: loop_without_ros(case, loop_cycles))
    say("sweep throughput on 1 and 2 local Dask workers (loop without DDS)")
    results["sweep_scaling"] = sweep_scaling(16 if quick else 60, 4.0 if quick else 10.0)
    say("a bare rclpy hop: Float64 publish -> callback, EventsExecutor, one process (best of 3)")
    results["rclpy_hop_us"] = rclpy_hop_us(500 if quick else 2000)
    for kind in ("events", "single"):
        say(f"closed loop through the ROS graph, lockstep, one process, {kind} executor"
            + (" (best of 2)" if kind == "events" else ""))
        results[f"graph_inprocess_{kind}"] = best_graph(lambda: graph(case, executor=kind),
                                                        2 if kind == "events" else 1)
    say("closed loop through the ROS graph, lockstep, --processes (nodes on the EventsExecutor)")
    results["graph_processes"] = graph(case, processes=True)
    say("closed loop through the ROS graph, lockstep, --processes, nodes on rclpy.spin")
    results["graph_processes_single"] = graph_with_node_executor(case, "single")
    n_msg = messages_per_cycle(case)
    for key in ("graph_inprocess_events", "graph_inprocess_single", "graph_processes",
                "graph_processes_single"):
        results[key].update(messages_per_cycle=n_msg, us_per_message=per_message_us(
            results[key], results["loop_without_ros"], n_msg))
    n_rt = realtime_cycles or (250 if quick else 10000)
    results["realtime_egr_estimate"] = REALTIME_EGR_ESTIMATE
    say(f"real time at 1500 rpm, {n_rt} cycles ({n_rt * CYCLE_MS_1500 / 1000:.0f} s of wall "
        f"time), egr_estimate {REALTIME_EGR_ESTIMATE}")
    results["realtime_1500"] = graph(bench_case(n_rt * CYCLE_MS_1500 / 1000.0, speed=1500.0,
                                                egr_estimate=REALTIME_EGR_ESTIMATE),
                                     realtime=True)
    n_this = n_rt if quick else n_rt // THIS_CYCLE_SHARE
    say(f"real time at 1500 rpm, {n_this} cycles, egr_estimate this_cycle (the default path)")
    results["realtime_1500_this_cycle"] = graph(
        bench_case(n_this * CYCLE_MS_1500 / 1000.0, speed=1500.0), realtime=True)
    n_live = max(n_rt // 20, 250)
    say(f"real time at 1500 rpm, {n_live} cycles, without and with --live and a subscribed "
        "Foxglove client")
    results["realtime_live"] = realtime_with_live(n_live * CYCLE_MS_1500 / 1000.0,
                                                  rounds=1 if quick else LIVE_ROUNDS_FULL,
                                                  processes=not quick)
    results.update(six_cylinders(quick, say))
    say("calibration: data set and fits for 1054 points")
    from dualfuel_ros.model import fitting as cal
    from dualfuel_ros.model.coefficients import PAPER_TABLE3
    from dualfuel_ros.studies import calibration as calibrate
    t0 = time.perf_counter()
    data = calibrate.generate_dataset(1054, 0)
    results["calibration_data_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cal.fit_gradient_descent(data, PAPER_TABLE3, max_iter=2000 if quick else 20000)
    results["calibration_gd_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cal.fit_levenberg_marquardt(data, PAPER_TABLE3)
    results["calibration_lm_s"] = time.perf_counter() - t0
    if not quick:
        say("the main job: dualfuel report (in a subprocess)")
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "dualfuel_ros.cli", "report", "--out",
                        str(Path(out_path).parent / "report")], check=True, capture_output=True)
        results["main_job_s"] = time.perf_counter() - t0
    results["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    results["peak_rss_children_mb"] = (resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
                                       / 1024.0)
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    Path(out_path).write_text(json.dumps(results, indent=2))
    return results


def table(r: dict) -> str:
    """Render the results of :func:`run` as a text table beside their targets.

    Parameters
    ----------
    r : dict
        Results of :func:`run` (or read back from its JSON file).

    Returns
    -------
    str
        One row per figure (measured, target, verdict with the ratio to the target), followed by
        the reasons (:func:`reasons`) derived from the same numbers.
    """
    base = r["loop_without_ros"]
    rows = [("quantity", "measured", "target", "verdict")]

    def verdict(value, target, higher=True):
        ok = value >= target if higher else value <= target
        ratio = value / target if higher else target / value if value else float("inf")
        return "met" if ok else f"missed: {ratio:.2f} of target"

    k = r.get("kernel", {})
    rows.append((f"plant, crank-resolved cycles/s, one at a time ({k.get('kernel', '?')} kernel)",
                 f"{r['plant_single']:.0f}", f">= {TARGETS['plant_single']:.0f}",
                 verdict(r["plant_single"], TARGETS["plant_single"])))
    if "plant_single_numpy" in r:
        rows.append(("plant, one at a time, numpy reference (before the kernel)",
                     f"{r['plant_single_numpy']:.0f}", "-",
                     f"kernel {r['plant_single'] / r['plant_single_numpy']:.1f}x faster"))
    if k:
        rows.append(("kernel: first-run compile / cached load in a new process, s",
                     f"{k['first_run_compile_s']:.1f} / {k['cached_load_s']:.2f}", "-",
                     "cache used" if k.get("cached_load_hits") else "-"))
    lim = r.get("solver_limit", {})
    if "kernel_alone_us" in r:
        floor = f"{lim['limit_us']:.1f} us" if "limit_us" in lim else "-"
        rows.append(("closed cycle in the kernel alone / operation-count floor, us",
                     f"{r['kernel_alone_us']:.1f}", floor, "-"))
    rows += plant_rows(r)
    rows.append(("plant, cycles/s, 256 operating points per call",
                 f"{r['plant_vectorised_256']:.0f}", "-", "-"))
    rows += analyzer_rows(r)
    rows.append(("closed loop without ROS, cycles/s", f"{base:.0f}", "-", "ratio 1.00"))
    sw = r.get("sweep_scaling")
    if sw:
        rows.append((f"sweep, {sw['scenarios']} x {sw['scenario_seconds']:g}-s scenarios: 1 / 2 "
                     "workers, scenarios/s (speed-up)",
                     f"{sw['workers_1_per_s']:.2f} / {sw['workers_2_per_s']:.2f} "
                     f"({sw['speedup_2_over_1']:.2f}x)", f">= {TARGETS['sweep_speedup']:.1f}x",
                     verdict(sw["speedup_2_over_1"], TARGETS["sweep_speedup"])))
        rows.append(("sweep: 1000 such scenarios on 2 workers (projected), s",
                     f"{sw['projected_1000_s']:.0f}", f"<= {TARGETS['sweep_1000_s']:.0f}",
                     verdict(sw["projected_1000_s"], TARGETS["sweep_1000_s"], higher=False)))
    for key, label, target in (("graph_inprocess_events", "graph in one process, EventsExecutor",
                                "graph_inprocess"),
                               ("graph_inprocess_single",
                                "graph in one process, SingleThreadedExecutor", "graph_inprocess"),
                               ("graph_processes", "graph with --processes", "graph_processes"),
                               ("graph_processes_single", "graph with --processes, rclpy.spin",
                                "graph_processes")):
        g = r[key]
        rows.append((f"{label}, cycles/s (ratio to no ROS)",
                     f"{g['cycles_per_s']:.0f} ({g['cycles_per_s'] / base:.2f})",
                     f">= {TARGETS[target]:.0f}", verdict(g["cycles_per_s"], TARGETS[target])))
    if "rclpy_hop_us" in r:
        ev = r["graph_inprocess_events"]
        hop = r["rclpy_hop_us"]
        per = ev.get("us_per_message", float("nan"))
        rows.append((f"graph in one process, EventsExecutor: us per message beyond the loop "
                     f"without ROS ({ev.get('messages_per_cycle', '?')} a cycle) / a bare rclpy "
                     f"hop, us (ratio)", f"{per:.0f} / {hop:.0f} ({per / hop:.2f}x)",
                     f"<= {TARGETS['graph_message_over_hop']:g}x",
                     verdict(per / hop, TARGETS["graph_message_over_hop"], higher=False)))
    rt = r["realtime_1500"]
    p99 = rt.get("soi_delay_p99_ms", float("nan"))
    est = r.get("realtime_egr_estimate", "this_cycle")
    rows.append((f"real time, 1500 rpm, {rt['cycles']} cycles, egr_estimate {est}: SOI delay "
                 "p50 / p99 / max, ms",
                 f"{rt.get('soi_delay_p50_ms', float('nan')):.3f} / {p99:.3f} / "
                 f"{rt.get('soi_delay_max_ms', float('nan')):.3f}",
                 f"p99 <= {TARGETS['realtime_p99_ms']:.2f} (25 % of the "
                 f"{FIRING_INTERVAL_MS:.1f}-ms firing interval; cycle {CYCLE_MS_1500:.0f})",
                 verdict(p99, TARGETS["realtime_p99_ms"], higher=False) + _p99_cause(rt)))
    rows.append(("real time: late SOIs", f"{rt['late_soi']} of {rt['cycles']}", "0",
                 _late_verdict(rt, CYCLE_MS_1500)))
    this = r.get("realtime_1500_this_cycle")
    if this:
        rows.append((f"real time, 1500 rpm, {this['cycles']} cycles, egr_estimate this_cycle "
                     "(the default path): SOI delay p50 / p99 / max, ms; late SOIs",
                     f"{this.get('soi_delay_p50_ms', float('nan')):.3f} / "
                     f"{this.get('soi_delay_p99_ms', float('nan')):.3f} / "
                     f"{this.get('soi_delay_max_ms', float('nan')):.3f}; {this['late_soi']}",
                     "-", "-"))
    if "realtime_live" in r:
        rows += live_rows(r["realtime_live"])
    if "six_cylinder_lockstep" in r:
        six = r["six_cylinder_lockstep"]
        one = r["graph_inprocess_events"]["cycles_per_s"]
        x_rt = six["cycles_per_s"] * CYCLE_MS_1500 / 1e3
        rows.append(("six cylinders, lockstep, one process, engine cycles/s (ratio to one "
                     "cylinder; times real time at 1500 rpm)",
                     f"{six['cycles_per_s']:.0f} ({six['cycles_per_s'] / one:.2f}; {x_rt:.1f}x)",
                     f">= {TARGETS['six_cylinder_lockstep_x_realtime']:.0f}x real time",
                     verdict(x_rt, TARGETS["six_cylinder_lockstep_x_realtime"])
                     + _six_cause(r, x_rt)))
        for speed, suffix in zip((*SIX_CYLINDER_REALTIME_S, 2400.0),
                                 ("",) * len(SIX_CYLINDER_REALTIME_S) + ("_this_cycle",)):
            rt6 = r.get(f"six_cylinder_realtime_{speed:.0f}{suffix}")
            if rt6 is None:
                continue
            firing = 120.0 / speed / 6 * 1e3
            kind = "this_cycle" if suffix else est
            rows.append((f"six cylinders, real time {speed:.0f} rpm, {rt6['cycles']} cycles, "
                         f"egr_estimate {kind}: late SOIs; SOI delay p99 / max, ms",
                         f"{rt6['late_soi']}; "
                         f"{rt6.get('soi_delay_p99_ms', float('nan')):.3f} / "
                         f"{rt6.get('soi_delay_max_ms', float('nan')):.3f}",
                         f"0 (firing {firing:.1f} ms)", _late_verdict(rt6, firing)))
    rows.append(("calibration: 1054-point data set, s", f"{r['calibration_data_s']:.1f}", "-",
                 "-"))
    rows.append(("calibration: gradient descent / Levenberg-Marquardt fit, s",
                 f"{r['calibration_gd_s']:.1f} / {r['calibration_lm_s']:.2f}", "-", "-"))
    if "main_job_s" in r:
        rows.append(("main job (dualfuel report), s", f"{r['main_job_s']:.0f}",
                     f"< {TARGETS['main_job_s']:.0f}",
                     verdict(r["main_job_s"], TARGETS["main_job_s"], higher=False)))
    rows.append(("peak memory (this process / children), MB",
                 f"{r['peak_rss_mb']:.0f} / {r['peak_rss_children_mb']:.0f}", "-", "-"))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [" | ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    return "\n".join(lines + ["", "Why (from this run's numbers):"]
                     + [f"- {w}" for w in reasons(r)])


def _six_cause(r: dict, x_rt: float) -> str:
    """Return the measured cause of a missed six-cylinder lockstep target (loop, then graph)."""
    loop6 = r.get("six_cylinder_loop_without_ros")
    if x_rt >= TARGETS["six_cylinder_lockstep_x_realtime"] or not loop6:
        return ""
    six_ms = 1e3 / r["six_cylinder_lockstep"]["cycles_per_s"]
    return (f" (the same six cylinders without ROS take {1e3 / loop6:.1f} ms per engine cycle, "
            f"{loop6 * CYCLE_MS_1500 / 1e3:.1f}x real time; the graph adds "
            f"{six_ms - 1e3 / loop6:.1f} ms; the target allows "
            f"{CYCLE_MS_1500 / TARGETS['six_cylinder_lockstep_x_realtime']:.1f} ms)")


def _p99_cause(rt: dict) -> str:
    """Return the measured cause of a missed p99 SOI-delay target: the path itself, or its tail."""
    p50 = rt.get("soi_delay_p50_ms", math.nan)
    p99 = rt.get("soi_delay_p99_ms", math.nan)
    target = TARGETS["realtime_p99_ms"]
    if not p99 > target:
        return ""
    if p50 > target:
        return (f" (the median delay, {p50:.2f} ms, is itself above it: the IVC -> SOI path's own "
                f"work, plant -> (EGR estimator, this_cycle only) -> controller -> plant, is "
                f"too slow here)")
    return (f" (the median delay, {p50:.2f} ms, is within it; the 1 % tail waited "
            f"{p99 - p50:.2f} ms more for other work: other processes on the machine or "
            f"callbacks queued before the path's)")


def _late_verdict(rt: dict, window_ms: float) -> str:
    """"met", or "missed" with its measured cause: the delays against the SOI's window."""
    if rt["late_soi"] == 0:
        return "met"
    return (f"missed: {rt['late_soi']} SOIs came after their {window_ms:.1f}-ms window (max "
            f"delay {rt.get('soi_delay_max_ms', float('nan')):.1f} ms of the on-time ones, p99 "
            f"{rt.get('soi_delay_p99_ms', float('nan')):.2f} ms)")


LIVE_TARGET_RATIO = 1.10
"""With --live and a subscribed client, SOI delay p50 and p99 within 10 % of those without."""


def live_verdict(lv: dict) -> tuple[bool, str]:
    """Return whether :func:`realtime_with_live` met the target and why, from its numbers.

    The verdict is on the medians of the paired ratios (:data:`LIVE_STATISTIC`, stated in the
    text) of ``client`` (and ``processes_client`` when measured) for p50 and p99. The cause of
    a miss is read from the arrangements, each as the same median of paired ratios: the
    server's presence alone (``server``), the server's own DDS readers instead of the
    recorder's feed (``client_dds``), a client sharing the graph's interpreter lock
    (``client_in_process``), and the run-to-run spread of the graph alone over the rounds
    (``without``'s max / min): a spread above the 10 % band means this machine's load moves the
    figure more than the target allows.
    """
    ratio, paired, runs = lv["ratio"], lv.get("paired", {}), lv["runs"]
    rounds = len(runs["without"])
    if len(ratio.get("client", {})) != 2:
        return False, "no SOI delays measured in some run (too few cycles)"
    targets = [a for a in ("client", "processes_client") if len(ratio.get(a, {})) == 2]
    missed = [f"{a} {q} x{ratio[a][q]:.2f}" for a in targets for q in ("p50", "p99")
              if not ratio[a][q] <= LIVE_TARGET_RATIO]
    met = not missed
    cycles = int(runs["without"][0].get("cycles", 0))
    parts = [f"by {', '.join(missed)}"] if missed else []
    parts.append(f"statistic: {LIVE_STATISTIC}; {rounds} round{'s' * (rounds != 1)} of "
                 f"{cycles} cycles (a p99 of {cycles} cycles is about its "
                 f"{max(1, round(cycles / 100))}-th largest delay)"
                 + ("; fewer than 3 rounds: indicative only" if rounds < 3 else ""))
    for q in ("p50", "p99"):
        alone = [r[f"soi_delay_{q}_ms"] for r in runs["without"] if f"soi_delay_{q}_ms" in r]
        others = ", ".join(f"{a} x{ratio[a][q]:.2f}" for a in runs
                           if a not in ("without", "processes_without") and q in ratio.get(a, {}))
        spread = max(alone) / min(alone) if alone else math.nan
        parts.append(f"{q} medians of paired ratios: {others}; the graph alone varies "
                     f"x{spread:.2f} between rounds")
        for a in targets:
            parts.append(f"{q} {a} / graph alone in each round: "
                         + ", ".join(f"{x:.2f}" for x in paired.get(a, {}).get(q, [])))

    def median(key):  # nan when no run measured it (a client that had not started)
        got = [r[key] for r in runs["client"] if math.isfinite(r.get(key, math.nan))]
        return float(np.median(got)) if got else math.nan

    share, cshare = median("server_cpu_share"), median("client_cpu_share")
    load = [r["load_average"] for k, rs in runs.items() for r in rs]
    parts.append(f"the server used {share * 100:.1f} % of a core and the client "
                 f"{cshare * 100:.1f} % while the graph ran; load average "
                 f"{min(load):.1f}-{max(load):.1f} on {os.cpu_count()} cores")
    return met, "; ".join(parts)


def live_rows(lv: dict) -> list[tuple]:
    """Rows of :func:`table` for :func:`realtime_with_live`: p50 and p99 per arrangement.

    Each row: the median over the rounds (each round's value in brackets) and the median of
    the paired ratios to the graph alone (:data:`LIVE_STATISTIC`); the target rows
    (:data:`LIVE_TARGET_RATIO`) are ``client``'s and ``processes_client``'s.
    """
    rows = []
    cycles = lv["runs"]["without"][0]["cycles"]
    for arrangement, rs in lv["runs"].items():
        nan = float("nan")
        med = {"p50": nan, "p99": nan, **lv["median"].get(arrangement, {})}
        ratio = {"p50": nan, "p99": nan, **lv["ratio"].get(arrangement, {})}
        label = LIVE_ARRANGEMENTS.get(arrangement.removeprefix("processes_"), arrangement)
        if arrangement.startswith("processes_"):
            label += ", --processes"
        each = "; ".join("/".join(f"{r.get(f'soi_delay_{q}_ms', float('nan')):.2f}"
                                  for q in ("p50", "p99")) for r in rs)
        target = "-"
        verdict = "-"
        if arrangement in ("client", "processes_client"):
            target = f"paired ratios <= {LIVE_TARGET_RATIO:.2f}"
            ok = all(v <= LIVE_TARGET_RATIO for v in ratio.values())
            verdict = "met" if ok else "missed"
        extra = ""
        if "client_messages" in rs[0]:
            extra = f", {min(r['client_messages'] for r in rs)}+ messages received"
        late = "/".join(str(r["late_soi"]) for r in rs)
        rows.append((f"real time 1500 rpm, {cycles} cycles, {label}{extra}: SOI delay "
                     f"p50 / p99 ms (each round: {each}; late SOIs {late})",
                     f"{med['p50']:.3f} / {med['p99']:.3f} (paired ratio {ratio['p50']:.2f} / "
                     f"{ratio['p99']:.2f})", target, verdict))
    return rows


def live_table(r: dict) -> str:
    """Render ``dualfuel bench --only live`` (:func:`realtime_with_live` alone) as a table."""
    rows = [("quantity", "measured", "target", "verdict"), *live_rows(r["realtime_live"])]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [" | ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    met, why = live_verdict(r["realtime_live"])
    return "\n".join(lines + ["", f"target {'met' if met else 'MISSED'}: {why}",
                              f"machine: {r['machine']}; load average at the start "
                              f"{r.get('load_average', '?')} (other work on the machine moves "
                              "these figures)"])


MESSAGES_PER_CYCLE = 34
"""Messages of one lockstep cycle in the benchmark graph (:func:`messages_per_cycle`): /clock, 7
from the test bench, 10 IVC inputs, 9 results and the true and measured pressure traces from the
plant, the EGR estimate, 3 from the adaptive controller (shadow), 1 + 1 from the feedforward
controller (driving). Used for a results file that does not say (``messages_per_cycle``)."""


def _plant_reason(r: dict) -> str:
    """Where the plant's time goes: the kernel, its operation-count floor, the Python around it."""
    plant_us = 1e6 / r["plant_single"]
    k = r.get("kernel", {})
    if k.get("kernel") != "numba" or "kernel_alone_us" not in r:
        return (f"the plant costs {plant_us:.0f} us per crank-resolved cycle with the numpy "
                f"reference ({k.get('reason', 'no compiled kernel')}): ~200 array operations of "
                f"a few microseconds of interpreter and dispatch overhead each")
    alone = r["kernel_alone_us"]
    lim = r.get("solver_limit", {})
    b = r.get("plant_breakdown", {})
    if "python_us" in b:  # the compiled cycle: its parts, measured alone in this run
        plant_us, alone = b["plant_us"], b["kernel_alone_us"]
        text = (f"the plant costs {plant_us:.0f} us per crank-resolved cycle, "
                f"{b['plant_over_kernel']:.2f}x the kernel alone ({alone:.0f} us through "
                f"closed_cycle: the same march plus its Python wrapper and result arrays, "
                f"interleaved blocks): the march {b['march_us']:.0f} us "
                f"(without closed_cycle's Python wrapper), the pressure "
                f"sensor's random draws {b['sensor_draws_us']:.0f} us (one standard normal per "
                f"encoder sample, numpy's PCG64 and ziggurat compiled), the compiled work after "
                f"the march {b['after_march_us']:.0f} us (limits, the sensor's reading, "
                f"residual gas; one compiled call with the march) and at IVC "
                f"{b['compose_us']:.0f} us, and {b['python_us']:.0f} us of Python (result "
                f"objects, 6 sensors, air path, two calls into compiled code)")
        if b["plant_over_kernel"] > TARGETS["plant_over_kernel"]:
            room = (TARGETS["plant_over_kernel"] - 1.0) * alone
            text += (f"; the target leaves {room:.0f} us around the kernel, the sensor's draws "
                     f"and the Python take {b['sensor_draws_us'] + b['python_us']:.0f} us")
    else:
        text = (f"the plant costs {plant_us:.0f} us per crank-resolved cycle: {alone:.0f} us in "
                f"the compiled closed cycle (one march of 1429 crank angles, the fired trace "
                f"branching off the motored one at SOC), {plant_us - alone:.0f} us of Python "
                f"around it (trapped charge, residual gas, air path, 6 sensors, result objects)")
    if "limit_us" in lim:
        ops = lim["operations"]
        text += (f"; the kernel's {ops['exp'] + ops['log']} exp/log, {ops['sqrt']} sqrt and "
                 f"{ops['div']} divisions cost {lim['limit_us']:.0f} us at this machine's "
                 f"measured throughput (a floor of {lim['limit_cycles_per_s']:.0f} cycles/s for "
                 f"the kernel: it counts the march's operations only); ")
        march = b.get("march_us")
        if march is not None:
            text += f"the march takes {march / lim['limit_us']:.1f}x that"
        else:
            text += f"the kernel alone takes {alone / lim['limit_us']:.1f}x that"
        text += (f": the other ~{ops['flop'] // 1000}k flops and the step-to-step dependency "
                 f"chain of a sequential march (each step needs the temperature of the one "
                 f"before)")
        if lim["limit_us"] / plant_us < TARGETS["plant_of_floor"]:
            text += (f"; {TARGETS['plant_of_floor']:g} of the floor needs the whole cycle in "
                     f"{lim['limit_us'] / TARGETS['plant_of_floor']:.0f} us")
            if march is not None:
                text += (f": the march alone takes {march:.0f} us and the work the floor does "
                         f"not count (the sensor's draws, the compiled work after the march and "
                         f"at IVC, the Python) {plant_us - march:.0f} us")
            else:
                text += f", the kernel alone takes {alone:.0f} us"
    if r["plant_single"] < TARGETS["plant_single"]:
        text += (f"; the target of {TARGETS['plant_single']:.0f} cycles/s needs "
                 f"{1e6 / TARGETS['plant_single']:.0f} us per cycle in all")
    return text


def reasons(r: dict) -> list[str]:
    """Where the time goes, from the measured rates (ms per cycle, us per message)."""
    loop_ms = 1e3 / r["loop_without_ros"]
    out = [_plant_reason(r)] + [
           f"the same work without ROS (plant, both controllers, EGR estimator, schedule) takes "
           f"{loop_ms:.2f} ms per cycle: no graph can run faster than "
           f"{r['loop_without_ros']:.0f} cycles/s here"]
    for key, label in (("graph_inprocess_events", "one process, EventsExecutor"),
                       ("graph_inprocess_single", "one process, SingleThreadedExecutor"),
                       ("graph_processes", "--processes"),
                       ("graph_processes_single", "--processes with rclpy.spin in the nodes")):
        g_ms = 1e3 / r[key]["cycles_per_s"]
        n_msg = r[key].get("messages_per_cycle", MESSAGES_PER_CYCLE)
        per_msg = (g_ms - loop_ms) * 1e3 / n_msg
        out.append(f"{label}: {g_ms:.2f} ms per cycle, {g_ms - loop_ms:.2f} ms more than "
                   f"without ROS, about {per_msg:.0f} us for each of the {n_msg} "
                   f"messages a cycle needs (serialise, publish, wake the executor, deserialise, "
                   f"Python callback)")
        if key == "graph_inprocess_events" and "rclpy_hop_us" in r:
            hop = r["rclpy_hop_us"]
            out.append(f"a bare rclpy hop (Float64 publish -> callback, EventsExecutor, one "
                       f"process) takes {hop:.0f} us here: the graph's {per_msg:.0f} us per "
                       f"message is {per_msg / hop:.2f}x that; what a cycle adds beyond the "
                       f"hops themselves is the nodes' Python (assembling each cycle's inputs "
                       f"from its topics, the per-cycle diagnostics) and the executor's "
                       f"wake-ups, one per message delivered to each subscriber")
    six = r.get("six_cylinder_lockstep")
    if six:
        six_ms = 1e3 / six["cycles_per_s"]
        out.append(f"six cylinders, lockstep: {six_ms:.2f} ms per engine cycle = "
                   f"{six_ms / 6:.2f} ms per firing (one cylinder's closed cycle, its "
                   f"controllers' callbacks and messages), against "
                   f"{1e3 / r['graph_inprocess_events']['cycles_per_s']:.2f} ms per cycle of "
                   f"the one-cylinder graph; 25x real time at 1500 rpm needs "
                   f"{CYCLE_MS_1500 / 25:.1f} ms per engine cycle")
    if "realtime_live" in r:
        met, why = live_verdict(r["realtime_live"])
        out.append(f"--live with a subscribed client: SOI delay target "
                   f"{'met' if met else 'missed'}: {why}")
    rt = r["realtime_1500"]
    if "soi_delay_p99_ms" in rt:
        path = ("plant -> feedforward controller -> plant, two message hops of Python "
                "callbacks (egr_estimate previous_cycle: the EGR estimate of the cycle before, "
                "off the path)" if r.get("realtime_egr_estimate") == "previous_cycle" else
                "plant -> EGR estimator -> feedforward controller -> plant, three message hops "
                "of Python callbacks")
        out.append(f"real time: the SOI answers the IVC publication through {path}; p99 "
                   f"{rt['soi_delay_p99_ms']:.3f} ms is "
                   f"{rt['soi_delay_p99_ms'] / CYCLE_MS_1500 * 100:.1f} % of the 80-ms cycle and "
                   f"{rt['soi_delay_p99_ms'] / FIRING_INTERVAL_MS * 100:.1f} % of the "
                   f"13.3-ms firing interval")
    return out
