"""The control-oriented combustion-phasing model: SOC (Eqns 8, 17-21), burn duration (Eqns 9-11),
Wiebe function (Eqns 12-16) and CA50 (Eqns 15, 22).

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
"""

from __future__ import annotations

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


def p_soi(p_ivc, soi, k_c, geometry: EngineGeometry = TABLE1):
    """Pressure at SOI from polytropic compression, Eqn 19: P_IVC (V_IVC / V_SOI)^k_c, bar."""
    ratio = geometry.volume(geometry.theta_ivc) / geometry.volume(_soi(soi, geometry))
    return _p_ivc(p_ivc) * ratio ** k_c


def t_soi(t_ivc, soi, k_c, geometry: EngineGeometry = TABLE1):
    """Temperature at SOI from polytropic compression, Eqn 20: T_IVC (V_IVC / V_SOI)^(k_c-1), K."""
    ratio = geometry.volume(geometry.theta_ivc) / geometry.volume(_soi(soi, geometry))
    return _t_ivc(t_ivc) * ratio ** (k_c - 1.0)


def kim_prefactor(egr, n, phi_ng, phi_di, coeffs: ModelCoefficients):
    """(c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4): the part of Eqn 8 taken out of the integral (Eqn 17).

    Its unit is CAD (the reciprocal of the Arrhenius rate prefactor per CAD).
    """
    phi_ng, phi_di = _phis(phi_ng, phi_di)
    c = coeffs
    return (c.c1 * _egr(egr) + c.c2) * _n(n) * (phi_ng ** c.c3 + phi_di ** c.c4)


def arrhenius_exponent(p, t, coeffs: ModelCoefficients):
    """c5 P^c6 / T, the exponent of Eqns 8 and 21 (P in bar, T in K)."""
    return coeffs.c5 * np.asarray(p, dtype=float) ** coeffs.c6 / np.asarray(t, dtype=float)


def soc_simplified(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs: ModelCoefficients,
                   geometry: EngineGeometry = TABLE1):
    """Start of combustion from the simplified knock integral, Eqn 21, CAD aTDC.

    SOC = SOI + (c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4) exp(c5 P_SOI^c6 / T_SOI), with P_SOI and
    T_SOI from Eqns 19-20.
    """
    soi = _soi(soi, geometry)
    ps = p_soi(p_ivc, soi, coeffs.k_c, geometry)
    ts = t_soi(t_ivc, soi, coeffs.k_c, geometry)
    return soi + kim_prefactor(egr, n, phi_ng, phi_di, coeffs) * np.exp(arrhenius_exponent(ps, ts, coeffs))


