"""The engine's limits (issue 21): limit quantities of a trace, the limits key, the limit
supervisor through the loop without DDS, and calibration data inside the limits.
"""

import dataclasses
import math

import numpy as np
import pytest

from dualfuel_ros.cases import CaseError, load_case, parse_case
from dualfuel_ros.control.limit_supervisor import LimitSupervisor
from dualfuel_ros.engine import limits
from dualfuel_ros.engine.cycle import crank_grid
from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig
from dualfuel_ros.model import fitting as cal
from dualfuel_ros.studies import calibration as calibrate
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.resources import config_path


@pytest.mark.unit
def test_trace_quantities_of_a_known_trace():
    theta = crank_grid()
    p = 100.0 + 2.0 * np.clip(theta + 5.0, 0.0, 10.0)  # 2 bar/CAD from -5 to +5 CAD, then flat
    q = limits.trace_quantities(theta, p, 1200.0, 380.0)
    assert q["p_max"][0] == pytest.approx(120.0)
    assert q["dp_max"][0] == pytest.approx(2.0, rel=1e-6)
    # Eng (2002): (beta dp/dt)^2 / (2 gamma p_max) sqrt(gamma R T_max)
    dpdt = 2.0e5 * 6.0 * 1200.0
    expect = (0.05e-3 * dpdt) ** 2 / (2 * 1.35 * 120e5) * math.sqrt(1.35 * 287 * q["t_max"][0])
    assert q["ringing_intensity"][0] == pytest.approx(expect * 1e-6)


@pytest.mark.unit
def test_plant_reports_the_limit_quantities_of_its_true_trace():
    eng = Engine(Demand(), EngineConfig(motored_cycles=0))
    _, out = eng.run_cycle(-4.0)
    q = limits.trace_quantities(eng.theta, out.pressure, 1200.0, out.t_ivc_true)
    assert out.p_max == pytest.approx(float(out.pressure.max()))
    assert out.dp_max == pytest.approx(float(q["dp_max"][0]))
    assert 150.0 < out.p_max < 300.0 and 0.5 < out.ringing_intensity < 20.0


@pytest.mark.unit
@pytest.mark.parametrize("bad, words", [
    ({"p_max": -1}, "limits.p_max: -1 is not a number in [50, 400] bar"),
    ({"p_max": "high"}, "limits.p_max: 'high'"),
    ({"knock": 3}, "unknown key(s) ['knock']"),
    ([200], "must be a mapping"),
])
def test_bad_limits_are_refused_with_one_line(tmp_path, bad, words):
    doc = load_case(config_path("cases", "limits", "p_max_hold.yaml"))
    from dualfuel_ros.cases import case_document
    d = case_document(doc)
    d["limits"] = bad
    with pytest.raises(CaseError) as err:
        parse_case(d, "x.yaml")
    assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.unit
def test_limits_key_defaults_and_round_trip():
    case = load_case(config_path("cases", "limits", "p_max_hold.yaml"))
    assert case.limits == {"p_max": 200.0, "dp_max": 15.0, "ringing_intensity": 5.0}
    assert load_case(config_path("cases", "case1.yaml")).limits is None


@pytest.mark.unit
def test_supervisor_retards_fast_and_advances_slowly():
    s = LimitSupervisor({"p_max": 200.0})
    assert s.reference(2.0) == 2.0 and math.isnan(s.limit)
    s.update({"p_max": 260.0, "dp_max": 5.0, "ringing_intensity": 1.0})
    after_one = s.reference(2.0)
    assert after_one > 2.0 + 5.0              # one exceeding cycle retards by several CAD
    s.update({"p_max": 199.0, "dp_max": 5.0, "ringing_intensity": 1.0})   # inside the margin
    assert s.reference(2.0) == after_one       # held
    s.update({"p_max": 150.0, "dp_max": 5.0, "ringing_intensity": 1.0})
    assert after_one - 0.2 < s.reference(2.0) < after_one   # advances slowly
    assert s.reference(after_one + 5.0) == after_one + 5.0  # a later reference is not bounded


@pytest.mark.unit
def test_predictive_bound_approaches_a_limit_from_below():
    """A synthetic engine whose peak pressure rises 3.3 %/CAD as CA50 advances (the median at
    Table A's points): the reference steps from 12 to 2 CAD; with the measured CA50 the bound
    stops CA50 before any cycle exceeds 200 bar and closes in on 0.99 of the limit. Without
    CA50 (the reactive law alone) the first cycle at the new reference exceeds it."""
    def p_max(ca50):
        return 180.0 * math.exp(0.033 * (12.0 - ca50))

    for with_ca50 in (True, False):
        s = LimitSupervisor({"p_max": 200.0})
        ca50, seen = 12.0, []
        s.reference(12.0)
        for _ in range(30):
            s.update({"p_max": p_max(ca50), "dp_max": 5.0, "ringing_intensity": 1.0},
                     ca50=ca50 if with_ca50 else None)
            ca50 = s.reference(2.0)       # the controllers place CA50 at the bounded reference
            seen.append(p_max(ca50))
        if with_ca50:
            assert max(seen) <= 200.0 and seen[-1] > 0.98 * 200.0, seen
            assert s.limit == pytest.approx(ca50)
        else:
            assert seen[0] > 200.0


