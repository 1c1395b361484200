"""The loop without DDS (sim/loop.py) against `dualfuel run`: bit-identical traces.

Scenarios are sampled from a Monte Carlo sweep (random operating points, transitions, sensor
errors, variability, plant seeds) plus the sensor-dropout fault case, which exercises the
adaptive controller's hand-over to the feedforward SOI (and, with the combined controller
driving, its lost-feedback path), each with every controller of the sweep (the combined one
too) driving and in shadow mode, and the CA50 from the combustion analyzer (ca50_source:
analyzer) on one and on six cylinders, its estimates included."""

import numpy as np
import pytest
import yaml

from dualfuel_ros.cases import CONTROLLERS, load_case, materialise
from dualfuel_ros.control import registry
from dualfuel_ros.control.steps import ControllerStep
from dualfuel_ros.sim.loop import ANALYZER_TRACES, order_steps, run_loop
from dualfuel_ros.resources import config_path
from dualfuel_ros.sweep.files import parse_sweep, scenario_case, scenarios

SAMPLED = {
    "name": "sampled", "cases": ["case1"], "controllers": "all", "duration": 3.0, "seed": 7,
    "scenarios": 2,
    "variants": [{
        "name": "random",
        "operating_point": {"speed": {"uniform": [1200, 1500]}, "p_im_gauge": {"uniform": [1.9, 3.3]},
                            "t_im": {"uniform": [330, 365]}, "phi_di": {"uniform": [0.2, 0.5]},
                            "phi_ng": {"uniform": [0.2, 0.7]}, "egr": {"uniform": [0.0, 0.5]}},
        "transitions": {"count": 2, "ramp": {"uniform": [0.0, 0.5]},
                        "set": {"speed": {"uniform": [1200, 1500]}, "ca50_ref": {"uniform": [6, 10]},
                                "egr": {"uniform": [0.0, 0.5]}}},
        "sensors": {"p_ivc": {"bias": {"normal": [0.0, 0.05]}, "noise": 0.01},
                    "t_ivc": {"bias": {"uniform": [-5, 5]}}, "ca50": {"noise": {"uniform": [0, 0.5]}}},
        "plant": {"ignition_variability": {"uniform": [0, 0.05]}, "seed": "random"}}],
}


def sampled_cases(tmp_path):
    sweep = parse_sweep(SAMPLED, str(tmp_path / "sampled.yaml"))
    cases = [scenario_case(s) for s in scenarios(sweep)]
    import dataclasses
    drive = load_case(config_path("cases", "drive_cycle.yaml"))
    # the cycle's first three changes (long ramps from 800 rpm, the last one cut by the end),
    # each 7 s earlier: the same transients in 11 s instead of 18
    drive = dataclasses.replace(drive, duration=11.0, changes=tuple(
        dataclasses.replace(c, at=round(c.at - 7.0, 6)) for c in drive.changes if c.at < 17.0))
    six = load_case(config_path("cases", "six_cylinder", "case1.yaml"))
    six = dataclasses.replace(six, duration=1.5, changes=(), seed=3)
    dropout = load_case(config_path("cases", "faults", "sensor_dropout.yaml"))
    dropout_combined = dataclasses.replace(dropout, name="sensor_dropout_combined",
                                           controllers=("combined", "adaptive"))
    analyzer = load_case(config_path("cases", "analyzer", "case1.yaml"))
    analyzer = dataclasses.replace(analyzer, duration=2.0, changes=tuple(
        dataclasses.replace(c, at=1.0) for c in analyzer.changes))
    six_analyzer = load_case(config_path("cases", "six_cylinder", "analyzer_balancing.yaml"))
    six_analyzer = dataclasses.replace(six_analyzer, duration=1.2, changes=())
    return cases + [dropout, dropout_combined, drive, six, analyzer, six_analyzer]


def _run_graph(case, out):
    """The graph runs of ``dualfuel run`` on the case file as written: the file read back, one
    lockstep graph per controller, in this process (run_case's runs without its metrics and
    figure, which no trace depends on; the command's own path from a file, for another
    process, is test_qos_namespaces' two-namespace test)."""
    from dualfuel_ros.ros.graph import run_graph
    written = materialise(load_case(materialise(case, out).path), out)   # as run_case does
    for controller in written.controllers:
        run_graph(written, controller, out / "bag" / controller, log_dir=out / "logs")


