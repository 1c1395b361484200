"""The pi plug-in: its law, and that once installed it runs wherever a built-in controller does.

Run after ``pip install --no-deps --no-build-isolation examples/pi_controller`` into the venv of
dualfuel_ros: ``.venv/bin/python -m pytest -q examples/pi_controller/tests``.
"""

import csv
import dataclasses
import json
import math
import os
import re
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pytest
import yaml
from pi_controller.step import PiStep

import dualfuel_ros
from dualfuel_ros.cases import CONTROLLERS, load_case, materialise
from dualfuel_ros.control import registry
from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.model.coefficients import load_coefficients
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.resources import config_path
from dualfuel_ros.sweep.files import parse_sweep

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
BIN = Path(sys.executable).parent
HERE = Path(__file__).resolve().parents[1]
COEFFS = load_coefficients(config_path("params", "model_operating.yaml"))


def fired(k, soi, d=13.0):
    """Return the CA50 of a linear stand-in engine: SOI + d, NaN in the two motored cycles."""
    return math.nan if k < 2 else soi + d


def close_loop(step, ref, cycles, plant=fired):
    y, sois = None, []
    for k in range(cycles):
        motored = k < 2
        named = {"ca50_ref": ref(k), "phi_ng": 0.0 if motored else 0.4,
                 "phi_di": 0.0 if motored else 0.4, "ca50": y}
        soi, _, _ = step.step(k, named)
        sois.append(soi)
        y = plant(k, soi)
    return np.array(sois), y


def test_registered_through_the_entry_point_not_as_a_built_in():
    eps = {ep.name: ep for ep in entry_points(group=registry.GROUP)}
    assert eps["pi"].value == "pi_controller:CONTROLLER"
    assert eps["pi"].dist.name == "dualfuel-pi-controller"
    c = registry.get("pi")
    assert (c.output, c.topic(), c.node_name, c.node) == ("soi_pi", "control/pi/soi",
                                                         "pi_controller", "")
    assert "pi" in registry.names() and "pi" not in registry.builtin_names()
    assert "pi" not in CONTROLLERS
    sweep = parse_sweep({"name": "s", "cases": ["case1"], "controllers": "all"}, "s.yaml")
    assert sweep.controllers == CONTROLLERS == ("adaptive", "feedforward", "combined")


def test_no_file_of_dualfuel_ros_names_it():
    package = Path(dualfuel_ros.__file__).parent
    pattern = re.compile(r"pi_controller|['\"]pi['\"]|controllers: \[pi")
    named = [str(p) for p in package.rglob("*.py") if pattern.search(p.read_text())]
    assert not named, named


def test_integral_action_removes_a_constant_offset():
    step = PiStep(COEFFS)
    sois, y = close_loop(step, lambda k: 8.0, 60)
    assert np.all(sois[:3] == -5.0)          # motored cycles, then no valid CA50 yet
    assert y == pytest.approx(8.0, abs=0.06)  # the 0.1-CAD SOI resolution
    assert step.integral == pytest.approx(-5.0 - (8.0 - 13.0), abs=0.1)
    other = PiStep(COEFFS)                    # the loop can fail: another engine, another SOI
    sois2, _ = close_loop(other, lambda k: 8.0, 60, lambda k, s: fired(k, s, d=10.0))
    assert abs(sois2[-1] - sois[-1]) > 2.5


def test_a_lost_ca50_holds_the_integral():
    step = PiStep(COEFFS)
    close_loop(step, lambda k: 8.0, 40)
    held = step.integral
    soi, level, message = step.step(40, {"ca50_ref": 8.0, "phi_ng": 0.4, "phi_di": 0.4,
                                         "ca50": math.nan})
    assert step.integral == held and level == "warn" and "integral held" in message
    assert soi == pytest.approx(-5.0 - held, abs=0.051) and math.isnan(step.error)


def test_no_wind_up_at_the_soi_limit():
    step = PiStep(COEFFS, SoiActuator(soi_min=-10.0, soi_max=5.0))
    # reference 0 CAD would need SOI -13: beyond soi_min; then a reachable 8 CAD
    sois, y = close_loop(step, lambda k: 0.0 if k < 100 else 8.0, 130)
    assert np.all(sois >= -10.0) and sois[99] == -10.0
    assert abs(step.integral) < 10.0
    assert y == pytest.approx(8.0, abs=0.06)