@pytest.mark.loop
@pytest.mark.parametrize("controller", ["adaptive", "combined", "feedforward"])
def test_an_advancing_reference_is_stopped_before_the_limit(controller):
    """config/cases/limits/p_max_advance.yaml (p_max_hold's operating point, limit 230 bar,
    reference 12 then 2 CAD aTDC at 2 s): the predictive bound keeps every fired cycle from the
    step on at or below the limit (the reactive law alone let 3 cycles through, up to 258 bar)
    and holds within 5 % of it."""
    case = load_case(config_path("cases", "limits", "p_max_advance.yaml"))
    assert case.limits["p_max"] == 230.0 and case.change_times() == [2.0]
    tr, fired = _loop(case, controller)
    after = fired & (tr["time"] >= 2.0)
    assert np.all(tr["p_max"][after] <= 230.0), tr["p_max"][after]
    end = fired & (tr["time"] > 3.5)
    assert np.all(tr["p_max"][end] >= 0.95 * 230.0) and np.all(tr["ca50"][end] < 8.0)


def _loop(case, controller):
    tr = run_loop(case, controller).traces
    return tr, np.isfinite(tr["ca50"])


@pytest.mark.loop
@pytest.mark.parametrize("controller", ["adaptive", "combined", "feedforward"])
def test_supervisor_holds_the_limit_and_feasible_references_are_tracked(controller):
    case = load_case(config_path("cases", "limits", "p_max_hold.yaml"))
    tr, fired = _loop(case, controller)
    late = fired & (tr["time"] >= 1.5)
    assert np.mean(tr["p_max"][late] <= 200.0) >= 0.99
    hold = fired & (tr["time"] > 3.0) & (tr["time"] < 4.0)
    assert np.all(np.isfinite(tr["ca50_limit"][hold]))        # the bound is recorded
    assert np.all(tr["ca50"][hold] > 6.0)                      # the reference 2 is not reached
    end = tr["time"] > 7.0
    e = tr["ca50"][end] - tr["ca50_ref"][end]
    band = 1.5 if controller == "feedforward" else 0.1        # the paper's bands
    assert np.all(np.abs(e) <= band), e


@pytest.mark.loop
def test_without_limits_key_nothing_is_bounded():
    case = load_case(config_path("cases", "limits", "p_max_hold.yaml"))
    free = dataclasses.replace(case, limits=None, duration=2.0, changes=())
    tr, fired = _loop(free, "combined")
    assert np.all(np.isnan(tr["ca50_limit"]))
    assert np.mean(tr["p_max"][fired & (tr["time"] > 1.0)] > 200.0) > 0.9


@pytest.mark.unit
def test_generated_calibration_points_stay_inside_the_limits():
    data = calibrate.generate_dataset(40, seed=3, limits={"p_max": 230.0})
    d = data.pop("dropped")
    assert d["kept"] == 40 == len(data["soc_cad"])
    assert d["generated"] == d["kept"] + d["unused"] + d["phi_total"] + d["no_ignition"] \
        + d["p_max"] + d["dp_max"] + d["ringing_intensity"]
    assert np.all(data["phi_di"] + data["phi_ng"] <= 1.0)
    assert d["p_max"] > 0 and d["phi_total"] > 0


@pytest.mark.unit
def test_a_users_csv_is_never_filtered_but_warned_about(tmp_path):
    data = {k: np.full(3, v) for k, v in dict(speed_rpm=1200.0, p_ivc_bar=3.0, t_ivc_k=380.0,
                                               phi_di=0.5, phi_ng=0.3, egr=0.2, x_r=0.04,
                                               soi_cad=-12.0, soc_cad=-5.0,
                                               ca50_cad=5.0).items()}
    data["phi_ng"][1] = 0.7
    path = cal.write_dataset(data, tmp_path / "mine.csv")
    back = cal.read_dataset(path)
    assert len(back["phi_ng"]) == 3
    (w,) = calibrate.user_data_warnings(back)
    assert "1 of 3 points" in w and "line" in w and "3" in w and "never filtered" in w


@pytest.mark.loop
def test_report_section_shows_the_predictive_bound_case():
    from dualfuel_ros.studies import limits as limits_report
    case, res = limits_report.advance_runs()
    assert set(res) == set(case.controllers)
    for r in res.values():
        assert r["cycles"] == 20 and r["beyond"] == 0 and r["p_max_max"] <= 230.0
        assert r["ca50_end"] == pytest.approx(r["bound_end"], abs=0.15)   # held at the bound
    hold = (load_case(config_path("cases", "limits", "p_max_hold.yaml")), {})
    text = "\n".join(limits_report.render([], hold, advance=(case, res)))
    assert "### The predictive bound" in text and "p_max_advance.yaml" in text
    for name, r in res.items():
        assert f"| {name} | 20 | 0 | {r['p_max_max']:.1f} |" in text
