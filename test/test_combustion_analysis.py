"""The pressure-sensor chain and the combustion analysis (no ROS): burn angles of a synthetic
trace, pegging, TDC and compression-ratio estimation, plausibility checks, and the plant's
traces unchanged by the sensor."""

import math
import re

import numpy as np
import pytest

from dualfuel_ros.control import combustion_analysis as ca
from dualfuel_ros.engine.geometry import TABLE1
from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig
from dualfuel_ros.engine.pressure_sensor import (PressureSensor, PressureSensorSpec, encoder_grid,
                                                 grid_from_label)
from dualfuel_ros.engine.sensors import SensorSpec
from dualfuel_ros.control.analyzer import AnalyzerStep

pytestmark = pytest.mark.unit

P_IVC, T_IVC, SPEED = 3.0, 380.0, 1200.0
SOC, DURATION, SHAPE, Q_FUEL = -2.0, 40.0, 1.0, 4000.0
WIEBE_A = 6.908


def wiebe_ca50():
    """CA50 of the single Wiebe function x_b = 1 - exp(-a ((theta - SOC) / duration)^(m + 1))."""
    return SOC + DURATION * (math.log(2.0) / WIEBE_A) ** (1.0 / (SHAPE + 1.0))


def synthetic_trace(step=0.01):
    """Adiabatic single-zone cycle, IVC to EVO, with a known Wiebe heat release, integrated
    independently of the analysis (fine explicit midpoint steps): (theta, p in bar)."""
    g = TABLE1
    theta = np.arange(g.theta_ivc, g.theta_evo + 1e-9, step)
    v = g.volume(theta)
    z = np.clip((theta - SOC) / DURATION, 0.0, None)
    q = Q_FUEL * (1.0 - np.exp(-WIEBE_A * z ** (SHAPE + 1.0)))
    mass_r = P_IVC * 1e5 * v[0] / T_IVC
    p = np.empty_like(theta)
    p[0] = P_IVC * 1e5
    for i in range(theta.size - 1):
        dv, dq = v[i + 1] - v[i], q[i + 1] - q[i]

        def rate(pp, vv):
            gam = 1.0 + ca.gamma_minus_one(pp * vv / mass_r)  # the analysis' own gamma(T)
            return ((gam - 1.0) * dq - gam * pp * dv) / vv

        half = p[i] + 0.5 * rate(p[i], v[i])
        p[i + 1] = p[i] + rate(half, 0.5 * (v[i] + v[i + 1]))
    return theta, p * 1e-5


@pytest.fixture(scope="module")
def synthetic():
    return synthetic_trace()


def sample(theta, p, resolution=0.2, tdc_error=0.0, offset=0.0):
    """An ideal encoder: samples at encoder angles, taken at encoder angle - tdc_error."""
    angles = encoder_grid(theta[0] + 1.0, theta[-1] - 1.0, resolution)
    return angles, np.interp(angles - tdc_error, theta, p) + offset


def test_synthetic_wiebe_trace_gives_its_ca50(synthetic):
    theta, p = synthetic
    angles, meas = sample(theta, p)
    r = ca.analyse_cycle(meas, ca.AnalysisGrid(angles), P_IVC, T_IVC, SPEED, method="net")
    assert r.valid, r.reason
    assert abs(r.ca50 - wiebe_ca50()) < 0.05
    assert r.ca10 < r.ca50 < r.ca90
    # the burned fraction rises from 0 to 1 and the heat release is the fuel's
    assert r.burned_fraction[0] == 0.0 and r.burned_fraction[-1] == 1.0
    assert abs(r.q_total - Q_FUEL) / Q_FUEL < 0.02
    # IMEP (bar) and the pressure peak against the fine trace itself
    v = TABLE1.volume(theta)
    imep = np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v)) / TABLE1.displacement
    assert abs(r.imep - imep) < 0.02 * abs(imep) and 2.0 < r.imep < 30.0
    assert abs(r.p_max - p.max()) < 0.005 * p.max()
    assert abs(r.theta_p_max - theta[np.argmax(p)]) <= 0.6
    assert abs(r.dp_max - np.max(np.diff(p)) / 0.01) < 0.1 * r.dp_max


