"""The combined controller on whole cases: a reference-and-fuelling step, shadow mode, the noise
test, lost CA50 feedback and an implausible input, through the loop without DDS (bit for bit
the graph: test_loop.py's equivalence test runs the combined controller driving and in shadow,
and with lost feedback; its health messages are what its node publishes on /diagnostics)."""

import dataclasses

import numpy as np
import pytest
import yaml

from dualfuel_ros.cases import load_case, parse_case
from dualfuel_ros.sim.metrics import run_metrics
from dualfuel_ros.resources import config_path

from graph_helpers import write_case
from loop_helpers import run_case_loop

pytestmark = pytest.mark.loop


@pytest.fixture(scope="module")
def step_run(tmp_path_factory):
    """Reference 8 -> 9 CAD and phi_NG 0.4 -> 0.5 at 2 s; combined driving, then adaptive
    driving with the combined controller in shadow mode. Ideal sensors: the paper's step
    targets (as case1-6 pin them); with the default sensors (issue 19) the input noise passes
    through Eqn 71 and the start-up condition's steady-state error reaches -0.150 CAD on
    issue 21's plant (ideal: -0.036 ... +0.055); default noise is tested in
    test_realistic_inputs.py and the default-sensor test below."""
    out = tmp_path_factory.mktemp("combined_step")
    path = write_case(out / "step.yaml", duration=4.0, change_at=2.0,
                      change={"ca50_ref": 9.0, "phi_ng": 0.5}, controllers=("combined", "adaptive"))
    doc = yaml.safe_load(path.read_text())
    doc.setdefault("plant", {})["sensors"] = "ideal"
    return run_case_loop(parse_case(doc, str(path)))


def test_combined_meets_its_step_targets_on_the_true_ca50(step_run):
    m = step_run["combined"].metrics
    assert m["fired_cycles"] == m["cycles"] - 2
    for cond in m["conditions"]:
        sse = cond["steady_state_error"]
        assert -0.1 <= sse["min"] <= sse["max"] <= 0.1
        assert cond["overshoot"] <= 0.5
    assert m["conditions"][1]["settling_cycles"] <= 5  # a step: no ramp cycles to discount
    tr = step_run["combined"].traces
    assert np.array_equal(tr["soi"], tr["soi_combined"])  # it drives the injector
    assert np.all(np.isfinite(tr["offset"])) and np.all(np.abs(tr["offset"]) < 1.0)


def test_combined_in_shadow_mode_learns_from_the_applied_soi(step_run):
    tr = step_run["adaptive"].traces
    assert np.array_equal(tr["soi"], tr["soi_adaptive"])
    shadow = tr["soi_combined"]
    assert np.all(np.isfinite(shadow[2:])) and not np.array_equal(shadow[2:], tr["soi"][2:])
    # both aim at the same reference on the same engine: once settled they command nearly the
    # same SOI, which the shadow law can only do if it learned from the SOI actually applied
    late = tr["time"] > 3.0
    assert np.max(np.abs(shadow[late] - tr["soi"][late])) <= 0.3


def test_noise_test_on_the_combined_controller():
    """Fig. 8's noise (SD 0.5 CAD on the measured CA50): the combined controller's true CA50
    error has an SD at most 0.25 CAD and a mean within 0.1 CAD (from 1 s on)."""
    case = load_case(config_path("cases", "noise.yaml"))
    case = dataclasses.replace(case, duration=6.0, controllers=("combined",), shadow=False)
    tr = run_case_loop(case)["combined"].traces
    ok = np.isfinite(tr["ca50"]) & (tr["time"] >= 1.0)
    e = (tr["ca50"] - tr["ca50_ref"])[ok]
    measured = (tr["ca50_measured"] - tr["ca50"])[ok]
    assert 0.35 < np.std(measured) < 0.65  # the noise really is there
    assert np.std(e) <= 0.25 and abs(np.mean(e)) <= 0.1
    assert np.std(e) < 0.5 * np.std(measured)  # the paper's law passes all of it (K = 1)


