"""The control-oriented combustion-phasing model of Sui, Pulpeiro González and Hall.

SOC (Eqns 8, 17-21), burn duration (Eqns 9-11), Wiebe function (Eqns 12-16) and CA50 (Eqns 15,
22) of W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion Phasing
in Dual-Fuel Compression Ignition Engines" (equation and table numbers are the paper's).

Every function is vectorised: scalar or array inputs broadcast against each other (one element
per operating point). Units: pressure in bar, temperature in K, speed ``n`` in rpm, angles in CAD
aTDC, EGR and residual fractions as mass fractions 0-1, equivalence ratios dimensionless.

Documented input ranges (outside them a ValueError names the input and its range):

========== ====================== =====================================
input      range                  meaning
========== ====================== =====================================
soi        (IVC, EVO) = (-148.5,  start of diesel injection, CAD aTDC
           137) for Table 1
p_ivc      (0, 20] bar            pressure at IVC
t_ivc      [200, 800] K           temperature at IVC
n          [300, 4000] rpm        engine speed
egr        [0, 1)                 EGR mass fraction
x_r        [0, 1)                 residual gas mass fraction (Eqn 11);
                                  X_d = egr + x_r (Eqn 10) is then in [0, 2)
phi_ng     (0, 2]                 natural-gas equivalence ratio (Eqn 5)
phi_di     (0, 2]                 diesel equivalence ratio (Eqn 6)
========== ====================== =====================================

Examples
--------
CA50 at a point inside Table 2 (N 1350 rpm, P_IVC 3.5 bar, T_IVC 390 K, EGR 25 %, phi_NG 0.45,
phi_DI 0.35) with the Table 3 coefficients and the mean residual fraction 0.0329, for three SOIs:

>>> import numpy as np
>>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
>>> np.round(ca50(np.array([-20.0, -15.0, -10.0]), 3.5, 390.0, 1350.0, 0.25, 0.0329, 0.45,
...               0.35, PAPER_TABLE3), 2)
array([-8.06, -4.52, -0.39])
"""

from __future__ import annotations

import functools

import numpy as np

from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.model.coefficients import ModelCoefficients
from dualfuel_ros.validation import check_range

WIEBE_A_DEFAULT = 6.908
"""Wiebe efficiency factor a of Eqn 12 for 99.9 % burned at theta = SOC + BD."""


def _soi(soi, geometry: EngineGeometry):
    return check_range("soi", soi, geometry.theta_ivc, geometry.theta_evo,
                       lo_open=True, hi_open=True, unit="CAD aTDC")


def _phis(phi_ng, phi_di):
    return (check_range("phi_ng", phi_ng, 0.0, 2.0, lo_open=True),
            check_range("phi_di", phi_di, 0.0, 2.0, lo_open=True))


def _egr(egr):
    return check_range("egr", egr, 0.0, 1.0, hi_open=True)


def _n(n):
    return check_range("n", n, 300.0, 4000.0, unit="rpm")


def _p_ivc(p_ivc):
    return check_range("p_ivc", p_ivc, 0.0, 20.0, lo_open=True, unit="bar")


def _t_ivc(t_ivc):
    return check_range("t_ivc", t_ivc, 200.0, 800.0, unit="K")


def _volume_ratio(soi, geometry: EngineGeometry):
    """V_IVC / V_SOI of a checked SOI (Eqns 19-20); one SOI's ratio is computed once.

    A controller asks for the ratio at its previous SOI every cycle, and its SOIs are
    quantised: the ratio of a scalar SOI is kept (:func:`_scalar_volume_ratio`), the same
    number the expression gives.
    """
    if type(soi) is np.float64:
        return _scalar_volume_ratio(float(soi), geometry)
    return geometry.volume(geometry.theta_ivc) / geometry.volume(soi)


@functools.lru_cache(maxsize=4096)
def _scalar_volume_ratio(soi: float, geometry: EngineGeometry):
    return geometry.volume(geometry.theta_ivc) / geometry.volume(np.float64(soi))


