"""Six cylinders: per-cylinder topics and controllers, in-process = multi-process and real time
per firing through the ROS graph (graph tier); balancing through the loop without DDS (loop
tier, bit for bit the graph: test_loop.py's equivalence test has a six-cylinder case)."""

import numpy as np
import pytest
import yaml

from dualfuel_ros.cases import load_case
from dualfuel_ros.nodes import topics as T
from dualfuel_ros.ros.graph import graph_nodes, run_graph
from dualfuel_ros.ros.bag import read_bag
from dualfuel_ros.ros.run import traces_from_bag
from dualfuel_ros.sim.loop import run_loop

from graph_helpers import run_case_graph, write_case
from loop_helpers import run_case_loop


def six(path, **kwargs):
    """A test case with six cylinders and the default deviations."""
    write_case(path, **kwargs)
    doc = yaml.safe_load(path.read_text())
    doc.update(cylinders=6, cylinder_variation={"seed": 0})
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def topics_run(tmp_path_factory):
    """Adaptive driving, feedforward in shadow mode, 1 s (10 cycles) through the graph: the
    adaptive run of ``dualfuel run`` on the case (the only one the tests read; run_case's second
    run, feedforward driving, and its figure are other graphs' and the loop's business)."""
    out = tmp_path_factory.mktemp("six")
    case = load_case(six(out / "six.yaml", duration=1.0, change_at=0.5, change={"ca50_ref": 10.0}))
    return out, run_graph(case, "adaptive", out / "result" / "bag" / "adaptive")


@pytest.fixture(scope="module")
def balanced(tmp_path_factory):
    out = tmp_path_factory.mktemp("six_loop")
    return run_case_loop(six(out / "six.yaml", duration=4.0, change_at=2.0,
                             change={"ca50_ref": 10.0}))


@pytest.mark.unit
def test_one_controller_per_cylinder_in_its_namespace(tmp_path):
    case = load_case(six(tmp_path / "names.yaml"))
    names = graph_nodes(case, "adaptive")
    assert [n for n in names if n.endswith("adaptive_controller")] == \
        [f"cyl{i}/adaptive_controller" for i in range(1, 7)]


@pytest.mark.graph
def test_every_cylinder_has_its_topics_and_engine_wide_ones_stay_at_the_root(topics_run):
    out, run = topics_run
    data = read_bag(run.bag)
    cycles = run.cycles
    assert cycles == 10 and int(run.plant_status.get("late_soi", 0) or 0) == 0
    for c in range(1, 7):
        for t in ("ca50", "ca50_measured", "soc", "imep", "p_ivc", "t_ivc", "x_r",
                  "cylinder_pressure", "soi_cmd", "soi_applied"):
            assert len(data[f"/cyl{c}/engine/{t}"]) == cycles, (c, t)
        assert len(data[f"/cyl{c}/control/adaptive/soi"]) == cycles
        assert len(data[f"/cyl{c}/control/feedforward/soi"]) == cycles
    for t in (T.CLOCK, T.SPEED, T.PHI_NG, T.PHI_DI, T.O2_AMBIENT, T.O2_INTAKE, T.O2_EXHAUST, T.EGR,
              T.EGR_ESTIMATE, T.CA50_REF):
        assert len(data[T.resolve(t)]) == cycles, t
    assert "/engine/speed" in data and "/control/ca50_ref" in data
    for t in (T.CA50, T.P_IVC, T.SOI_CMD, T.ADAPTIVE_SOI):
        assert T.resolve(t) not in data, t


