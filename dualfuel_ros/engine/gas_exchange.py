"""Trapped charge, combustion products and residual gas of the virtual engine (vectorised).

Mass bookkeeping per cylinder and cycle (kg):
    trapped at IVC  m = P_IVC V_IVC / (R T_IVC) = m_air + m_EGR + m_NG + m_r
    EGR fraction    EGR = m_EGR / (m_air + m_EGR)          (the quantity of Eqn 69)
    fuels           m_NG = phi_NG m_air / AFR_st,NG,  m_diesel = phi_DI m_air / AFR_st,DI
                                                                                   (Eqns 5-6)
    residual        X_r = m_r / (m_air + m_NG + m_diesel + m_EGR)                  (Eqn 11)
The residual is what the cylinder keeps at exhaust TDC: the clearance volume filled with burned
gas at exhaust back-pressure, at the temperature the gas reaches expanding from EVO to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dualfuel_ros.engine.cycle import Charge
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.engine.heat_transfer import T_WALL
from dualfuel_ros.engine.thermo import (
    AFR_ST_DIESEL,
    AFR_ST_NG,
    LHV_DIESEL,
    LHV_NG,
    O2_PER_DIESEL,
    O2_PER_NG,
    R_BURNED,
    X_O2_AIR,
    charge_gas_constant,
    gamma_of_temperature,
)

BACKPRESSURE_RATIO = 1.1
"""Exhaust manifold over intake manifold pressure. A high-pressure EGR loop needs the exhaust
above the intake to drive EGR; 1.05-1.3 is usual on turbocharged heavy-duty diesels."""

COOLANT_TEMPERATURE = 363.0
"""Engine coolant temperature on the cold side of the EGR cooler, K (90 degC: the thermostat
setting of heavy-duty diesels, 85-95 degC)."""

EGR_COOLER_NTU = 2.8
"""Number of transfer units UA / (m_dot c_p) of the EGR cooler at the reference EGR flow
(:data:`EGR_FLOW_REFERENCE`): effectiveness 1 - exp(-2.8) = 0.94. Clean heavy-duty EGR coolers
reach 0.85-0.95 (0.94: a clean cooler at part-load flow) and lose 0.1-0.2 to fouling (Hoard
et al., SAE 2008-01-2475; Abarham et al., SAE 2009-01-1506); the coolant's capacity rate is far
above the gas's, so C_min/C_max -> 0 and epsilon = 1 - exp(-NTU) (Incropera & DeWitt,
Fundamentals of Heat and Mass Transfer, Eqn 11.35a)."""

EGR_COOLER_FLOW_EXPONENT = -0.2
"""NTU scales with the EGR mass flow to this power: the gas-side UA of a turbulent tube flow
grows as m_dot^0.8 (Dittus-Boelter, Incropera & DeWitt Eqn 8.60), the capacity rate as m_dot,
so a larger EGR flow leaves the cooler hotter."""

EGR_FLOW_REFERENCE = (0.25, 1200.0, 3.01325)
"""(EGR fraction, speed rpm, intake pressure bar) of the reference EGR flow (Table A case 1):
the EGR mass flow is taken proportional to EGR x N x p_im (the engine's trapped-mass flow at
a near-constant volumetric efficiency)."""

CP_RATIO_EGR = 1.06
"""c_p of the cooled recirculated gas over that of the fresh charge air at 300-450 K (lean
diesel products with ~5 % CO2 and H2O: 1.06-1.08 kJ/(kg K) against 1.005-1.01; Heywood 1988,
Fig. 4-9)."""

INDUCTION_NTU = 0.42
"""NTU of the heat transfer from the intake port, valves and cylinder walls to the charge
during induction at the reference speed and intake pressure (1200 rpm, 3.01 bar):
effectiveness 0.34, i.e. 40-60 K of charge heating at Table A's points. That is above the
10-40 K Heywood (1988, Sec. 6.4 and 12.6) gives for the rise from manifold to IVC; it is what
Table 2 implies: the paper's engine reaches T_IVC 372.6-408.9 K from a 300 K manifold
(Table A), and a warm heavy-duty engine with a late IVC (31.5 CAD after BDC, Table 1) heats its
charge longest."""

INDUCTION_FLOW_EXPONENT = -0.2
"""NTU of the induction heat transfer scales with speed and intake pressure to this power:
the coefficient grows with the charge's mass flux to the 0.8 power (Woschni's and port
correlations, Heywood Eqns 12.19-12.21), the time available falls as 1/N and the mass
heated grows as p_im, so (N p_im)^(0.8 - 1)."""

INDUCTION_WALL_LOAD_SLOPE = 60.0
"""Rise of the intake-side wall temperature (port, valve, cylinder) per unit of relative
fuelling, K: the surfaces run at heat_transfer.T_WALL at Table A case 1's fuelling and their
temperature over the coolant rises about linearly with the heat flux, i.e. the fuel per cycle
(Heywood 1988, Fig. 12-29 and Sec. 12.7: head and valve temperatures rise 50-100 K from light
to full load)."""

FUELLING_REFERENCE = 0.8 * 0.75 * 3.01325 / 335.0
"""(phi_DI + phi_NG) (1 - EGR) p_im / T of Table A case 1 (phi 0.4 + 0.4, EGR 0.25, 3.01 bar,
335 K mixture), bar/K: the fuel per cycle up to a constant, the load of the wall temperature."""

INTAKE_VALVE_DIAMETER_RATIO = 0.36
EXHAUST_VALVE_DIAMETER_RATIO = 0.32
"""Valve head diameter over bore of a four-valve heavy-duty head (two of each): 0.35-0.37 B
intake, 0.30-0.33 B exhaust (Heywood 1988, Sec. 6.3)."""

OVERLAP_MEAN_LIFT = 0.23e-3
"""Equivalent lift of both valves during Table 1's 32.5 CAD overlap (IVO 356.5, EVC 389 CAD),
m: with sin^2 lift profiles of 11 mm (0.25 D_v) over 230 CAD (0.53 mm each at mid-overlap), the
time mean of the two curtains' series area over the overlap equals that of both valves at
0.23 mm."""

OVERLAP_DISCHARGE_COEFFICIENT = 0.6
"""Discharge coefficient of a valve curtain at low lift (Heywood 1988, Fig. 6-19: 0.55-0.7)."""

DIESEL_EFFICIENCY = 0.99
"""Combustion efficiency of the diesel pilot."""

NG_SLIP_AT_LEAN_LIMIT = 0.2
NG_SLIP_DECAY = 0.15
"""Combustion efficiency of the premixed gas, 1 - 0.2 exp(-(phi_NG - 0.2)/0.15): a very lean gas
charge only burns near the pilot plumes (80 % at phi_NG 0.2), a richer one burns out (99 % at
0.7), as methane-slip measurements of dual-fuel engines show (e.g. Konigsson et al., SAE
2011-01-1962)."""


@dataclass
class Composition:
    """The trapped charge of M cycles and its bookkeeping (every field an (M,) array).

    Attributes
    ----------
    charge : Charge
        The state at IVC for the closed cycle.
    m_air, m_egr, m_ng, m_diesel, m_residual : numpy.ndarray
        Masses, kg.
    x_r : numpy.ndarray
        Residual fraction of Eqn 11.
    combustion_efficiency : numpy.ndarray
        Released over injected fuel energy, 0-1.
    x_o2_intake, x_o2_exhaust, fuel_energy : numpy.ndarray
        See the field comments.
    """

    charge: Charge
    m_air: np.ndarray
    m_egr: np.ndarray
    m_ng: np.ndarray
    m_diesel: np.ndarray
    m_residual: np.ndarray
    x_r: np.ndarray
    combustion_efficiency: np.ndarray
    x_o2_intake: np.ndarray     # O2 mass fraction of air + EGR in the intake manifold
    x_o2_exhaust: np.ndarray    # O2 mass fraction of the products (equal to the charge if motored)
    fuel_energy: np.ndarray     # J, chemical energy of the injected fuels


def ng_combustion_efficiency(phi_ng):
    """Combustion efficiency of the premixed natural gas.

    eta_NG = 1 - 0.2 exp(-(phi_NG - 0.2) / 0.15) (see :data:`NG_SLIP_DECAY`).

    Parameters
    ----------
    phi_ng : float or array_like
        Natural-gas equivalence ratio, > 0.

    Returns
    -------
    numpy.ndarray
        eta_NG, < 1.

    Examples
    --------
    >>> ng_combustion_efficiency([0.2, 0.7]).round(3)
    array([0.8  , 0.993])
    """
    phi = np.asarray(phi_ng, dtype=float)
    return 1.0 - NG_SLIP_AT_LEAN_LIMIT * np.exp(-(phi - 0.2) / NG_SLIP_DECAY)


def trapped_charge(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual, x_o2_residual,
                   fired, geometry: EngineGeometry = TABLE1) -> Composition:
    """Compose the trapped charge at IVC from the IVC state and the mixture.

    Bookkeeping of the module docstring: ideal-gas trapped mass, Eqns 5-6 for the fuels, Eqn 11
    for X_r; the heat to be released is limited by the O2 available.

    Parameters
    ----------
    p_ivc : float or array_like
        Pressure at IVC, bar (absolute).
    t_ivc : float or array_like
        Temperature at IVC, K.
    speed : float or array_like
        Engine speed, rpm.
    phi_di, phi_ng : float or array_like
        Diesel and natural-gas equivalence ratios (Eqns 5-6).
    egr : float or array_like
        EGR mass fraction of air + EGR, in [0, 1).
    x_o2_egr : float or array_like
        O2 mass fraction of the recirculated gas.
    m_residual : float or array_like
        Residual gas mass kept from the previous cycle, kg.
    x_o2_residual : float or array_like
        O2 mass fraction of the residual gas.
    fired : bool or array_like of bool
        False for a motored cycle (no fuel).
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    Composition
        (M,) arrays; scalar inputs give M = 1.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 5, 6 and 11.
    """
    p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual, x_o2_residual, fired = \
        np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in
                              (p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2_egr, m_residual,
                               x_o2_residual, fired)))
    fired = fired.astype(bool)
    v_ivc = geometry.volume(geometry.theta_ivc)
    ng_per_gas = (1.0 - egr) * np.where(fired, phi_ng, 0.0) / AFR_ST_NG
    r_gas = np.full(p_ivc.shape, 290.0)
    for _ in range(2):  # R depends on the composition, which depends on the mass (converges fast)
        m = p_ivc * 1e5 * v_ivc / (r_gas * t_ivc)
        m_gas = np.maximum(m - m_residual, 1e-9) / (1.0 + ng_per_gas)
        m_ng = ng_per_gas * m_gas
        r_gas = charge_gas_constant(m_ng / m, (egr * m_gas + m_residual) / m)
    m = p_ivc * 1e5 * v_ivc / (r_gas * t_ivc)
    m_gas = np.maximum(m - m_residual, 1e-9) / (1.0 + ng_per_gas)
    m_air, m_egr, m_ng = (1.0 - egr) * m_gas, egr * m_gas, ng_per_gas * m_gas
    m_diesel = np.where(fired, phi_di * m_air / AFR_ST_DIESEL, 0.0)
    x_o2_intake = (1.0 - egr) * X_O2_AIR + egr * x_o2_egr
    o2 = x_o2_intake * m_gas + x_o2_residual * m_residual
    eta_ng = ng_combustion_efficiency(np.maximum(phi_ng, 1e-6))
    o2_needed = eta_ng * m_ng * O2_PER_NG + DIESEL_EFFICIENCY * m_diesel * O2_PER_DIESEL
    o2_limit = np.minimum(1.0, o2 / np.maximum(o2_needed, 1e-30))
    fuel_energy = m_ng * LHV_NG + m_diesel * LHV_DIESEL
    q_fuel = o2_limit * (eta_ng * m_ng * LHV_NG + DIESEL_EFFICIENCY * m_diesel * LHV_DIESEL)
    eta = np.where(fuel_energy > 0.0, q_fuel / np.maximum(fuel_energy, 1e-30), 0.0)
    o2_left = o2 - o2_limit * o2_needed
    charge = Charge(p_ivc=p_ivc, t_ivc=t_ivc, mass=m, r_gas=r_gas, speed=speed, phi_di=phi_di,
                    phi_ng=phi_ng, x_o2=o2 / m, q_fuel=q_fuel,
                    diesel_share=np.where(fuel_energy > 0,
                                          m_diesel * LHV_DIESEL / np.maximum(fuel_energy, 1e-30),
                                          1.0))
    return Composition(charge=charge, m_air=m_air, m_egr=m_egr, m_ng=m_ng, m_diesel=m_diesel,
                       m_residual=m_residual, x_r=m_residual / (m_air + m_ng + m_diesel + m_egr),
                       combustion_efficiency=eta, x_o2_intake=x_o2_intake,
                       x_o2_exhaust=o2_left / (m + m_diesel), fuel_energy=fuel_energy)


def residual_gas(p_evo, t_evo, p_exhaust, geometry: EngineGeometry = TABLE1):
    """Residual mass and temperature kept at exhaust TDC.

    The burned gas expands isentropically from the EVO state to the exhaust pressure (blow-down),
    T_r = T_EVO (p_exh / p_EVO)^((gamma-1)/gamma), and fills the clearance volume at p_exh:
    m_r = p_exh V_0 / (R_b T_r) (cf. Heywood 1988, Ch. 6).

    Parameters
    ----------
    p_evo : float or array_like
        Cylinder pressure at EVO, bar, > 0.
    t_evo : float or array_like
        Gas temperature at EVO, K.
    p_exhaust : float or array_like
        Exhaust manifold pressure, bar.
    geometry : EngineGeometry, optional
        Slider-crank geometry giving V_0 (default: Table 1).

    Returns
    -------
    m_r : numpy.ndarray
        Residual mass, kg.
    t_r : numpy.ndarray
        Residual temperature, K.
    """
    gamma = gamma_of_temperature(t_evo)
    t_r = (np.asarray(t_evo)
           * (np.asarray(p_exhaust) / np.asarray(p_evo)) ** ((gamma - 1.0) / gamma))
    m_r = np.asarray(p_exhaust) * 1e5 * geometry.clearance_volume / (R_BURNED * t_r)
    return m_r, t_r


def egr_cooler_effectiveness(egr, speed, p_intake):
    """Effectiveness epsilon = 1 - exp(-NTU) of the EGR cooler (:func:`egr_cooler_outlet`).

    NTU = EGR_COOLER_NTU (m_dot / m_dot_ref)^EGR_COOLER_FLOW_EXPONENT, the EGR mass flow m_dot
    proportional to EGR N p_im (:data:`EGR_FLOW_REFERENCE`); egr a mass fraction, speed rpm,
    p_intake bar. The plant's compiled cycle takes it from here (numpy's exp and power), so
    that both paths give the same bits.

    >>> round(float(egr_cooler_effectiveness(0.25, 1200.0, 3.01325)), 4)
    0.9392
    """
    egr0, n0, p0 = EGR_FLOW_REFERENCE
    flow = np.maximum(np.asarray(egr, dtype=float) / egr0 * np.asarray(speed) / n0
                      * np.asarray(p_intake) / p0, 1e-6)
    return 1.0 - np.exp(-EGR_COOLER_NTU * flow ** EGR_COOLER_FLOW_EXPONENT)


def induction_effectiveness(speed, p_intake):
    """Share 1 - exp(-NTU_w) of the wall-to-charge temperature difference taken up in induction.

    NTU_w = INDUCTION_NTU (N p_im / (1200 rpm 3.01 bar))^INDUCTION_FLOW_EXPONENT (speed rpm,
    p_intake bar; :func:`fresh_charge_temperature`, step 2).

    >>> round(float(induction_effectiveness(1200.0, 3.01325)), 4)
    0.343
    """
    _, n0, p0 = EGR_FLOW_REFERENCE
    ntu = INDUCTION_NTU * (np.asarray(speed) / n0 * np.asarray(p_intake) / p0) \
        ** INDUCTION_FLOW_EXPONENT
    return 1.0 - np.exp(-ntu)


def egr_cooler_outlet(t_exhaust, egr, speed, p_intake):
    """Temperature of the recirculated gas leaving the EGR cooler (effectiveness-NTU model).

    T_EGR = T_exh - epsilon (T_exh - T_coolant), epsilon = 1 - exp(-NTU),
    NTU = EGR_COOLER_NTU (m_dot / m_dot_ref)^EGR_COOLER_FLOW_EXPONENT with the EGR mass flow
    m_dot proportional to EGR N p_im (:data:`EGR_FLOW_REFERENCE`).

    Parameters
    ----------
    t_exhaust : float or array_like
        Exhaust gas temperature at the cooler inlet, K (the residual's blow-down temperature).
    egr : float or array_like
        EGR mass fraction of air + EGR.
    speed : float or array_like
        Engine speed, rpm.
    p_intake : float or array_like
        Intake-manifold pressure, bar.

    Returns
    -------
    numpy.ndarray
        Cooler outlet temperature, K (the coolant's when there is no EGR flow).

    Examples
    --------
    >>> round(float(egr_cooler_outlet(800.0, 0.25, 1200.0, 3.01325)), 1)
    389.6
    """
    eps = egr_cooler_effectiveness(egr, speed, p_intake)
    t_exh = np.asarray(t_exhaust, dtype=float)
    return t_exh - eps * (t_exh - COOLANT_TEMPERATURE)


def fresh_charge_temperature(t_air, t_exhaust, speed, p_intake, phi_di, phi_ng, egr,
                             t_wall=T_WALL):
    """Temperature of the inducted air + EGR at IVC, before it mixes with the residual gas, K.

    1. The charge air (at ``t_air``, the intake-manifold temperature of Table A, i.e. after the
       charge-air cooler) mixes with the cooled EGR (:func:`egr_cooler_outlet`):
       T_mix = ((1 - EGR) T_air + EGR r T_EGR) / ((1 - EGR) + EGR r), r = CP_RATIO_EGR. The
       port-injected natural gas is taken at T_air (its heat capacity is 2-4 % of the charge's).
    2. Ports, valves and cylinder walls heat it during induction:
       T = T_mix + epsilon_w (T_w - T_mix), epsilon_w = 1 - exp(-NTU_w),
       NTU_w = INDUCTION_NTU (N p_im / (1200 rpm 3.01 bar))^INDUCTION_FLOW_EXPONENT (less
       heating at higher speed), T_w = t_wall + INDUCTION_WALL_LOAD_SLOPE (F / F_ref - 1) with
       the fuelling F = (phi_DI + phi_NG)(1 - EGR) p_im / T_mix (hotter walls at higher load).

    Parameters
    ----------
    t_air : float or array_like
        Charge-air temperature in the intake manifold, K.
    t_exhaust : float or array_like
        Exhaust temperature at the EGR cooler inlet, K.
    speed : float or array_like
        Engine speed, rpm.
    p_intake : float or array_like
        Intake-manifold pressure, bar.
    phi_di, phi_ng : float or array_like
        The demanded equivalence ratios (the walls stay warm through motored cycles).
    egr : float or array_like
        EGR mass fraction of air + EGR the cylinder draws.
    t_wall : float or array_like, optional
        Combustion-chamber wall temperature at the reference load, K (default
        :data:`~dualfuel_ros.engine.heat_transfer.T_WALL`; a cylinder's own with deviations).

    Returns
    -------
    numpy.ndarray
        Temperature, K.

    Examples
    --------
    >>> round(float(fresh_charge_temperature(300.0, 800.0, 1200.0, 3.01325, 0.4, 0.4, 0.25)), 1)
    367.5
    """
    egr = np.asarray(egr, dtype=float)
    t_egr = egr_cooler_outlet(t_exhaust, egr, speed, p_intake)
    w_air, w_egr = 1.0 - egr, egr * CP_RATIO_EGR
    t_mix = (w_air * np.asarray(t_air) + w_egr * t_egr) / (w_air + w_egr)
    fuelling = (np.asarray(phi_di) + np.asarray(phi_ng)) * (1.0 - egr) * np.asarray(p_intake) \
        / t_mix
    t_w = np.asarray(t_wall) + INDUCTION_WALL_LOAD_SLOPE * (fuelling / FUELLING_REFERENCE - 1.0)
    return t_mix + induction_effectiveness(speed, p_intake) * (t_w - t_mix)


def overlap_orifice(geometry: EngineGeometry = TABLE1):
    """Return the valve overlap's effective area C_D A (m^2) and duration (CAD).

    Those of :func:`overlap_backflow`: 1/A^2 = 1/A_in^2 + 1/A_ex^2, A = 2 pi D_v L; None for
    an engine file without IVO and EVC.
    """
    if geometry.theta_ivo is None or geometry.theta_evc is None:
        return None
    a_in = 2.0 * np.pi * INTAKE_VALVE_DIAMETER_RATIO * geometry.bore * OVERLAP_MEAN_LIFT
    a_ex = 2.0 * np.pi * EXHAUST_VALVE_DIAMETER_RATIO * geometry.bore * OVERLAP_MEAN_LIFT
    area = OVERLAP_DISCHARGE_COEFFICIENT / np.sqrt(1.0 / a_in ** 2 + 1.0 / a_ex ** 2)
    return float(area), geometry.theta_evc - (geometry.theta_ivo + 720.0)


def overlap_backflow(p_exhaust, p_intake, t_exhaust, speed, geometry: EngineGeometry = TABLE1):
    """Burned gas pushed back into the intake during the valve overlap, kg per cycle.

    With the exhaust above the intake (a high-pressure EGR loop needs it) the exhaust gas flows
    through the cylinder into the intake port while both valves are open, and is inducted
    again: it adds to the residual gas. Quasi-steady incompressible orifice flow through the
    two valve curtains in series,
    m = C_D A sqrt(2 rho_exh (p_exh - p_im)) t_ov,  1/A^2 = 1/A_in^2 + 1/A_ex^2,
    A = 2 pi D_v L (two valves each), t_ov = overlap / (6 N) s; zero if p_exh <= p_im (forward
    scavenging is not modelled), and zero for an engine file without IVO and EVC. About 0.6 %
    of the trapped mass at Table A's 1200 rpm (X_r 0.03 -> 0.036).

    Parameters
    ----------
    p_exhaust, p_intake : float or array_like
        Exhaust and intake manifold pressures, bar.
    t_exhaust : float or array_like
        Exhaust gas temperature, K.
    speed : float or array_like
        Engine speed, rpm.
    geometry : EngineGeometry, optional
        Bore and valve timing (default: Table 1).

    Returns
    -------
    numpy.ndarray
        Mass, kg.

    Examples
    --------
    >>> round(float(overlap_backflow(3.31, 3.01, 800.0, 1200.0)) * 1e6, 1)  # mg
    34.6
    """
    orifice = overlap_orifice(geometry)
    if orifice is None:
        return np.zeros(np.broadcast(np.asarray(p_exhaust), np.asarray(speed)).shape)
    area, overlap = orifice
    dp = np.maximum(np.asarray(p_exhaust, dtype=float) - np.asarray(p_intake), 0.0) * 1e5
    rho = np.asarray(p_exhaust) * 1e5 / (R_BURNED * np.asarray(t_exhaust))
    return area * np.sqrt(2.0 * rho * dp) * overlap / (6.0 * np.asarray(speed, dtype=float))


def ivc_temperature(t_fresh, t_residual, residual_mass_fraction):
    """T_IVC from adiabatic mixing (equal c_p) of the fresh charge with the residual gas.

    T_IVC = (1 - y_r) T_fresh + y_r T_r, T_fresh from :func:`fresh_charge_temperature`.

    Parameters
    ----------
    t_fresh : float or array_like
        Temperature of the inducted air + EGR, K.
    t_residual : float or array_like
        Residual gas temperature T_r, K.
    residual_mass_fraction : float or array_like
        Residual share y_r of the trapped mass, in [0, 1].

    Returns
    -------
    numpy.ndarray
        T_IVC, K.

    Examples
    --------
    >>> float(ivc_temperature(335.0, 800.0, 0.05))
    358.25
    """
    y = np.asarray(residual_mass_fraction, dtype=float)
    return (1.0 - y) * np.asarray(t_fresh) + y * np.asarray(t_residual)
