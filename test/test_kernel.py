"""The compiled closed-cycle kernel against the numpy reference (dualfuel_ros/engine/cycle.py).

Where both run the same discrete equations (the kernel's exact mid-point variant and the
reference's Picard passes, both converged), they agree to 1e-6; the plant's kernel (one
extrapolated mid-point evaluation per step) agrees with the converged reference within 0.02 CAD
in SOC and CA50 and 0.2 % in pressure. Over Table 2's ranges: its 128 corners, its centre and
Latin-hypercube points, with cycle-to-cycle variability on.
"""

import itertools
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from dualfuel_ros.engine import cycle, kernel
from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig
from dualfuel_ros.studies.calibration import TABLE2_RANGES

pytestmark = [pytest.mark.unit,
              pytest.mark.skipif(kernel.kernel_name() != "numba",
                                 reason="numba kernel not available here")]

NAMES = ("speed_rpm", "p_ivc_bar", "t_ivc_k", "phi_di", "phi_ng", "egr", "soi_cad")
CONVERGED_PASSES = 40


def table2_points(n_random=48, seed=1):
    """Table 2's corners, its centre and Latin-hypercube points: dict of (M,) arrays."""
    from scipy.stats import qmc  # not at collection: scipy.stats takes ~1.5 s CPU to import
    lo = np.array([TABLE2_RANGES[k][0] for k in NAMES])
    hi = np.array([TABLE2_RANGES[k][1] for k in NAMES])
    corners = np.array(list(itertools.product((0.0, 1.0), repeat=len(NAMES))))
    u = np.vstack([corners, np.full((1, len(NAMES)), 0.5),
                   qmc.LatinHypercube(d=len(NAMES), seed=seed).random(n_random)])
    x = lo + u * (hi - lo)
    return dict(zip(NAMES, x.T))


def charges(points, seed=2):
    """Trapped charges at the points (residual and EGR O2 varied too) and variability scales."""
    rng = np.random.default_rng(seed)
    m = len(points["speed_rpm"])
    comp = gx.trapped_charge(points["p_ivc_bar"], points["t_ivc_k"], points["speed_rpm"],
                             points["phi_di"], points["phi_ng"], points["egr"],
                             rng.uniform(0.05, 0.15, m), rng.uniform(1e-4, 4e-4, m),
                             rng.uniform(0.05, 0.15, m), True)
    delay = np.exp(0.15 * rng.standard_normal(m))
    burn = np.exp(0.1 * rng.standard_normal(m))
    return comp.charge, points["soi_cad"], delay, burn


T_WALLS = np.linspace(430.0, 470.0, 177)
"""A wall temperature per point (the six-cylinder engine's cylinders differ in it)."""


def converged_reference(monkeypatch, charge, soi, delay, burn, t_wall=450.0):
    monkeypatch.setattr(cycle, "MOTORED_PASSES", CONVERGED_PASSES)
    monkeypatch.setattr(cycle, "FIRED_PASSES", CONVERGED_PASSES)
    return cycle.closed_cycle(charge, np.asarray(soi), delay_scale=delay, burn_scale=burn,
                              t_wall=t_wall)


@pytest.fixture(scope="module")
def table2():
    """Charges, SOI and variability over Table 2, and the converged reference's cycles there."""
    charge, soi, delay, burn = charges(table2_points())
    with pytest.MonkeyPatch.context() as mp:
        ref = converged_reference(mp, charge, soi, delay, burn, T_WALLS)
    return charge, soi, delay, burn, ref


def test_exact_variant_equals_converged_reference_to_1e_6(table2):
    charge, soi, delay, burn, ref = table2
    res = kernel._compiled_closed_cycle(charge, soi, delay_scale=delay, burn_scale=burn,
                                        t_wall=T_WALLS, corrections=4)
    assert np.all(np.isfinite(ref.soc)) and np.all(np.isfinite(ref.ca50))
    for name in ("soc", "ca50"):
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=0, atol=1e-6,
                                   err_msg=name)
    for name in ("pressure", "temperature", "p_motored", "burned_fraction", "imep",
                 "q_released", "q_wall", "ng_integral_at_soi", "ignition_delay_ms",
                 "premixed_fraction", "burn_duration_diffusion", "p_evo", "t_evo"):
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=1e-6,
                                   atol=1e-12, err_msg=name)