@pytest.mark.graph
def test_loop_and_dualfuel_run_give_identical_traces(tmp_path):
    from dualfuel_ros.ros.run import traces_from_bag
    cases = sampled_cases(tmp_path)
    sampled = cases[:2]   # the Monte Carlo draws really differ
    assert len({(c.initial["speed"], c.seed) for c in sampled}) == len(sampled)
    assert all("combined" in c.controllers for c in sampled)
    for case in cases:
        out = tmp_path / case.name
        _run_graph(case, out)
        for controller in case.controllers:
            graph = traces_from_bag(out / "bag" / controller, cylinders=case.cylinders)
            loop = run_loop(case, controller).traces
            assert np.array_equal(graph["time"], loop["time"]) and len(loop["time"]) > 10
            pairs = [(graph, loop)] if case.cylinders == 1 else \
                [(graph["cylinders"][c], loop["cylinders"][c]) for c in range(1, case.cylinders + 1)]
            for g, lp in pairs:
                keys = ["ca50", "soi", "soi_applied", "soi_adaptive", "soi_feedforward",
                        "soi_combined", "offset"]
                if case.ca50_source == "analyzer":
                    keys += ["ca50_measured", *ANALYZER_TRACES]
                for key in keys:
                    assert np.array_equal(g[key], lp[key], equal_nan=True), (case.name, controller, key)
                assert np.isfinite(lp["ca50"][2:]).all()


@pytest.mark.loop
def test_the_loop_notices_a_different_plant():
    """The comparison above can fail: another seed gives another CA50 trace."""
    import dataclasses
    case = load_case(config_path("cases", "noise.yaml"))
    case = dataclasses.replace(case, duration=1.0)
    a = run_loop(case, "adaptive").traces
    b = run_loop(dataclasses.replace(case, seed=case.seed + 1), "adaptive").traces
    assert not np.array_equal(a["ca50"], b["ca50"], equal_nan=True)


@pytest.mark.unit
def test_every_case_controller_has_a_registered_step():
    from dualfuel_ros.model.coefficients import load_coefficients
    coeffs = load_coefficients(config_path("params", "model_calibrated.yaml"))
    for name in CONTROLLERS:
        step = registry.get(name).make_step(coeffs)
        assert isinstance(step, ControllerStep) and step.OUTPUT == f"soi_{name}", name
    assert set(CONTROLLERS) <= set(registry.names())
    with pytest.raises(ValueError, match="not registered"):
        registry.get("nonexistent")


@pytest.mark.unit
def test_controllers_run_in_the_order_their_inputs_allow():
    from dualfuel_ros.model.coefficients import load_coefficients
    from dualfuel_ros.sim.loop import make_steps
    coeffs = load_coefficients(config_path("params", "model_calibrated.yaml"))
    steps = make_steps(["adaptive", "feedforward"], coeffs)
    assert [n for n, _ in order_steps(steps)] == ["feedforward", "adaptive"]

    class Waits(ControllerStep):
        OUTPUT = "soi_waits"
        INPUTS = ("ca50_ref", "soi_other")

    class Other(ControllerStep):
        OUTPUT = "soi_other"
        INPUTS = ("soi_waits",)

    with pytest.raises(ValueError, match="wait for each other"):
        order_steps({"a": Waits(coeffs), "b": Other(coeffs)})