def test_known_tdc_error_and_offset_are_corrected(synthetic):
    theta, p = synthetic
    angles, meas = sample(theta, p, resolution=0.5, tdc_error=0.4, offset=-0.25)
    right = ca.analyse_cycle(meas, ca.AnalysisGrid(angles, 0.4), P_IVC, T_IVC, SPEED, method="net")
    assert abs(right.ca50 - wiebe_ca50()) < 0.05
    assert abs(right.offset - -0.25) < 0.02
    assert abs(right.q_total - Q_FUEL) / Q_FUEL < 0.01
    # without the TDC correction (or with its sign reversed) the first law does not close: a
    # spurious release around TDC
    for offset in (0.0, -0.4):
        wrong = ca.analyse_cycle(meas, ca.AnalysisGrid(angles, offset), P_IVC, T_IVC, SPEED, method="net")
        assert abs(wrong.q_total - Q_FUEL) / Q_FUEL > 0.03


@pytest.mark.parametrize("offset", [-0.3, 0.0, 0.2])
def test_pegging_recovers_a_known_offset(offset, synthetic):
    """The least-squares pegging needs no manifold pressure: on the plant's trace (its own
    gamma and wall heat) within 0.03 bar, on a trace of the analysis' own gamma(T) exactly;
    a constant-exponent fit would be 0.1 bar off. The plant's P_IVC is its MAP, so the manifold
    method also finds the offset on the plant's trace."""
    engine = Engine(Demand(), EngineConfig(motored_cycles=0))
    inputs, out = engine.run_cycle(-6.0)
    angles, meas = sample(engine.theta, out.pressure, offset=offset)
    grid = ca.AnalysisGrid(angles)
    assert abs(ca.peg_offset(meas, grid, inputs.p_ivc) - offset) < 0.02
    off, _, n, _ = ca.fit_polytropic(meas, grid, inputs.t_ivc)
    assert abs(off - offset) < 0.03 and 1.3 < n < 1.42
    theta, p = synthetic
    angles, meas = sample(theta, p, offset=offset)
    off, _, n, _ = ca.fit_polytropic(meas, ca.AnalysisGrid(angles), T_IVC)
    assert abs(off - offset) < 0.01


def motored_step(tdc_error, compression_ratio=17.0, wall_heat_scale=1.0, cycles=2):
    """An AnalyzerStep fed the plant's motored cycles through the default sensor chain."""
    from dataclasses import replace

    from dualfuel_ros.engine.description import load_engine
    nominal = load_engine()
    described = replace(nominal, geometry=replace(nominal.geometry,
                                                  compression_ratio=compression_ratio))
    engine = Engine(Demand(), EngineConfig(engine=described, motored_cycles=cycles,
                                           wall_heat_scale=wall_heat_scale,
                                           cylinder_pressure=PressureSensorSpec(tdc_error=tdc_error)))
    step = AnalyzerStep()
    for k in range(cycles):
        i, o = engine.run_cycle(-5.0)
        out = step.step(k, engine.pressure_sensor.label, o.pressure_measured, i.p_ivc, i.t_ivc,
                        i.speed, 0.0, 0.0)
        assert not out.fired and out.result is not None and not out.result.valid
    return step, out


@pytest.mark.parametrize("tdc_error", [-0.6, 0.3, 1.0])
def test_tdc_shift_is_estimated_from_motored_traces(tdc_error):
    """The plant's own motored cycles (Woschni wall heat, its gamma(T)) through the default
    sensor chain: the analysis' own gamma and Hohenberg loss still close the first law at the
    right TDC."""
    step, out = motored_step(tdc_error)
    assert abs(step.tdc_offset - tdc_error) < 0.08
    assert out.estimates["tdc_offset_estimate"] == step.tdc_offset and step.fits == 1


