"""dualfuel report: a shortened report end to end, and the paper's numbers file."""

import json
import os
import re
from pathlib import Path

import pytest

from dualfuel_ros.studies import report
from dualfuel_ros.cli import main

CASE_ROW = re.compile(r"^\| (\d) \| (adaptive|feedforward|combined) \| (.+) \|$")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["report", "--quick", "--out", str(out)]) == 0
    return out


@pytest.mark.graph  # the quick report runs its cases through the ROS graph
def test_every_figure_is_written(quick_report):
    figs = quick_report / "figures"
    names = ["fig4a_soc_parity.png", "fig4b_ca50_parity.png", "fig8_noise.png"] + \
        [f"fig7{letter}_case{i}.png" for i, letter in zip(range(1, 7), "abcdef")]
    for name in names:
        assert (figs / name).read_bytes()[:4] == b"\x89PNG", name
        assert f"figures/{name}" in (quick_report / "REPORT.md").read_text()


@pytest.mark.graph  # the quick report runs its cases through the ROS graph
def test_six_cylinder_section_has_every_controller_and_condition(quick_report):
    text = (quick_report / "REPORT.md").read_text()
    assert "## Six cylinders: cylinder-to-cylinder variation" in text
    assert (quick_report / "figures" / "six_cylinders.png").read_bytes()[:4] == b"\x89PNG"
    assert "figures/six_cylinders.png" in text
    rows = re.findall(r"^\| (adaptive|feedforward|combined) \| ([12]) \| ([0-9.]+) \| ([0-9.]+) \| (.+) \|$",
                      text, re.MULTILINE)
    assert len(rows) == 6, rows
    for controller in ("adaptive", "combined"):
        assert re.search(rf"- {controller}, condition 1: balanced after \d+ cycles", text)


@pytest.mark.graph  # the quick report runs its cases through the ROS graph
def test_analyzer_section_has_its_figures_and_tables(quick_report):
    text = (quick_report / "REPORT.md").read_text()
    for name in ("analyzer_ca50_parity.png", "analyzer_cycle.png"):
        assert (quick_report / "figures" / name).read_bytes()[:4] == b"\x89PNG", name
        assert f"figures/{name}" in text
    section = text.split("## CA50 from the cylinder-pressure trace")[1]
    rows = re.findall(r"^\| (analyzer_\w+) \| (\d+) \| (\d+) \| ([-+.\d]+) / ([.\d]+) / ([.\d]+) \|", section,
                      re.MULTILINE)
    assert [r[0] for r in rows] == ["analyzer_case1", "analyzer_case4", "analyzer_noise"]
    for name, fired, missing, mean, rms, _ in rows[:2]:
        assert int(fired) > 30 and int(missing) == 0 and abs(float(mean)) <= 0.15 and float(rms) <= 0.26
    sens = re.findall(r"^\| ([^|]+) \| ([-+.\d]+) \| ([.\d]+) \| ([.\d]+) \| (\d+) \|$", section, re.MULTILINE)
    assert len(sens) == 13
    assert f"({report.QUICK_SENSITIVITY_POINTS} operating points, no ROS)" in section
    ideal = next(r for r in sens if r[0].startswith("ideal sensor"))
    uncorrected = next(r for r in sens if "not estimated" in r[0])
    assert float(uncorrected[1]) > 0.2  # the TDC error matters, and its estimate removes it
    estimated = next(r for r in sens if "estimated from" in r[0])
    assert abs(float(estimated[1]) - float(ideal[1])) < 0.05


@pytest.mark.graph  # the quick report runs its cases through the ROS graph
def test_every_table_cell_is_filled_from_a_measured_run(quick_report):
    text = (quick_report / "REPORT.md").read_text()
    rows = [CASE_ROW.match(line) for line in text.splitlines()]
    rows = [r for r in rows if r]
    assert len(rows) == 6 * 2 * 3  # six cases, two conditions, three controllers
    for r in rows:
        cells = [c.strip() for c in r.group(3).split("|")]
        assert len(cells) == 4
        for cell in cells:
            ours = cell.split(" / ")[0]
            assert ours and ours != "n/a" and not ours.startswith("n/a"), r.group(0)
            assert re.search(r"\d", ours) or ours == "not settled", r.group(0)
    # the cells are the runs' metrics, not typed-in numbers
    metrics = json.loads((quick_report / "case1" / "metrics.json").read_text())
    sse = metrics["runs"]["adaptive"]["conditions"][0]["steady_state_error"]
    first = next(r for r in rows if r.group(1) == "1" and r.group(2) == "adaptive")
    assert f"{sse['min']:+.3f} .. {sse['max']:+.3f}" in first.group(3)
    for case in report.CASES + ("noise",):
        assert (quick_report / case / "bag" / "adaptive" / "metadata.yaml").is_file()
    noise = re.search(r"\| SD of the actual CA50 error \(all fired cycles\) \| ([\d.]+) CAD \| 0.8512 CAD \|", text)
    assert noise and 0.2 < float(noise.group(1)) < 1.5
    assert "## Expected outcome on our plant" in text and "(shortened runs" in text


@pytest.mark.unit
def test_paper_numbers_each_appear_in_their_sentence():
    entries = report.load_paper_results()
    assert len(entries) > 40
    for e in entries:
        values = e["value"] if isinstance(e["value"], list) else [e["value"]]
        for v in values:
            text = f"{abs(v):g}"
            variants = {text, f"{abs(v):.3f}", f"{abs(v):.2f}", f"{abs(v):.1f}", f"{abs(v):.4f}"}
            assert any(t in e["sentence"] for t in variants), (e["case"], e["metric"], v)
        assert e["controller"] in ("adaptive", "feedforward")
        assert e["metric"] in ("settling_cycles", "overshoot", "steady_state_error", "transient_min",
                               "transient_max", "error_sd", "error_max")


@pytest.mark.unit
def test_paper_sentences_are_quoted_verbatim():
    """Each sentence of config/paper/results.yaml is in the paper's text, which the repository
    does not ship: point DUALFUEL_PAPER at a Markdown or text copy of the paper to run this."""
    paper = Path(os.environ.get("DUALFUEL_PAPER", ""))
    if not os.environ.get("DUALFUEL_PAPER") or not paper.is_file():
        pytest.skip("the paper's text is not available: set DUALFUEL_PAPER to a text copy of it")
    text = paper.read_text()
    for e in report.load_paper_results():
        assert e["sentence"] in text, e["sentence"]


@pytest.mark.slow
def test_bench_runs_and_reports_every_quantity(tmp_path, capfd):
    """dualfuel bench is a benchmark, not a test: only that it measures and reports everything
    (``dualfuel bench --quick`` as a user runs it; the smoke run in test_bench_smoke.py checks
    the same keys on a tiny run in the default tiers)."""
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--realtime-cycles", "15", "--out", str(out)]) == 0
    text = capfd.readouterr().out
    results = json.loads(out.read_text())
    for key in ("plant_single", "plant_vectorised_256", "loop_without_ros", "graph_inprocess_events",
                "graph_inprocess_single", "graph_processes", "realtime_1500", "calibration_data_s",
                "six_cylinder_lockstep", "six_cylinder_realtime_1500", "six_cylinder_realtime_2400",
                "sweep_scaling"):
        assert key in results
    assert results["realtime_1500"]["cycles"] == 15
    assert "SOI delay p50 / p99 / max" in text and "ratio to no ROS" in text
    assert "six cylinders, real time 2400 rpm" in text and results["six_cylinder_realtime_2400"]["cycles"] == 20
    assert results["sweep_scaling"]["workers_2_per_s"] > 0 and "1 / 2 workers" in text