def p_soi(p_ivc, soi, k_c, geometry: EngineGeometry = TABLE1):
    """Pressure at SOI from polytropic compression from IVC, Eqn 19.

    P_SOI = P_IVC (V_IVC / V_SOI)^k_c

    Parameters
    ----------
    p_ivc : float or array_like
        Cylinder pressure at IVC, bar (absolute), in (0, 20].
    soi : float or array_like
        Start of injection, CAD aTDC, strictly between IVC and EVO of ``geometry``.
    k_c : float
        Polytropic exponent (Table 3: 1.0546), > 1.
    geometry : EngineGeometry, optional
        Slider-crank geometry giving V(theta) and the IVC angle (default: Table 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        P_SOI, bar.

    Raises
    ------
    ValueError
        If ``p_ivc`` or ``soi`` is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 19.

    Examples
    --------
    >>> round(float(p_soi(3.5, -15.0, 1.0546)), 2)
    47.63
    """
    ratio = _volume_ratio(_soi(soi, geometry), geometry)
    return _p_ivc(p_ivc) * ratio ** k_c


def t_soi(t_ivc, soi, k_c, geometry: EngineGeometry = TABLE1):
    """Temperature at SOI from polytropic compression from IVC, Eqn 20.

    T_SOI = T_IVC (V_IVC / V_SOI)^(k_c - 1)

    Parameters
    ----------
    t_ivc : float or array_like
        Charge temperature at IVC, K, in [200, 800].
    soi : float or array_like
        Start of injection, CAD aTDC, strictly between IVC and EVO of ``geometry``.
    k_c : float
        Polytropic exponent (Table 3: 1.0546), > 1.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        T_SOI, K.

    Raises
    ------
    ValueError
        If ``t_ivc`` or ``soi`` is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 20.

    Examples
    --------
    >>> round(float(t_soi(390.0, -15.0, 1.0546)), 1)
    446.4
    """
    ratio = _volume_ratio(_soi(soi, geometry), geometry)
    return _t_ivc(t_ivc) * ratio ** (k_c - 1.0)


def kim_prefactor(egr, n, phi_ng, phi_di, coeffs: ModelCoefficients):
    """Prefactor of the knock integral taken out of the integral, Eqn 17.

    (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4): the reciprocal of the pre-exponential factor of the
    Arrhenius function of Eqn 4 divided by N, constant over one cycle (Eqns 8 and 17).

    Parameters
    ----------
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    n : float or array_like
        Engine speed N, rpm, in [300, 4000].
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    coeffs : ModelCoefficients
        Coefficient set (uses c1-c4).

    Returns
    -------
    numpy.ndarray or numpy.float64
        The prefactor, CAD (with Table 3's coefficients, for N in rpm).

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 4, 8 and 17.
    """
    phi_ng, phi_di = _phis(phi_ng, phi_di)
    c = coeffs
    return (c.c1 * _egr(egr) + c.c2) * _n(n) * (phi_ng ** c.c3 + phi_di ** c.c4)


def arrhenius_exponent(p, t, coeffs: ModelCoefficients):
    """Exponent c5 P^c6 / T of the Arrhenius function, Eqns 4, 8 and 21.

    Parameters
    ----------
    p : float or array_like
        Cylinder pressure, bar, > 0.
    t : float or array_like
        Charge temperature, K, > 0.
    coeffs : ModelCoefficients
        Coefficient set (uses c5, c6).

    Returns
    -------
    numpy.ndarray
        The dimensionless exponent; not range-checked (the callers check P_IVC and T_IVC).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 4, 8 and 21.
    """
    return coeffs.c5 * np.asarray(p, dtype=float) ** coeffs.c6 / np.asarray(t, dtype=float)