def test_fired_cycles_refine_the_compression_ratio():
    """The compression before combustion of the fired cycles (every FIRED_CR_EVERY-th, an
    exponentially weighted mean from the motored estimate, bounded memory: floats): a plant at
    CR 17.6 whose two motored cycles give 17.557 ends within 0.03 after 160 cycles; a stale
    ratio (17.0 forced after the motored fit) moves more than halfway towards the plant's."""
    from dataclasses import replace

    from dualfuel_ros.control import analyzer as an
    from dualfuel_ros.engine.description import load_engine
    nominal = load_engine()
    described = replace(nominal, geometry=replace(nominal.geometry, compression_ratio=17.6))
    for stale in (False, True):
        engine = Engine(Demand(egr=0.25), EngineConfig(engine=described, seed=2))
        step = AnalyzerStep()
        for k in range(160):
            i, o = engine.run_cycle(-4.0)
            out = step.step(k, engine.pressure_sensor.label, o.pressure_measured, i.p_ivc,
                            i.t_ivc, i.speed, i.phi_di, i.phi_ng)
            if k == 1:
                motored = step.compression_ratio
                if stale:
                    step.compression_ratio = step.fired_compression_ratio = 17.0
                    step._rebuild()
        cr = out.estimates["compression_ratio_estimate"]
        assert cr == step.fired_compression_ratio and isinstance(cr, float)
        assert abs(step.compression_ratio - cr) <= an.CR_REBUILD  # the grid's follows it
        if stale:
            assert abs(cr - 17.6) < 0.3, cr
        else:
            assert abs(cr - 17.6) < min(0.03, abs(motored - 17.6)), (motored, cr)
    assert step.fired_cycles == 158


@pytest.mark.parametrize("compression_ratio,wall_heat_scale", [(16.4, 1.0), (17.0, 0.7),
                                                               (17.6, 1.3)])
def test_compression_ratio_is_estimated_from_motored_traces(compression_ratio, wall_heat_scale):
    """The clearance volume from the compression curve: within 0.15 of the plant's ratio whatever
    its wall heat, and the heat-loss multiplier follows the plant's wall heat."""
    step, out = motored_step(0.3, compression_ratio, wall_heat_scale)
    assert abs(step.compression_ratio - compression_ratio) < 0.15, step.compression_ratio
    assert out.estimates["compression_ratio_estimate"] == step.compression_ratio
    nominal, _ = motored_step(0.3)
    assert (step.heat_scale - nominal.heat_scale) * (wall_heat_scale - 1.0) >= 0.0


def test_motored_memory_is_bounded():
    step, _ = motored_step(0.3, cycles=7)
    assert len(step.motored) == 4 and step.fits == 6


def test_default_chain_meets_the_ca50_targets_at_table2_points():
    """A few Table 2 operating points through the default sensor (TDC estimated): analysed minus
    true CA50 inside the issue's bounds (|mean| <= 0.15, RMS <= 0.26 CAD). With the combustion
    heat-loss term's k fitted to a flat end of combustion (before the calibrated
    COMBUSTION_LOSS) it was -0.389 (EGR 0), +0.061 (EGR 0.4), -0.242 (EGR 0.2) CAD."""
    errors = []
    for speed, p_im, egr, soi in ((1200, 2.9, 0.0, -15.0), (1500, 4.3, 0.4, -12.0), (1350, 3.5, 0.2, -18.0)):
        engine = Engine(Demand(speed=speed, p_im=p_im, egr=egr), EngineConfig(seed=3))
        cycles = [engine.run_cycle(soi) for _ in range(6)]
        angles = engine.pressure_sensor.angles
        motored = cycles[:2]
        step = AnalyzerStep()
        for k, (i, o) in enumerate(cycles):
            out = step.step(k, engine.pressure_sensor.label, o.pressure_measured, i.p_ivc,
                            i.t_ivc, i.speed, i.phi_di, i.phi_ng)
            if k >= 2:
                assert out.result.valid, out.result.reason
                errors.append(out.ca50 - o.ca50)
    e = np.array(errors)
    assert abs(e.mean()) <= 0.15 and np.sqrt(np.mean(e ** 2)) <= 0.26, e


