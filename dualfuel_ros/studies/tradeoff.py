"""The combined controller's design trade-off: CA50 error SD against settling cycles.

The figure sweeps the filter's steady gain (through its drift setting q0, at fixed r) and, for
each setting, runs the noise test and a case's operating-point change with the combined
controller driving, in the loop without DDS (``sim/loop.py``, the graph's code bit for
bit; the filter settings are what the node's parameters are in the graph). A few hundred cycles
per setting.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from dualfuel_ros.cases import Case
from dualfuel_ros.control.combined import FilterSettings, closed_loop_error_variance
from dualfuel_ros.sim.loop import run_loop
from dualfuel_ros.sim.metrics import ramp_cycles, run_metrics


def combined_run(case: Case, settings: FilterSettings) -> dict[str, np.ndarray]:
    """Run ``case`` with the combined controller alone driving, tuned by ``settings``."""
    case = dataclasses.replace(case, controllers=("combined",), shadow=False)
    return run_loop(case, "combined", step_options={"combined": {"settings": settings}}).traces


def sweep(noise_case: Case, step_case: Case, drift_sds, model_change_gains=None,
          condition: int = 1, progress=None) -> list[dict]:
    """Run the noise test and a step case with the combined law for each setting.

    The settings are every q0 = drift_sd^2 with every rho of ``model_change_gains`` (default:
    the design's and 0); rho = 0 is the plain steady-state Kalman filter (no rate state either:
    rate_change_gain 0). The controller's coefficients are the cases' calibration for it.

    Returns one dict per setting: ``drift_sd``, ``model_change_gain``, ``gain`` (K_inf),
    ``error_sd`` and ``error_mean`` (true CA50 error of the noise test from 1 s on),
    ``theory_sd`` (:func:`closed_loop_error_variance` with the case's sensor noise),
    ``settling_after_ramp`` (None: not settled) and ``overshoot`` of ``step_case``'s condition
    ``condition`` (0-based).
    """
    default = FilterSettings()
    rhos = (model_change_gains if model_change_gains is not None
            else (default.model_change_gain, 0.0))
    sensor_sd = noise_case.plant.get("sensors", {}).get("ca50", {}).get("noise", 0.0)
    out, todo = [], [(rho, drift) for rho in rhos for drift in drift_sds]
    for j, (rho, drift) in enumerate(todo):
        settings = FilterSettings(drift_sd=float(drift), model_change_gain=float(rho),
                                  rate_change_gain=default.rate_change_gain if rho else 0.0)
        tr = combined_run(noise_case, settings)
        ok = np.isfinite(tr["ca50"]) & (tr["time"] >= 1.0)
        e = (tr["ca50"] - tr["ca50_ref"])[ok]
        st = combined_run(step_case, settings)
        m = run_metrics(st["time"], st["ca50"], st["ca50_ref"], st["soi"], np.isfinite(st["ca50"]),
                        step_case)["conditions"][condition]
        settle = m["settling_cycles"]
        rc = ramp_cycles(step_case, st, condition)
        gain = settings.steady_gain()
        out.append({"drift_sd": float(drift), "model_change_gain": float(rho), "gain": gain,
                    "error_sd": float(np.std(e)), "error_mean": float(np.mean(e)),
                    "theory_sd": math.sqrt(closed_loop_error_variance(gain, sensor_sd ** 2)),
                    "settling_after_ramp": None if settle is None else max(settle - rc, 0),
                    "overshoot": m["overshoot"]})
        if progress:
            progress.step("trade-off sweep", j + 1, len(todo))
    return out