def soc_simplified(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs: ModelCoefficients,
                   geometry: EngineGeometry = TABLE1):
    """Start of combustion from the simplified knock integral, Eqn 21.

    SOC = SOI + (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4) exp(c5 P_SOI^c6 / T_SOI),

    with P_SOI and T_SOI from Eqns 19-20: Eqn 18 (P and T held at their SOI values from SOI to
    SOC) solved for SOC.

    Parameters
    ----------
    soi : float or array_like
        Start of diesel injection, CAD aTDC, strictly between IVC and EVO.
    p_ivc : float or array_like
        Pressure at IVC, bar (absolute), in (0, 20].
    t_ivc : float or array_like
        Temperature at IVC, K, in [200, 800].
    n : float or array_like
        Engine speed, rpm, in [300, 4000].
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    coeffs : ModelCoefficients
        Coefficient set (c1-c6, k_c).
    geometry : EngineGeometry, optional
        Slider-crank geometry for V_IVC / V_SOI (default: Table 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        SOC, CAD aTDC; inputs broadcast against each other.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 18-21.

    Examples
    --------
    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> round(float(soc_simplified(-15.0, 3.5, 390.0, 1350.0, 0.25, 0.45, 0.35, PAPER_TABLE3)), 2)
    -10.64
    """
    soi = _soi(soi, geometry)
    ps = p_soi(p_ivc, soi, coeffs.k_c, geometry)
    ts = t_soi(t_ivc, soi, coeffs.k_c, geometry)
    return soi + (kim_prefactor(egr, n, phi_ng, phi_di, coeffs)
                  * np.exp(arrhenius_exponent(ps, ts, coeffs)))


def soc_integral(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs: ModelCoefficients,
                 geometry: EngineGeometry = TABLE1, step: float = 0.01, max_delay: float = 90.0):
    """Start of combustion from the knock integral of Eqn 8, solved numerically.

    The integrand exp(-c5 P^c6 / T) / [(c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4)] is evaluated on
    the polytropic traces P(theta) = P_IVC (V_IVC/V)^k_c and T(theta) = T_IVC (V_IVC/V)^(k_c-1)
    (Eqn 17 with the dynamic P and T), integrated with the trapezoidal rule on a ``step``-CAD grid
    from SOI, and SOC is where the integral reaches 1 (linear interpolation inside a step). The
    IVC-SOI term of Eqn 7 is neglected as in the paper. This is the Livengood-Wu knock integral
    (Livengood and Wu 1955) with the paper's Arrhenius function, Eqn 4.

    Parameters
    ----------
    soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs, geometry
        As in :func:`soc_simplified` (same units and ranges).
    step : float, optional
        Integration step, CAD (default 0.01).
    max_delay : float, optional
        Longest ignition delay searched, CAD after SOI (default 90).

    Returns
    -------
    numpy.ndarray
        SOC, CAD aTDC; NaN where the integral does not reach 1 within ``max_delay`` CAD of SOI or
        before EVO (no ignition predicted).

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 7, 8 and 17.
    .. [2] J. C. Livengood and P. C. Wu, "Correlation of autoignition phenomena in internal
       combustion engines and rapid compression machines", Fifth Symposium (International) on
       Combustion, 1955.

    Examples
    --------
    With P and T rising after SOI the integral ignites earlier than Eqn 21 (-10.64):

    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> round(float(soc_integral(-15.0, 3.5, 390.0, 1350.0, 0.25, 0.45, 0.35, PAPER_TABLE3)), 2)
    -11.04
    """
    soi = _soi(soi, geometry)
    pre = kim_prefactor(egr, n, phi_ng, phi_di, coeffs)
    p_ivc, t_ivc = _p_ivc(p_ivc), _t_ivc(t_ivc)
    soi, pre, p_ivc, t_ivc = np.broadcast_arrays(soi, pre, p_ivc, t_ivc)
    shape = soi.shape
    soi, pre, p_ivc, t_ivc = (a.ravel() for a in (soi, pre, p_ivc, t_ivc))
    v_ivc = geometry.volume(geometry.theta_ivc)
    soc = np.full(soi.shape, np.nan)
    acc = np.zeros(soi.shape)
    # 10-CAD blocks, the first node repeats the last of the previous block
    block = np.arange(0.0, 10.0 + step / 2, step)
    start = 0.0
    while start < max_delay:
        todo = np.isnan(soc)
        if not todo.any():
            break
        theta = soi[todo, None] + start + block[None, :]
        valid = theta < geometry.theta_evo
        ratio = v_ivc / geometry.volume(np.minimum(theta, geometry.theta_evo))
        rate = np.exp(-arrhenius_exponent(p_ivc[todo, None] * ratio ** coeffs.k_c,
                                          t_ivc[todo, None] * ratio ** (coeffs.k_c - 1.0),
                                          coeffs)) / pre[todo, None]
        rate = np.where(valid, rate, 0.0)
        cum = acc[todo, None] + np.concatenate(
            [np.zeros((rate.shape[0], 1)),
             np.cumsum(0.5 * (rate[:, 1:] + rate[:, :-1]) * step, axis=1)],
            axis=1)
        crossed = cum[:, -1] >= 1.0
        idx = np.argmax(cum >= 1.0, axis=1)
        rows = np.nonzero(crossed)[0]
        i1 = idx[rows]
        c0, c1 = cum[rows, i1 - 1], cum[rows, i1]
        frac = (1.0 - c0) / (c1 - c0)
        sub = np.nonzero(todo)[0]
        soc[sub[rows]] = theta[rows, i1 - 1] + frac * step
        acc[sub] = cum[:, -1]
        start += 10.0
    return soc.reshape(shape)


