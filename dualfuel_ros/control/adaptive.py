"""Adaptive feedback CA50 controller.

State-space model Eqns 23-27, control law Eqn 29, gradient observer Eqns 37-41 with the learning
rate of Eqn 39 of W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of
Combustion Phasing in Dual-Fuel Compression Ignition Engines".

Units: y (CA50) and u (SOI) in CAD aTDC, speed in rpm, pressures in bar, temperatures in K.
"""

from __future__ import annotations

import math

import numpy as np

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.model import combustion as cm
from dualfuel_ros.model.coefficients import ModelCoefficients
from dualfuel_ros.validation import check_range


def adaptive_states(n, phi_ng, phi_di, coeffs: ModelCoefficients):
    """States x1, x2 of the CA50 state-space model, Eqns 26-27.

    x1 = N (phi_NG^c3 + phi_DI^c4)   (Eqn 26), rpm
    x2 = phi_NG^c9 + phi_DI^c10      (Eqn 27), dimensionless

    Parameters
    ----------
    n : float or array_like
        Engine speed N, rpm, in [300, 4000].
    phi_ng, phi_di : float or array_like
        Natural-gas and diesel equivalence ratios (Eqns 5-6), each in (0, 2].
    coeffs : ModelCoefficients
        Coefficient set (c3, c4, c9, c10).

    Returns
    -------
    x1, x2 : numpy.ndarray or numpy.float64
        The states (rpm, dimensionless).

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 23, 26 and 27.

    Examples
    --------
    Case 1 of Table A (1200 rpm, phi_NG = phi_DI = 0.4) with Table 3's coefficients:

    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> x1, x2 = adaptive_states(1200.0, 0.4, 0.4, PAPER_TABLE3)
    >>> round(float(x1), 1), round(float(x2), 4)
    (2496.8, 3.3815)
    """
    phi_ng = check_range("phi_ng", phi_ng, 0.0, 2.0, lo_open=True)
    phi_di = check_range("phi_di", phi_di, 0.0, 2.0, lo_open=True)
    n = check_range("n", n, 300.0, 4000.0, unit="rpm")
    c = coeffs
    return n * (phi_ng ** c.c3 + phi_di ** c.c4), phi_ng ** c.c9 + phi_di ** c.c10


_SCALARS = (float, int, np.float64)


def _scalar_states(n, phi_ng, phi_di, coeffs: ModelCoefficients):
    """:func:`adaptive_states` of plain numbers inside their ranges, or None (then that one).

    The same numpy operations on the same types (np.float64 inputs, as its range checks return
    them), so the same bits, without its three range checks: the controller runs it every cycle.
    Anything else (an array, NaN, a value out of range) gives None, and :func:`adaptive_states`
    raises its error.
    """
    if not (type(n) in _SCALARS and type(phi_ng) in _SCALARS and type(phi_di) in _SCALARS):
        return None
    n, phi_ng, phi_di = float(n), float(phi_ng), float(phi_di)
    if not (0.0 < phi_ng <= 2.0 and 0.0 < phi_di <= 2.0 and 300.0 <= n <= 4000.0):
        return None
    f64, c = np.float64, coeffs
    phi_ng, phi_di = f64(phi_ng), f64(phi_di)
    return f64(n) * (phi_ng ** c.c3 + phi_di ** c.c4), phi_ng ** c.c9 + phi_di ** c.c10


def model_alpha(egr, p_soi, t_soi, coeffs: ModelCoefficients):
    """Model parameter alpha = (c1 EGR + c2) exp(c5 P_SOI^c6 / T_SOI), Eqn 24.

    Parameters
    ----------
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    p_soi : float or array_like
        Pressure at SOI, bar (Eqn 19).
    t_soi : float or array_like
        Temperature at SOI, K (Eqn 20).
    coeffs : ModelCoefficients
        Coefficient set (c1, c2, c5, c6).

    Returns
    -------
    numpy.ndarray or numpy.float64
        alpha, CAD/rpm.

    Raises
    ------
    ValueError
        If ``egr`` is not finite or outside [0, 1).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 24.
    """
    egr = check_range("egr", egr, 0.0, 1.0, hi_open=True)
    return (coeffs.c1 * egr + coeffs.c2) * np.exp(cm.arrhenius_exponent(p_soi, t_soi, coeffs))