@pytest.mark.loop
def test_the_loop_runs_the_analyzer_as_the_ca50_source():
    """ca50_source: analyzer: the controllers read the analysed CA50 (close to the true one, not
    the plant's sensor), and the analyzer's estimates are traced per cycle."""
    import dataclasses
    case = load_case(config_path("cases", "analyzer", "case1.yaml"))
    case = dataclasses.replace(case, duration=1.0, changes=())
    tr = run_loop(case, "adaptive").traces
    fired = np.isfinite(tr["ca50"])
    assert fired.sum() == 8
    np.testing.assert_array_equal(tr["ca50_measured"][fired], tr["analysed_ca50"][fired])
    assert np.all(np.abs(tr["analysed_ca50"] - tr["ca50"])[fired] < 0.3)
    assert np.all(tr["analysed_ca50"][fired] != tr["ca50"][fired])
    assert abs(tr["tdc_offset_estimate"][-1] - 0.3) < 0.1  # the sensor's default TDC error
    assert abs(tr["compression_ratio_estimate"][-1] - 17.0) < 0.25
    sensor = run_loop(dataclasses.replace(case, ca50_source="sensor"), "adaptive").traces
    assert "analysed_ca50" not in sensor


@pytest.mark.graph
def test_limit_supervisor_on_the_analyzer_gives_identical_traces(tmp_path):
    """ca50_source: analyzer with limits: the supervisor reads the analyzer's p_max, dp_max,
    ringing intensity and CA50 (the graph's limit_source: analyzer) in the loop too; it acts
    (the bound is set) and loop and graph agree bit for bit, for a controller that reads CA50
    itself (adaptive) and one whose CA50 input only the supervisor adds (feedforward)."""
    import dataclasses
    from dualfuel_ros.ros.run import traces_from_bag
    case = load_case(config_path("cases", "analyzer", "case1.yaml"))
    case = dataclasses.replace(case, name="analyzer_limits", duration=2.0, changes=(),
                               controllers=("adaptive", "feedforward"), shadow=False,
                               limits={"p_max": 170.0, "dp_max": 15.0, "ringing_intensity": 5.0})
    _run_graph(case, tmp_path)
    for controller in case.controllers:
        graph = traces_from_bag(tmp_path / "bag" / controller)
        loop = run_loop(case, controller).traces
        assert np.isfinite(loop["ca50_limit"]).sum() > 5          # the supervisor acted
        assert not np.array_equal(loop["analysed_p_max"], loop["p_max"], equal_nan=True)
        for key in ("ca50_limit", "soi", "ca50", "ca50_measured", "p_max", "analysed_p_max",
                    "analysed_dp_max", "analysed_ringing_intensity"):
            assert np.array_equal(graph[key], loop[key], equal_nan=True), (controller, key)


def _previous_egr_case(tmp_path, cylinders=1):
    """case1 (six_cylinder/case1 with ``cylinders`` 6), short, with an EGR step (the estimates
    move) and ``egr_estimate: previous_cycle``."""
    import dataclasses
    from dualfuel_ros.cases import Change
    name = "case1.yaml" if cylinders == 1 else "six_cylinder/case1.yaml"
    case = load_case(config_path("cases", *name.split("/")))
    return dataclasses.replace(case, name=f"previous_egr_{cylinders}", duration=1.5 if cylinders == 1 else 1.0,
                               changes=(Change(0.6, 0.0, {"egr": 0.4}),), egr_estimate="previous_cycle",
                               controllers=("feedforward", "combined"), shadow=True)


@pytest.mark.loop
def test_previous_cycle_egr_estimate_is_the_estimate_of_the_cycle_before():
    """egr_estimate: previous_cycle: cycle k's feedforward SOI is Eqn 71 with the estimate made
    from cycle k-1's O2 readings (cycle 0: the estimator's initial 0.0), recomputed here by a
    fresh step from the loop's traces; the default (this_cycle) reads cycle k's, and the paper's
    path is unchanged by the key's existence (its default run equals a run with the key set
    to this_cycle)."""
    import dataclasses
    from dualfuel_ros.sim.loop import case_coefficients, make_steps
    base = load_case(config_path("cases", "case1.yaml"))
    base = dataclasses.replace(base, duration=2.0)
    for mode in ("this_cycle", "previous_cycle"):
        tr = run_loop(dataclasses.replace(base, egr_estimate=mode), "feedforward").traces
        step = make_steps(["feedforward"], case_coefficients(base, ["feedforward"]))["feedforward"]
        est = tr["egr_estimate"]
        egr = est if mode == "this_cycle" else np.concatenate([[0.0], est[:-1]])
        soi = [step.step(k, {n: float(tr[n][k]) if n != "egr" else float(egr[k])
                             for n in step.INPUTS})[0] for k in range(len(est))]
        assert np.array_equal(soi, tr["soi_feedforward"]), mode
        assert len(set(np.round(est[3:], 3))) > 3   # the estimates move from cycle to cycle
    default = run_loop(base, "feedforward").traces
    this = run_loop(dataclasses.replace(base, egr_estimate="this_cycle"), "feedforward").traces
    prev = run_loop(dataclasses.replace(base, egr_estimate="previous_cycle"), "feedforward").traces
    assert all(np.array_equal(default[k], this[k], equal_nan=True) for k in default if k != "cylinders")
    assert not np.array_equal(default["soi"], prev["soi"])   # the key acts


