"""A tiny run of `dualfuel bench` (graph tier): every measurement runs, on a few cycles, and the
JSON keys that issue 24 names (and every other key of today's bench) exist.

`dualfuel bench --quick` itself is in the slow tier (test_report.py); benchmarks are not tests,
so nothing here asserts a time. The measurements are the bench's own functions, called with
fewer cycles, repeats and points.
"""

import contextlib
import io
import json
import math

import pytest

from dualfuel_ros.cli import main
from dualfuel_ros.engine import kernel
from dualfuel_ros.model import fitting as cal
from dualfuel_ros.bench import benchmark
from dualfuel_ros.studies import calibration as calibrate

pytestmark = pytest.mark.graph

ISSUE_24_KEYS = ("plant_single", "kernel_alone_us", "solver_limit.limit_cycles_per_s",
                 "graph_inprocess_events.cycles_per_s", "realtime_1500.late_soi",
                 "realtime_1500.soi_delay_p99_ms", "six_cylinder_realtime_2400.late_soi")
"""Keys of bench.json that exist today and must stay (issue 24)."""

ISSUE_24_NEW_KEYS = ("rclpy_hop_us", "graph_inprocess_events.us_per_message")
"""Keys issue 24 asks the bench to add."""

TODAYS_KEYS = ("machine", "quick", "kernel", "plant_single", "plant_single_numpy",
               "kernel_alone_us", "solver_limit", "plant_vectorised_256",
               "analyzer_us_per_cycle", "loop_without_ros", "sweep_scaling",
               "graph_inprocess_events", "graph_inprocess_single", "graph_processes",
               "graph_processes_single", "realtime_1500", "six_cylinder_lockstep",
               "six_cylinder_realtime_1500", "six_cylinder_realtime_2400", "calibration_data_s",
               "calibration_gd_s", "calibration_lm_s", "peak_rss_mb", "peak_rss_children_mb",
               "plant_breakdown", "realtime_egr_estimate", "realtime_1500_this_cycle",
               "six_cylinder_realtime_2400_this_cycle")
"""Top-level keys of today's bench.json (``--quick``: no ``main_job_s``)."""


def lookup(results: dict, dotted: str):
    """The value at ``a.b`` of the results, KeyError if absent."""
    value = results
    for part in dotted.split("."):
        value = value[part]
    return value


def shrunk(mp):
    """Make every measurement of ``benchmark.run`` tiny: the same functions, fewer cycles."""
    b = benchmark
    case, single, alone = b.bench_case, b.plant_single, b.kernel_alone_us
    vec, ana, loop, sweep = b.plant_vectorised, b.analyzer_us_per_cycle, b.loop_without_ros, \
        b.sweep_scaling
    mp.setattr(b, "best_of", lambda measure, repeats=3: measure())
    # two numba compiles from an empty cache (minutes on a loaded machine): the slow tier's
    # bench run measures them; here the kernel's own report of this process
    nan = float("nan")
    mp.setattr(b, "kernel_compile_times", lambda: {
        "kernel": kernel.kernel_name(), "first_run_compile_s": nan, "cached_load_s": nan,
        "cached_load_hits": 0, "reason": "not measured in the smoke run (slow tier)"})
    mp.setattr(b, "plant_single", lambda cycles: single(min(cycles, 5)))
    mp.setattr(b, "kernel_alone_us", lambda repeats=200: alone(2))
    breakdown = b.plant_breakdown
    mp.setattr(b, "plant_breakdown", lambda blocks=7, cycles=100: breakdown(2, 3))
    mp.setattr(b, "plant_vectorised", lambda points, repeats: vec(8, 1))
    mp.setattr(b, "analyzer_us_per_cycle", lambda cycles: ana(3))
    mp.setattr(b, "loop_without_ros", lambda c, cycles: loop(c, 5))
    mp.setattr(b, "sweep_scaling", lambda n, duration=10.0, worker_counts=(1, 2):
               sweep(2, duration, worker_counts))
    # the graph runs (both executors, --processes, six cylinders, real time): 3 cycles each
    mp.setattr(b, "bench_case", lambda duration, speed=1200.0, cylinders=1,
               egr_estimate="this_cycle": case(min(duration, 0.3), speed, cylinders, egr_estimate))
    gen, gd = calibrate.generate_dataset, cal.fit_gradient_descent
    mp.setattr(calibrate, "generate_dataset", lambda n, seed: gen(30, seed))
    mp.setattr(cal, "fit_gradient_descent",
               lambda data, start, max_iter=2000, **kw: gd(data, start, max_iter=20, **kw))


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    with pytest.MonkeyPatch.context() as mp:
        shrunk(mp)
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            rc = main(["bench", "--quick", "--realtime-cycles", "3", "--out", str(out)])
        assert rc == 0, text.getvalue()[-3000:]
    return json.loads(out.read_text()), text.getvalue()


def test_tiny_bench_run_writes_every_key_of_issue_24_and_of_today(bench):
    results, _ = bench
    missing = [k for k in (*ISSUE_24_KEYS, *TODAYS_KEYS) if not _has(results, k)]
    assert not missing, missing
    assert results["realtime_1500"]["cycles"] == 3
    assert results["sweep_scaling"]["workers_2_per_s"] > 0


def test_tiny_bench_run_prints_its_table(bench):
    _, text = bench
    assert "SOI delay p50 / p99 / max" in text and "ratio to no ROS" in text
    assert "six cylinders, real time 2400 rpm" in text and "1 / 2 workers" in text
    # the real-time runs name their EGR estimate; the default path is measured beside them
    assert "1500 rpm, 3 cycles, egr_estimate previous_cycle" in text
    assert "egr_estimate this_cycle (the default path)" in text


def test_tiny_bench_run_writes_the_keys_issue_24_adds(bench):
    results, text = bench
    missing = [k for k in ISSUE_24_NEW_KEYS if not _has(results, k)]
    assert not missing, missing
    # measured, not placeholders: a hop takes time, and the graph's figure is what its rate and
    # the loop's say (no time is asserted)
    hop = results["rclpy_hop_us"]
    assert math.isfinite(hop) and hop > 0
    ev = results["graph_inprocess_events"]
    assert ev["messages_per_cycle"] == benchmark.messages_per_cycle(benchmark.bench_case(1.0))
    assert ev["us_per_message"] == pytest.approx(
        (1 / ev["cycles_per_s"] - 1 / results["loop_without_ros"]) * 1e6
        / ev["messages_per_cycle"])
    assert "a bare rclpy hop" in text and "per message beyond the loop" in text


def test_rclpy_hop_measures_a_chain_of_messages():
    # a chain of 20 hops has to run to its end for a finite figure (60-s timeout otherwise inf)
    assert math.isfinite(benchmark.rclpy_hop_us(20, repeats=1))


def _has(results, dotted):
    try:
        lookup(results, dotted)
    except (KeyError, TypeError):
        return False
    return True
