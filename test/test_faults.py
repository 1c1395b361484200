"""Fault-injection cases: each fault's defined response, reported in its controller's health
(what /diagnostics carries), recovery when it ends, and CA50 inside a stated band of the
reference meanwhile.

The responses are checked through the loop without DDS (loop tier; bit for bit the graph, see
test_loop.py, whose equivalence test includes the sensor-dropout case); the graph test checks
what only the graph shows: the plant node reporting lost SOI commands on /diagnostics."""

import dataclasses

import numpy as np
import pytest

from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.resources import config_path

from loop_helpers import fault_case, run_case_loop


def run_fault(name):
    """The fault case through the loop: traces and every controller's health messages."""
    case = fault_case(name)
    res = run_case_loop(case)[case.controllers[0]]
    return res.traces, res.diagnostics()


def window(tr, start, end):
    return (tr["time"] >= start - 1e-9) & (tr["time"] < end - 1e-9)


@pytest.mark.loop
def test_ca50_sensor_dropout_hands_over_to_feedforward_without_a_bump():
    tr, diags = run_fault("sensor_dropout")
    e = tr["ca50"] - tr["ca50_ref"]
    during = window(tr, 3.0, 5.0)
    assert np.all(np.isnan(tr["ca50_measured"][during]))
    assert np.max(np.abs(e[during])) <= 1.5           # stated band: the feedforward controller's
    steps = np.abs(np.diff(tr["soi"][window(tr, 2.9, 5.0)]))
    assert steps.max() <= 0.25                         # bumpless: the offset decays, no jump
    assert any("feedback lost" in d and "feedforward SOI" in d for d in diags)
    assert any("feedback returned" in d for d in diags)
    assert np.max(np.abs(e[window(tr, 5.3, 6.0)])) <= 0.1  # adaptive control again


@pytest.mark.loop
def test_nan_burst_on_ivc_sensors_is_rejected_and_last_good_values_held():
    tr, diags = run_fault("nan_burst")
    before, during = window(tr, 2.5, 3.0), window(tr, 3.0, 3.4)
    assert np.all(tr["soi"][during] == tr["soi"][before][-1])
    e = tr["ca50"] - tr["ca50_ref"]
    assert np.max(np.abs(e[during] - e[before][-1])) <= 0.05
    assert any("p_ivc=nan" in d and "holding" in d for d in diags)
    assert any("t_ivc=inf" in d for d in diags)
    assert diags[-1] == "controlling" or any(d == "controlling" for d in diags[-5:])


@pytest.mark.loop
def test_stuck_ivc_temperature_sensor_keeps_feedforward_in_band():
    tr, _ = run_fault("stuck_sensor")
    during = window(tr, 3.0, 6.0)
    assert np.ptp(tr["t_ivc"][during]) == 0.0  # stuck
    e = tr["ca50"] - tr["ca50_ref"]
    assert np.max(np.abs(e[during])) <= 1.5


@pytest.mark.loop
def test_biased_o2_sensor_shifts_the_egr_estimate_and_recovers():
    tr, _ = run_fault("biased_o2")
    during, before = window(tr, 3.5, 6.0), window(tr, 2.0, 3.0)
    err = tr["egr_estimate"] - tr["egr"]
    assert np.max(np.abs(err[before])) < 0.005
    assert np.min(np.abs(err[during])) > 0.01   # the bias moves Eqn 69's estimate
    e = tr["ca50"] - tr["ca50_ref"]
    assert np.max(np.abs(e[during])) <= 1.5


@pytest.mark.loop
def test_soi_command_loss_holds_the_previous_soi_without_wind_up():
    tr, _ = run_fault("soi_command_loss")
    during = window(tr, 3.0, 3.5)
    held = tr["soi_applied"][window(tr, 2.9, 3.0)][-1]
    assert np.all(tr["soi_applied"][during] == held)
    assert not np.all(tr["soi"][during] == held)  # the controller did command another SOI
    e = tr["ca50"] - tr["ca50_ref"]
    assert np.max(np.abs(e[during])) <= 1.1            # the held SOI: the 1-CAD reference step is missed
    after = window(tr, 3.5, 6.0)
    assert np.max(e[after]) <= 0.15                     # no wind-up overshoot when commands return
    assert np.max(np.abs(e[window(tr, 3.7, 6.0)])) <= 0.1


@pytest.mark.graph
def test_the_plant_node_reports_lost_soi_commands_on_diagnostics(tmp_path):
    """The plant node's side of the SOI-command loss (the loop has no /diagnostics): the held
    SOI on /engine/soi_applied and the loss named by /plant (case shortened to 4 s)."""
    from graph_helpers import run_case_graph
    case = dataclasses.replace(fault_case("soi_command_loss"), duration=4.0)
    run, tr, _ = run_case_graph(case, tmp_path / "loss")   # dualfuel run's graph, no figure
    bag = run.bag
    held = tr["soi_applied"][window(tr, 2.9, 3.0)][-1]
    assert np.all(tr["soi_applied"][window(tr, 3.0, 3.5)] == held)
    diags = [s.message for _, m in read_bag(bag, {T.DIAGNOSTICS}).get(T.DIAGNOSTICS, [])
             for s in m.status if s.name == "/plant"]
    assert any("SOI command lost" in d for d in diags), diags


@pytest.mark.unit
@pytest.mark.parametrize("text, match", [
    ("faults: [{type: melt, sensor: ca50, start: 1, end: 2}]", "faults\\[0\\].type='melt'"),
    ("faults: [{type: nan, sensor: lambda, start: 1, end: 2}]", "faults\\[0\\].sensor='lambda'"),
    ("faults: [{type: nan, sensor: ca50, start: 2, end: 1}]", "faults\\[0\\].end=1.0: must be after start"),
    ("faults: [{type: bias, sensor: ca50, start: 1, end: 2}]", "faults\\[0\\].value=None: missing"),
])
def test_bad_fault_entries_are_refused(tmp_path, text, match):
    from dualfuel_ros.cases import CaseError, load_case
    src = config_path("cases", "case1.yaml").read_text().replace("changes:", text + "\nchanges:")
    path = tmp_path / "bad.yaml"
    path.write_text(src)
    with pytest.raises(CaseError, match=match):
        load_case(path)


@pytest.mark.loop
def test_soak_drive_stays_finite_and_bounded():
    """The first minute of the soak drive (random ramps of every input), adaptive control."""
    from dualfuel_ros.cases import load_case
    case = load_case(config_path("cases", "soak.yaml"))
    short = dataclasses.replace(case, duration=60.0, controllers=("adaptive",), shadow=False,
                                changes=tuple(ch for ch in case.changes if ch.at + ch.ramp < 59.0))
    m = run_case_loop(short)["adaptive"].metrics
    assert m["nonfinite_ca50_fired"] == 0
    assert -25.0 <= m["soi_min"] <= m["soi_max"] <= 5.0
    for cond in m["conditions"]:
        sse = cond["steady_state_error"]
        assert sse is None or max(abs(sse["min"]), abs(sse["max"])) <= 0.1
