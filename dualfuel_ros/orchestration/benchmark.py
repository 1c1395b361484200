"""``dualfuel bench``: how fast the virtual engine and the node network run, measured in one run.

Benchmarks, not tests: nothing here asserts a time. Each figure is printed beside its target
with the ratio measured in this run; the table is also saved as JSON.
"""

from __future__ import annotations

import dataclasses
import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from dualfuel_ros.cases import load_case, materialise
from dualfuel_ros.orchestration.graph import run_graph
from dualfuel_ros.control.adaptive import AdaptiveController, model_parameters
from dualfuel_ros.control.egr_estimator import EgrEstimator
from dualfuel_ros.control.feedforward import FeedforwardController
from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine.cycle import closed_cycle
from dualfuel_ros.engine.plant import ATMOSPHERE, Demand, Engine
from dualfuel_ros.model.coefficients import (
    CALIBRATION_FILES,
    DEFAULT_CALIBRATION,
    load_coefficients,
)
from dualfuel_ros.resources import config_path

TARGETS = {
    "plant_single": 2000.0, "graph_inprocess": 1000.0, "graph_processes": 300.0,
    "realtime_p99_ms": 1.0, "realtime_late": 0, "main_job_s": 120.0,
    "analyzer_us_per_cycle": 150.0,
}
FIRING_INTERVAL_MS = 120.0 / 1500.0 / 6 * 1e3  # 13.3 ms: six cylinders at 1500 rpm
CYCLE_MS_1500 = 120.0 / 1500.0 * 1e3           # 80 ms


def _rate(n, seconds):
    return n / seconds if seconds > 0 else float("inf")


def best_of(measure, repeats: int = 3) -> float:
    """The highest of ``repeats`` rates: on a shared machine the slower blocks measure the
    neighbours, not the code."""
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


def plant_vectorised(points: int, repeats: int) -> float:
    """Crank-resolved cycles per second with ``points`` operating points per call."""
    rng = np.random.default_rng(0)
    comp = gx.trapped_charge(rng.uniform(2.85, 4.37, points), rng.uniform(372, 409, points),
                             rng.uniform(1200, 1500, points), rng.uniform(0.2, 0.5, points),
                             rng.uniform(0.2, 0.7, points), rng.uniform(0.0, 0.5, points), 0.08, 2e-4, 0.08, True)
    soi = rng.uniform(-20, -10, points)
    closed_cycle(comp.charge, soi)
    t0 = time.perf_counter()
    for _ in range(repeats):
        closed_cycle(comp.charge, soi)
    return _rate(points * repeats, time.perf_counter() - t0)


def analyzer_us_per_cycle(cycles: int) -> float:
    """Measure the combustion analysis of measured fired traces, microseconds per cycle.

    Pegging, filter, gross heat release, burn angles, IMEP, peaks and checks; the TDC offset is
    estimated beforehand, as the node does once per run.
    """
    from dualfuel_ros.control import combustion_analysis as ca
    engine = Engine(Demand())
    runs = [engine.run_cycle(-4.0) for _ in range(2 + 20)]
    angles = engine.pressure_sensor.angles
    motored = runs[:2]
    tdc = ca.estimate_tdc_offset(angles, np.array([o.pressure_measured for _, o in motored]),
                                 [i.p_ivc for i, _ in motored], [i.t_ivc for i, _ in motored],
                                 [i.speed for i, _ in motored])
    grid = ca.AnalysisGrid(angles, tdc)
    fired = [(o.pressure_measured, i.p_ivc, i.t_ivc, i.speed) for i, o in runs[2:]]
    t0 = time.perf_counter()
    for k in range(cycles):
        trace, p_ivc, t_ivc, speed = fired[k % len(fired)]
        ca.analyse_cycle(trace, grid, p_ivc, t_ivc, speed)
    return (time.perf_counter() - t0) / cycles * 1e6


