"""The plant's per-cycle work compiled (issue 24 item 1) against its numpy reference path.

The compiled cycle (kernel._compose_cycle at IVC; kernel._march, then kernel._finish_cycle
after the SOI) must give the plant's numbers bit for bit: the loop and the graph share the plant,
and no shipped result may move. The reference is the same plant with ``kernel.unfused()``: the
numpy helpers (fresh-charge temperature, residual gas, overlap backflow, limits, the pressure
sensor's numpy.interp and draws) around the same compiled kernel.
"""

import dataclasses
import math
import tracemalloc

import numpy as np
import pytest

from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine import kernel, limits
from dualfuel_ros.engine.description import load_engine
from dualfuel_ros.engine.geometry import TABLE1
from dualfuel_ros.engine.multicylinder import draw_deviations
from dualfuel_ros.engine.plant import (
    CylinderDeviation,
    Demand,
    Engine,
    EngineConfig,
    MultiCylinderEngine,
    compose_charge,
    residual_state,
)
from dualfuel_ros.engine.pressure_sensor import PressureSensor, PressureSensorSpec
from dualfuel_ros.engine.sensors import DEFAULT_SENSORS, Fault, SensorSpec

pytestmark = [pytest.mark.unit,
              pytest.mark.skipif(kernel.kernel_name() != "numba", reason="numba not available")]

CONFIGS = {
    "noisy, faults, thermal shock": EngineConfig(
        seed=3, ignition_variability=0.05, burn_variability=0.05,
        sensors={"ca50": SensorSpec(noise=0.5), "p_ivc": SensorSpec(noise=0.02, lag=0.01),
                 "o2_intake": SensorSpec(bias=0.001)},
        faults=(Fault(type="soi_loss", start=0.3, end=0.5),
                Fault(type="stuck", start=0.2, end=0.6, sensor="t_ivc"),
                Fault(type="nan", start=0.5, end=0.7, sensor="o2_exhaust")),
        cylinder_pressure=PressureSensorSpec(noise=0.05, tdc_error=0.3, thermal_shock=1.0)),
    "default sensors, saturating transducer": EngineConfig(
        seed=5, sensors=dict(DEFAULT_SENSORS), wall_heat_scale=1.3, motored_cycles=0,
        cylinder_pressure=PressureSensorSpec(resolution=0.5, tdc_error=-0.7, full_scale=150.0,
                                             offset_drift=0.0)),
    "cat_scote, ideal transducer, no air-path lag": EngineConfig(
        seed=7, engine=load_engine("cat_scote"), cylinder_pressure=PressureSensorSpec.ideal(0.1),
        egr_delay=0.0, manifold_time_constant=0.0),
}


def _demand(k: int) -> Demand:
    return Demand(speed=1200.0 + 40.0 * k, egr=0.25 - 0.015 * k, p_im=3.0 + 0.05 * k,
                  phi_ng=0.4 + 0.01 * k)


def _same(a, b, where):
    """Exact equality (NaN equal to NaN) of two cycles' fields."""
    for name in a:
        x, y = a[name], b[name]
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), f"{where}: {name}"
        elif isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), f"{where}: {name}"
        else:
            assert x == y, f"{where}: {name} {x!r} != {y!r}"


def _run_one(config, cycles=12):
    engine = Engine(Demand(), config)
    rows = []
    for k in range(cycles):
        inputs, out = engine.run_cycle(-10.0 + 0.37 * k + (40.0 if k == 9 else 0.0), _demand(k))
        rows.append((vars(inputs).copy(), vars(out).copy()))
    return rows


@pytest.mark.parametrize("name", list(CONFIGS))
def test_compiled_cycle_equals_the_numpy_helpers_bit_for_bit(name):
    fused = _run_one(CONFIGS[name])
    with kernel.unfused():
        reference = _run_one(CONFIGS[name])
    for k, ((i1, o1), (i2, o2)) in enumerate(zip(fused, reference)):
        _same(i1, i2, f"cycle {k} inputs")
        _same(o1, o2, f"cycle {k} outputs")
    # the runs do exercise the cases: fired cycles, a clamped SOI, a measured trace
    assert any(math.isfinite(o["ca50"]) for _, o in fused)
    assert any(o["soi_clamped"] for _, o in fused)