def test_plant_kernel_within_tolerance_of_converged_reference(table2):
    charge, soi, delay, burn, ref = table2
    res = kernel.closed_cycle(charge, soi, delay_scale=delay, burn_scale=burn, t_wall=T_WALLS)
    assert kernel.CORRECTIONS == 0  # the fast variant is the one tested here
    assert np.max(np.abs(res.soc - ref.soc)) < 0.02
    assert np.max(np.abs(res.ca50 - ref.ca50)) < 0.02
    assert np.max(np.abs(res.pressure / ref.pressure - 1.0)) < 2e-3
    assert np.max(np.abs(res.p_motored / ref.p_motored - 1.0)) < 2e-3
    np.testing.assert_allclose(res.imep, ref.imep, rtol=2e-3)
    # the same algorithm for the burn given SOC: burned fraction to rounding once SOC agrees
    np.testing.assert_allclose(res.q_released, ref.q_released, rtol=1e-6)


def test_single_cycle_path_equals_vectorised_path(table2):
    charge, soi, delay, burn, _ = table2
    many = kernel.closed_cycle(charge, soi, delay_scale=delay, burn_scale=burn, t_wall=T_WALLS)
    for k in (0, 77, 128, len(soi) - 1):
        one = kernel.closed_cycle(cycle.Charge(**{f: getattr(charge, f)[k:k + 1] for f in
                                                  kernel._CHARGE_FIELDS}),
                                  float(soi[k]), delay_scale=float(delay[k]),
                                  burn_scale=float(burn[k]), t_wall=float(T_WALLS[k]))
        np.testing.assert_array_equal(one.pressure[0], many.pressure[k])
        assert one.ca50[0] == many.ca50[k] and one.soc[0] == many.soc[k]


def test_motored_cycle_and_misfire_have_no_soc(monkeypatch):
    comp = gx.trapped_charge(3.0, 380.0, 1200.0, 0.4, 0.4, 0.25, 0.1, 2e-4, 0.1, fired=False)
    ref = converged_reference(monkeypatch, comp.charge, np.array([-12.0]), 1.0, 1.0)
    res = kernel.closed_cycle(comp.charge, -12.0)
    assert np.isnan(res.soc[0]) and np.isnan(res.ca50[0]) and np.isnan(ref.soc[0])
    assert res.q_released[0] == 0.0
    np.testing.assert_array_equal(res.pressure, res.p_motored)
    np.testing.assert_allclose(res.pressure, ref.pressure, rtol=2e-3)
    np.testing.assert_allclose(res.ng_integral_at_soi, ref.ng_integral_at_soi, rtol=1e-3)
    # an ignition delay so long that the integral never reaches 1: a misfire, NaN as the reference
    fired = gx.trapped_charge(3.0, 380.0, 1200.0, 0.4, 0.4, 0.25, 0.1, 2e-4, 0.1, fired=True)
    ref = converged_reference(monkeypatch, fired.charge, np.array([-12.0]), 1e6, 1.0)
    res = kernel.closed_cycle(fired.charge, -12.0, delay_scale=1e6)
    assert np.isnan(ref.soc[0]) and np.isnan(res.soc[0]) and np.isnan(res.ca50[0])
    assert res.premixed_fraction[0] == pytest.approx(ref.premixed_fraction[0], rel=1e-12)


def test_gas_exchange_kernels_equal_the_reference():
    rng = np.random.default_rng(3)
    m = 64
    args = (rng.uniform(1.0, 6.0, m), rng.uniform(300, 420, m), rng.uniform(600, 2400, m),
            rng.uniform(0.05, 0.8, m), rng.uniform(0.0, 0.9, m), rng.uniform(0.0, 0.6, m),
            rng.uniform(0.0, 0.2314, m), rng.uniform(0.0, 5e-4, m), rng.uniform(0.0, 0.2314, m),
            rng.uniform(0, 1, m) > 0.3)
    ref, res = gx.trapped_charge(*args), kernel.trapped_charge(*args)
    for name in kernel._CHARGE_FIELDS:
        np.testing.assert_allclose(getattr(res.charge, name), getattr(ref.charge, name),
                                   rtol=1e-12, err_msg=name)
    for name in kernel._COMPOSITION_FIELDS:
        # atol: the exhaust O2 of an O2-limited charge is a difference of equal masses, 0 to
        # rounding (1e-17) in both
        np.testing.assert_allclose(getattr(res, name), getattr(ref, name), rtol=1e-12,
                                   atol=1e-15, err_msg=name)
    one = kernel.trapped_charge(*(float(a[5]) for a in args[:9]), bool(args[9][5]))
    assert one.charge.q_fuel[0] == pytest.approx(ref.charge.q_fuel[5], rel=1e-12)
    assert one.x_o2_exhaust[0] == pytest.approx(ref.x_o2_exhaust[5], rel=1e-12)
    p_evo, t_evo, p_exh = rng.uniform(3, 12, m), rng.uniform(700, 1400, m), rng.uniform(1, 6, m)
    for r, k in zip(gx.residual_gas(p_evo, t_evo, p_exh), kernel.residual_gas(p_evo, t_evo, p_exh)):
        np.testing.assert_allclose(k, r, rtol=1e-12)
    assert kernel.ivc_temperature(300.0, 800.0, 0.04) == pytest.approx(
        float(gx.ivc_temperature(300.0, 800.0, 0.04)), rel=1e-15)


