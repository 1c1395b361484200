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

INTAKE_WALL_HEATING = 35.0
"""Rise of the fresh charge temperature from the intake manifold to IVC by the hot ports, valves
and walls, K (Heywood Ch. 6: 10-40 K; the upper part for a warm heavy-duty engine)."""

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


def ivc_temperature(t_intake, t_residual, residual_mass_fraction):
    """T_IVC from adiabatic mixing (equal c_p) of the fresh charge with the residual gas.

    T_IVC = (1 - y_r)(T_im + INTAKE_WALL_HEATING) + y_r T_r: the fresh charge is heated by the
    ports and walls first.

    Parameters
    ----------
    t_intake : float or array_like
        Intake manifold temperature T_im, K.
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
    >>> float(ivc_temperature(300.0, 800.0, 0.05))
    358.25
    """
    y = np.asarray(residual_mass_fraction, dtype=float)
    return (1.0 - y) * (np.asarray(t_intake) + INTAKE_WALL_HEATING) + y * np.asarray(t_residual)