def dilution_fraction(egr, x_r):
    """Dilution fraction X_d = EGR + X_r, Eqn 10.

    Parameters
    ----------
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    x_r : float or array_like
        Residual gas mass fraction (Eqn 11), in [0, 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        X_d, mass fraction in [0, 2).

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 10.
    """
    return _egr(egr) + check_range("x_r", x_r, 0.0, 1.0, hi_open=True)


def residual_fraction(m_r, m_air, m_ng, m_diesel, m_egr):
    """Residual gas fraction X_r = m_r / (m_air + m_NG + m_diesel + m_EGR), Eqn 11.

    Parameters
    ----------
    m_r : float or array_like
        Residual gas mass kept from the previous cycle, kg, >= 0.
    m_air : float or array_like
        Fresh air mass, kg, > 0.
    m_ng, m_diesel, m_egr : float or array_like
        Natural gas, diesel and recirculated exhaust mass, kg, each >= 0.

    Returns
    -------
    numpy.ndarray or numpy.float64
        X_r, mass fraction >= 0.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 11.
    """
    m_r = check_range("m_r", m_r, 0.0)
    total = (check_range("m_air", m_air, 0.0, lo_open=True) + check_range("m_ng", m_ng, 0.0)
             + check_range("m_diesel", m_diesel, 0.0) + check_range("m_egr", m_egr, 0.0))
    return m_r / total


def burn_duration(x_d, phi_ng, phi_di, c7, c8, c9, c10):
    """Burn duration BD = c7 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), Eqn 9.

    Parameters
    ----------
    x_d : float or array_like
        Dilution fraction EGR + X_r (Eqn 10), in [0, 2).
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    c7, c8, c9, c10 : float
        Coefficients of Eqn 9 (c7 in CAD). Passing c11 for c7 gives CA50 - SOC (Eqn 15).

    Returns
    -------
    numpy.ndarray or numpy.float64
        BD, CAD.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 9.
    """
    phi_ng, phi_di = _phis(phi_ng, phi_di)
    x_d = check_range("x_d", x_d, 0.0, 2.0, hi_open=True)  # EGR + X_r: two fractions, each < 1
    return c7 * (1.0 + x_d) ** c8 * (phi_ng ** c9 + phi_di ** c10)