def test_default_chain_is_unbiased_over_table2():
    """40 points drawn over Table 2's ranges (the report's sensitivity sample), two measured
    motored cycles then the fired one measured 10 times, default sensor: |mean| <= 0.15 and
    RMS <= 0.26 CAD (measured -0.003 / 0.034 with the burned gas's gamma offset estimated;
    +0.055 / 0.133 without it, and +0.031 / 0.120 before it and the recalibration of
    COMBUSTION_LOSS with it: that remainder followed EGR and the mixture strength)."""
    from dualfuel_ros.studies import analyzer as ar
    s = ar._stats(ar.analysed_errors(ar.table2_cycles(40, 0), ar.DEFAULT))
    assert s["refused"] == 0 and abs(s["mean"]) <= 0.15 and s["rms"] <= 0.26, s


def test_the_burned_gas_gamma_offset_removes_the_egr_dependence():
    """The burned gas's gamma offset fitted on the expansion (combustion_analysis.
    burned_gamma_fit, a running mean in AnalyzerStep): through the default sensor at EGR 0 and
    0.5 (Case 4's range) the analysed CA50's bias moves by under 0.1 CAD (measured +0.05 /
    +0.01) and stays within 0.15; without it, by more than 0.15 (+0.23 / -0.05), the bias
    that kept the adaptive loop of analyzer/case4 outside +-0.2 CAD. The offset follows EGR
    (-0.023 / +0.009): the expansion of a diluted charge is cooler, where the analysis'
    products' gamma is furthest from this plant's."""
    from dualfuel_ros.control import analyzer as an
    bias, offset = {}, {}
    for estimate in (True, False):
        for egr in (0.0, 0.5):
            engine = Engine(Demand(speed=1200, p_im=3.0, egr=egr, phi_di=0.4, phi_ng=0.4),
                            EngineConfig(seed=1))
            step = AnalyzerStep(estimate_burned_gamma=estimate)
            e = []
            for k in range(40):
                i, o = engine.run_cycle(-4.0)
                out = step.step(k, engine.pressure_sensor.label, o.pressure_measured, i.p_ivc,
                                i.t_ivc, i.speed, i.phi_di, i.phi_ng)
                if k >= 15:
                    e.append(out.ca50 - o.ca50)
            bias[estimate, egr] = float(np.mean(e))
            offset[estimate, egr] = step.burned_gamma_offset
            if estimate:
                assert step.burned_gamma_fits == 38 and abs(
                    step.burned_gamma_offset) < an.BURNED_GAMMA_LIMIT
                assert abs(bias[estimate, egr]) <= 0.15, bias
            else:
                assert step.burned_gamma_offset == 0.0 and step.burned_gamma_fits == 0
    assert abs(bias[True, 0.5] - bias[True, 0.0]) < 0.1, bias
    assert abs(bias[False, 0.5] - bias[False, 0.0]) > 0.15, bias
    assert offset[True, 0.5] - offset[True, 0.0] > 0.02, offset


def test_combustion_loss_is_its_calibration():
    """COMBUSTION_LOSS is the median of studies.analyzer.combustion_loss_calibration (the
    coefficient that gives each Table 2 point's reference CA50 through an ideal sensor, the
    burned gas's gamma offset converged): within 3 % over its 40 points (1.85 m/s measured,
    spread 5 %; 16 % before that offset was estimated); Hohenberg's flux alone (0) is never
    enough."""
    from dualfuel_ros.studies import analyzer as ar
    k = ar.combustion_loss_calibration(40, 0)
    assert np.all(np.isfinite(k)) and np.all(k > 0.5), k
    assert abs(np.median(k) / ca.COMBUSTION_LOSS - 1.0) < 0.03, (np.median(k), k)