def test_engine_cycles_with_variability_match_the_converged_reference(monkeypatch):
    config = EngineConfig(seed=5, ignition_variability=0.1, burn_variability=0.1)
    demands = [Demand(), Demand(speed=1500.0, egr=0.45, phi_ng=0.65), Demand(phi_di=0.25)]

    def run():
        engine = Engine(demands[0], config)
        out = []
        for k in range(12):
            engine.start_cycle(demands[k // 4])
            out.append(engine.finish_cycle(-14.0 + 0.3 * k))
        return out

    fast = run()
    monkeypatch.setitem(kernel._state, "name", "numpy")
    monkeypatch.setattr(cycle, "MOTORED_PASSES", CONVERGED_PASSES)
    monkeypatch.setattr(cycle, "FIRED_PASSES", CONVERGED_PASSES)
    slow = run()
    assert sum(np.isfinite(o.ca50) for o in fast) == 10  # the first two cycles are motored
    for f, s in zip(fast, slow):
        assert f.soi == s.soi
        assert np.isnan(f.ca50) == np.isnan(s.ca50)
        if np.isfinite(s.ca50):
            assert abs(f.ca50 - s.ca50) < 0.02 and abs(f.soc - s.soc) < 0.02
        assert np.max(np.abs(f.pressure / s.pressure - 1.0)) < 2e-3


def test_compile_failure_falls_back_to_the_reference_with_one_warning(monkeypatch):
    def broken(*args):
        raise RuntimeError("simulated LLVM failure")

    monkeypatch.setitem(kernel._state, "name", None)
    monkeypatch.setitem(kernel._state, "compile_s", None)
    monkeypatch.setattr(kernel, "_march", broken)
    comp = gx.trapped_charge(3.0, 380.0, 1200.0, 0.4, 0.4, 0.25, 0.1, 2e-4, 0.1, True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        a = kernel.closed_cycle(comp.charge, -12.0)
        b = kernel.closed_cycle(comp.charge, -12.0)
        assert kernel.kernel_name() == "numpy"
    assert len([w for w in caught if "numpy reference" in str(w.message)]) == 1
    assert "simulated LLVM failure" in str(caught[0].message)
    ref = cycle.closed_cycle(comp.charge, np.array([-12.0]))
    np.testing.assert_array_equal(a.pressure, ref.pressure)
    np.testing.assert_array_equal(b.ca50, ref.ca50)
    assert kernel.kernel_info()["reason"].startswith("the numba kernel did not compile")


def test_environment_selects_the_reference_with_one_warning():
    code = ("import warnings, numpy as np\n"
            "warnings.simplefilter('always')\n"
            "from dualfuel_ros.engine import kernel\n"
            "from dualfuel_ros.engine.plant import Engine\n"
            "e = Engine()\n"
            "for _ in range(3): e.run_cycle(-10.0)\n"
            "print(kernel.kernel_name())\n")
    env = {**os.environ, "DUALFUEL_KERNEL": "numpy"}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["numpy"]
    assert proc.stderr.count("RuntimeWarning") == 1
    assert "DUALFUEL_KERNEL=numpy" in proc.stderr


def test_cache_directory_falls_back_when_the_package_is_read_only(monkeypatch, tmp_path):
    package = os.path.dirname(kernel.__file__)
    real_access = os.access
    # set (to "", which counts as unset) through monkeypatch, so that what the fallback sets is
    # undone after the test: a NUMBA_CACHE_DIR left in this worker's environment sent every node
    # process it started later to an empty cache (a full compile at start-up: "plant stopped
    # responding" in test_loop's --processes run on a fresh clone)
    monkeypatch.setenv("NUMBA_CACHE_DIR", "")
    monkeypatch.setattr(os, "access",
                        lambda path, mode: False if str(path).startswith(package)
                        else real_access(path, mode))
    monkeypatch.setenv("HOME", str(tmp_path))
    kernel._cache_dir_fallback()
    target = os.environ["NUMBA_CACHE_DIR"]
    assert target.startswith(str(tmp_path)) and os.path.isdir(target)
