"""The paper's reproduction (Table A cases 1-6, Fig. 7) through the loop without DDS: the
adaptive law within +-0.1 CAD and the feedforward law within +-1.5 CAD at steady state in all
12 conditions, each with the case files' ``table2`` calibration (issue 21's targets; the same
metrics as the report's tables, dualfuel_ros.sim.metrics)."""

import numpy as np
import pytest

from dualfuel_ros.cases import load_case
from dualfuel_ros.resources import config_path
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.sim.metrics import run_metrics
from dualfuel_ros.studies.report import ADAPTIVE_BAND, CASES, FEEDFORWARD_BAND, PAPER_CALIBRATION

pytestmark = pytest.mark.loop


def _steady_state_errors(name, controller):
    case = load_case(config_path("cases", f"{name}.yaml"))
    assert case.calibration_of(controller) == PAPER_CALIBRATION
    tr = run_loop(case, controller).traces
    m = run_metrics(tr["time"], tr["ca50"], tr["ca50_ref"], tr["soi"], np.isfinite(tr["ca50"]),
                    case)
    return [c["steady_state_error"] for c in m["conditions"]]


@pytest.mark.parametrize("name", CASES)
def test_both_paper_laws_meet_their_bands_in_every_condition(name):
    adaptive = _steady_state_errors(name, "adaptive")
    feedforward = _steady_state_errors(name, "feedforward")
    assert len(adaptive) == len(feedforward) == 2
    for i, sse in enumerate(adaptive):
        assert -ADAPTIVE_BAND <= sse["min"] <= sse["max"] <= ADAPTIVE_BAND, (name, i + 1, sse)
    for i, sse in enumerate(feedforward):
        assert -FEEDFORWARD_BAND <= sse["min"] <= sse["max"] <= FEEDFORWARD_BAND, (name, i + 1, sse)