@pytest.mark.loop
def test_adaptive_balances_every_cylinder_and_feedforward_shows_the_imbalance(balanced):
    ad, ff = balanced["adaptive"].metrics, balanced["feedforward"].metrics
    assert ad["cycles"] == 40 and ad["nonfinite_ca50_fired"] == 0
    for cond in ad["engine"]["conditions"]:
        assert cond["balanced_cycles"] is not None and cond["balanced_cycles"] <= 20
        assert cond["ca50_spread"] <= 0.2 and cond["max_abs_error"] <= 0.1
    for m in ad["cylinders"].values():
        for cond in m["conditions"]:
            assert -0.1 <= cond["steady_state_error"]["min"] <= cond["steady_state_error"]["max"] <= 0.1
    for cond in ff["engine"]["conditions"]:
        assert cond["ca50_spread"] > 0.5 and cond["balanced_cycles"] is None
        assert 5.0 < cond["imep_spread_pct"] < 40.0
    # different cylinders need different SOIs: the controllers found them
    tr = balanced["adaptive"].traces
    final = [tr["cylinders"][c]["soi"][-1] for c in range(1, 7)]
    assert max(final) - min(final) > 0.5


@pytest.mark.graph
def test_six_cylinder_in_process_and_multi_process_traces_are_identical(tmp_path):
    case = load_case(six(tmp_path / "same.yaml", duration=1.2, change_at=0.6, change={"egr": 0.35},
                         ramp=0.3, controllers=("adaptive",), shadow=False))
    one = run_graph(case, "adaptive", tmp_path / "one")
    many = run_graph(case, "adaptive", tmp_path / "many", processes=True, log_dir=tmp_path / "logs")
    a, b = traces_from_bag(one.bag, cylinders=6), traces_from_bag(many.bag, cylinders=6)
    assert one.cycles == many.cycles == 12
    for c in range(1, 7):
        np.testing.assert_array_equal(a["cylinders"][c]["ca50"], b["cylinders"][c]["ca50"])
        np.testing.assert_array_equal(a["cylinders"][c]["soi"], b["cylinders"][c]["soi"])
        assert np.all(np.isfinite(a["cylinders"][c]["ca50"][2:]))
    assert (tmp_path / "logs" / "adaptive_cyl3_adaptive_controller.log").is_file()


@pytest.mark.graph
@pytest.mark.serial  # paced by the wall clock: not beside another test
def test_six_cylinder_realtime_steps_once_per_firing(tmp_path):
    case = load_case(six(tmp_path / "rt.yaml", duration=1.0, change_at=0.5,
                         controllers=("feedforward",), shadow=False))
    run = run_graph(case, "feedforward", tmp_path / "rt", realtime=True)
    assert run.cycles == 10 and run.wall_seconds >= 0.9  # ten 100-ms cycles at 1200 rpm
    tr = traces_from_bag(run.bag, cylinders=6)
    for c in range(1, 7):
        assert np.all(np.isfinite(tr["cylinders"][c]["ca50"][2:]))
    late = int(run.plant_status.get("late_soi", 0))
    per_cyl = sum(int(run.plant_status.get(f"late_soi_cyl{c}", 0)) for c in range(1, 7))
    assert late == per_cyl
    if late == 0:  # every SOI in time: the cycles run after the bookings are the loop's
        loop = run_loop(case, "feedforward").traces
        for c in range(1, 7):
            for key in ("ca50", "soi", "soi_applied"):
                np.testing.assert_array_equal(tr["cylinders"][c][key], loop["cylinders"][c][key])


@pytest.mark.graph
def test_six_cylinders_in_a_namespace(tmp_path):
    """dualfuel run --namespace: the cylinders' controllers under /<ns>/cyl<i>, reading the
    graph's engine-wide topics and clock under /<ns>."""
    case = load_case(six(tmp_path / "ns.yaml", duration=1.0, change_at=0.5,
                         controllers=("adaptive",), shadow=False))
    run = run_graph(case, "adaptive", tmp_path / "bag", namespace="rig6")
    assert run.cycles == 10
    data = read_bag(run.bag)
    for c in range(1, 7):
        assert len(data[f"/rig6/cyl{c}/engine/ca50"]) == 10
        assert len(data[f"/rig6/cyl{c}/control/adaptive/soi"]) == 10
    assert len(data["/rig6/clock"]) == 10 and "/clock" not in data
    tr = traces_from_bag(run.bag, "rig6", cylinders=6)
    assert all(np.all(np.isfinite(tr["cylinders"][c]["ca50"][2:])) for c in range(1, 7))


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """The six-cylinder analyzer case, shortened to 4 s (reference step at 2 s)."""
    import dataclasses

    from dualfuel_ros.resources import config_path

    out = tmp_path_factory.mktemp("six_analyzer")
    case = load_case(config_path("cases", "six_cylinder", "analyzer_balancing.yaml"))
    case = dataclasses.replace(case, duration=4.0, changes=tuple(
        dataclasses.replace(ch, at=2.0) for ch in case.changes))
    _, tr, metrics = run_case_graph(case, out)   # dualfuel run's graph and metrics, no figure
    return case, metrics, tr, out


