"""The combined controller's design trade-off: CA50 error SD against settling cycles.

The figure sweeps the filter's steady gain (through its drift setting q0, at fixed r) and, for
each setting, runs the noise test and a case's operating-point change in a closed loop without
ROS: the plant (:class:`~dualfuel_ros.engine.plant.Engine`), the EGR estimator (Eqn 69) and the
combined law, cycle by cycle in the order the graph runs them (the bench's demand for the
cycle's start time, the IVC measurements, the SOI, the cycle). Motored cycles hold the initial
SOI, as the nodes do. A few hundred cycles per setting, about a millisecond each.
"""

from __future__ import annotations

import math

import numpy as np

from dualfuel_ros.cases import Case
from dualfuel_ros.control.combined import (
    CombinedController,
    FilterSettings,
    closed_loop_error_variance,
)
from dualfuel_ros.control.egr_estimator import EgrEstimator
from dualfuel_ros.control.feedforward import FeedforwardController
from dualfuel_ros.engine.plant import ATMOSPHERE, Demand, Engine, EngineConfig
from dualfuel_ros.engine.sensors import SensorSpec
from dualfuel_ros.orchestration.metrics import ramp_cycles, run_metrics

SOI_INITIAL = -5.0
"""SOI while motored and before the first command, CAD aTDC (the nodes' ``soi_initial``)."""


def engine_for(case: Case) -> Engine:
    """Build the plant a graph run of ``case`` starts: its initial demand, seed, settings."""
    init = case.initial
    demand = Demand(speed=init["speed"], p_im=init["p_im_gauge"] + ATMOSPHERE, t_im=init["t_im"],
                    phi_di=init["phi_di"], phi_ng=init["phi_ng"], egr=init["egr"])
    plant = case.plant
    sensors = {n: SensorSpec(**spec) for n, spec in plant.get("sensors", {}).items()}
    config = EngineConfig(seed=case.seed, motored_cycles=plant.get("motored_cycles", 2),
                          ignition_variability=plant.get("ignition_variability", 0.0),
                          burn_variability=plant.get("burn_variability", 0.0), sensors=sensors)
    return Engine(demand, config)


class OpenLoop:
    """The feedforward law (Eqn 71) with the combined law's per-cycle interface."""

    def __init__(self, coeffs, soi_initial: float = SOI_INITIAL):
        self.law = FeedforwardController(coeffs, soi_initial=soi_initial)

    def command(self, *args):
        """Eqn 71's SOI for the cycle; (soi, saturated)."""
        return self.law.command(*args)

    def observe(self, y, u_applied=None) -> bool:
        """No feedback: the measured CA50 is not used."""
        return False

    def motored(self) -> None:
        """Nothing to reset."""


def closed_loop(case: Case, law) -> dict[str, np.ndarray]:
    """Run ``case`` with ``law`` driving the injector; per-cycle traces as in a bag.

    ``law`` is a :class:`CombinedController` or an :class:`OpenLoop`.
    """
    engine = engine_for(case)
    egr = EgrEstimator(egr_initial=0.0, egr_max=0.9)
    rows = {k: [] for k in ("time", "ca50", "ca50_measured", "ca50_ref", "soi")}
    soi, y_prev, u_prev = SOI_INITIAL, math.nan, math.nan
    while engine.time < case.duration - 1e-9:
        t = engine.time
        ref = case.value("ca50_ref", t)
        demand = Demand(speed=case.value("speed", t),
                        p_im=case.value("p_im_gauge", t) + ATMOSPHERE,
                        t_im=case.value("t_im", t), phi_di=case.value("phi_di", t),
                        phi_ng=case.value("phi_ng", t), egr=case.value("egr", t))
        i = engine.start_cycle(demand)
        egr_est, _ = egr.update(i.o2_ambient, i.o2_intake, i.o2_exhaust)
        if i.fired:
            law.observe(y_prev, u_prev)
            soi, _ = law.command(ref, i.speed, max(i.phi_ng, 1e-6), i.phi_di, egr_est, i.p_ivc,
                                 i.t_ivc)
        else:
            law.motored()
        out = engine.finish_cycle(soi)
        y_prev, u_prev = out.ca50_measured, out.soi
        for key, value in (("time", t), ("ca50", out.ca50), ("ca50_measured", out.ca50_measured),
                           ("ca50_ref", ref), ("soi", out.soi)):
            rows[key].append(value)
    return {k: np.array(v, dtype=float) for k, v in rows.items()}


def sweep(noise_case: Case, step_case: Case, coeffs, drift_sds, model_change_gains=None,
          condition: int = 1, progress=None) -> list[dict]:
    """Run the noise test and a step case with the combined law for each setting.

    The settings are every q0 = drift_sd^2 with every rho of ``model_change_gains`` (default:
    the design's and 0).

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
        settings = FilterSettings(drift_sd=float(drift), model_change_gain=float(rho))
        tr = closed_loop(noise_case, CombinedController(coeffs, settings))
        ok = np.isfinite(tr["ca50"]) & (tr["time"] >= 1.0)
        e = (tr["ca50"] - tr["ca50_ref"])[ok]
        st = closed_loop(step_case, CombinedController(coeffs, settings))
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
