"""Sanity tests of the virtual engine, as an engine engineer would run them."""

import math

import numpy as np
import pytest

from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine.airpath import EgrPath
from dualfuel_ros.engine.cycle import closed_cycle, crank_grid, solve_first_law
from dualfuel_ros.engine.geometry import TABLE1
from dualfuel_ros.engine.heat_transfer import T_WALL, woschni_coefficient
from dualfuel_ros.engine.plant import Demand, Engine, EngineConfig, steady_state
from dualfuel_ros.engine.sensors import SensorSpec
from dualfuel_ros.engine.thermo import X_O2_AIR, gamma_of_temperature

pytestmark = pytest.mark.unit

NOMINAL = dict(speed=1200.0, p_ivc=3.5, t_ivc=390.0, phi_di=0.4, phi_ng=0.4, egr=0.25, soi=-15.0)
TABLE_A = [  # (speed, phi_ng, egr) of every first and second condition of Table A
    (1200, 0.4, 0.25), (1500, 0.4, 0.25), (1200, 0.3, 0.25), (1200, 0.5, 0.25),
    (1200, 0.4, 0.0), (1200, 0.4, 0.5), (1500, 0.5, 0.25), (1200, 0.3, 0.0), (1500, 0.5, 0.5),
]


def motored_charge(p_ivc=3.0, t_ivc=380.0, speed=1200.0):
    return gx.trapped_charge(p_ivc, t_ivc, speed, 0.4, 0.4, 0.25, 0.1, 2e-4, 0.1, fired=False).charge


def test_grid_step_and_span():
    theta = crank_grid()
    assert theta[0] == TABLE1.theta_ivc and theta[-1] == TABLE1.theta_evo
    assert np.diff(theta).max() <= 0.2 + 1e-12


def test_motored_trace_against_polytropic_compression():
    charge = motored_charge()
    theta = crank_grid()
    t, p, q_wall = solve_first_law(theta, charge)
    v = TABLE1.volume(theta)
    tdc = np.argmin(np.abs(theta))
    n_eff = math.log(p[0, tdc] / p[0, 0]) / math.log(v[0] / v[tdc])
    # heat loss makes the effective polytropic exponent lower than gamma at IVC (~1.39)
    assert 1.30 < n_eff < float(gamma_of_temperature(380.0))
    # compression is close to polytropic with that exponent over the whole stroke
    poly = p[0, 0] * (v[0] / v[: tdc + 1]) ** n_eff
    assert np.max(np.abs(p[0, : tdc + 1] / poly - 1.0)) < 0.04
    # peak motored pressure sits slightly before TDC because of heat loss
    assert -2.0 < theta[np.argmax(p[0])] <= 0.0
    assert q_wall[0, :tdc].sum() > 0.0


def test_first_law_solver_against_direct_ode_integration():
    """The integrating-factor/Picard solution against scipy's RK45 on
    m c_v(T) dT/dtheta = -p dV/dtheta - dQ_wall/dtheta (motored, Woschni)."""
    charge = motored_charge(p_ivc=3.0, t_ivc=380.0, speed=1350.0)
    theta = crank_grid()
    t_grid, p_grid, _ = solve_first_law(theta, charge)
    m, r, n = float(charge.mass[0]), float(charge.r_gas[0]), 1350.0
    ref = TABLE1.displacement * 380.0 / (100.0 * 3.0 * TABLE1.volume(theta[0]))
    sp = TABLE1.mean_piston_speed(n)

    def rhs(th, y):
        temp = y[0]
        vol = TABLE1.volume(th)
        pres = m * r * temp / vol
        h = woschni_coefficient(pres * 1e-5, temp, TABLE1.bore, sp, 0.0, ref, False)
        dq_wall = h * TABLE1.wall_area(th) * (temp - T_WALL) / (6.0 * n)
        cv = r / (gamma_of_temperature(temp) - 1.0)
        return [(-pres * TABLE1.dvolume_dtheta(th) - dq_wall) / (m * cv)]

    from scipy.integrate import solve_ivp  # here: scipy.integrate costs every worker ~1 s CPU
    sol = solve_ivp(rhs, (theta[0], theta[-1]), [380.0], t_eval=theta, rtol=1e-8, atol=1e-6)
    assert np.max(np.abs(sol.y[0] - t_grid[0])) < 1.0  # K, whole cycle


def test_heat_released_equals_fuel_energy_times_efficiency():
    comp = gx.trapped_charge(3.5, 390.0, 1200.0, 0.4, 0.4, 0.25, 0.08, 2e-4, 0.08, True)
    res = closed_cycle(comp.charge, np.array([-12.0]))
    expected = comp.fuel_energy[0] * comp.combustion_efficiency[0]
    assert 0.9 < comp.combustion_efficiency[0] < 1.0
    assert res.q_released[0] == pytest.approx(expected, rel=2e-3)
    # an independent look from the pressure trace alone: apparent (net) heat release
    # dQ_net = d(pV)/(gamma - 1) + p dV, plus wall heat, gives back the heat released
    v = TABLE1.volume(res.theta)
    p = res.pressure[0] * 1e5
    pv = p * v
    t_mid = 0.5 * (res.temperature[0, 1:] + res.temperature[0, :-1])
    q_net = np.sum(np.diff(pv) / (gamma_of_temperature(t_mid) - 1.0) + 0.5 * (p[1:] + p[:-1]) * np.diff(v))
    assert q_net + res.q_wall[0] == pytest.approx(expected, rel=0.02)
    # heat loss is a realistic share of the fuel energy for a heavy-duty engine
    assert 0.05 < res.q_wall[0] / expected < 0.3