def test_pressure_ratio_method_lags_the_heat_release(synthetic):
    """Sellnau's pressure ratio p / p_mot - 1 as the burn curve (method pressure_ratio): valid,
    ordered, and later than the release it stands for (it weighs heat by 1 / (p V), so the
    heat released late, at lower temperature, counts more): 2.5 CAD on this trace."""
    theta, p = synthetic
    angles, meas = sample(theta, p)
    r = ca.analyse_cycle(meas, ca.AnalysisGrid(angles), P_IVC, T_IVC, SPEED,
                         method="pressure_ratio")
    assert r.valid, r.reason
    assert r.ca10 < r.ca50 < r.ca90 and 1.0 < r.ca50 - wiebe_ca50() < 4.0, r.ca50
    step = AnalyzerStep(method="pressure_ratio")
    assert step.method == "pressure_ratio"
    with pytest.raises(ValueError, match="apparent_heat_release|must be one of"):
        ca.apparent_heat_release(meas[:10], ca.AnalysisGrid(angles), 1.0, SPEED, slice(0, 10),
                                 method="pressure_ratio")


def test_implausible_traces_are_refused(synthetic):
    theta, p = synthetic
    angles, meas = sample(theta, p)
    grid = ca.AnalysisGrid(angles)
    cases = {
        "flatline": np.full(angles.size, 3.0) + 0.01 * np.sin(angles),
        "saturated": np.minimum(meas, 0.8 * meas.max()),
        "NaN": np.where(angles > 5.0, np.nan, meas),
        "samples": meas[:-3],
    }
    for reason, trace in cases.items():
        r = ca.analyse_cycle(trace, grid, P_IVC, T_IVC, SPEED)
        assert not r.valid and reason in r.reason and math.isnan(r.ca50), (reason, r.reason)
    at_full_scale = ca.analyse_cycle(meas, grid, P_IVC, T_IVC, SPEED, full_scale=0.9 * meas.max())
    assert not at_full_scale.valid and "saturated" in at_full_scale.reason


def test_a_motored_cycle_analysed_as_fired_is_a_misfire():
    engine = Engine(Demand(), EngineConfig(motored_cycles=1, cylinder_pressure=PressureSensorSpec(tdc_error=0.0)))
    inputs, out = engine.run_cycle(-5.0)
    r = ca.analyse_cycle(out.pressure_measured, ca.AnalysisGrid(engine.pressure_sensor.angles), inputs.p_ivc,
                         inputs.t_ivc, inputs.speed, fired=True)
    assert not r.valid and "misfire" in r.reason
    assert r.p_max > 80.0 and math.isfinite(r.imep)


def test_sensor_does_not_change_the_plants_random_streams():
    """The same seed gives the same CA50 (and CA50-sensor) trace whatever the pressure sensor."""
    def run(spec):
        engine = Engine(Demand(), EngineConfig(seed=5, ignition_variability=0.05,
                                               sensors={"ca50": SensorSpec(noise=0.3)},
                                               cylinder_pressure=spec))
        return [engine.run_cycle(-5.0)[1] for _ in range(6)]

    a, b = run(PressureSensorSpec()), run(PressureSensorSpec(noise=0.5, thermal_shock=1.0, resolution=0.5))
    np.testing.assert_array_equal([o.ca50 for o in a], [o.ca50 for o in b])
    np.testing.assert_array_equal([o.ca50_measured for o in a], [o.ca50_measured for o in b])
    np.testing.assert_array_equal(a[4].pressure, b[4].pressure)
    assert a[3].pressure_measured.size != b[3].pressure_measured.size