@pytest.mark.graph
def test_one_analyzer_per_cylinder_reads_and_publishes_its_own_cylinders_topics(analysed):
    """ca50_source: analyzer with six cylinders: one combustion_analyzer per cylinder under
    /cyl<i> reads that cylinder's measured trace and publishes its measured CA50 and results
    (the plant's CA50 sensor is silent, nothing of the analyzers at the root)."""
    case, m, tr, out = analysed
    assert [n for n in graph_nodes(case, "adaptive") if n.endswith("combustion_analyzer")] == \
        [f"cyl{i}/combustion_analyzer" for i in range(1, 7)]
    assert m["cycles"] == 40 and m["late_soi"] == 0 and m["nonfinite_ca50_fired"] == 0
    data = read_bag(out / "bag" / "adaptive")
    for c in range(1, 7):
        for t in (T.CA50_MEASURED, T.CYLINDER_PRESSURE_MEASURED, *T.ANALYZER_OUTPUTS):
            assert len(data[T.resolve(T.in_cylinder(t, c, 6))]) == 40, (c, t)
    for t in (T.CA50_MEASURED, *T.ANALYZER_OUTPUTS):
        assert T.resolve(t) not in data, t
    for c in range(1, 7):
        cyl = tr["cylinders"][c]
        fired = np.isfinite(cyl["ca50"])
        assert fired.sum() == 38 and np.all(np.isnan(cyl["ca50_measured"][:2]))
        np.testing.assert_array_equal(cyl["ca50_measured"][fired], cyl["analysed_ca50"][fired])
        # it is this cylinder's trace that was analysed: within 0.5 CAD of its own true CA50,
        # while the cylinders differ by more than that in the open-loop cycles
        assert np.all(np.abs(cyl["analysed_ca50"] - cyl["ca50"])[fired] < 0.5), c
        e = (cyl["analysed_ca50"] - cyl["ca50"])[fired]
        assert np.sqrt(np.mean(e ** 2)) <= 0.26, (c, e)
    first = [tr["cylinders"][c]["ca50"][2] for c in range(1, 7)]
    assert np.ptp(first) > 0.5


@pytest.mark.graph
def test_every_cylinders_analysed_ca50_is_unbiased(analysed):
    """The target of one cylinder on every cylinder: |mean| <= 0.15 CAD of the analysed CA50's
    error."""
    _, m, tr, _ = analysed
    for c in range(1, 7):
        cyl = tr["cylinders"][c]
        fired = np.isfinite(cyl["ca50"])
        e = (cyl["analysed_ca50"] - cyl["ca50"])[fired]
        assert abs(e.mean()) <= 0.15, (c, e.mean())


@pytest.mark.graph
def test_every_cylinders_loop_holds_the_true_ca50(analysed):
    """The adaptive loop closed on each cylinder's analysed CA50 holds its true CA50 within 0.2."""
    _, m, tr, _ = analysed
    for c in range(1, 7):
        for cond in m["cylinders"][c]["conditions"]:
            sse = cond["steady_state_error"]
            assert -0.2 <= sse["min"] <= sse["max"] <= 0.2, (c, sse)