def wiebe_burned_fraction(theta, soc, bd, a: float = WIEBE_A_DEFAULT, b: float = 2.0):
    """Mass fraction burned x_b(theta) = 1 - exp(-a [(theta - SOC)/BD]^b), Eqn 12.

    The Wiebe function (Wiebe; see Heywood 1988, Ch. 9); 0 before SOC.

    Parameters
    ----------
    theta : float or array_like
        Crank angle, CAD aTDC.
    soc : float or array_like
        Start of combustion, CAD aTDC.
    bd : float or array_like
        Burn duration, CAD, > 0.
    a : float, optional
        Efficiency factor (default 6.908 = ln 1000: 99.9 % burned at SOC + BD).
    b : float, optional
        Form factor (default 2).

    Returns
    -------
    numpy.ndarray
        x_b, burned mass fraction in [0, 1).

    Raises
    ------
    ValueError
        If ``bd`` is not finite or not positive.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 12.
    .. [2] J. B. Heywood, Internal Combustion Engine Fundamentals, McGraw-Hill, 1988, Ch. 9.

    Examples
    --------
    >>> round(float(wiebe_burned_fraction(wiebe_ca50(0.0, 40.0), 0.0, 40.0)), 6)
    0.5
    """
    bd = check_range("bd", bd, 0.0, lo_open=True, unit="CAD")
    z = np.clip((np.asarray(theta, dtype=float) - np.asarray(soc, dtype=float)) / bd, 0.0, None)
    return 1.0 - np.exp(-a * z ** b)


def wiebe_ca50(soc, bd, a: float = WIEBE_A_DEFAULT, b: float = 2.0):
    """CA50 = SOC + (ln 2 / a)^(1/b) BD, Eqn 14: the Wiebe function (Eqn 12) at x_b = 0.5.

    Parameters
    ----------
    soc : float or array_like
        Start of combustion, CAD aTDC.
    bd : float or array_like
        Burn duration, CAD, > 0.
    a, b : float, optional
        Wiebe efficiency and form factors (defaults 6.908 and 2).

    Returns
    -------
    numpy.ndarray
        CA50, CAD aTDC.

    Raises
    ------
    ValueError
        If ``bd`` is not finite or not positive.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 13-14.

    Examples
    --------
    >>> round(float(wiebe_ca50(0.0, 40.0)), 3)
    12.671
    """
    bd = check_range("bd", bd, 0.0, lo_open=True, unit="CAD")
    return np.asarray(soc, dtype=float) + (np.log(2.0) / a) ** (1.0 / b) * bd


def c11_from_wiebe(c7, a: float = WIEBE_A_DEFAULT, b: float = 2.0):
    """Coefficient c11 = (ln 2 / a)^(1/b) c7 of Eqn 15, Eqn 16.

    Parameters
    ----------
    c7 : float or array_like
        Burn-duration coefficient of Eqn 9, CAD.
    a, b : float, optional
        Wiebe efficiency and form factors (defaults 6.908 and 2).

    Returns
    -------
    numpy.ndarray or float
        c11, CAD.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 16.

    Examples
    --------
    >>> round(float(c11_from_wiebe(1.0)), 4)
    0.3168
    """
    return (np.log(2.0) / a) ** (1.0 / b) * c7


def combustion_duration_term(egr, x_r, phi_ng, phi_di, coeffs: ModelCoefficients):
    """CA50 - SOC = c11 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), the last term of Eqns 15 and 22.

    Parameters
    ----------
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    x_r : float or array_like
        Residual gas mass fraction, in [0, 1); X_d = EGR + X_r (Eqn 10).
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    coeffs : ModelCoefficients
        Coefficient set (c8-c11).

    Returns
    -------
    numpy.ndarray or numpy.float64
        CA50 - SOC, CAD.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 10, 15, 16 and 22.

    Examples
    --------
    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> round(float(combustion_duration_term(0.25, 0.0329, 0.45, 0.35, PAPER_TABLE3)), 3)
    6.114
    """
    c = coeffs
    return burn_duration(dilution_fraction(egr, x_r), phi_ng, phi_di, c.c11, c.c8, c.c9, c.c10)