def model_beta(x_d, coeffs: ModelCoefficients):
    """Model parameter beta = c11 (1 + X_d)^c8, Eqn 25.

    Parameters
    ----------
    x_d : float or array_like
        Dilution fraction EGR + X_r (Eqn 10), in [0, 2).
    coeffs : ModelCoefficients
        Coefficient set (c8, c11).

    Returns
    -------
    numpy.ndarray or numpy.float64
        beta, CAD.

    Raises
    ------
    ValueError
        If ``x_d`` is not finite or outside [0, 2).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 25.
    """
    x_d = check_range("x_d", x_d, 0.0, 2.0, hi_open=True)
    return coeffs.c11 * (1.0 + x_d) ** coeffs.c8


def model_parameters(soi, p_ivc, t_ivc, egr, x_r, coeffs: ModelCoefficients, geometry=cm.TABLE1):
    """Model parameters alpha and beta (Eqns 24-25) at an operating point.

    P_SOI and T_SOI come from Eqns 19-20 and X_d from Eqn 10. Used to initialise the observer
    from the model instead of from zero.

    Parameters
    ----------
    soi : float or array_like
        SOI, CAD aTDC, strictly between IVC and EVO.
    p_ivc : float or array_like
        Pressure at IVC, bar (absolute), in (0, 20].
    t_ivc : float or array_like
        Temperature at IVC, K, in [200, 800].
    egr : float or array_like
        EGR mass fraction, in [0, 1).
    x_r : float or array_like
        Residual gas mass fraction, in [0, 1).
    coeffs : ModelCoefficients
        Coefficient set.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    alpha, beta : numpy.ndarray or numpy.float64
        CAD/rpm and CAD.

    Raises
    ------
    ValueError
        If an input is not finite or outside its range.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 10, 19-20 and 24-25.

    Examples
    --------
    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> alpha, beta = model_parameters(-10.0, 3.0, 380.0, 0.25, 0.0329, PAPER_TABLE3)
    >>> round(float(alpha), 6), round(float(beta), 4)
    (0.001535, 1.6424)
    """
    ps = cm.p_soi(p_ivc, soi, coeffs.k_c, geometry)
    ts = cm.t_soi(t_ivc, soi, coeffs.k_c, geometry)
    return model_alpha(egr, ps, ts, coeffs), model_beta(cm.dilution_fraction(egr, x_r), coeffs)


def control_law(y_d, alpha_bar, beta_bar, x1, x2):
    """Adaptive control law u = y_d - alpha_bar x1 - beta_bar x2, Eqn 29.

    The SOI for which the observed model (Eqn 31) predicts the desired CA50.

    Parameters
    ----------
    y_d : float or array_like
        Desired CA50, CAD aTDC.
    alpha_bar, beta_bar : float or array_like
        Observed model parameters, CAD/rpm and CAD.
    x1, x2 : float or array_like
        States of Eqns 26-27, rpm and dimensionless.

    Returns
    -------
    float or numpy.ndarray
        u, the SOI, CAD aTDC (not limited; see :class:`SoiActuator`).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 28-29.

    Examples
    --------
    >>> round(control_law(8.0, 0.0015, 1.6, 2500.0, 3.4), 6)
    -1.19
    """
    return y_d - alpha_bar * x1 - beta_bar * x2


def learning_rate(x1, x2):
    """Learning rate eta = 1 / (x1^2 + x2^2) of the observer, Eqn 39.

    Parameters
    ----------
    x1, x2 : float or array_like
        States of Eqns 26-27, not both zero.

    Returns
    -------
    float or numpy.ndarray
        eta, in the reciprocal unit of x1^2.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 39.
    """
    return 1.0 / (x1 * x1 + x2 * x2)


