"""Adaptive feedback CA50 controller: state-space model Eqns 23-27, control law Eqn 29,
gradient observer Eqns 37-41 with the learning rate of Eqn 39.

Units: y (CA50) and u (SOI) in CAD aTDC, speed in rpm, pressures in bar, temperatures in K.
"""

from __future__ import annotations

import math

import numpy as np

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.model.coefficients import ModelCoefficients
from dualfuel_ros.model import combustion as cm
from dualfuel_ros.validation import check_range


def adaptive_states(n, phi_ng, phi_di, coeffs: ModelCoefficients):
    """States of the CA50 state-space model.

    x1 = N (phi_NG^c3 + phi_DI^c4)   (Eqn 26), rpm
    x2 = phi_NG^c9 + phi_DI^c10      (Eqn 27), dimensionless
    """
    phi_ng = check_range("phi_ng", phi_ng, 0.0, 2.0, lo_open=True)
    phi_di = check_range("phi_di", phi_di, 0.0, 2.0, lo_open=True)
    n = check_range("n", n, 300.0, 4000.0, unit="rpm")
    c = coeffs
    return n * (phi_ng ** c.c3 + phi_di ** c.c4), phi_ng ** c.c9 + phi_di ** c.c10


def model_alpha(egr, p_soi, t_soi, coeffs: ModelCoefficients):
    """alpha = (c1 EGR + c2) exp(c5 P_SOI^c6 / T_SOI), Eqn 24, CAD/rpm."""
    egr = check_range("egr", egr, 0.0, 1.0, hi_open=True)
    return (coeffs.c1 * egr + coeffs.c2) * np.exp(cm.arrhenius_exponent(p_soi, t_soi, coeffs))


def model_beta(x_d, coeffs: ModelCoefficients):
    """beta = c11 (1 + X_d)^c8, Eqn 25, CAD."""
    x_d = check_range("x_d", x_d, 0.0, 2.0, hi_open=True)
    return coeffs.c11 * (1.0 + x_d) ** coeffs.c8


def model_parameters(soi, p_ivc, t_ivc, egr, x_r, coeffs: ModelCoefficients, geometry=cm.TABLE1):
    """alpha and beta of Eqns 24-25 at an operating point, with P_SOI and T_SOI from Eqns 19-20.

    Used to initialise the observer from the model instead of from zero.
    """
    ps = cm.p_soi(p_ivc, soi, coeffs.k_c, geometry)
    ts = cm.t_soi(t_ivc, soi, coeffs.k_c, geometry)
    return model_alpha(egr, ps, ts, coeffs), model_beta(cm.dilution_fraction(egr, x_r), coeffs)


def control_law(y_d, alpha_bar, beta_bar, x1, x2):
    """u = y_d - alpha_bar x1 - beta_bar x2, Eqn 29: the SOI that makes the observed model hit y_d."""
    return y_d - alpha_bar * x1 - beta_bar * x2


def learning_rate(x1, x2):
    """eta = 1 / (x1^2 + x2^2), Eqn 39."""
    return 1.0 / (x1 * x1 + x2 * x2)


def observer_update(alpha_bar, beta_bar, x1, x2, error):
    """One gradient step of the observer, Eqns 37-41.

    alpha_bar(k+1) = alpha_bar(k) + eta x1 e,  beta_bar(k+1) = beta_bar(k) + eta x2 e,
    with eta from Eqn 39 and e = y - y_d (Eqns 40-41 as printed) or e = y - y_bar (Eqn 30).
    After one step, alpha_bar x1 + beta_bar x2 has moved by exactly e.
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
        """SOI for a cycle (Eqn 29), limited and quantised. Returns (soi, saturated)."""
        y_d = float(check_range("y_d", y_d, -60.0, 90.0, unit="CAD aTDC"))
        x1, x2 = (float(v) for v in adaptive_states(n, phi_ng, phi_di, self.coeffs))
        u, saturated = self.actuator.apply(control_law(y_d, self.alpha_bar, self.beta_bar, x1, x2))
        self._pending = (y_d, x1, x2, u, saturated)
        return u, saturated

    def predicted_output(self, u_applied: float | None = None) -> float:
        """y_bar of Eqn 31 for the last command (with ``u_applied`` in place of the command)."""
        y_d, x1, x2, u, _ = self._pending
        return (u if u_applied is None else u_applied) + self.alpha_bar * x1 + self.beta_bar * x2

    def align(self, u: float, y_d: float, n: float, phi_ng: float, phi_di: float) -> None:
        """Re-initialise alpha_bar so that the control law (Eqn 29) gives ``u`` now: the bumpless
        return from a fallback. beta_bar is kept; the pending command is dropped."""
        x1, x2 = (float(v) for v in adaptive_states(n, phi_ng, phi_di, self.coeffs))
        self.alpha_bar = (y_d - u - self.beta_bar * x2) / x1
        self._pending = None

    @property
    def pending(self) -> bool:
        """Whether a command awaits its cycle's CA50."""
        return self._pending is not None

    def observe(self, y: float, u_applied: float | None = None) -> bool:
        """Update alpha_bar, beta_bar from the measured CA50 of the last commanded cycle.

        ``u_applied`` is the SOI the injector actually received, when it may differ from this
        controller's command (shadow mode, another controller driving): the observer then uses
        the prediction error with that SOI, so it learns the engine and not the other controller.
        Returns False (no adaptation) when there is no pending command or ``y`` is not finite
        (a misfire or motored cycle has no CA50); the pending command is dropped either way.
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
        self.alpha_bar, self.beta_bar = observer_update(self.alpha_bar, self.beta_bar, x1, x2, error)
        self._pending = None
        return True