@pytest.mark.parametrize("kp, ki", [(-0.1, 0.5), (0.2, math.nan)])
def test_bad_gains_are_refused(kp, ki):
    with pytest.raises(ValueError, match="gains"):
        PiStep(COEFFS, kp=kp, ki=ki)


def test_table_a_case_1_in_the_loop():
    case = load_case(HERE / "cases" / "pi_case1.yaml")
    tr = run_loop(case, "pi").traces
    assert np.array_equal(tr["soi"], tr["soi_pi"])
    assert np.isfinite(tr["soi_adaptive"]).all() and np.isfinite(tr["pi_integral"]).all()
    fired_ = np.isfinite(tr["ca50"])
    for t_end in (5.0, 10.0):
        window = fired_ & (tr["time"] > t_end - 1.0) & (tr["time"] <= t_end)
        err = (tr["ca50"] - tr["ca50_ref"])[window]
        assert window.sum() > 5 and np.all(np.abs(err) <= 0.1), err


def dualfuel(*args, timeout=600):
    proc = subprocess.run([str(BIN / "dualfuel"), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


@pytest.fixture(scope="module")
def graph_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pi_graph")
    case = load_case(HERE / "cases" / "pi_case1.yaml")
    case = dataclasses.replace(case, duration=1.5, controllers=("pi",),
                               changes=(dataclasses.replace(case.changes[0], at=0.75),))
    path = materialise(case, tmp).path
    dualfuel("run", path, "--out", tmp / "one")
    dualfuel("run", path, "--out", tmp / "processes", "--processes")
    return case, tmp


def test_dualfuel_run_in_one_process_and_in_processes(graph_runs):
    from dualfuel_ros.ros.bag import read_bag
    from dualfuel_ros.ros.run import traces_from_bag
    case, tmp = graph_runs
    traces = {}
    for how in ("one", "processes"):
        bag = tmp / how / "bag" / "pi"
        data = read_bag(bag)
        assert {"/control/pi/soi", "/control/pi/integral", "/engine/soi_cmd"} <= set(data)
        assert not any(t.startswith("/control/adaptive") for t in data)  # pi alone
        tr = traces_from_bag(bag)
        assert len(tr["time"]) == 15 and np.array_equal(tr["soi"], tr["soi_pi"])  # pi drives
        traces[how] = tr
    loop = run_loop(case, "pi").traces
    for key in loop:
        assert np.array_equal(traces["one"][key], traces["processes"][key], equal_nan=True), key
        assert np.array_equal(traces["one"][key], loop[key], equal_nan=True), key
    metrics = json.loads((tmp / "one" / "metrics.json").read_text())
    assert list(metrics["runs"]) == ["pi"] and metrics["runs"]["pi"]["fired_cycles"] == 13
    assert (tmp / "one" / "fig7_pi_case1.png").read_bytes()[:4] == b"\x89PNG"
    log = (tmp / "processes" / "logs" / "pi_pi_controller.log")
    assert log.exists()


def test_dualfuel_sweep(tmp_path):
    doc = yaml.safe_load((HERE / "cases" / "pi_sweep.yaml").read_text())
    doc.update(duration=1.5, scenarios=1, variants=doc["variants"][:2])
    path = tmp_path / "pi_sweep.yaml"
    path.write_text(yaml.safe_dump(doc))
    dualfuel("sweep", path, "--out", tmp_path / "out", "--workers", "1")
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["controller"] for r in rows} == {"pi"} and all(r["error"] == "" for r in rows)
    assert len(rows) == 2  # two scenarios, one operating condition in 1.5 s
    assert all(abs(float(r["steady_state_error"])) < 0.5 for r in rows)
    assert "pi" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.parametrize("args, message", [
    (["-p", "controller:=nope"], "must be one of adaptive, feedforward, combined, pi"),
    (["-p", "controller:=pi", "-p", "kp:=-1.0"], "kp"),
])
def test_the_generic_executable_refuses_a_bad_configuration(args, message):
    proc = subprocess.run([str(BIN / "controller"), "--ros-args", *args], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