def observer_update(alpha_bar, beta_bar, x1, x2, error):
    """One gradient step of the observer, Eqns 37-41.

    alpha_bar(k+1) = alpha_bar(k) + eta x1 e,  beta_bar(k+1) = beta_bar(k) + eta x2 e,
    with eta from Eqn 39 and e = y - y_d (Eqns 40-41 as printed) or e = y - y_bar (Eqn 30).
    After one step, alpha_bar x1 + beta_bar x2 has moved by exactly e.

    Parameters
    ----------
    alpha_bar, beta_bar : float or array_like
        Observed parameters at cycle k, CAD/rpm and CAD.
    x1, x2 : float or array_like
        States of cycle k (Eqns 26-27).
    error : float or array_like
        Observer error e, CAD.

    Returns
    -------
    alpha_bar, beta_bar : float or numpy.ndarray
        Observed parameters at cycle k + 1.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 30-41.

    Examples
    --------
    >>> a, b = observer_update(0.0015, 1.6, 2500.0, 3.4, 0.5)
    >>> round(a * 2500.0 + b * 3.4 - (0.0015 * 2500.0 + 1.6 * 3.4), 12)
    0.5
    """
    eta = learning_rate(x1, x2)
    return alpha_bar + eta * x1 * error, beta_bar + eta * x2 * error