def test_sensor_chain_errors_and_grid_label():
    theta = np.linspace(-148.5, 137.0, 1429)
    p = 3.0 + 100.0 * np.exp(-(theta / 20.0) ** 2)
    sensor = PressureSensor(PressureSensorSpec(tdc_error=0.5, noise=0.0, offset_drift=0.0), theta, 0)
    np.testing.assert_allclose(grid_from_label(sensor.label), sensor.angles)
    assert sensor.angles[0] >= theta[0] + 0.5 and sensor.angles[-1] <= theta[-1] - 0.5
    meas = sensor.measure(p)
    # the peak appears 0.5 CAD late on the encoder scale, scaled by the gain, shifted by the offset
    assert abs(sensor.angles[np.argmax(meas)] - 0.4) <= 0.11 or abs(sensor.angles[np.argmax(meas)] - 0.6) <= 0.11
    assert abs(meas.max() - (103.0 * sensor.gain + sensor.offset)) < 0.1
    assert abs(sensor.gain - 1.0) <= 0.02 and abs(sensor.offset) <= 0.3
    with pytest.raises(ValueError, match="resolution"):
        PressureSensorSpec(resolution=2.0)
    with pytest.raises(ValueError, match="does not name a crank grid"):
        grid_from_label("bar")


def test_gamma_of_the_analysis_is_its_own_correlation():
    """gamma(T, lambda): air at 300 K 1.40, falling with temperature and with the share of
    products; not the plant's linear gamma(T)."""
    from dualfuel_ros.engine.thermo import gamma_of_temperature
    t = np.linspace(300.0, 2500.0, 50)
    g_air, g_burned = ca.gamma_minus_one(t), ca.gamma_minus_one(t, 0.8)
    assert abs(g_air[0] - 0.40) < 0.005
    assert np.all(np.diff(g_air) < 0) and np.all(g_burned < g_air)
    assert 0.25 < float(ca.gamma_minus_one(2000.0, 1.0)) < 0.27
    assert np.max(np.abs(g_air - (gamma_of_temperature(t) - 1.0))) > 0.01


def test_a_trace_with_a_huge_negative_offset_is_refused_without_warnings(synthetic):
    theta, p = synthetic
    angles, meas = sample(theta, p)
    with np.errstate(all="raise"):
        r = ca.analyse_cycle(meas - 50.0, ca.AnalysisGrid(angles), P_IVC, T_IVC, SPEED)
    assert r.valid  # pegging removes any offset...
    with np.errstate(all="raise"):
        r = ca.analyse_cycle(meas, ca.AnalysisGrid(angles), P_IVC + 30.0, T_IVC, SPEED,
                             peg="manifold")
    assert not r.valid and "implausible compression" in r.reason  # ...unless its reference is wrong
    with np.errstate(all="raise"):  # no compression where the pegging fits it: refused
        flat = np.where(angles < -60.0, meas[angles < -60.0].mean(), meas)
        r = ca.analyse_cycle(flat, ca.AnalysisGrid(angles), P_IVC, T_IVC, SPEED)
    assert not r.valid and "implausible compression" in r.reason
    r = ca.analyse_cycle(meas, ca.AnalysisGrid(angles), -P_IVC, T_IVC, SPEED)
    assert not r.valid and "IVC state not usable" in r.reason


def test_case_keys_of_the_pressure_sensor_and_the_ca50_source(tmp_path):
    from dualfuel_ros.cases import CaseError, load_case, parse_case
    from dualfuel_ros.resources import config_path
    for name in ("case1", "case4", "noise"):
        assert load_case(config_path("cases", "analyzer", f"{name}.yaml")).ca50_source == "analyzer"
    assert load_case(config_path("cases", "case1.yaml")).ca50_source == "sensor"
    doc = {"name": "x", "duration": 1.0, "controllers": ["adaptive"], "ca50_source": "analyzer",
           "initial": dict(speed=1200, p_im_gauge=2, t_im=300, phi_di=0.4, phi_ng=0.4, egr=0.25,
                           ca50_ref=8)}
    for bad, message in (({"ca50_source": "magic"}, "ca50_source='magic': must be one of"),
                         ({"plant": {"sensors": {"cylinder_pressure": {"tdc_error": 5}}}},
                          "plant.sensors.cylinder_pressure.tdc_error=5.0: must be between -2 and 2"),
                         ({"plant": {"sensors": {"cylinder_pressure": {"gain": 1}}}},
                          "plant.sensors.cylinder_pressure.gain=1: unknown key")):
        with pytest.raises(CaseError, match=re.escape(message)):
            parse_case({**doc, **bad}, "x.yaml")


