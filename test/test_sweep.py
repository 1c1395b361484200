"""`dualfuel sweep`: sweep-file validation, results, resuming after Ctrl-C, a separately started
Dask scheduler with two workers, and a worker killed during a sweep."""

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from dualfuel_ros.cases import CONTROLLERS
from dualfuel_ros.sweep.run import run_scenario
from dualfuel_ros.sweep.files import SweepError, load_sweep, parse_sweep, scenarios

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


def sweep_file(path, scenarios=2, duration=2.0, **extra):
    doc = {"name": Path(path).stem, "description": "test sweep", "cases": ["case1"],
           "controllers": "all", "duration": duration, "seed": 1, "scenarios": scenarios,
           "variants": [{"name": "nominal"},
                        {"name": "errors", "sensors": {"p_ivc": {"bias": {"uniform": [-0.05, 0.05]}}},
                         "signals": {"phi_di": {"scale": 0.1}}, "model": {"x_r_mean": {"bias": 0.03}}}]}
    doc.update(extra)
    Path(path).write_text(yaml.safe_dump(doc))
    return Path(path)


def dualfuel(*args, timeout=300):
    return subprocess.run([str(BIN / "dualfuel"), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.unit
@pytest.mark.parametrize("change, key, allowed", [
    ({"colour": 1}, "colour", "unknown key"),
    ({"controllers": ["adaptive", "pid"]}, "controllers", "must be 'all' or a list"),
    ({"scenarios": 0}, "scenarios", "whole number"),
    ({"cases": ["no_such_case"]}, "cases", "not found"),
    ({"variants": [{"name": "a", "sensors": {"lambda": {"bias": 1}}}]}, "variants[0].sensors.lambda",
     "unknown key"),
    ({"variants": [{"name": "a", "sensors": {"p_ivc": {"noise": -1}}}]}, "variants[0].sensors.p_ivc.noise",
     "between 0"),
    ({"variants": [{"name": "a", "operating_point": {"speed": {"normal": [1200, 50]}}}]},
     "variants[0].operating_point.speed", "uniform"),
    ({"variants": [{"name": "a", "operating_point": {"speed": {"uniform": [500, 1500]}}}]},
     "variants[0].operating_point.speed.uniform", "between 600"),
    ({"variants": [{"name": "a", "model": {"c99": {"scale": 0.1}}}]}, "variants[0].model.c99", "unknown key"),
    ({"variants": [{"name": "a"}, {"name": "a"}]}, "variants", "distinct"),
    ({"variants": [{"name": "a b"}]}, "variants[0].name", "letters"),
    ({"variants": [{"name": "a", "transitions": {"count": 3, "ramp": 1.0, "set": {"speed": 1300}}}]},
     "variants[0].transitions.ramp", "interval"),
    ({"variants": [{"name": "a", "plant": {"cylinder_variation": {"injector_timing": 1.0}}}]},
     "variants[0].plant.cylinder_variation.injector_timing", "needs base cases with cylinders"),
    ({"cases": ["six_cylinder/case1.yaml"],
      "variants": [{"name": "a", "plant": {"cylinder_variation": {"injector_timing": 9.0}}}]},
     "variants[0].plant.cylinder_variation.injector_timing", "between 0 and 3"),
])
def test_bad_sweep_files_are_refused_with_file_key_value_and_what_is_allowed(tmp_path, change, key, allowed):
    path = sweep_file(tmp_path / "bad.yaml", **change)
    with pytest.raises(SweepError) as err:
        load_sweep(path)
    text = str(err.value)
    assert text.startswith(f"{path}: {key}") and allowed in text, text


@pytest.mark.unit
def test_the_command_exits_2_with_one_line(tmp_path, capsys):
    """`dualfuel sweep` on a bad file (its exit status is what main returns)."""
    from dualfuel_ros.cli import main
    path = sweep_file(tmp_path / "bad.yaml", scenarios="many")
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "scenarios='many'" in lines[0] and "Traceback" not in err


@pytest.mark.unit
def test_scenarios_are_reproducible_and_distinct(tmp_path):
    sweep = load_sweep(sweep_file(tmp_path / "s.yaml", scenarios=3))
    a, b = list(scenarios(sweep)), list(scenarios(sweep))
    assert [s.values for s in a] == [s.values for s in b]
    biases = [s.values["sensors.p_ivc.bias"] for s in a if s.variant == "errors"]
    assert len(set(biases)) == 3 and all(-0.05 <= x <= 0.05 for x in biases)
    assert len({s.id for s in a}) == sweep.scenario_count() == 6


def _table(out):
    return pq.read_table(out / "results.parquet").to_pylist()


@pytest.mark.loop
def test_local_sweep_writes_table_summary_and_figures(tmp_path):
    path = sweep_file(tmp_path / "local.yaml", scenarios=2, duration=6.0)
    out = tmp_path / "out"
    proc = dualfuel("sweep", path, "--out", out, "--workers", 2)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = _table(out)
    # case1 changes its reference at 5 s: two operating conditions
    assert len(rows) == 4 * len(CONTROLLERS) * 2
    assert {r["controller"] for r in rows} == set(CONTROLLERS)
    assert len({(r["scenario"], r["controller"], r["condition"]) for r in rows}) == len(rows)
    for r in rows:
        assert r["error"] == "" and r["cycles"] > 0
        for k in ("steady_state_error", "overshoot", "error_sd", "in.speed", "pert.sensors.p_ivc.bias"):
            assert k in r
    nominal = [r for r in rows if r["variant"] == "nominal"]
    assert all(r["pert.sensors.p_ivc.bias"] == 0.0 for r in nominal)
    adaptive = [r for r in nominal if r["controller"] == "adaptive"]
    assert all(abs(r["steady_state_error"]) < 0.1 for r in adaptive)  # the adaptive law's zero error
    csv_lines = (out / "results.csv").read_text().strip().splitlines()
    assert len(csv_lines) == len(rows) + 1
    summary = (out / "summary.md").read_text()
    assert "## error_sd" in summary and "| errors | feedforward | 4 |" in summary
    for fig in ("distributions.png", "error_vs_perturbation.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
    assert "scenarios [" in proc.stderr and "/s ETA" in proc.stderr


def _parts(out):
    return {p.name: (p.stat().st_mtime_ns, p.read_text()) for p in (out / "parts").glob("*.json")}


def _wait(predicate, timeout, proc=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            return False
        time.sleep(0.1)
    return False


@pytest.mark.loop
def test_ctrl_c_then_rerun_finishes_without_recomputing(tmp_path):
    path = sweep_file(tmp_path / "resume.yaml", scenarios=6, duration=3.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BIN / "dualfuel"), "sweep", str(path), "--out", str(out), "--workers", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert _wait(lambda: len(list((out / "parts").glob("*.json"))) >= 2, 120, proc), proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)   # as Ctrl-C in a terminal: the workers get it too
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "run the same command again" in err and "Traceback" not in err
    before = _parts(out)
    assert 2 <= len(before) < 12
    assert not (out / "results.parquet").exists()
    again = dualfuel("sweep", path, "--out", out, "--workers", 1)
    assert again.returncode == 0, again.stderr[-3000:]
    assert f"{len(before)} already done" in again.stderr
    after = _parts(out)
    assert len(after) == 12
    assert all(after[name] == before[name] for name in before)  # not recomputed, not rewritten
    rows = _table(out)
    assert len({r["scenario"] for r in rows}) == 12 and len(rows) == 12 * len(CONTROLLERS)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args, log):
    return subprocess.Popen([str(BIN / "dask"), *args], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True, cwd=ROOT)


def _kill(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A real `dask scheduler` and two `dask worker` processes on 127.0.0.1, random free ports.

    One cluster for this file's two tests (five process start-ups fewer): the two-worker test
    comes first, then the killed-worker test kills worker w2 (the file's order, which
    ``make test`` keeps: both tests share this fixture, so they run on one xdist worker)."""
    tmp_path = tmp_path_factory.mktemp("dask")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = [open(tmp_path / f"dask_{i}.log", "w") for i in range(3)]
    procs = []
    try:
        procs.append(_start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                            logs[0]))
        for i in (1, 2):
            procs.append(_start(["worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                                 "--nworkers", "1", "--no-dashboard", "--name", f"w{i}"], logs[i]))
        from distributed import Client
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        yield address, procs
    finally:
        for proc in reversed(procs):
            _kill(proc)
        for log in logs:
            log.close()


@pytest.mark.loop
def test_sweep_on_a_separately_started_scheduler_with_two_workers(tmp_path, dask_cluster):
    address, _ = dask_cluster
    path = sweep_file(tmp_path / "remote.yaml", scenarios=2)
    out = tmp_path / "out"
    proc = dualfuel("sweep", path, "--out", out, "--scheduler", address)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"cluster: {address}, 2 workers" in proc.stderr, "w2 killed? this test runs first"
    rows = _table(out)
    assert len(rows) == 4 * len(CONTROLLERS) and all(r["error"] == "" for r in rows)
    # the same rows as the scenarios run here, in this process (as on a local worker)
    here = [r for s in scenarios(load_sweep(path)) for r in run_scenario(s)]
    strip = [{k: _nan_as_text(v) for k, v in r.items() if k != "scenario_wall_s"} for r in rows]
    assert strip == [{k: _nan_as_text(r.get(k, 0.0)) for k in strip[0]} for r in here]


def _nan_as_text(value):
    """NaN (an unsettled condition's settling_cycles) compares equal to NaN after a round trip."""
    return "nan" if isinstance(value, float) and math.isnan(value) else value


@pytest.mark.loop
def test_a_killed_worker_loses_no_scenario(tmp_path, dask_cluster):
    address, procs = dask_cluster
    path = sweep_file(tmp_path / "kill.yaml", scenarios=8, duration=3.0)
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BIN / "dualfuel"), "sweep", str(path), "--out", str(out),
                             "--scheduler", address], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        assert _wait(lambda: len(list((out / "parts").glob("*.json"))) >= 2, 120, proc)
        _kill(procs[2])   # worker w2, nanny and all, SIGKILL
        at_kill = len(list((out / "parts").glob("*.json")))
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]
    assert at_kill < 16  # the worker died while scenarios were still running
    rows = _table(out)
    assert len({r["scenario"] for r in rows}) == 16 and len(rows) == 16 * len(CONTROLLERS)
    assert json.loads((out / "sweep.json").read_text())["ran"] == 16


@pytest.mark.unit
def test_shipped_sweeps_are_valid_and_as_documented():
    from dualfuel_ros.cases import CONTROLLERS
    from dualfuel_ros.resources import config_path
    t4 = load_sweep(config_path("sweeps", "table4_closed_loop.yaml"))
    assert t4.controllers == CONTROLLERS                     # every controller present
    assert len(t4.cases) == 6 and t4.scenario_count() == 6 * (1 + 12 + 2 + 32)
    singles = [v for v in t4.variants if len(v.perturbations) == 1]
    assert len(singles) == 12
    assert {v.name for v in t4.variants} >= {"nominal", "all+", "all-", "all_mixed_signs"}
    mc = load_sweep(config_path("sweeps", "monte_carlo.yaml"))
    assert mc.scenario_count() >= 1000 and all(c.duration == 10.0 for c in mc.cases)
    table2 = {"speed": (1200, 1500), "p_im_gauge": (2.85 - 1.01325, 4.37 - 1.01325),
              "phi_di": (0.2, 0.5), "phi_ng": (0.2, 0.7), "egr": (0.0, 0.5)}
    for s in list(scenarios(mc))[:200]:
        points = [s.case_doc["initial"]] + [ch["set"] for ch in s.case_doc["changes"]]
        for p in points:
            for k, (lo, hi) in table2.items():
                assert lo - 1e-9 <= p[k] <= hi + 1e-9, (s.id, k, p[k])
        assert len(s.case_doc["changes"]) == 2
    dc = load_sweep(config_path("sweeps", "drive_cycle.yaml"))
    assert dc.cases[0].name == "drive_cycle" and dc.scenario_count() == 8


@pytest.mark.unit
def test_variant_scenarios_override_the_sweep_count(tmp_path):
    path = sweep_file(tmp_path / "v.yaml", scenarios=2,
                      variants=[{"name": "a"}, {"name": "b", "scenarios": 5,
                                                "sensors": {"ca50": {"noise": {"uniform": [0, 1]}}}}])
    sweep = load_sweep(path)
    assert sweep.scenario_count() == 7
    assert [s.variant for s in scenarios(sweep)].count("b") == 5


@pytest.mark.unit
def test_drive_cycle_case_is_the_generators_output_and_long_enough():
    from dualfuel_ros.cases import load_case
    from dualfuel_ros.sim import drive_cycle
    from dualfuel_ros.resources import config_path
    path = config_path("cases", "drive_cycle.yaml")
    assert path.read_text() == drive_cycle.text()
    case = load_case(path)
    assert case.duration >= 600.0 and len(case.changes) > 50
    speeds = [ch.values["speed"] for ch in case.changes]
    assert min(speeds) == 800.0 and max(speeds) > 1600.0   # idle and freeway


@pytest.mark.loop
def test_a_six_cylinder_base_case_gives_rows_per_cylinder(tmp_path):
    variants = [{"name": "nominal"},
                {"name": "spread", "plant": {"cylinder_seed": "random",
                                             "cylinder_variation": {"injector_timing": 2.0}}}]
    path = sweep_file(tmp_path / "six.yaml", scenarios=1, duration=1.5,
                      cases=["six_cylinder/case1.yaml"], variants=variants)
    sweep = load_sweep(path)
    spread = [s for s in scenarios(sweep) if s.variant == "spread"][0]
    assert spread.case_doc["cylinder_variation"]["injector_timing"] == 2.0
    assert spread.case_doc["cylinder_variation"]["seed"] != 0
    # the scenarios as a worker runs them (the Dask path: test_local_sweep_... above)
    rows = [r for s in scenarios(sweep) for r in run_scenario(s)]
    assert len(rows) == 2 * len(CONTROLLERS) * 6 and {r["cylinder"] for r in rows} == set(range(1, 7))
    # the cylinders differ (deviations), so their errors do
    errors = {r["steady_state_error"] for r in rows if r["controller"] == "feedforward"}
    assert len(errors) > 2
