"""The combustion analyzer's targets under model mismatch, through the loop without DDS (bit for
bit the graph, test_loop.py): analysed minus true CA50 |mean| <= 0.15 CAD and RMS <= 0.30 CAD
on every cylinder of a six-cylinder engine with a compression-ratio SD of 0.3 and at plant wall
heat x0.7 and x1.3; the adaptive and combined loops closed on the analysed CA50 hold the true
CA50 within +-0.2 CAD at steady state. Plus the case key ``plant.wall_heat_scale``."""

import dataclasses
import functools

import numpy as np
import pytest

from dualfuel_ros.cases import CaseError, load_case, parse_case
from dualfuel_ros.engine.multicylinder import draw_deviations
from dualfuel_ros.studies import analyzer as ar
from dualfuel_ros.resources import config_path

pytestmark = pytest.mark.loop

MEAN, RMS, LOOP = 0.15, 0.30, 0.2


def _check(rows):
    for r in rows:
        where = (r["controller"], r["cylinder"])
        assert r["refused"] == 0, where
        assert abs(r["mean"]) <= MEAN and r["rms"] <= RMS, (where, r["mean"], r["rms"])
        assert -LOOP <= r["loop_min"] and r["loop_max"] <= LOOP, (where, r)


@functools.lru_cache(maxsize=None)
def _spread_rows(controller):
    """Per-cylinder rows of the six-cylinder engine with a compression-ratio SD of 0.3, 6 s
    with the change at 3 s as the wall-heat runs (in 4 s the combined loop's first condition,
    2 s from start-up, reached -0.229 CAD on cylinder 1; -0.106 in 6 s)."""
    six = load_case(config_path("cases", "six_cylinder", "analyzer_balancing.yaml"))
    six = dataclasses.replace(six, cylinder_variation={"compression_ratio": 0.3, "seed": 0},
                              controllers=(controller,), duration=6.0, changes=tuple(
                                  dataclasses.replace(c, at=3.0) for c in six.changes))
    return tuple({"controller": controller, **r} for r in ar._loop_row(six, controller))


@pytest.mark.parametrize("controller", ["adaptive", "combined"])
def test_every_cylinder_analysed_within_bounds_with_a_compression_ratio_spread(controller):
    rows = _spread_rows(controller)
    for r in rows:
        where = (r["controller"], r["cylinder"])
        assert r["refused"] == 0, where
        assert abs(r["mean"]) <= MEAN and r["rms"] <= RMS, (where, r["mean"], r["rms"])
    # each cylinder's own compression ratio is estimated (within 0.1, unbiased to 0.05; they
    # spread by 0.6; without the gamma offset 0.12-0.18 high, test_the_gamma_offset_...)
    dev = draw_deviations(6, {"compression_ratio": 0.3}, 0)
    true = np.array([17.0 + d.compression_ratio for d in dev])
    est = np.array([r["compression_ratio"] for r in rows])
    assert np.ptp(true) > 0.5 and np.all(np.abs(est - true) < 0.1), (est, true)
    assert abs(np.mean(est - true)) < 0.05, (est, true)
    assert all(abs(r["tdc_offset"] - 0.3) < 0.08 for r in rows)  # the sensor's TDC error


@pytest.mark.parametrize("controller", ["adaptive", "combined"])
def test_loops_hold_true_ca50_with_a_compression_ratio_spread(controller):
    for r in _spread_rows(controller):
        assert -LOOP <= r["loop_min"] and r["loop_max"] <= LOOP, (r["cylinder"], r)


@pytest.mark.parametrize("scale", [0.7, 1.3])
@pytest.mark.parametrize("controller", ["adaptive", "combined"])
def test_one_cylinder_at_another_wall_heat(scale, controller):
    base = load_case(config_path("cases", "analyzer", "case1.yaml"))
    case = dataclasses.replace(base, plant={**base.plant, "wall_heat_scale": scale},
                               controllers=(controller,), duration=6.0, changes=tuple(
                                   dataclasses.replace(c, at=3.0) for c in base.changes))
    _check([{"controller": controller, **r} for r in ar._loop_row(case, controller)])