def test_lost_feedback_leaves_the_feedforward_in_charge_and_bad_inputs_are_held(tmp_path):
    """CA50 NaN for 1 s: the offset is held and CA50 stays on the reference; a NaN T_IVC burst
    is rejected and held; both reported on /diagnostics."""
    doc = yaml.safe_load(write_case(tmp_path / "lost.yaml", duration=4.0, change_at=3.5,
                                    controllers=("combined",), shadow=False).read_text())
    doc["faults"] = [{"type": "nan", "sensor": "ca50", "start": 2.0, "end": 3.0},
                     {"type": "nan", "sensor": "t_ivc", "start": 1.5, "end": 1.7}]
    doc["plant"] = {"sensors": "ideal"}  # the faults alone
    case = parse_case(doc, str(tmp_path / "lost.yaml"))
    res = run_case_loop(case)["combined"]
    tr = res.traces
    during = (tr["time"] >= 2.1) & (tr["time"] < 3.0)
    assert np.all(np.isnan(tr["ca50_measured"][during]))
    offset = tr["offset"][during]
    assert np.ptp(offset[1:]) <= 1e-6  # no measurement update: held (the map at the same point)
    e = tr["ca50"] - tr["ca50_ref"]
    assert np.max(np.abs(e[during])) <= 0.1
    m = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"], np.isfinite(tr["ca50"]),
                    case)
    assert m["soi_min"] > -25.0 and np.all(np.isfinite(tr["soi"]))
    diags = res.diagnostics("soi_combined")
    assert any("feedback lost" in d and "feedforward" in d for d in diags)
    assert any("t_ivc=nan" in d and "holding" in d for d in diags)
    assert any("feedback returned" in d for d in diags)


def test_default_sensor_noise_and_a_model_input_without_any_valid_value(tmp_path):
    """A case without plant.sensors (the default sensors) whose P_IVC sensor reports NaN for the
    first 1.5 s: the measured P_IVC shows the default noise afterwards; the feedforward controller
    (in shadow) holds its SOI and reports ERROR (its node's /diagnostics level); the combined
    controller, driving, runs Eqn 71 on a nominal P_IVC and keeps closing its loop on CA50 (WARN).
    Through the loop (the health messages are what the nodes publish on /diagnostics)."""
    doc = yaml.safe_load(write_case(tmp_path / "pivc.yaml", duration=3.0, change_at=2.5,
                                    controllers=("combined", "feedforward")).read_text())
    doc["faults"] = [{"type": "nan", "sensor": "p_ivc", "start": 0.0, "end": 1.5}]
    case = parse_case(doc, str(tmp_path / "pivc.yaml"))
    assert "sensors" not in doc.get("plant", {})
    res = run_case_loop(case, controllers=("combined",))["combined"]  # the feedforward in shadow
    tr = res.traces
    after = tr["time"] >= 1.5
    assert np.all(np.isnan(tr["p_ivc"][~after]))
    assert 0.01 < np.std(tr["p_ivc"][after]) < 0.035  # the 0.02-bar default
    during = (tr["time"] > 0.3) & (tr["time"] < 1.5)
    assert np.all(tr["soi_feedforward"][during] == tr["soi_feedforward"][during][0])  # held
    assert np.ptp(tr["soi_combined"][during]) > 0.0  # not held: the loop is closed
    e = tr["ca50"] - tr["ca50_ref"]
    assert np.max(np.abs(e[(tr["time"] > 1.0) & (tr["time"] < 1.5)])) <= 0.3
    levels = {lv for o, _, lv, msg in res.messages
              if o == "soi_feedforward" and "no valid input" in msg}
    assert levels == {"error"}
    assert any("nominal p_ivc" in d for d in res.diagnostics("soi_combined"))