@pytest.mark.graph
def test_previous_cycle_egr_estimate_gives_identical_traces_in_graph_processes_and_loop(tmp_path):
    """egr_estimate: previous_cycle (the plant's O2 sensors after the booking, the controllers'
    egr input lagged one cycle): one-process lockstep, --processes and the loop agree bit for bit,
    on one cylinder (feedforward driving, combined in shadow) and on six (in one process)."""
    from dualfuel_ros.ros.graph import run_graph
    from dualfuel_ros.ros.run import traces_from_bag
    one = _previous_egr_case(tmp_path)
    _run_graph(one, tmp_path / "one")
    written = materialise(one, tmp_path / "many")
    assert written.egr_estimate == "previous_cycle"
    run_graph(written, "feedforward", tmp_path / "many" / "bag", processes=True,
              log_dir=tmp_path / "many" / "logs")
    keys = ("ca50", "soi", "soi_feedforward", "soi_combined", "egr_estimate")
    for controller in one.controllers:
        graph = traces_from_bag(tmp_path / "one" / "bag" / controller)
        loop = run_loop(one, controller).traces
        assert len(loop["soi"]) == 15
        for key in keys:
            assert np.array_equal(graph[key], loop[key], equal_nan=True), (controller, key)
    many = traces_from_bag(tmp_path / "many" / "bag")
    loop = run_loop(one, "feedforward").traces
    for key in keys:
        assert np.array_equal(many[key], loop[key], equal_nan=True), key
    six = _previous_egr_case(tmp_path, cylinders=6)
    six = type(six)(**{**six.__dict__, "controllers": ("feedforward",), "shadow": False})
    _run_graph(six, tmp_path / "six")
    graph = traces_from_bag(tmp_path / "six" / "bag" / "feedforward", cylinders=6)
    loop = run_loop(six, "feedforward").traces
    for c in range(1, 7):
        for key in ("ca50", "soi"):
            assert np.array_equal(graph["cylinders"][c][key], loop["cylinders"][c][key], equal_nan=True), (c, key)


@pytest.mark.unit
def test_egr_estimate_key_is_checked(tmp_path):
    """A bad egr_estimate is one clear line (CaseError, exit status 2 in the CLI); a good one
    survives the case's YAML round trip and reaches the plant's and controllers' parameters."""
    import dataclasses
    from dualfuel_ros.cases import CaseError, parse_case
    from dualfuel_ros.ros.graph import node_parameters
    doc = yaml.safe_load(open(config_path("cases", "case1.yaml")))
    with pytest.raises(CaseError, match=r"egr_estimate='last_cycle': must be one of this_cycle, previous_cycle"):
        parse_case({**doc, "egr_estimate": "last_cycle"}, "x.yaml")
    case = parse_case({**doc, "egr_estimate": "previous_cycle"}, "x.yaml")
    assert materialise(case, tmp_path).egr_estimate == "previous_cycle"
    assert node_parameters(case, "feedforward", "feedforward_controller")["egr_estimate"] == "previous_cycle"
    assert node_parameters(case, "feedforward", "plant")["o2_after_soi"] is True
    default = dataclasses.replace(case, egr_estimate="this_cycle")
    assert "o2_after_soi" not in node_parameters(default, "feedforward", "plant")
    assert "egr_estimate" not in node_parameters(default, "feedforward", "feedforward_controller")