class AdaptiveController:
    """Eqns 29 and 40-41 with actuator limits and quantisation; adds no physics of its own.

    Per cycle: :meth:`command` with the cycle's reference and operating point returns the SOI;
    :meth:`observe` with that cycle's measured CA50 updates alpha_bar and beta_bar.

    ``error_signal`` selects the observer error: ``"reference"`` uses y - y_d as in Eqns 40-41;
    ``"prediction"`` uses y - y_bar with y_bar = u + alpha_bar x1 + beta_bar x2 from the SOI
    actually applied (Eqns 30-31). When the command was saturated the prediction error is always
    used, so the observer learns the engine, not the actuator limit, and cannot wind up.

    Parameters
    ----------
    coeffs : ModelCoefficients
        Coefficient set for the states (Eqns 26-27).
    alpha0, beta0 : float
        Initial observed parameters, CAD/rpm and CAD, finite (e.g. from
        :func:`model_parameters`).
    actuator : SoiActuator, optional
        SOI limits and resolution (default: ``SoiActuator()``).
    error_signal : str, optional
        "reference" (default) or "prediction", see above.

    Raises
    ------
    ValueError
        If ``error_signal`` is unknown or ``alpha0``/``beta0`` is not finite.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 29-31 and 40-41.

    Examples
    --------
    >>> from dualfuel_ros.model.coefficients import PAPER_TABLE3
    >>> ctl = AdaptiveController(PAPER_TABLE3, alpha0=0.0015, beta0=1.6)
    >>> ctl.command(8.0, 1200.0, 0.4, 0.4)
    (-1.2, False)
    >>> ctl.observe(9.0)  # measured CA50 1 CAD late: the next SOI is 1 CAD earlier
    True
    >>> ctl.command(8.0, 1200.0, 0.4, 0.4)
    (-2.2, False)
    """

    ERROR_SIGNALS = ("reference", "prediction")

    def __init__(self, coeffs: ModelCoefficients, alpha0: float, beta0: float,
                 actuator: SoiActuator | None = None, error_signal: str = "reference"):
        if error_signal not in self.ERROR_SIGNALS:
            raise ValueError(f"error_signal={error_signal!r} must be one of {self.ERROR_SIGNALS}")
        for name, v in (("alpha0", alpha0), ("beta0", beta0)):
            if not math.isfinite(v):
                raise ValueError(f"{name}={v!r} must be finite")
        self.coeffs = coeffs
        self.actuator = actuator or SoiActuator()
        self.error_signal = error_signal
        self.alpha_bar = float(alpha0)
        self.beta_bar = float(beta0)
        self._pending = None  # (y_d, x1, x2, u_applied, saturated) of the last command

    def command(self, y_d: float, n: float, phi_ng: float, phi_di: float) -> tuple[float, bool]:
        """SOI for a cycle by Eqn 29, limited and quantised.

        Parameters
        ----------
        y_d : float
            Desired CA50, CAD aTDC, in [-60, 90].
        n : float
            Engine speed, rpm, in [300, 4000].
        phi_ng, phi_di : float
            Equivalence ratios, each in (0, 2].

        Returns
        -------
        soi : float
            The command, CAD aTDC.
        saturated : bool
            Whether Eqn 29 asked for an SOI outside the actuator limits.

        Raises
        ------
        ValueError
            If an input is not finite or outside its range.
        """
        y_d = float(check_range("y_d", y_d, -60.0, 90.0, unit="CAD aTDC"))
        states = _scalar_states(n, phi_ng, phi_di, self.coeffs) or \
            adaptive_states(n, phi_ng, phi_di, self.coeffs)
        x1, x2 = float(states[0]), float(states[1])
        u, saturated = self.actuator.apply(control_law(y_d, self.alpha_bar, self.beta_bar, x1, x2))
        self._pending = (y_d, x1, x2, u, saturated)
        return u, saturated

    def predicted_output(self, u_applied: float | None = None) -> float:
        """Observed output y_bar = u + alpha_bar x1 + beta_bar x2 of the last command, Eqn 31.

        Parameters
        ----------
        u_applied : float, optional
            SOI to use in place of the command, CAD aTDC.

        Returns
        -------
        float
            y_bar, CAD aTDC.
        """
        y_d, x1, x2, u, _ = self._pending
        return (u if u_applied is None else u_applied) + self.alpha_bar * x1 + self.beta_bar * x2

    def align(self, u: float, y_d: float, n: float, phi_ng: float, phi_di: float) -> None:
        """Re-initialise alpha_bar so that the control law (Eqn 29) gives ``u`` now.

        The bumpless return from a fallback: beta_bar is kept; the pending command is dropped.

        Parameters
        ----------
        u : float
            SOI being applied, CAD aTDC.
        y_d : float
            Desired CA50, CAD aTDC.
        n, phi_ng, phi_di : float
            Operating point for the states (Eqns 26-27).
        """
        states = _scalar_states(n, phi_ng, phi_di, self.coeffs) or \
            adaptive_states(n, phi_ng, phi_di, self.coeffs)
        x1, x2 = float(states[0]), float(states[1])
        self.alpha_bar = (y_d - u - self.beta_bar * x2) / x1
        self._pending = None

    @property
    def pending(self) -> bool:
        """Whether a command awaits its cycle's CA50."""
        return self._pending is not None

    def observe(self, y: float, u_applied: float | None = None) -> bool:
        """Update alpha_bar, beta_bar from the measured CA50 of the last commanded cycle.

        Eqns 40-41 (or Eqns 30-31 with the prediction error, see the class docstring).

        Parameters
        ----------
        y : float
            Measured CA50 of the cycle, CAD aTDC.
        u_applied : float, optional
            The SOI the injector actually received, when it may differ from this controller's
            command (shadow mode, another controller driving): the observer then uses the
            prediction error with that SOI, so it learns the engine and not the other controller.

        Returns
        -------
        bool
            False (no adaptation) when there is no pending command or ``y`` is not finite (a
            misfire or motored cycle has no CA50); the pending command is dropped either way.
        """
        if self._pending is None:
            return False
        if not math.isfinite(y):
            self._pending = None
            return False
        y_d, x1, x2, u, saturated = self._pending
        if u_applied is not None and math.isfinite(u_applied) and abs(u_applied - u) > 1e-9:
            error = y - self.predicted_output(u_applied)
        elif saturated or self.error_signal == "prediction":
            error = y - self.predicted_output()
        else:
            error = y - y_d
        self.alpha_bar, self.beta_bar = observer_update(self.alpha_bar, self.beta_bar, x1, x2,
                                                        error)
        self._pending = None
        return True