def loop_without_ros(case, cycles: int) -> float:
    """The graph's work in a plain Python loop: schedule, plant, EGR estimator, the feedforward
    controller driving and the adaptive one in shadow mode."""
    coeffs = load_coefficients(config_path("params", CALIBRATION_FILES[DEFAULT_CALIBRATION]))
    engine, est = Engine(Demand()), EgrEstimator()
    ff = FeedforwardController(coeffs)
    a0, b0 = model_parameters(-5.0, 3.0, 350.0, 0.25, coeffs.x_r_mean, coeffs)
    ad = AdaptiveController(coeffs, float(a0), float(b0))
    t0 = time.perf_counter()
    for _ in range(cycles):
        t = engine.time
        demand = Demand(speed=case.value("speed", t), p_im=case.value("p_im_gauge", t) + ATMOSPHERE,
                        t_im=case.value("t_im", t), phi_di=case.value("phi_di", t),
                        phi_ng=case.value("phi_ng", t), egr=case.value("egr", t))
        ref = case.value("ca50_ref", t)
        i = engine.start_cycle(demand)
        egr, _ = est.update(i.o2_ambient, i.o2_intake, i.o2_exhaust)
        soi = engine.soi
        if i.fired:
            soi, _ = ff.command(ref, i.speed, i.phi_ng, i.phi_di, egr, i.p_ivc, i.t_ivc)
            ad.command(ref, i.speed, i.phi_ng, i.phi_di)
        out = engine.finish_cycle(soi)
        ad.observe(out.ca50_measured, soi)
    return _rate(cycles, time.perf_counter() - t0)


def graph(case, **kwargs) -> dict:
    """One lockstep (or real-time) run of the graph without recording; the plant's own timing."""
    with tempfile.TemporaryDirectory() as tmp:
        run = run_graph(materialise(case, tmp), "feedforward", Path(tmp) / "bag", record=False,
                        log_dir=Path(tmp), **kwargs)
    st = run.plant_status
    wall = float(st.get("wall_s", run.wall_seconds))
    return {"cycles": run.cycles, "wall_s": wall, "cycles_per_s": _rate(run.cycles, wall),
            "late_soi": int(st.get("late_soi", 0)),
            **{k: float(v) for k, v in st.items() if k.startswith("soi_delay_")}}


def bench_case(duration: float, speed: float = 1200.0, cylinders: int = 1):
    """Return case 1's first operating point at ``speed`` for ``duration`` s.

    Feedforward drives, adaptive in shadow mode; ``cylinders`` > 1 with the default deviations
    (one controller pair per cylinder).
    """
    case = load_case(config_path("cases", "case1.yaml"))
    initial = {**case.initial, "speed": speed}
    return dataclasses.replace(case, duration=duration, changes=(), initial=initial, shadow=True,
                               cylinders=cylinders)


SIX_CYLINDER_REALTIME_S = {1500.0: 60.0, 2400.0: 30.0}
"""Wall seconds of the six-cylinder real-time runs (the issue's 60 s at 1500 rpm)."""


def six_cylinders(quick: bool, say) -> dict:
    """Measure six cylinders: lockstep, and real time at 1500 and 2400 rpm.

    Lockstep engine cycles/s in one process (compared with the one-cylinder :func:`graph`);
    real time: late SOIs and SOI delays.
    """
    out = {}
    say("six cylinders, lockstep, one process")
    out["six_cylinder_lockstep"] = graph(bench_case(2.0 if quick else 40.0, cylinders=6))
    for speed, seconds in SIX_CYLINDER_REALTIME_S.items():
        seconds = 1.0 if quick else seconds
        say(f"six cylinders, real time at {speed:.0f} rpm, {seconds:.0f} s")
        out[f"six_cylinder_realtime_{speed:.0f}"] = graph(bench_case(seconds, speed, 6),
                                                          realtime=True)
    return out


