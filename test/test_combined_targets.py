"""The combined controller's case targets on the true CA50, on Table A's cases 1-6 and on unseen
cases of the same kind (config/cases/unseen/), run in the graph's loop without DDS (bit for bit
the graph, see test_loop.py): steady-state error within +-0.1 CAD, settled within 5 cycles after
a ramp ends, overshoot at most 0.5 CAD, in every condition.

egr_step_down (EGR 0.5 -> 0.2 step) overshot by 0.527 CAD with one offset for every operating
point (the one learned at EGR 0.5 applied at 0.2); with the model-error map over speed x EGR
(control/combined.py, ModelErrorMap) the offset at EGR 0.2 is the map's there, and it meets its
targets like the others. The cases pin exact sensors (the 0.1-CAD settling band is below the
default sensors' noise).
The start-ups at EGR 0.4-0.5 (egr_step_down, mixed_ramp_down, egr_step_speed_step) settled 12,
14 and 12 cycles after the first fired cycle on issue 21's intake physics with the drift rate's
decay phi = 0.5 (the EGR estimate converges by about 0.72-0.75 of its last move per cycle after
the start); with the default phi = 0.7 they settle in 5 or fewer (docs/controllers.md, "How the
combined law's defaults were chosen").
"""

import pytest

from dualfuel_ros.cases import load_case
from dualfuel_ros.studies import combined as cr
from dualfuel_ros.resources import config_path

pytestmark = pytest.mark.loop

ASSERTED = ("boost_ramp_down", "boost_step", "egr_step_down", "egr_step_speed_step",
            "mixed_ramp_down", "phi_di_step", "reference_steps", "speed_ramp_down",
            "t_im_ramp_down", "t_im_step")
NOT_ASSERTED = ()


def test_the_unseen_folder_holds_the_asserted_cases_and_the_listed_misses():
    cases = {c.name: c for c in cr.unseen_cases()}
    assert sorted(cases) == sorted(ASSERTED + NOT_ASSERTED)
    for case in cases.values():  # same kind: no noise, no variability, a change after 3-6 s
        assert all(not any(spec.values()) for spec in case.plant["sensors"].values())
        assert not case.plant.get("ignition_variability")
        assert not case.plant.get("burn_variability") and case.changes
        assert 8.0 <= case.duration <= 10.0


def _assert_targets(case):
    rows = cr.unseen_runs([case])
    assert len(rows) == len(case.changes) + 1
    for r in rows:
        sse, m = r["metrics"]["steady_state_error"], r["metrics"]
        where = f"{case.name} condition {r['condition']}"
        assert -cr.BAND <= sse["min"] and sse["max"] <= cr.BAND, (where, sse)
        assert r["after"] is not None and r["after"] <= cr.SETTLING, (where, r["after"])
        assert m["overshoot"] <= cr.OVERSHOOT, (where, m["overshoot"])
        assert r["met"]


@pytest.mark.parametrize("name", ASSERTED)
def test_combined_controller_meets_its_targets_on_an_unseen_case(name):
    _assert_targets(next(c for c in cr.unseen_cases() if c.name == name))


@pytest.mark.parametrize("name", [f"case{i}" for i in range(1, 7)])
def test_combined_controller_meets_its_targets_on_table_a(name):
    """Case 6's second condition (speed, phi_NG and EGR ramps) settles 4 cycles after the ramp
    with the drift-rate state, 6 without it (FilterSettings(rate_change_gain=0))."""
    _assert_targets(load_case(config_path("cases", f"{name}.yaml")))