def perturbed(**changes):
    point = dict(NOMINAL)
    point.update(changes)
    return point


@pytest.mark.parametrize("name, low, high, soc_sign, ca50_sign", [
    ("soi", -18.0, -12.0, +1, +1),       # later injection, later combustion
    ("p_ivc", 3.0, 4.0, -1, -1),         # denser, hotter compression: shorter delay
    ("t_ivc", 375.0, 405.0, -1, -1),     # hotter charge: shorter delay
    ("egr", 0.1, 0.4, +1, +1),           # less O2: longer delay, slower burn
    ("phi_di", 0.3, 0.5, -1, -1),        # bigger pilot: shorter delay, faster burn
    ("phi_ng", 0.3, 0.6, +1, +1),        # methane inhibits the pilot's ignition
    ("speed", 1200.0, 1500.0, +1, +1),   # same time, more crank angle
])
def test_each_input_moves_soc_and_ca50_the_right_way(name, low, high, soc_sign, ca50_sign):
    lo = steady_state(**perturbed(**{name: low}))
    hi = steady_state(**perturbed(**{name: high}))
    if name == "soi":  # SOI itself moves SOC; compare timing, not delay
        assert np.sign(hi["soc"][0] - lo["soc"][0]) == soc_sign
    else:
        assert np.sign((hi["soc"] - hi["soi"])[0] - (lo["soc"] - lo["soi"])[0]) == soc_sign
    assert np.sign(hi["ca50"][0] - lo["ca50"][0]) == ca50_sign


def test_ignition_follows_injection_by_1_to_10_cad_over_table2():
    rng = np.random.default_rng(7)
    m = 300
    pts = dict(speed=rng.uniform(1200, 1500, m), p_ivc=rng.uniform(2.85, 4.37, m),
               t_ivc=rng.uniform(372.56, 408.87, m), phi_di=rng.uniform(0.2, 0.5, m),
               phi_ng=rng.uniform(0.2, 0.7, m), egr=rng.uniform(0.0, 0.5, m), soi=rng.uniform(-20, -10, m))
    # the corners, where the delay is extreme
    pts = {k: np.concatenate([v, [1200, 1500] if k == "speed" else
                              {"p_ivc": [4.37, 2.85], "t_ivc": [408.87, 372.56], "phi_di": [0.5, 0.2],
                               "phi_ng": [0.2, 0.7], "egr": [0.0, 0.5], "soi": [-10, -20]}[k]])
           for k, v in pts.items()}
    out = steady_state(**pts)
    delay = out["soc"] - out["soi"]
    assert np.all(np.isfinite(delay))
    assert delay.min() >= 1.0 and delay.max() <= 10.0
    assert np.all(out["ca50"] > out["soc"])
    assert 0.02 <= np.median(out["x_r"]) <= 0.05
    assert np.all((out["x_r"] > 0.01) & (out["x_r"] < 0.08))
    # the first phase of Eqn 7 is small, as the paper argues
    assert np.median(out["ng_integral_at_soi"]) < 0.05


def settled_ca50(demand, soi, cycles=25):
    engine = Engine(demand)
    for _ in range(cycles):
        _, out = engine.run_cycle(soi)
    return out.ca50


@pytest.mark.parametrize("speed, phi_ng, egr", TABLE_A)
def test_ca50_8_reachable_at_table_a_points(speed, phi_ng, egr):
    demand = Demand(speed=speed, phi_ng=phi_ng, egr=egr)
    assert settled_ca50(demand, -25.0) < 8.0 < settled_ca50(demand, 5.0)


def test_start_up_is_motored_and_soi_is_quantised():
    engine = Engine(Demand())
    outs = [engine.run_cycle(-9.87)[1] for _ in range(4)]
    assert math.isnan(outs[0].ca50) and math.isnan(outs[1].ca50)
    assert all(math.isfinite(o.ca50) for o in outs[2:])
    assert outs[2].soi == pytest.approx(-9.9, abs=1e-9)
    assert outs[0].imep < 0.5 < outs[2].imep


def test_same_seed_same_cycles_with_noise_and_variability():
    cfg = dict(ignition_variability=0.05, burn_variability=0.05,
               sensors={"ca50": SensorSpec(noise=0.5), "p_ivc": SensorSpec(noise=0.02, lag=0.05)})

    def trace(seed):
        engine = Engine(Demand(), EngineConfig(seed=seed, **cfg))
        rows = []
        for _ in range(10):
            i, o = engine.run_cycle(-8.0)
            rows.append((i.p_ivc, o.ca50, o.ca50_measured))
        return np.array(rows, dtype=float)

    a, b, c = trace(3), trace(3), trace(4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[2:], c[2:])