def test_six_cylinders_with_deviations_equal_the_numpy_helpers():
    deviations = draw_deviations(6)
    assert any(d.compression_ratio for d in deviations)

    def run():
        engine = MultiCylinderEngine(Demand(), CONFIGS["noisy, faults, thermal shock"], 6,
                                     deviations)
        rows = []
        for k in range(4):
            inputs, outs = engine.run_cycle({c: -10.0 + 0.1 * c + 0.2 * k for c in range(1, 7)},
                                            Demand(speed=1400.0, egr=0.2 + 0.01 * k))
            rows.append(([vars(i).copy() for i in inputs.cylinders],
                         {c: vars(o).copy() for c, o in outs.items()}))
        return rows

    fused = run()
    with kernel.unfused():
        reference = run()
    for k, ((ins1, outs1), (ins2, outs2)) in enumerate(zip(fused, reference)):
        for c, (a, b) in enumerate(zip(ins1, ins2)):
            _same(a, b, f"cycle {k} cylinder {c + 1} inputs")
        for c in outs1:
            _same(outs1[c], outs2[c], f"cycle {k} cylinder {c} outputs")


def test_compose_cycle_equals_compose_charge():
    geometry = TABLE1
    for egr, speed, residual_t, fired in ((0.25, 1200.0, 800.0, True), (0.0, 1500.0, 950.0, True),
                                          (0.4, 900.0, 700.0, False)):
        d = Demand(speed=speed, egr=egr)
        ref, t_ref = compose_charge(d, fired, 2.1e-4, residual_t, 0.11, 289.0, egr, 0.12,
                                    geometry, 450.0)
        out = np.empty((20, 1))
        t_ivc = kernel._compose_cycle(d.p_im, d.t_im, speed, d.phi_di, d.phi_ng, egr, 0.12,
                                      2.1e-4, residual_t, 0.11, 289.0, fired,
                                      kernel.ivc_volume(geometry), 450.0,
                                      float(gx.egr_cooler_effectiveness(egr, speed, d.p_im)),
                                      float(gx.induction_effectiveness(speed, d.p_im)), out)
        assert t_ivc == t_ref
        comp = kernel.composition_from(out)
        for f in dataclasses.fields(comp.charge):
            assert getattr(comp.charge, f.name)[0] == getattr(ref.charge, f.name)[0], f.name
        assert comp.x_r[0] == ref.x_r[0] and comp.x_o2_exhaust[0] == ref.x_o2_exhaust[0]


def test_finish_cycle_equals_limits_sensor_and_residual_references():
    """_finish_cycle on a fired trace against limits.trace_quantities, PressureSensor.measure
    (numpy.interp, also at samples on grid points and outside the grid) and residual_state."""
    engine = Engine(Demand())
    for _ in range(3):
        engine.run_cycle(-6.0)
    engine.start_cycle()
    comp = engine.cylinders[1].composition()
    res = kernel.closed_cycle(comp.charge, -6.0, TABLE1, engine.theta)
    theta, p, xb = engine.theta, res.pressure[0], res.burned_fraction[0]
    spec = PressureSensorSpec(noise=0.05, thermal_shock=1.5, full_scale=100.0, tdc_error=0.0)
    a, b = (PressureSensor(spec, theta, seed=4) for _ in range(2))
    for s in (a, b):  # samples on grid points, between them, left and right of the grid
        s.true_angles = np.concatenate([theta[[0, 5, 700]], [theta[0] - 1.0, theta[-1] + 1.0],
                                        0.5 * (theta[10:20] + theta[11:21]), theta[-1:]])
        s.angles = s.true_angles + s.spec.tdc_error
        j = np.clip(np.searchsorted(theta, s.true_angles, side="right") - 1, 0, theta.size - 1)
        kind = np.where(theta[j] == s.true_angles, 1, 0)
        kind[s.true_angles < theta[0]] = 2
        kind[s.true_angles > theta[-1]] = 3
        s.plan = np.ascontiguousarray(np.stack([j, kind]).astype(np.int64))
        s._z = np.zeros(s.angles.size)
    expected = b.measure(p, xb)
    grid = kernel.plant_grid(theta, TABLE1)
    par = kernel.plant_constants(theta, TABLE1, 450.0, 1.0, a)
    scratch = np.stack([res.temperature[0], res.p_motored[0], xb, xb, np.zeros_like(xb)])
    p_meas, out = np.empty(a.angles.size), np.empty(len(kernel.PLANT_RESULTS))
    t_ivc = float(comp.charge.t_ivc[0])
    kernel._finish_cycle(grid, par, a.plan, a.true_angles, a._z, a.pcg_state(), scratch,
                         np.ascontiguousarray(p), p_meas, out, a.offset, 1200.0,
                         engine.demand.p_im, t_ivc)
    assert np.array_equal(p_meas, expected)
    assert (p_meas == 100.0).any() and out[15] == b.offset
    q = limits.trace_quantities(theta, p, 1200.0, t_ivc, TABLE1)
    got = dict(zip(kernel.PLANT_RESULTS, out.tolist()))
    for name in ("p_max", "dp_max", "t_max", "ringing_intensity"):
        assert got[name] == float(q[name][0]), name
    m_r, t_r = residual_state(res, engine.demand.p_im, TABLE1, 1200.0)
    assert (got["residual_mass"], got["residual_t"]) == (m_r, t_r)
    # a trace with a NaN (a diverged cycle): the limits are NaN, as numpy's max makes them
    p_nan = np.ascontiguousarray(p)
    p_nan[700] = math.nan
    kernel._finish_cycle(grid, par, a.plan, a.true_angles, a._z, a.pcg_state(), scratch, p_nan,
                         p_meas, out, a.offset, 1200.0, engine.demand.p_im, t_ivc)
    q = limits.trace_quantities(theta, p_nan, 1200.0, t_ivc, TABLE1)
    for name in ("p_max", "dp_max", "t_max"):
        assert math.isnan(out[kernel.PLANT_RESULTS.index(name)]), name
        assert math.isnan(float(q[name][0])), name


