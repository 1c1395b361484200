"""EGR fraction from oxygen mass fractions, Eqn 69.

Mixing air (O2 mass fraction x_amb) with exhaust gas (x_exh) at EGR mass fraction EGR gives
intake O2 x_int = (1 - EGR) x_amb + EGR x_exh, so

    EGR = (x_amb - x_int) / (x_amb - x_exh).

The paper prints Eqn 69 with numerator and denominator swapped, (x_amb - x_exh)/(x_amb - x_int),
which is >= 1 for any engine that burns fuel (x_exh < x_int); we implement the mass balance above
and return a fraction 0-1 instead of a percentage.
"""

from __future__ import annotations

import numpy as np

from dualfuel_ros.validation import check_range

MIN_O2_DIFFERENCE = 1e-4
"""Smallest x_amb - x_exh (mass fraction) for which Eqn 69 is defined. Below it the exhaust holds
as much O2 as air (no fuel burned, e.g. a motored cycle) and the EGR fraction is unobservable."""


def egr_from_o2(x_o2_amb, x_o2_int, x_o2_exh):
    """EGR mass fraction from ambient, intake and exhaust O2 mass fractions, Eqn 69 (corrected).

    EGR = (x_O2,amb - x_O2,int) / (x_O2,amb - x_O2,exh), the O2 mass balance of mixing air
    with exhaust gas; the paper prints the fraction inverted and in percent (see the module
    docstring).

    Parameters
    ----------
    x_o2_amb, x_o2_int, x_o2_exh : float or array_like
        Oxygen mass fractions, each in [0, 1], of ambient air (0.2314 for dry air), of the intake
        manifold (air + EGR, upstream of the gas injectors) and of the exhaust manifold.

    Returns
    -------
    numpy.ndarray or numpy.float64
        EGR mass fraction, unclipped: sensor errors can push it slightly outside [0, 1).

    Raises
    ------
    ValueError
        If an input is not finite or outside [0, 1], or x_amb - x_exh < MIN_O2_DIFFERENCE (the
        denominator of Eqn 69 is zero or negative: no combustion, or exhaust richer in O2 than
        air).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 69.

    Examples
    --------
    Intake gas of 25 % exhaust (x_O2 0.12) in air (0.2314):

    >>> x_int = 0.75 * 0.2314 + 0.25 * 0.12
    >>> round(float(egr_from_o2(0.2314, x_int, 0.12)), 6)
    0.25
    """
    amb = check_range("x_o2_amb", x_o2_amb, 0.0, 1.0)
    intake = check_range("x_o2_int", x_o2_int, 0.0, 1.0)
    exh = check_range("x_o2_exh", x_o2_exh, 0.0, 1.0)
    denom = amb - exh
    # one reading (the estimator's every cycle): a scalar comparison, without np.any's
    # reduction machinery; the same test and the same quotient
    short = denom < MIN_O2_DIFFERENCE if type(denom) is np.float64 else \
        np.any(denom < MIN_O2_DIFFERENCE)
    if short:
        bad = np.asarray(denom).min()
        raise ValueError(
            f"x_o2_amb - x_o2_exh = {bad:.3g} makes Eqn 69 divide by zero: it must be at least "
            f"{MIN_O2_DIFFERENCE:g} (the exhaust must hold less O2 than ambient air)")
    return (amb - intake) / denom


class EgrEstimator:
    """EGR estimate by Eqn 69 with a defined fallback.

    Estimates outside [0, egr_max] are clipped, and when the equation is undefined (motored
    cycle, bad sensor) the last good estimate is held.

    Parameters
    ----------
    egr_initial : float, optional
        Estimate held until the first valid update, in [0, egr_max] (default 0).
    egr_max : float, optional
        Upper clip, in (0, 1) (default 0.95).

    Raises
    ------
    ValueError
        If a parameter is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 69.

    Examples
    --------
    >>> est = EgrEstimator()
    >>> est.update(0.2314, 0.2314, 0.2314)[1][:52]  # motored: exhaust O2 = air, Eqn 69 undefined
    'held: x_o2_amb - x_o2_exh = 0 makes Eqn 69 divide by'
    >>> round(est.update(0.2314, 0.20355, 0.12)[0], 6), est.update(0.2314, 0.20355, 0.12)[1]
    (0.25, 'ok')
    """

    def __init__(self, egr_initial: float = 0.0, egr_max: float = 0.95):
        self.egr_max = float(check_range("egr_max", egr_max, 0.0, 1.0, lo_open=True, hi_open=True))
        self.estimate = float(check_range("egr_initial", egr_initial, 0.0, self.egr_max))

    def update(self, x_o2_amb: float, x_o2_int: float, x_o2_exh: float) -> tuple[float, str]:
        """Update the estimate from one set of O2 readings (Eqn 69).

        Parameters
        ----------
        x_o2_amb, x_o2_int, x_o2_exh : float
            Ambient, intake-manifold and exhaust O2 mass fractions.

        Returns
        -------
        estimate : float
            EGR mass fraction in [0, egr_max].
        status : str
            "ok", "clipped" or "held: <reason>" (the previous estimate is returned).
        """
        try:
            raw = float(egr_from_o2(x_o2_amb, x_o2_int, x_o2_exh))
        except ValueError as exc:
            return self.estimate, f"held: {exc}"
        clipped = min(max(raw, 0.0), self.egr_max)
        self.estimate = clipped
        return clipped, "ok" if clipped == raw else "clipped"
