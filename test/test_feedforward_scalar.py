"""The feedforward law's scalar path (issue 24: the SOI path's Python) gives the general Eqn 71's
bits for every scalar input in range, and hands every other input to it (its errors)."""

import math

import numpy as np
import pytest

from dualfuel_ros.control.feedforward import (
    FeedforwardController,
    _scalar_feedforward_soi,
    feedforward_soi,
)
from dualfuel_ros.engine.description import load_engine
from dualfuel_ros.engine.geometry import TABLE1
from dualfuel_ros.model.coefficients import CALIBRATION_FILES, PAPER_TABLE3, load_coefficients
from dualfuel_ros.resources import config_path

pytestmark = pytest.mark.unit

COEFFS = [PAPER_TABLE3] + [load_coefficients(config_path("params", f))
                           for f in sorted(set(CALIBRATION_FILES.values()))]


def _inputs(rng, n):
    soi = np.round(rng.uniform(-40.0, 20.0, n), 1)   # quantised, as the controller's SOIs
    return zip(rng.uniform(-60.0, 90.0, n), rng.uniform(300.0, 4000.0, n),
               rng.uniform(1e-6, 2.0, n), rng.uniform(1e-3, 2.0, n), rng.uniform(0.0, 0.95, n),
               rng.uniform(0.5, 20.0, n), rng.uniform(200.0, 800.0, n), soi)


@pytest.mark.parametrize("engine", ["table1", "cat_scote"])
@pytest.mark.parametrize("coeffs", COEFFS)
@pytest.mark.parametrize("kind", [float, np.float64])
def test_the_scalar_path_gives_the_general_bits(engine, coeffs, kind):
    rng = np.random.default_rng(71)
    geometry = load_engine(engine).geometry
    for args in _inputs(rng, 300):
        args = [kind(a) for a in args]
        fast = _scalar_feedforward_soi(*args, coeffs, geometry)
        ref = feedforward_soi(*args, coeffs, geometry)
        assert type(fast) is type(ref) is np.float64
        assert fast.tobytes() == ref.tobytes(), args


@pytest.mark.parametrize("index, value", [(0, 91.0), (1, 299.0), (2, 0.0), (3, 2.5), (4, 1.0),
                                          (5, 0.0), (6, 801.0), (7, -148.5), (7, 137.0),
                                          (0, math.nan), (5, math.inf), (6, "380"),
                                          (1, np.array([1500.0]))])
def test_other_inputs_go_to_the_general_function(index, value):
    args = [8.0, 1500.0, 0.4, 0.4, 0.25, 3.0, 380.0, -10.0]
    args[index] = value
    assert _scalar_feedforward_soi(*args, PAPER_TABLE3, TABLE1) is None
    if isinstance(value, (str, np.ndarray)):
        return   # the general function's own handling, as before
    ctrl = FeedforwardController(PAPER_TABLE3)
    ctrl.soi_prev = args.pop()
    with pytest.raises(ValueError):
        ctrl.command(*args)