def test_compiled_cycle_allocates_only_the_published_traces():
    """Per cycle the compiled plant allocates the true and the measured trace (K + J floats)
    and small objects; the numpy path allocates several (K,) temporaries more."""
    def peak_of_one_cycle():
        engine = Engine(Demand())
        for _ in range(4):
            engine.run_cycle(-5.0)
        tracemalloc.start()
        try:
            base = tracemalloc.get_traced_memory()[0]
            out = engine.run_cycle(-5.0)[1]
            peak = tracemalloc.get_traced_memory()[1] - base
        finally:
            tracemalloc.stop()
        return peak, out.pressure.nbytes + out.pressure_measured.nbytes

    peak, published = peak_of_one_cycle()
    assert peak < published + 8192, (peak, published)
    with kernel.unfused():
        peak_reference, _ = peak_of_one_cycle()
    assert peak_reference > published + 3 * 1429 * 8


def test_numpy_kernel_runs_the_reference_path():
    with kernel.implementation("numpy"):
        assert not kernel.fused()
        engine = Engine(Demand(), EngineConfig(motored_cycles=0))
        out = engine.run_cycle(-5.0)[1]
        assert engine.cylinders[1].fast is None and math.isfinite(out.ca50)
    assert kernel.fused()


def test_unknown_deviation_free_cylinder_keeps_its_geometry():
    engine = MultiCylinderEngine(Demand(), EngineConfig(), 2,
                                 (CylinderDeviation(), CylinderDeviation(compression_ratio=-1.0)))
    engine.run_cycle(-5.0)
    grids = [engine.cylinders[c].fast.grid for c in (1, 2)]
    assert not np.array_equal(grids[0][1], grids[1][1])  # V(theta) of CR 17 and CR 16


def test_compiled_normals_are_numpys_and_hand_the_stream_back():
    """kernel._standard_normal on the sensor's PCG64 state gives numpy's standard_normal draws
    (ziggurat tails and wedges included), and the sensor's rng continues where it stopped."""
    spec = PressureSensorSpec()
    a, b = (PressureSensor(spec, np.linspace(-148.4, 137.0, 1428), seed=11, stream=2)
            for _ in range(2))
    st = a.pcg_state()
    n = 200_000
    got = np.array([kernel._standard_normal(st) for _ in range(n)])
    expected = b.rng.standard_normal(n)
    assert np.array_equal(got, expected)
    assert np.abs(got).max() > kernel._ZIG_R  # the tail beyond the ziggurat's base was drawn
    assert a.rng.standard_normal() == b.rng.standard_normal()
    assert a.pcg_state() is not st  # taken again from numpy's generator, where it was left
    # the buffer fill of the plant's cycle (state in registers): the same draws, and the state
    filled = np.empty(n)
    kernel._fill_normals(a.pcg_state(), filled)
    assert np.array_equal(filled, b.rng.standard_normal(n))
    assert np.abs(filled).max() > kernel._ZIG_R
    assert a.rng.standard_normal() == b.rng.standard_normal()