def test_the_bounds_can_fail_without_the_estimates():
    """Without the compression-curve estimates (nominal CR, TDC offset 0) the same engine misses
    the error bounds: the estimates are what meets them."""
    from dualfuel_ros.sim.loop import run_loop
    six = load_case(config_path("cases", "six_cylinder", "analyzer_balancing.yaml"))
    six = dataclasses.replace(six, cylinder_variation={"compression_ratio": 0.3, "seed": 0},
                              duration=2.0, changes=())
    tr = run_loop(six, "adaptive", analyzer_options={"estimate_tdc": False}).traces
    means = []
    for cyl in tr["cylinders"].values():
        fired = np.isfinite(cyl["ca50"])
        means.append(np.nanmean((cyl["analysed_ca50"] - cyl["ca50"])[fired]))
    assert max(abs(m) for m in means) > MEAN, means


def test_the_gamma_offset_removes_the_compression_ratio_bias():
    """The motored closure with the gamma offset fixed at 0 (the correlation alone) puts the
    compression ratio 0.1-0.2 high on every cylinder: the plant's gamma is 0.004-0.008 above the
    analysis' over 500-1000 K; fitting the offset (Klein and Eriksson 2005) removes the bias."""
    from dualfuel_ros.sim.loop import run_loop
    six = load_case(config_path("cases", "six_cylinder", "analyzer_balancing.yaml"))
    six = dataclasses.replace(six, cylinder_variation={"compression_ratio": 0.3, "seed": 0},
                              duration=0.3, changes=())
    dev = draw_deviations(6, {"compression_ratio": 0.3}, 0)
    true = np.array([17.0 + d.compression_ratio for d in dev])
    bias = {}
    for on in (False, True):
        tr = run_loop(six, "adaptive", analyzer_options={"estimate_gamma": on}).traces
        est = np.array([c["compression_ratio_estimate"][-1] for c in tr["cylinders"].values()])
        offsets = np.array([c["gamma_offset"][-1] for c in tr["cylinders"].values()])
        bias[on] = est - true
        assert np.all(offsets == 0.0) if not on else np.all((offsets > 0.002) & (offsets < 0.02))
    assert np.all(bias[False] > 0.1), bias
    assert np.all(np.abs(bias[True]) < 0.1) and abs(np.mean(bias[True])) < 0.05, bias


def test_wall_heat_scale_is_a_validated_case_key(tmp_path):
    doc = {"name": "w", "duration": 1.0, "controllers": ["adaptive"],
           "initial": {"speed": 1200, "p_im_gauge": 2, "t_im": 300, "phi_di": 0.4, "phi_ng": 0.4,
                       "egr": 0.25, "ca50_ref": 8},
           "plant": {"wall_heat_scale": 1.3}}
    assert parse_case(doc, "w.yaml").plant["wall_heat_scale"] == 1.3
    for bad in (0.4, 2.5, "x", float("nan")):
        with pytest.raises(CaseError, match="plant.wall_heat_scale"):
            parse_case({**doc, "plant": {"wall_heat_scale": bad}}, "w.yaml")
    from dualfuel_ros.engine.plant import EngineConfig
    with pytest.raises(ValueError, match="wall_heat_scale"):
        EngineConfig(wall_heat_scale=3.0)


def test_wall_heat_scale_changes_the_plants_motored_pressure():
    """It multiplies the wall heat: more heat loss, a lower motored peak pressure."""
    from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig
    peaks = [float(Engine(Demand(), EngineConfig(wall_heat_scale=s)).run_cycle(-5.0)[1]
                   .pressure.max()) for s in (0.7, 1.0, 1.3)]
    assert peaks[0] > peaks[1] > peaks[2], peaks


def test_sweeps_take_wall_heat_scale(tmp_path):
    from dualfuel_ros.sweep.files import SweepError, parse_sweep, scenario_case, scenarios
    doc = {"name": "w", "cases": ["case1"], "controllers": ["adaptive"], "duration": 1.0,
           "scenarios": 2, "variants": [{"name": "v", "plant": {
               "wall_heat_scale": {"uniform": [0.7, 1.3]}}}]}
    cases = [scenario_case(s) for s in scenarios(parse_sweep(doc, "w.yaml"))]
    values = [c.plant["wall_heat_scale"] for c in cases]
    assert all(0.7 <= v <= 1.3 for v in values) and len(set(values)) == 2
    doc["variants"][0]["plant"]["wall_heat_scale"] = {"uniform": [0.1, 1.0]}
    with pytest.raises(SweepError, match="wall_heat_scale"):
        parse_sweep(doc, "w.yaml")
