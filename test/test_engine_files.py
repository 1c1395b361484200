"""Engine description files (config/engines/), the case key ``engine:`` and the plant settings.

The settings map a case to the plant and to and from the plant node's parameters; the engine
file sets the plant's geometry (a compression ratio of 15 instead of 17 lowers the motored peak
pressure as slider-crank compression says) and a bad file stops with one line and exit 2.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from dualfuel_ros.cases import CaseError, case_document, load_case, materialise, parse_case
from dualfuel_ros.engine.description import (
    SOURCE_KEYS,
    EngineFileError,
    load_engine,
    shipped_engines,
)
from dualfuel_ros.engine.geometry import TABLE1
from dualfuel_ros.engine.plant import EngineConfig
from dualfuel_ros.plant_settings import PARAMETERS, PlantSettings
from dualfuel_ros.resources import config_path

BIN = Path(sys.executable).parent
TABLE1_FILE = config_path("engines", "table1.yaml")


def _case(tmp_path, **extra):
    doc = yaml.safe_load(config_path("cases", "case1.yaml").read_text())
    doc.update(duration=0.3, changes=[], **extra)
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _engine_file(tmp_path, name="engine.yaml", **changes):
    doc = yaml.safe_load(TABLE1_FILE.read_text())
    doc.update(changes)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.unit
def test_table1_file_is_the_papers_table1_and_the_default_geometry():
    engine = load_engine()
    g = engine.geometry
    assert g == TABLE1
    assert (g.bore, g.stroke, g.rod, g.compression_ratio) == (0.126, 0.166, 0.251, 17.0)
    assert (g.theta_ivc, g.theta_evo, g.theta_ivo, g.theta_evc) == (-148.5, 137.0, -363.5, 389.0)
    assert engine.firing_order == (1, 5, 3, 6, 2, 4) and engine.wall_temperature == 450.0
    assert g.displacement * 6 == pytest.approx(12.4e-3, rel=0.01)


@pytest.mark.unit
@pytest.mark.parametrize("name", shipped_engines())
def test_every_shipped_engine_loads_and_cites_a_source_for_every_value(name):
    engine = load_engine(name)
    assert engine.name == name
    doc = yaml.safe_load(config_path("engines", f"{name}.yaml").read_text())
    assert "compression_ratio" in doc  # a top-level key
    assert set(engine.sources) == {k for k in SOURCE_KEYS if k in doc}, "a value without source"


@pytest.mark.loop
def test_a_second_real_engine_runs_in_the_plant():
    assert len(shipped_engines()) >= 2
    scote = load_engine("cat_scote")
    assert scote.geometry.displacement == pytest.approx(2.44e-3, rel=0.005)  # its published 2.44 L
    engine = PlantSettings(engine="cat_scote", config=EngineConfig(engine=scote)).build()
    for _ in range(4):
        _, outs = engine.run_cycle(-8.0)
    out = outs[1]
    assert np.isfinite(out.ca50) and -5.0 < out.ca50 < 30.0 and out.imep > 1.0


@pytest.mark.unit
@pytest.mark.parametrize("changes, match", [
    ({"compresion_ratio": 15.0}, "compresion_ratio=15.0: unknown key"),
    ({"compression_ratio": 1.0}, "compression_ratio=1.0: must be above 1"),
    ({"compression_ratio": "high"}, "compression_ratio='high': must be a number"),
    ({"stroke": 0.0}, "stroke=0.0: must be above 0"),
    ({"stroke": -166.0}, "stroke=-166.0: must be above 0"),
    ({"rod": 80.0}, "rod=80.0: must be longer than the crank radius"),
    ({"firing_order": [1, 2, 3, 4, 5, 5]}, "firing_order=.*each cylinder 1-6 once"),
    ({"valve_timing": {"ivc": -148.5}}, "valve_timing.evo=None: missing"),
    ({"valve_timing": {"ivc": 10.0, "evo": 137.0}}, "valve_timing.ivc=10.0"),
    ({"wall_temperature": float("nan")}, "wall_temperature=nan"),
    ({"sources": {"colour": "red"}}, "sources.colour"),
])
def test_a_bad_engine_file_is_refused_in_one_line(tmp_path, changes, match):
    path = _engine_file(tmp_path, **changes)
    with pytest.raises(EngineFileError, match=match) as info:
        load_engine(str(path))
    assert "\n" not in str(info.value) and str(path) in str(info.value)


@pytest.mark.unit
def test_dualfuel_run_stops_on_a_bad_engine_file_with_one_line_and_exit_2(tmp_path):
    bad = _engine_file(tmp_path, compression_ratio=0.5)
    for value in (str(bad), "no_such_engine"):
        case = _case(tmp_path, engine=value)
        proc = subprocess.run([str(BIN / "dualfuel"), "run", str(case), "--out",
                               str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "engine" in lines[0], proc.stderr


@pytest.mark.graph
def test_plant_node_stops_on_a_bad_engine_parameter_with_exit_2(tmp_path):
    bad = _engine_file(tmp_path, stroke=-1.0)
    proc = subprocess.run([str(BIN / "plant"), "--ros-args", "-p", f"engine:={bad}"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "stroke=-1.0" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.unit
def test_case_engine_key_takes_a_name_or_a_path_beside_the_case(tmp_path):
    default = load_case(_case(tmp_path))
    assert default.engine == "table1" and "engine" not in case_document(default)
    assert load_case(_case(tmp_path, engine="cat_scote")).engine == "cat_scote"
    _engine_file(tmp_path, name="mine.yaml", compression_ratio=15.0)
    case = load_case(_case(tmp_path, engine="mine.yaml"))  # relative to the case file
    assert Path(case.engine).is_absolute() and Path(case.engine).name == "mine.yaml"
    copied = materialise(case, tmp_path / "elsewhere")  # a copy in another folder still runs
    assert copied.engine == case.engine and parse_case(case_document(case)).engine == case.engine
    with pytest.raises(CaseError, match="cylinders=6: engine 'cat_scote' has 1 cylinder"):
        load_case(_case(tmp_path, engine="cat_scote", cylinders=6))
    with pytest.raises(CaseError, match="engine"):
        load_case(_case(tmp_path, engine=17))


@pytest.mark.unit
@pytest.mark.parametrize("name", ["case1.yaml", "noise.yaml", "variability.yaml",
                                  "faults/biased_o2.yaml", "faults/soi_command_loss.yaml",
                                  "analyzer/noise.yaml", "six_cylinder/balancing.yaml"])
def test_plant_settings_round_trip_through_node_parameters(name):
    case = load_case(config_path("cases", *name.split("/")))
    settings = PlantSettings.from_case(case)
    params = settings.to_parameters()
    assert set(params) == {p.name for p in PARAMETERS}
    for p in PARAMETERS:  # the types and ranges the node declares, so it accepts them
        value = params[p.name]
        assert type(value) is p.kind, p.name
        if p.lo is not None:
            assert p.lo <= value <= p.hi, p.name
        if p.choices:
            assert value in p.choices
    back = PlantSettings.from_parameters(params)
    assert back == settings
    assert back.deviations() == settings.deviations()
    assert PlantSettings.from_parameters({}) == PlantSettings()


@pytest.mark.unit
def test_plant_settings_carry_the_case_into_the_plant():
    case = load_case(config_path("cases", "six_cylinder", "balancing.yaml"))
    s = PlantSettings.from_case(case)
    assert s.cylinders == case.cylinders == 6 and s.config.seed == case.seed
    assert s.demand.p_im == pytest.approx(case.initial["p_im_gauge"] + 1.01325)
    assert s.variation_seed == case.cylinder_variation.get("seed", 0)
    assert s.build().order == (1, 5, 3, 6, 2, 4)
    with pytest.raises(ValueError, match="unknown plant parameter"):
        PlantSettings.from_parameters({"compression_ratio": 15.0})


def _motored_peak(case):
    engine = PlantSettings.from_case(case).build()
    inputs, outs = engine.run_cycle(-10.0)
    assert not inputs.fired  # the first cycles are motored
    return float(np.max(outs[1].pressure)), engine.geometry


@pytest.mark.unit
def test_compression_ratio_of_the_engine_file_sets_the_motored_peak_pressure(tmp_path):
    """CR 15 instead of 17: the motored peak falls as polytropic compression from IVC says."""
    cr15 = _engine_file(tmp_path, name="cr15.yaml", compression_ratio=15)
    p17, g17 = _motored_peak(load_case(_case(tmp_path)))
    case15 = load_case(_case(tmp_path, engine=str(cr15)))
    assert PlantSettings.from_case(case15).to_parameters()["engine"] == str(cr15.resolve())
    p15, g15 = _motored_peak(case15)
    assert g15.compression_ratio == 15.0 and g17.compression_ratio == 17.0

    def ratio(g):  # effective compression ratio, V(IVC) / V(TDC)
        return float(g.volume(g.theta_ivc) / g.volume(0.0))

    r = ratio(g15) / ratio(g17)
    assert r ** 1.40 < p15 / p17 < r ** 1.25, (p15, p17, r)


@pytest.mark.loop
def test_a_sweep_replaces_its_base_cases_engine(tmp_path):
    from dualfuel_ros.sweep.files import SweepError, parse_sweep, scenario_case, scenarios
    _engine_file(tmp_path, name="cr15.yaml", compression_ratio=15.0)
    doc = {"name": "s", "cases": ["case1"], "controllers": ["feedforward"], "duration": 0.3,
           "engine": "cr15.yaml"}
    sweep = parse_sweep(doc, str(tmp_path / "s.yaml"))  # relative to the sweep file
    case = scenario_case(next(scenarios(sweep)))
    assert case.engine == str((tmp_path / "cr15.yaml").resolve())
    assert PlantSettings.from_case(case).config.geometry.compression_ratio == 15.0
    with pytest.raises(SweepError, match="engine: .*no such engine"):
        parse_sweep({**doc, "engine": "nope"}, str(tmp_path / "s.yaml"))


PHYSICS = ("heat_transfer", "thermo", "cycle", "kernel", "gas_exchange", "plant")


@pytest.mark.unit
def test_the_loader_and_the_controller_steps_import_no_plant_physics():
    code = ("import sys\n"
            "import dualfuel_ros.engine.description, dualfuel_ros.control.steps\n"
            f"bad = [m for m in {PHYSICS!r} if 'dualfuel_ros.engine.' + m in sys.modules]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.unit
def test_the_ecu_side_gets_the_engine_files_nominal_geometry(tmp_path):
    from dualfuel_ros.control.steps import AdaptiveStep, CombinedStep, FeedforwardStep
    from dualfuel_ros.model.coefficients import load_coefficients
    from dualfuel_ros.ros.graph import node_parameters
    cr15 = _engine_file(tmp_path, name="cr15.yaml", compression_ratio=15.0)
    case = load_case(_case(tmp_path, engine=str(cr15)))
    for node in ("adaptive_controller", "feedforward_controller", "combined_controller",
                 "combustion_analyzer", "plant"):
        assert node_parameters(case, "adaptive", node)["engine"] == case.engine, node
    g15 = load_engine(case.engine).geometry
    coeffs = load_coefficients(config_path("params", "model_operating.yaml"))
    point = {"ca50_ref": 8.0, "speed": 1200.0, "phi_ng": 0.4, "phi_di": 0.4, "p_ivc": 3.0,
             "t_ivc": 360.0, "egr": 0.25}
    soi = {}
    for g in (TABLE1, g15):
        step = FeedforwardStep(coeffs, geometry=g)
        assert step.law.geometry is g
        soi[g.compression_ratio] = step.step(2, point)[0]
        assert CombinedStep(coeffs, geometry=g).law.geometry is g
    # a lower compression ratio compresses less: the model needs an earlier SOI for CA50 8
    assert soi[15.0] < soi[17.0]
    a15, a17 = AdaptiveStep(coeffs, geometry=g15).law, AdaptiveStep(coeffs).law
    assert (a15.alpha_bar, a15.beta_bar) != (a17.alpha_bar, a17.beta_bar)


@pytest.mark.unit
def test_the_calibration_data_come_from_the_engine_file(tmp_path):
    from dualfuel_ros.studies.calibration import generate_dataset
    from dualfuel_ros.engine.limits import LIMIT_RANGES
    cr15 = _engine_file(tmp_path, name="cr15.yaml", compression_ratio=15.0)
    inputs = ["speed_rpm", "p_ivc_bar", "t_ivc_k", "phi_di", "phi_ng", "egr", "soi_cad"]

    def common_soc(a, b):
        """SOC of the draws kept in both data sets (same seeds: same inputs), a's and b's."""
        rows = [{tuple(r): i for i, r in enumerate(np.column_stack([d[k] for k in inputs]))}
                for d in (a, b)]
        both = sorted(set(rows[0]) & set(rows[1]))
        return (np.array([a["soc_cad"][rows[0][r]] for r in both]),
                np.array([b["soc_cad"][rows[1][r]] for r in both]))

    # each engine's own cycles decide (generate_dataset's limit filter) which draws are kept,
    # so the two data sets need not hold the same points: compare the draws kept in both
    loose = {name: hi for name, (lo, hi) in LIMIT_RANGES.items()}   # widest limits allowed
    s17, s15 = common_soc(generate_dataset(8, seed=1, limits=loose),
                          generate_dataset(8, seed=1, engine=str(cr15), limits=loose))
    assert len(s17) >= 6
    assert np.all(s15 > s17)  # colder compression ignites later
    # with the engine file's limits (250 bar): the cooler CR 15 engine exceeds p_max less often
    f17 = generate_dataset(8, seed=1)
    f15 = generate_dataset(8, seed=1, engine=str(cr15))
    r17, r15 = (f["dropped"]["p_max"] / f["dropped"]["generated"] for f in (f17, f15))
    assert r15 < r17
    s17, s15 = common_soc(f17, f15)
    assert len(s17) >= 1 and np.all(s15 > s17)