def ca50_from_soc(soc, egr, x_r, phi_ng, phi_di, coeffs: ModelCoefficients):
    """CA50 = SOC + c11 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), Eqn 15.

    Parameters
    ----------
    soc : float or array_like
        Start of combustion, CAD aTDC.
    egr, x_r, phi_ng, phi_di, coeffs
        As in :func:`combustion_duration_term`.

    Returns
    -------
    numpy.ndarray
        CA50, CAD aTDC.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 15.
    """
    return (np.asarray(soc, dtype=float)
            + combustion_duration_term(egr, x_r, phi_ng, phi_di, coeffs))


def ca50(soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di, coeffs: ModelCoefficients,
         geometry: EngineGeometry = TABLE1):
    """CA50 predicted by the simplified control-oriented model, Eqn 22.

    CA50 = SOI + (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4) exp(c5 P_SOI^c6 / T_SOI)
    + c11 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), with P_SOI, T_SOI from Eqns 19-20 and
    X_d = EGR + X_r (Eqn 10).

    Parameters
    ----------
    soi : float or array_like
        Start of diesel injection, CAD aTDC, strictly between IVC and EVO.
    p_ivc : float or array_like
        Pressure at IVC, bar (absolute), in (0, 20].
    t_ivc : float or array_like
        Temperature at IVC, K, in [200, 800].
    n : float or array_like
        Engine speed, rpm, in [300, 4000].
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    x_r : float or array_like
        Residual gas mass fraction (Eqn 11), in [0, 1).
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    coeffs : ModelCoefficients
        Coefficient set (Table 3: :data:`~dualfuel_ros.model.coefficients.PAPER_TABLE3`).
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    numpy.ndarray or numpy.float64
        CA50, CAD aTDC; inputs broadcast against each other.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 19-22.

    Examples
    --------
    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> round(float(ca50(-15.0, 3.5, 390.0, 1350.0, 0.25, 0.0329, 0.45, 0.35, PAPER_TABLE3)), 2)
    -4.52
    """
    soc = soc_simplified(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs, geometry)
    return ca50_from_soc(soc, egr, x_r, phi_ng, phi_di, coeffs)


class Ca50Model:
    """A coefficient set bound to an engine geometry; adds no physics of its own.

    Parameters
    ----------
    coeffs : ModelCoefficients
        Coefficient set of Eqn 22.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 8, 21 and 22.

    Examples
    --------
    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> model = Ca50Model(PAPER_TABLE3)
    >>> round(float(model.ca50(-15.0, 3.5, 390.0, 1350.0, 0.25, 0.0329, 0.45, 0.35)), 2)
    -4.52
    """

    def __init__(self, coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1):
        self.coeffs = coeffs
        self.geometry = geometry

    def soc(self, soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di):
        """SOC by Eqn 21.

        Parameters
        ----------
        soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di
            As in :func:`soc_simplified`.

        Returns
        -------
        numpy.ndarray or numpy.float64
            SOC, CAD aTDC.
        """
        return soc_simplified(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, self.coeffs,
                              self.geometry)

    def soc_integral(self, soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, **kwargs):
        """SOC by Eqn 8 solved numerically.

        Parameters
        ----------
        soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, **kwargs
            As in :func:`soc_integral`.

        Returns
        -------
        numpy.ndarray
            SOC, CAD aTDC (NaN: no ignition).
        """
        return soc_integral(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, self.coeffs,
                            self.geometry, **kwargs)

    def ca50(self, soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di):
        """CA50 by Eqn 22.

        Parameters
        ----------
        soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di
            As in :func:`ca50`.

        Returns
        -------
        numpy.ndarray or numpy.float64
            CA50, CAD aTDC.
        """
        return ca50(soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di, self.coeffs, self.geometry)