def soc_integral(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs: ModelCoefficients,
                 geometry: EngineGeometry = TABLE1, step: float = 0.01, max_delay: float = 90.0):
    """Start of combustion from the knock integral of Eqn 8, solved numerically, CAD aTDC.

    The integrand exp(-c5 P^c6 / T) / [(c1 EGR + c2) N (phi_NG^c3 + phi_DI^c4)] is evaluated on
    the polytropic traces P(theta) = P_IVC (V_IVC/V)^k_c and T(theta) = T_IVC (V_IVC/V)^(k_c-1)
    (Eqn 17 with the dynamic P and T), integrated with the trapezoidal rule on a ``step``-CAD grid
    from SOI, and SOC is where the integral reaches 1 (linear interpolation inside a step).

    Returns NaN where the integral does not reach 1 within ``max_delay`` CAD of SOI or before EVO
    (no ignition predicted).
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
    block = np.arange(0.0, 10.0 + step / 2, step)  # 10-CAD blocks, first node repeats last of previous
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
            [np.zeros((rate.shape[0], 1)), np.cumsum(0.5 * (rate[:, 1:] + rate[:, :-1]) * step, axis=1)],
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
    """Dilution fraction X_d = EGR + X_r, Eqn 10."""
    return _egr(egr) + check_range("x_r", x_r, 0.0, 1.0, hi_open=True)


def residual_fraction(m_r, m_air, m_ng, m_diesel, m_egr):
    """Residual gas fraction X_r = m_r / (m_air + m_NG + m_diesel + m_EGR), Eqn 11 (masses in kg)."""
    m_r = check_range("m_r", m_r, 0.0)
    total = (check_range("m_air", m_air, 0.0, lo_open=True) + check_range("m_ng", m_ng, 0.0)
             + check_range("m_diesel", m_diesel, 0.0) + check_range("m_egr", m_egr, 0.0))
    return m_r / total


def burn_duration(x_d, phi_ng, phi_di, c7, c8, c9, c10):
    """Burn duration BD = c7 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), Eqn 9, CAD."""
    phi_ng, phi_di = _phis(phi_ng, phi_di)
    x_d = check_range("x_d", x_d, 0.0, 2.0, hi_open=True)  # EGR + X_r: two fractions, each < 1
    return c7 * (1.0 + x_d) ** c8 * (phi_ng ** c9 + phi_di ** c10)


def wiebe_burned_fraction(theta, soc, bd, a: float = WIEBE_A_DEFAULT, b: float = 2.0):
    """Mass fraction burned x_b(theta) = 1 - exp(-a [(theta - SOC)/BD]^b), Eqn 12 (0 before SOC)."""
    bd = check_range("bd", bd, 0.0, lo_open=True, unit="CAD")
    z = np.clip((np.asarray(theta, dtype=float) - np.asarray(soc, dtype=float)) / bd, 0.0, None)
    return 1.0 - np.exp(-a * z ** b)


def wiebe_ca50(soc, bd, a: float = WIEBE_A_DEFAULT, b: float = 2.0):
    """CA50 = SOC + (ln 2 / a)^(1/b) BD, Eqn 14, CAD aTDC."""
    bd = check_range("bd", bd, 0.0, lo_open=True, unit="CAD")
    return np.asarray(soc, dtype=float) + (np.log(2.0) / a) ** (1.0 / b) * bd


def c11_from_wiebe(c7, a: float = WIEBE_A_DEFAULT, b: float = 2.0):
    """c11 = (ln 2 / a)^(1/b) c7, Eqn 16."""
    return (np.log(2.0) / a) ** (1.0 / b) * c7


def combustion_duration_term(egr, x_r, phi_ng, phi_di, coeffs: ModelCoefficients):
    """CA50 - SOC = c11 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), the last term of Eqns 15 and 22, CAD."""
    c = coeffs
    return burn_duration(dilution_fraction(egr, x_r), phi_ng, phi_di, c.c11, c.c8, c.c9, c.c10)


def ca50_from_soc(soc, egr, x_r, phi_ng, phi_di, coeffs: ModelCoefficients):
    """CA50 = SOC + c11 (1 + X_d)^c8 (phi_NG^c9 + phi_DI^c10), Eqn 15, CAD aTDC."""
    return np.asarray(soc, dtype=float) + combustion_duration_term(egr, x_r, phi_ng, phi_di, coeffs)


def ca50(soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di, coeffs: ModelCoefficients,
         geometry: EngineGeometry = TABLE1):
    """CA50 predicted by the simplified model, Eqn 22, CAD aTDC."""
    soc = soc_simplified(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, coeffs, geometry)
    return ca50_from_soc(soc, egr, x_r, phi_ng, phi_di, coeffs)


class Ca50Model:
    """A coefficient set bound to an engine geometry; adds no physics of its own."""

    def __init__(self, coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1):
        self.coeffs = coeffs
        self.geometry = geometry

    def soc(self, soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di):
        """Eqn 21."""
        return soc_simplified(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, self.coeffs, self.geometry)

    def soc_integral(self, soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, **kwargs):
        """Eqn 8, solved numerically."""
        return soc_integral(soi, p_ivc, t_ivc, n, egr, phi_ng, phi_di, self.coeffs, self.geometry, **kwargs)

    def ca50(self, soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di):
        """Eqn 22."""
        return ca50(soi, p_ivc, t_ivc, n, egr, x_r, phi_ng, phi_di, self.coeffs, self.geometry)