def test_compiled_analysis_equals_the_numpy_reference():
    """control/analysis_kernel.py (numba) against the numpy code it replaces: two operating
    points, motored then fired cycles, gross and net release, polytropic and manifold pegging,
    with the same AnalyzerStep in each process; the burned-fraction and release curves, and
    the fired-cycle compression ratio and the burned gas's gamma fit of each fired cycle."""
    import json
    import os
    import subprocess
    import sys
    code = (
        "import json\n"
        "from dualfuel_ros.control import combustion_analysis as ca\n"
        "from dualfuel_ros.control.analyzer import AnalyzerStep\n"
        "from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig\n"
        "out = [ca.warm_kernels()]\n"
        "for speed, p_im, egr, soi in ((1200, 2.9, 0.0, -15.0), (1500, 4.3, 0.4, -12.0)):\n"
        "    engine = Engine(Demand(speed=speed, p_im=p_im, egr=egr), EngineConfig(seed=3))\n"
        "    for method, peg in (('gross', 'polytropic'), ('net', 'polytropic'),\n"
        "                        ('gross', 'manifold')):\n"
        "        step = AnalyzerStep(method=method, peg=peg)\n"
        "        for k in range(5):\n"
        "            i, o = engine.run_cycle(soi)\n"
        "            r = step.step(k, engine.pressure_sensor.label, o.pressure_measured, i.p_ivc,\n"
        "                          i.t_ivc, i.speed, i.phi_di, i.phi_ng).result\n"
        "            cr = ca.fired_compression_ratio(o.pressure_measured, step.grid, i.p_ivc,\n"
        "                                            i.t_ivc, i.speed, step.heat_scale,\n"
        "                                            r.offset,\n"
        "                                            r.ca10 - 5.0 if r.valid else -10.0)\n"
        "            curves = [float(r.burned_fraction @ r.theta), float(r.heat_release.sum())]\n"
        "            out.append([r.ca10, r.ca50, r.ca90, r.imep, r.p_max, r.dp_max, r.offset,\n"
        "                        r.polytropic_index, r.ringing_intensity, r.q_total,\n"
        "                        step.compression_ratio, step.gamma_offset, cr,\n"
        "                        *(curves if r.valid else [0.0, 0.0]), r.burned_gamma_fit,\n"
        "                        step.burned_gamma_offset])\n"
        "print(json.dumps(out))\n")
    runs = {}
    for kernel in ("numba", "numpy"):
        env = dict(os.environ, DUALFUEL_ANALYZER_KERNEL=kernel)
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True)
        runs[kernel] = json.loads(proc.stdout.splitlines()[-1])
    assert runs["numba"][0] is True and runs["numpy"][0] is False  # which one ran
    a, b = (np.array(runs[k][1:], dtype=float) for k in ("numba", "numpy"))
    fired = np.r_[2:15, 17:30]  # each engine's first two cycles are motored
    assert a.shape == (30, 17) and np.all(np.isfinite(a[fired][:, [0, 1, 2, 3, 12]]))
    gross = np.r_[2:5, 10:15, 17:20, 25:30]  # the burned gas's gamma is fitted on gross releases
    assert np.all(np.isfinite(a[gross, 15])) and np.all(np.isnan(a[5:10, 15]))
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=True), np.nanmax(
        np.abs(a - b) / np.maximum(np.abs(b), 1e-9), axis=0)