def run(out_path, quick: bool = False, realtime_cycles: int | None = None, progress=None) -> dict:
    say = progress.say if progress else (lambda text: None)
    n_plant = 300 if quick else 2000
    results = {"machine": f"{platform.machine()}, {platform.python_implementation()} "
                          f"{platform.python_version()}", "quick": quick}
    say("plant, one cycle at a time (best of 3)")
    results["plant_single"] = best_of(lambda: plant_single(n_plant))
    say("plant, vectorised over 256 operating points (best of 3)")
    results["plant_vectorised_256"] = best_of(lambda: plant_vectorised(256, 2 if quick else 8))
    say("combustion analyzer, one measured cycle at a time (best of 3)")
    results["analyzer_us_per_cycle"] = min(analyzer_us_per_cycle(500 if quick else 5000)
                                           for _ in range(3))
    loop_cycles = 200 if quick else 1000
    case = bench_case(loop_cycles * 0.1)
    say("closed loop without ROS (best of 3)")
    results["loop_without_ros"] = best_of(lambda: loop_without_ros(case, loop_cycles))
    for kind in ("events", "single"):
        say(f"closed loop through the ROS graph, lockstep, one process, {kind} executor")
        results[f"graph_inprocess_{kind}"] = graph(case, executor=kind)
    say("closed loop through the ROS graph, lockstep, --processes")
    results["graph_processes"] = graph(case, processes=True)
    n_rt = realtime_cycles or (250 if quick else 10000)
    say(f"real time at 1500 rpm, {n_rt} cycles ({n_rt * CYCLE_MS_1500 / 1000:.0f} s of wall time)")
    results["realtime_1500"] = graph(bench_case(n_rt * CYCLE_MS_1500 / 1000.0, speed=1500.0), realtime=True)
    results.update(six_cylinders(quick, say))
    say("calibration: data set and fits for 1054 points")
    from dualfuel_ros.orchestration import calibrate
    from dualfuel_ros.model import calibration as cal
    from dualfuel_ros.model.coefficients import PAPER_TABLE3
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
    results["peak_rss_children_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    Path(out_path).write_text(json.dumps(results, indent=2))
    return results


def table(r: dict) -> str:
    base = r["loop_without_ros"]
    rows = [("quantity", "measured", "target", "verdict")]

    def verdict(value, target, higher=True):
        ok = value >= target if higher else value <= target
        ratio = value / target if higher else target / value if value else float("inf")
        return "met" if ok else f"missed: {ratio:.2f} of target"

    rows.append(("plant, crank-resolved cycles/s, one at a time", f"{r['plant_single']:.0f}",
                 f">= {TARGETS['plant_single']:.0f}", verdict(r["plant_single"], TARGETS["plant_single"])))
    rows.append(("plant, cycles/s, 256 operating points per call", f"{r['plant_vectorised_256']:.0f}", "-", "-"))
    if "analyzer_us_per_cycle" in r:
        us = r["analyzer_us_per_cycle"]
        rows.append(("combustion analyzer, us per cycle", f"{us:.0f}",
                     f"<= {TARGETS['analyzer_us_per_cycle']:.0f}",
                     verdict(us, TARGETS["analyzer_us_per_cycle"], higher=False)))
    rows.append(("closed loop without ROS, cycles/s", f"{base:.0f}", "-", "ratio 1.00"))
    for key, label, target in (("graph_inprocess_events", "graph in one process, EventsExecutor", "graph_inprocess"),
                               ("graph_inprocess_single", "graph in one process, SingleThreadedExecutor", "graph_inprocess"),
                               ("graph_processes", "graph with --processes", "graph_processes")):
        g = r[key]
        rows.append((f"{label}, cycles/s (ratio to no ROS)", f"{g['cycles_per_s']:.0f} ({g['cycles_per_s'] / base:.2f})",
                     f">= {TARGETS[target]:.0f}", verdict(g["cycles_per_s"], TARGETS[target])))
    rt = r["realtime_1500"]
    p99 = rt.get("soi_delay_p99_ms", float("nan"))
    rows.append((f"real time, 1500 rpm, {rt['cycles']} cycles: SOI delay p50 / p99 / max, ms",
                 f"{rt.get('soi_delay_p50_ms', float('nan')):.3f} / {p99:.3f} / {rt.get('soi_delay_max_ms', float('nan')):.3f}",
                 f"p99 < {TARGETS['realtime_p99_ms']:g} (cycle {CYCLE_MS_1500:.0f}, firing {FIRING_INTERVAL_MS:.1f})",
                 verdict(p99, TARGETS["realtime_p99_ms"], higher=False)))
    rows.append(("real time: late SOIs", f"{rt['late_soi']} of {rt['cycles']}", "0",
                 "met" if rt["late_soi"] == 0 else "missed"))
    if "six_cylinder_lockstep" in r:
        six = r["six_cylinder_lockstep"]
        one = r["graph_inprocess_events"]["cycles_per_s"]
        rows.append(("six cylinders, lockstep, one process, engine cycles/s (ratio to one "
                     "cylinder)",
                     f"{six['cycles_per_s']:.0f} ({six['cycles_per_s'] / one:.2f})", "-", "-"))
        for speed in SIX_CYLINDER_REALTIME_S:
            rt6 = r[f"six_cylinder_realtime_{speed:.0f}"]
            firing = 120.0 / speed / 6 * 1e3
            rows.append((f"six cylinders, real time {speed:.0f} rpm, {rt6['cycles']} cycles: "
                         "late SOIs; SOI delay p99 / max, ms", f"{rt6['late_soi']}; "
                         f"{rt6.get('soi_delay_p99_ms', float('nan')):.3f} / "
                         f"{rt6.get('soi_delay_max_ms', float('nan')):.3f}",
                         f"0 (firing {firing:.1f} ms)",
                         "met" if rt6["late_soi"] == 0 else "missed"))
    rows.append(("calibration: 1054-point data set, s", f"{r['calibration_data_s']:.1f}", "-", "-"))
    rows.append(("calibration: gradient descent / Levenberg-Marquardt fit, s",
                 f"{r['calibration_gd_s']:.1f} / {r['calibration_lm_s']:.2f}", "-", "-"))
    if "main_job_s" in r:
        rows.append(("main job (dualfuel report), s", f"{r['main_job_s']:.0f}", f"< {TARGETS['main_job_s']:.0f}",
                     verdict(r["main_job_s"], TARGETS["main_job_s"], higher=False)))
    rows.append(("peak memory (this process / children), MB", f"{r['peak_rss_mb']:.0f} / {r['peak_rss_children_mb']:.0f}", "-", "-"))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = [" | ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows]
    lines.insert(1, "-+-".join("-" * w for w in widths))
    return "\n".join(lines + ["", "Why (from this run's numbers):"] + [f"- {w}" for w in reasons(r)])


MESSAGES_PER_CYCLE = 32
"""Messages of one lockstep cycle in the benchmark graph: /clock, 7 from the test bench, 10 IVC
inputs, 6 results and the true and measured pressure traces from the plant, the EGR estimate,
3 + 1 from the adaptive controller (shadow), 1 + 1 from the feedforward controller (driving)."""


def reasons(r: dict) -> list[str]:
    """Where the time goes, from the measured rates (ms per cycle, us per message)."""
    plant_ms = 1e3 / r["plant_single"]
    loop_ms = 1e3 / r["loop_without_ros"]
    out = [f"the plant costs {plant_ms:.2f} ms per crank-resolved cycle: 7 first-law solutions of the "
           f"closed cycle on 1429 crank angles (3 for the motored trace, 4 for the fired one, Picard "
           f"iterations on the Woschni wall heat) in numpy, where each of ~200 array operations of a "
           f"cycle costs a few microseconds of interpreter and dispatch overhead; vectorised over 256 "
           f"operating points it reaches {r['plant_vectorised_256']:.0f} cycles/s. A compiled kernel "
           f"(numba or C) for the first-law pass would be needed for {TARGETS['plant_single']:.0f} "
           f"single cycles/s; we kept the readable numpy",
           f"the same work without ROS (plant, both controllers, EGR estimator, schedule) takes "
           f"{loop_ms:.2f} ms per cycle: no graph can run faster than {r['loop_without_ros']:.0f} cycles/s here"]
    for key, label in (("graph_inprocess_events", "one process, EventsExecutor"),
                       ("graph_inprocess_single", "one process, SingleThreadedExecutor"),
                       ("graph_processes", "--processes")):
        g_ms = 1e3 / r[key]["cycles_per_s"]
        per_msg = (g_ms - loop_ms) * 1e3 / MESSAGES_PER_CYCLE
        out.append(f"{label}: {g_ms:.2f} ms per cycle, {g_ms - loop_ms:.2f} ms more than without ROS, "
                   f"about {per_msg:.0f} us for each of the {MESSAGES_PER_CYCLE} messages a cycle needs "
                   f"(serialise, publish, wake the executor, deserialise, Python callback)")
    rt = r["realtime_1500"]
    if "soi_delay_p99_ms" in rt:
        out.append(f"real time: the SOI answers the IVC publication through plant -> EGR estimator -> "
                   f"feedforward controller -> plant, three message hops of Python callbacks; p99 "
                   f"{rt['soi_delay_p99_ms']:.3f} ms is {rt['soi_delay_p99_ms'] / CYCLE_MS_1500 * 100:.1f} % of "
                   f"the 80-ms cycle and {rt['soi_delay_p99_ms'] / FIRING_INTERVAL_MS * 100:.1f} % of the "
                   f"13.3-ms firing interval")
    return out