def test_egr_transport_delay_and_lag():
    path = EgrPath(0.0, 0.08, delay=0.1, time_constant=0.15)
    t, dt, egr = 0.0, 0.02, []
    for _ in range(50):
        t += dt
        path.advance(t, dt, 0.5, 0.08)  # step command at t = 0
        egr.append(path.egr)
    egr = np.array(egr)
    times = dt * np.arange(1, 51)
    assert np.all(egr[times < 0.1 - 1e-9] == 0.0)  # nothing arrives before the delay
    i63 = np.argmax(egr >= 0.5 * (1 - math.exp(-1)))
    assert times[i63] == pytest.approx(0.1 + 0.15, abs=0.03)  # delay + one time constant
    assert egr[-1] == pytest.approx(0.5, abs=0.01)
    # the intake O2 follows the mixture of air and EGR gas
    assert path.x_o2_intake == pytest.approx(0.5 * X_O2_AIR + 0.5 * 0.08, abs=2e-3)


def test_demand_outside_validity_limits_is_refused():
    with pytest.raises(ValueError, match=r"egr=0\.9 .*\[0, 0\.6\]"):
        Demand(egr=0.9)
    with pytest.raises(ValueError, match=r"speed=nan rpm"):
        Demand(speed=float("nan"))
    with pytest.raises(ValueError, match="unknown sensor"):
        EngineConfig(sensors={"lambda": SensorSpec()})


def test_picard_passes_converge_the_fired_and_motored_traces():
    from dualfuel_ros.engine.cycle import FIRED_PASSES, MOTORED_PASSES
    comp = gx.trapped_charge(3.0, 350.0, 1200.0, 0.4, 0.4, 0.25, 0.08, 2e-4, 0.08, True)
    theta = crank_grid()
    t_ref, p_ref, _ = solve_first_law(theta, comp.charge, passes=12)
    t_mot, p_mot, _ = solve_first_law(theta, comp.charge, passes=MOTORED_PASSES)
    assert np.abs(t_mot - t_ref).max() < 0.1
    res = closed_cycle(comp.charge, np.array([-4.0]))
    dq = np.diff(res.burned_fraction, axis=1) * comp.charge.q_fuel[:, None]
    t_f, p_f, _ = solve_first_law(theta, comp.charge, dq, p_ref, res.soc, passes=12, t_guess=t_ref)
    assert np.abs(res.temperature - t_f).max() < 1.0
    assert np.abs(res.pressure - p_f).max() < 0.1
    assert FIRED_PASSES >= 1


# -- intake charge (issue 21): EGR cooler, wall heating, overlap backflow ----------------------

def _warm_cycle(speed, phi_ng, egr, soi=-4.0, phi_di=0.4):
    eng = Engine(Demand(speed=speed, phi_di=phi_di, phi_ng=phi_ng, egr=egr),
                 EngineConfig(motored_cycles=0, initial_soi=soi))
    for _ in range(8):
        inputs, out = eng.run_cycle(soi)
    return inputs, out


@pytest.mark.parametrize("point", TABLE_A)
def test_table_a_points_land_in_table2_t_ivc_box(point):
    inputs, out = _warm_cycle(*point)
    assert 372.56 <= out.t_ivc_true <= 408.87
    assert 0.95 <= out.p_ivc_true / Demand().p_im <= 1.05
    assert 0.02 <= inputs.x_r <= 0.06


def test_t_ivc_rises_with_partly_cooled_egr():
    temps = [_warm_cycle(1200, 0.4, egr)[1].t_ivc_true for egr in (0.0, 0.25, 0.5)]
    assert temps[0] < temps[1] < temps[2]


def test_egr_cooler_effectiveness_falls_with_flow():
    t = [float(gx.egr_cooler_outlet(800.0, egr, 1200.0, 3.0)) for egr in (0.1, 0.25, 0.5)]
    assert gx.COOLANT_TEMPERATURE < t[0] < t[1] < t[2] < 800.0


def test_wall_heating_falls_with_speed_and_rises_with_load():
    def heat(speed=1200.0, phi=0.4):
        return float(gx.fresh_charge_temperature(300.0, 800.0, speed, 3.0, phi, phi, 0.0)) - 300.0
    assert heat(1500.0) < heat(1200.0)
    assert heat(phi=0.3) < heat(phi=0.5)
    assert 20.0 < heat() < 70.0   # from a 300 K manifold without EGR


def test_overlap_backflow_needs_exhaust_above_intake_and_falls_with_speed():
    assert float(gx.overlap_backflow(3.0, 3.0, 800.0, 1200.0)) == 0.0
    slow, fast = (float(gx.overlap_backflow(3.3, 3.0, 800.0, n)) for n in (1200.0, 1500.0))
    assert slow == pytest.approx(fast * 1500.0 / 1200.0)
    assert 0.0 < slow < 0.02 * float(motored_charge().mass[0])
