"""Combined CA50 controller: the Eqn 71 feedforward plus a Kalman filter on the model error.

The paper's future work asks for a way to "decrease the impact of measurement noise ... the
addition of a filter or the change of the learning rate". This law keeps the model-based
feedforward (Eqn 71) for an immediate answer to a measured change of the operating point and
adds feedback on the measured CA50 that treats the measurement as noisy and the model error as
slowly varying. It uses only what the paper's controllers have: the measured IVC state, the EGR
estimate, speed, equivalence ratios, the reference, the measured CA50 and the applied SOI.

Model
-----
Eqn 71 is Eqn 22 solved for SOI: with h(k) = CA50_model - SOI, the model's "SOI-to-CA50 offset"
(ignition delay, Eqn 21, plus burn term, at the measured operating point z(k) and V_SOI of the
previous SOI),

    u_ff(k) = y_d(k) - h(k).

Like Eqn 23, the engine is written as linear in the SOI with an additive model error d:

    y(k)   = u(k) + h(k) + d(k) + w(k)           true CA50, w: cycle-to-cycle variability
    y_m(k) = y(k) + v(k)                          measured CA50, v: sensor noise
    d(k+1) = d(k) + s(k) + xi(k),  xi ~ N(0, q(k))      the model error drifts ...
    s(k+1) = phi s(k) + zeta(k),  zeta ~ N(0, q_s(k))    ... with a rate that dies away

w and v are white and cannot be told apart from one measurement: r = var(w) + var(v). The
rate s (CAD per cycle, 0 <= phi < 1: ``rate_decay``) is a local-linear-trend state whose trend
decays: after a change of the operating point ends, the engine's EGR still settles through the
air path's transport delay and manifold lag, and the EGR estimate with it (on our engine the
model error then moves by up to 0.15 CAD per cycle, each cycle's move about half the last). A
filter of d alone, fed by the previous cycle's CA50, trails such a drift by a cycle; the rate
state predicts it.

Filter (two-state Kalman on x = (d, s), one step per cycle)
------------------------------------------------------------
With F = [[1, 1], [0, phi]], H = [1, 0] and P the 2 x 2 error covariance:

time update       x^-(k) = F x^(k-1),   P-(k) = F P(k-1) F' + diag(q(k), q_s(k))
command           u(k) = y_d(k) - h(k) - d^-(k)    (= Eqn 71 aimed at y_d - d^)
measurement       nu(k) = y_m(k) - (u_a(k) + h(k) + d^-(k))   innovation, u_a = applied SOI
                  K(k) = P-(k) H' / (P-_dd(k) + r)  (gain of d: K_d, of s: K_s)
                  x^(k) = x^-(k) + K(k) nu(k),      P(k) = P-(k) - K(k) H P-(k)

P-_dd is the prior variance of d; "the gain" below is K_d.

With the applied SOI in the innovation, a clamped, lost or foreign (shadow mode) command cannot
wind the estimate up. A cycle without a valid CA50 gets no measurement update (P_dd keeps
growing by q) and drops the drift rate (:meth:`ModelErrorFilter.hold`), so the feedforward
part, with the last offset held, stays in charge and the gain on return is
higher, as it should be after a gap.

Process noise. Between operating points the model error changes, by an amount that grows with
how far the model's own prediction moved. So

    q(k) = q0 + (rho (h(k) - h(k-1)))^2,     q_s(k) = (rho_s (h(k) - h(k-1)))^2,

q0 the steady drift, rho the relative model error and rho_s (``rate_change_gain``) its share
that turns into a drift rate, with h(k) - h(k-1) the change of h from the measured operating
point alone, including the EGR estimate's (both at the same V_SOI: the filter's own SOI moves
do not count, so sensor noise does not raise the gain through them). At a constant operating
point q = q0 and q_s = 0; during a step or ramp of speed, fuelling, EGR, boost or temperature,
and while the EGR estimate still moves after it, P grows and the gains rise, then fall back. A
reference step does not move h.

Steady state (Riccati). At a constant operating point q_s = 0, so P_ss shrinks by phi^2 and
the covariance P_ds by phi per cycle, K_s and the rate s^ die away geometrically, and the
filter becomes the scalar one with x = d: P-(k) = P(k-1) + q0, K = P- / (P- + r),
P = (1 - K) P-. With rho_s = 0 it is that scalar filter throughout. With q constant, P- obeys
P- = P-(r / (P- + r)) + q, i.e.
P-^2 - q P- - q r = 0, so

    P-_inf = (q + sqrt(q^2 + 4 q r)) / 2,   K_inf = P-_inf / (P-_inf + r),   P_inf = K_inf r,

and K_inf^2 / (1 - K_inf) = q / r. On the model above, e(k) = y(k) - y_d(k) = d(k) - d^-(k) + w(k)
(the true CA50 error), and d(k) - d^-(k) has variance P-_inf (:func:`steady_state`). On an engine
whose model error is constant (q_true = 0) the filter with gain K driven by white noise of
variance r gives

    e(k+1) - w(k+1) = (1 - K)(e(k) - w(k)) - K (v(k) + w(k)),
    var(e) = var(w) + K r / (2 - K)                            (:func:`closed_loop_error_variance`)

Design (the trade-off). A larger K settles faster after a change of the model error (the error
falls by (1 - K) per cycle) but passes more noise. The noise test (sigma_v = 0.5 CAD) needs
sqrt(K r / (2 - K)) <= 0.25 CAD, i.e. K <= 0.4; the variability test (sigma_v = 0, the
feedforward's CA50 SD is sigma_w) needs sqrt(1 + K / (2 - K)) = sqrt(2 / (2 - K)) <= 1.05, i.e.
K <= 0.19, less what the 0.1-CAD SOI quantisation adds. The defaults (r = 0.5^2 CAD^2,
q0 = 0.02^2 CAD^2 per cycle) give K_inf = 0.039: at a constant operating point the filter
averages over about 25 cycles. The operating-point term (rho = 8) raises the gain to about 1
while the measured operating point moves, where the 5-cycle settling target needs it; a
change of the model error that the measured operating point does not show (an unmeasured
disturbance) is followed with the slow K_inf. The paper's adaptive law (Eqns 39-41) is the
special case K = 1 without feedforward: all of the measured error is taken each cycle.

The rate state's defaults (phi = 0.7, rho_s = 3) and the measurements behind them are in
docs/controllers.md, "How the combined law's defaults were chosen".

Input lag. The EGR estimate comes from three O2 sensors with a nominal 0.1-s response
(:data:`NOMINAL_INPUT_LAG`): in a large, fast move of a noisy (production-sensor) estimate the
conditioner undoes that lag (:class:`InputConditioner`): from the first move on, a Kalman filter
of the sensor lag and the manifold's settling (:func:`lag_kalman`) averages the readings after
a step into its level. A measurement from a cycle whose estimate still moved
beyond its noise band (its CA50 error carries the compensation's amplified noise) is taken
with P_dd at most :attr:`CombinedController.MOTION_VARIANCE` and the extra noise
:attr:`CombinedController.MOTION_NOISE` (a gain of about 0.74 instead of 1), and neither it
nor the first measurement after such cycles learns a drift rate (:meth:`ModelErrorFilter.hold`
first: one error, taken with a large gain after the motion, says nothing about a rate).
``lag_compensation`` = False: as without.

The first two fired cycles after motoring are not used (:attr:`CombinedController.WARMUP_CYCLES`),
and an innovation beyond ``outlier_gate`` standard deviations of its own prediction,
sqrt(P- + r), is not used either unless ``outlier_limit`` of them come in a row (then the
filter restarts from P = initial_sd^2): a single wild measurement moves nothing.

Units: CAD aTDC for angles, CAD^2 for variances, rpm, bar, K as in Eqn 71.

References
----------
Sui, Pulpeiro Gonzalez, Hall: Eqns 22, 23, 71 and the future-work paragraph.
R. E. Kalman (1960), A new approach to linear filtering and prediction problems.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.control.feedforward import feedforward_soi
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.model.coefficients import ModelCoefficients
from dualfuel_ros.validation import check_range


def steady_state(q: float, r: float) -> tuple[float, float, float]:
    """Steady-state solution of the scalar Riccati equation of a random walk seen in white noise.

    Parameters
    ----------
    q : float
        Process-noise variance of the model error per cycle, CAD^2, > 0.
    r : float
        Measurement-noise variance (sensor noise plus cycle-to-cycle variability), CAD^2, > 0.

    Returns
    -------
    (P_prior, K, P_post) : tuple of float
        Prior error variance P-_inf = (q + sqrt(q^2 + 4 q r)) / 2 (CAD^2), the Kalman gain
        K_inf = P-_inf / (P-_inf + r) and the posterior variance P_inf = K_inf r (CAD^2).
    """
    q = float(check_range("q", q, 0.0, math.inf, lo_open=True, unit="CAD^2"))
    r = float(check_range("r", r, 0.0, math.inf, lo_open=True, unit="CAD^2"))
    prior = 0.5 * (q + math.sqrt(q * q + 4.0 * q * r))
    gain = prior / (prior + r)
    return prior, gain, gain * r


def gain_for(q_over_r: float) -> float:
    """Steady-state Kalman gain for the ratio q/r: the root in (0, 1) of K^2 / (1 - K) = q/r."""
    s = float(check_range("q_over_r", q_over_r, 0.0, math.inf, lo_open=True))
    return 0.5 * (-s + math.sqrt(s * s + 4.0 * s))


def closed_loop_error_variance(gain: float, r: float, w_var: float = 0.0) -> float:
    """Variance of the true CA50 error with a fixed gain on an engine with constant model error.

    Parameters
    ----------
    gain : float
        Feedback gain K, 0 < K < 2.
    r : float
        Variance of the white noise in the measured CA50 (sensor noise plus variability), CAD^2.
    w_var : float
        The part of ``r`` that is true cycle-to-cycle variability of the CA50, CAD^2.

    Returns
    -------
    float
        var(y - y_d) = w_var + K r / (2 - K), CAD^2.
    """
    k = float(check_range("gain", gain, 0.0, 2.0, lo_open=True, hi_open=True))
    return float(w_var) + k * float(r) / (2.0 - k)


@dataclass(frozen=True)
class FilterSettings:
    """Tuning of the model-error filter (see the module docstring).

    ``noise_sd`` sqrt(r), CAD: the white part of the measured CA50 (sensor noise and
    variability). ``drift_sd`` sqrt(q0), CAD per cycle: the model error's steady drift.
    ``model_change_gain`` rho: model error change per CAD of change in the model's prediction.
    ``rate_decay`` phi: the drift rate's decay per cycle (0 <= phi < 1).
    ``rate_change_gain`` rho_s: drift-rate change per CAD of change in the model's prediction
    (0: no rate state, the scalar filter).
    ``initial_sd`` sqrt(P(0)), CAD: the model error before the first measurement.
    ``outlier_gate``: innovations beyond this many standard deviations sqrt(P- + r) are not
    used (0 = every innovation is used); ``outlier_limit`` consecutive ones are taken as a real
    change: the filter is re-initialised with P = initial_sd^2 and uses the next one.
    ``noise_window``: cycles of input changes each input's noise SD is estimated from;
    ``noise_prior``: weight, in cycles of changes, of the nominal input noise
    (:data:`NOMINAL_INPUT_NOISE`) in that estimate (0 = estimated from the changes alone).
    ``lag_compensation``: undo the nominal response time of an input's sensor
    (:data:`NOMINAL_INPUT_LAG`, :class:`InputConditioner`) while that input shows its nominal
    noise (needs ``noise_prior`` > 0).
    """

    noise_sd: float = 0.5
    drift_sd: float = 0.02
    model_change_gain: float = 8.0
    rate_decay: float = 0.7
    rate_change_gain: float = 3.0
    initial_sd: float = 1.0
    outlier_gate: float = 4.0
    outlier_limit: int = 2
    noise_window: int = 40
    noise_prior: int = 10
    input_gain: float = 0.2
    input_gate: float = 4.0
    map_rate: float = 0.1
    map_gain: float = 0.2
    map_limit: float = 3.0
    map_freeze: bool = False
    lag_compensation: bool = True

    def __post_init__(self):
        check_range("noise_sd", self.noise_sd, 0.0, 100.0, lo_open=True, unit="CAD")
        check_range("drift_sd", self.drift_sd, 0.0, 100.0, lo_open=True, unit="CAD")
        check_range("model_change_gain", self.model_change_gain, 0.0, 100.0)
        check_range("rate_decay", self.rate_decay, 0.0, 1.0, hi_open=True)
        check_range("rate_change_gain", self.rate_change_gain, 0.0, 100.0)
        check_range("initial_sd", self.initial_sd, 0.0, 100.0, unit="CAD")
        check_range("outlier_gate", self.outlier_gate, 0.0, 100.0)
        check_range("input_gain", self.input_gain, 0.0, 1.0, lo_open=True)
        check_range("input_gate", self.input_gate, 0.0, 100.0)
        check_range("map_rate", self.map_rate, 0.0, 1.0)
        check_range("map_gain", self.map_gain, 0.0, 1.0)
        check_range("map_limit", self.map_limit, 0.0, 50.0, unit="CAD")
        for name in ("map_freeze", "lag_compensation"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}={getattr(self, name)!r} must be true or false")
        for name, lo in (("outlier_limit", 1), ("noise_window", 3), ("noise_prior", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or not lo <= v <= 10000:
                raise ValueError(f"{name}={v!r} must be a whole number {lo}-10000")

    @property
    def r(self) -> float:
        """Measurement-noise variance, CAD^2."""
        return self.noise_sd ** 2

    @property
    def q(self) -> float:
        """Steady process-noise variance, CAD^2 per cycle."""
        return self.drift_sd ** 2

    def steady_gain(self) -> float:
        """K_inf at a constant operating point."""
        return steady_state(self.q, self.r)[1]


class ModelErrorFilter:
    """The Kalman filter on the model error d and its decaying rate s (time, measurement updates).

    ``offset`` is d^, ``rate`` s^ (CAD per cycle); ``variance`` is P_dd, ``covariance`` P_ds and
    ``rate_variance`` P_ss; ``gain`` the last K_d.
    """

    def __init__(self, settings: FilterSettings | None = None, offset0: float = 0.0):
        self.settings = settings or FilterSettings()
        self.offset = float(check_range("offset0", offset0, -50.0, 50.0, unit="CAD"))
        self.rate = 0.0
        self.variance = self.settings.initial_sd ** 2
        self.covariance = 0.0
        self.rate_variance = 0.0
        self.gain = math.nan
        self.outliers = 0  # consecutive innovations outside the gate

    def predict(self, model_change: float = 0.0) -> float:
        """Time update over one cycle; return the process noise q(k) of d used.

        ``model_change``: CAD the model's prediction moved with the measured operating point.
        """
        s = self.settings
        phi = s.rate_decay
        q = s.q + (s.model_change_gain * model_change) ** 2
        self.offset += self.rate
        self.rate *= phi
        p_dd, p_ds, p_ss = self.variance, self.covariance, self.rate_variance
        self.variance = p_dd + 2.0 * p_ds + p_ss + q
        self.covariance = phi * (p_ds + p_ss)
        self.rate_variance = phi * phi * p_ss + (s.rate_change_gain * model_change) ** 2
        return q

    def hold(self) -> None:
        """Note a cycle without a measurement: drop the drift rate, so the offset is held.

        The rate is a prediction over the next few cycles that only the measurements keep
        valid; without them the offset d^ is held as it is (the feedforward with the last
        offset is in charge) and P_dd keeps growing by q.
        """
        self.rate = 0.0
        self.covariance = 0.0
        self.rate_variance = 0.0

    def update(self, innovation: float, extra_r: float = 0.0) -> float:
        """Measurement update with the innovation y_m - y_predicted, CAD; return the gain K_d.

        The gain is 0 for an innovation rejected by the outlier gate. ``extra_r``: CAD^2 of
        noise this one measurement has beyond r (added to P-_dd + r in the gains only).
        """
        s = self.settings
        limit = s.outlier_gate * math.sqrt(self.variance + s.r)
        if s.outlier_gate > 0.0 and abs(innovation) > limit:
            self.outliers += 1
            if self.outliers < s.outlier_limit:
                self.gain = 0.0
                return 0.0
            self.variance = max(self.variance, s.initial_sd ** 2)
        self.outliers = 0
        total = self.variance + s.r + float(extra_r)
        self.gain = self.variance / total
        rate_gain = self.covariance / total
        self.offset += self.gain * innovation
        self.rate += rate_gain * innovation
        self.rate_variance -= rate_gain * self.covariance
        self.covariance *= 1.0 - self.gain
        self.variance *= 1.0 - self.gain
        return self.gain


def noise_sd(changes) -> float:
    """SD of the white-noise part of a signal from its cycle-to-cycle changes (signal units).

    With x(k) = m(k) + n(k), n white of variance sigma^2 and m the signal's real motion, the
    changes dn(k) of white noise are negatively correlated, E[dn(k) dn(k-1)] = -sigma^2, while
    a smooth motion's changes keep their sign (a ramp, the settling after a step):
    E[dm(k) dm(k-1)] >= 0. So

        sigma^2 ~= max(0, -mean(dx(k) dx(k-1))),

    with each change first limited to 2.5 times the changes' robust SD (1.4826 median |dx|),
    so that the few large changes of a step or of the start-up count as ordinary ones. At a
    constant operating point it is the noise variance; while the operating point moves it is
    less: an error on the safe side (less smoothing, the motion passed on at once). Over 40
    changes of white noise, 90 % of the estimates lie within 0.64-1.32 sigma. 0 for fewer than
    three changes.
    """
    c = [float(v) for v in changes]
    if len(c) < 3:
        return 0.0
    limit = 2.5 * 1.4826 * sorted(abs(v) for v in c)[len(c) // 2]
    c = [max(-limit, min(limit, v)) for v in c]
    cov = sum(a * b for a, b in zip(c[1:], c[:-1])) / (len(c) - 1)
    return math.sqrt(max(0.0, -cov))


def mad_sd(changes) -> float:
    """Estimate white noise's SD as 1.4826 median |change| / sqrt(2) (0 below 3 changes)."""
    c = sorted(abs(float(v)) for v in changes)
    return 1.4826 * c[len(c) // 2] / math.sqrt(2.0) if len(c) >= 3 else 0.0


def sign_flips(changes) -> float:
    """Fraction of successive changes of opposite sign (NaN for fewer than two changes).

    For white noise successive changes correlate by -0.5, so they flip sign with probability
    1/2 + arcsin(1/2) / pi = 2/3; a smooth motion (a ramp, a settling) keeps its sign.
    """
    c = [float(v) for v in changes if v != 0.0]
    if len(c) < 2:
        return math.nan
    return sum((a > 0) != (b > 0) for a, b in zip(c[1:], c[:-1])) / (len(c) - 1)


def hybrid_sd(changes) -> float:
    """Estimate the noise SD: :func:`mad_sd` where the changes flip sign like noise, else 0.

    1.4826 median |dx| / sqrt(2) is a steady estimate of white noise (over 40 changes, 90 %
    within 0.70-1.38 sigma) but takes a smooth motion (the EGR estimate converging after the
    start or after a step) for noise. Noise flips the sign of its changes 2/3 of the time, a
    smooth motion hardly ever (:func:`sign_flips`), so the median estimate is used only where at
    least half of the changes flip sign (4 changes at least): a signal without noise is never
    smoothed.
    """
    flips = sign_flips(changes)
    if len(changes) < 4 or not flips >= HYBRID_FLIPS:
        return 0.0
    return mad_sd(changes)


HYBRID_FLIPS = 0.25
NOISE_ESTIMATOR = hybrid_sd


NOMINAL_INPUT_NOISE = {"p_ivc": 0.02, "t_ivc": 2.0, "egr": 0.01}
"""Nominal noise SD of the measured inputs with production sensors (bar, K, mass fraction): the
ECU's datasheet knowledge of its sensors, the prior of each input's noise estimate
(:class:`NoiseScale`), never the plant's actual sensor settings.

- ``p_ivc``: 0.02 bar, a manifold-absolute-pressure sensor such as NXP's MPX4250A (1.5 % of its
  20-250 kPa span, about 0.035 bar worst case; quantisation 0.0025 bar adds 0.0007).
- ``t_ivc``: 2 K, the IVC temperature estimated from the manifold thermistor (+-1-2 K) and a
  charge-heating model.
- ``egr``: 0.01, the EGR estimate (Eqn 69) from three wideband O2 sensors (Bosch LSU 4.9, SD
  0.001 O2 mass fraction each): E = (x_amb - x_int) / (x_amb - x_exh) gives, by first-order
  error propagation, sigma_E = sigma_O2 sqrt(1 + (1 - E)^2 + E^2) / (x_amb - x_exh); with
  x_amb = 0.233, x_amb - x_exh about 0.12 (Table A's middle point) and E = 0.25: 0.0106.

Speed and the equivalence ratios are the ECU's own commands and set points: no prior (0)."""


NOMINAL_INPUT_LAG = {"egr": 0.1}
"""Nominal first-order response time of the measured inputs' sensors, s: the ECU's datasheet
knowledge, like :data:`NOMINAL_INPUT_NOISE`, never the plant's sensor settings.

- ``egr``: 0.1 s, the t63 of a wideband O2 sensor behind its protection tube (Bosch LSU 4.9:
  of the order of 100 ms). The EGR estimate (Eqn 69) is a ratio of three such readings; with
  equal lags on all three it follows a change of the EGR with about the same first-order lag.

P_IVC (a manifold-pressure sensor, about 1 ms) and the computed T_IVC: no lag."""

LAG_BOUNDS = {"egr": (0.0, 0.95)}
"""Bounds of a lag-compensated input: Eqn 71's range of the EGR estimate (control/input_guard)."""

NOMINAL_INPUT_SETTLING = {"egr": 0.15}
"""Nominal first-order time constant, s, through which an input follows a step of what sets it:
the ECU's calibration of its engine (nominal engine data), like :data:`NOMINAL_INPUT_LAG`.

- ``egr``: 0.15 s, the intake manifold's mixing of a changed EGR flow (a filling-and-emptying
  model's time constant, about the manifold volume over the volume flow of the cylinders): an
  EGR valve step reaches the charge through it, so after a step the charge's EGR settles by a
  share exp(-dt / 0.15) of what is left per cycle (0.51 at 1200 rpm)."""


def lag_kalman(state, z: float, dt: float, lag: float, settling: float, sd: float,
               gain: float, gate: float):
    """One cycle of the lag model's Kalman filter of a lagged input; (state, estimate, jumped).

    State (u, x, y, P): the input's set point u (piecewise constant: an EGR valve's position),
    the input x, which follows u through the first-order ``settling`` time constant (the
    manifold's mixing, :data:`NOMINAL_INPUT_SETTLING`; 0: x = u), and the sensor's state y, which
    follows x through the sensor's ``lag`` (:data:`NOMINAL_INPUT_LAG`); the reading is
    z = y + v, v of SD ``sd``. With f = exp(-dt / settling) and a = 1 - exp(-dt / lag):

        u(k) = u(k-1) + eta,   x(k) = f x(k-1) + (1 - f) u(k),   y(k) = (1 - a) y(k-1) + a x(k).

    eta has the variance gain^2 / (1 - gain) sd^2, so that at a constant input the filter
    smooths about as the conditioner's exponential average with ``gain`` does. An innovation
    beyond ``gate`` SDs of its prediction is a new move (``jumped``): P_uu is raised by the
    square of the set-point step that explains it (the innovation over y's sensitivity to u,
    a (1 - f)), so the move is followed at once, and the readings that follow it are averaged
    into u: after a step the estimate's noise falls with each reading (a least-squares fit of
    the step's level along the two lags) instead of being 1.69 sd per cycle, as an inversion
    of the sensor lag from the last reading alone is. ``estimate``: x(k).
    """
    u, x, y, p = state
    a = -math.expm1(-dt / lag)
    f = math.exp(-dt / settling) if settling > 0.0 else 0.0
    big_f = ((1.0, 0.0, 0.0), (1.0 - f, f, 0.0), (a * (1.0 - f), a * f, 1.0 - a))
    g = (1.0, 1.0 - f, a * (1.0 - f))
    r = sd * sd
    q = gain * gain / (1.0 - gain) * r
    xs = (u, f * x + (1.0 - f) * u, (1.0 - a) * y + a * (f * x + (1.0 - f) * u))
    fp = [[sum(big_f[i][k] * p[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    pp = [[sum(fp[i][k] * big_f[j][k] for k in range(3)) + q * g[i] * g[j] for j in range(3)]
          for i in range(3)]
    nu = z - xs[2]
    total = pp[2][2] + r
    jumped = gate > 0.0 and abs(nu) > gate * math.sqrt(total)
    if jumped:
        size = nu / g[2]
        pp = [[pp[i][j] + size * size * g[i] * g[j] for j in range(3)] for i in range(3)]
        total = pp[2][2] + r
    k = [pp[i][2] / total for i in range(3)]
    xs = tuple(xs[i] + k[i] * nu for i in range(3))
    p = tuple(tuple(pp[i][j] - k[i] * k[j] * total for j in range(3)) for i in range(3))
    return (*xs, p), xs[1], jumped



class NoiseScale:
    """The noise SD of a signal, estimated from its last ``window`` cycle-to-cycle changes.

    With a prior (``prior_sd`` sigma_0 > 0, ``prior_weight`` N0 > 0 pseudo-changes) the
    estimate starts from the sensor's nominal noise instead of from 0:

        sigma^2 = sigma_0^2                                    for m < 4 changes,
        sigma^2 = (N0 sigma_0^2 + m sigma_m^2) / (N0 + m)      for m >= 4,

    m the changes kept since the restart (not limited to the window, so the prior's weight
    dies away) and sigma_m :func:`hybrid_sd` of the window's changes. The prior is dropped (the
    changes alone decide, as without one) as soon as the changes contradict it: two changes
    or more that never flip sign or are all 0 (a smooth motion or an exact sensor: noise flips
    the sign of successive changes 2/3 of the time), or a robust SD (:func:`mad_sd`) of three
    or more below a quarter of sigma_0 (an exact sensor; a noise of sigma_0 gives that with
    about 5 % probability over three changes).
    """

    def __init__(self, window: int = 40, prior_sd: float = 0.0, prior_weight: int = 0):
        self.window = int(window)
        self.prior_sd = float(prior_sd)
        self.prior_weight = int(prior_weight)
        self.changes: list[float] = []
        self.count = 0
        self.skip = 0

    def restart(self, skip: int = 0) -> None:
        """Forget the changes kept and ignore the next ``skip`` ones (an engine start)."""
        self.changes = []
        self.count = 0
        self.skip = int(skip)

    def _contradicted(self) -> bool:
        c = self.changes
        if len(c) >= 2 and not sign_flips(c) > 0.0:
            return True
        return len(c) >= 3 and mad_sd(c) < 0.25 * self.prior_sd

    @property
    def nominal(self) -> bool:
        """Whether the changes show the nominal sensor.

        True with a prior that the changes do not contradict and noise seen in them
        (:func:`hybrid_sd` > 0); False for an exact sensor (after its first two changes) and
        before four changes since the restart.
        """
        return (self.prior_sd > 0.0 and self.prior_weight > 0 and not self._contradicted()
                and self.observed_sd > 0.0)

    @property
    def observed_sd(self) -> float:
        """:func:`hybrid_sd` of the changes kept, without the prior."""
        return NOISE_ESTIMATOR(self.changes)

    @property
    def sd(self) -> float:
        """:func:`noise_sd` of the changes kept, with the prior (see the class docstring)."""
        est = NOISE_ESTIMATOR(self.changes)
        if self.prior_sd <= 0.0 or self.prior_weight <= 0 or self._contradicted():
            return est
        m = self.count
        if m < 4:
            return self.prior_sd
        n0 = self.prior_weight
        return math.sqrt((n0 * self.prior_sd ** 2 + m * est ** 2) / (n0 + m))

    def add(self, change: float) -> None:
        """Keep one more change (the oldest one goes beyond ``window``)."""
        if self.skip > 0:
            self.skip -= 1
            return
        self.changes.append(float(change))
        self.count += 1
        if len(self.changes) > self.window:
            self.changes.pop(0)


class InputConditioner:
    """Noise-adaptive smoothing of one measured input (P_IVC, T_IVC, EGR estimate, ...).

    The input's noise SD sigma^ is estimated online (:class:`NoiseScale`, :func:`noise_sd`).
    A reading x(k) within the band ``gate`` sigma^ of the smoothed value s(k-1) is taken as
    noise, and s follows it by ``gain`` (an exponential average over about 1 / gain cycles); a
    reading outside the band is a move of the operating point, and s jumps to it:

        nu = x(k) - s(k-1)
        s(k) = s(k-1) + gain nu,   excess = 0                           if |nu| <= band,
        s(k) = x(k),               excess = sign(nu) (|nu| - band)      otherwise.

    ``excess``, the part of the move beyond the noise band, is the input's motion (what the
    model-error filter's process noise grows with). A step is passed at once, with the one
    reading's noise; a ramp too slow to leave the band in one cycle lags by at most the band
    before s jumps. White noise is reduced to sqrt(gain / (2 - gain)) of its SD (0.33 at gain
    0.2) and its excess over a 4-sigma band is nil in practice. With an exact sensor sigma^ = 0:
    s = x and the excess is the whole change, as without conditioning.

    With a nominal noise (``prior_sd``, :data:`NOMINAL_INPUT_NOISE`) the motion band uses
    sigma^ with that prior (:attr:`NoiseScale.sd`), so the first cycles after a start do not take
    the sensor's noise for motion; the smoothing uses the changes' own estimate alone
    (:attr:`NoiseScale.observed_sd`), so an exact sensor's reading is never delayed: a reading
    within the prior's band but beyond the observed one is taken as it is, without excess.
    ``gain`` = 1: no smoothing (the band still tells motion from noise).

    Sensor lag. With a nominal response time ``lag`` tau (:data:`NOMINAL_INPUT_LAG`) the reading
    is a first-order lag of the input, y(k) = y(k-1) + a (x(k) - y(k-1)) with
    a = 1 - exp(-dt / tau) over the cycle's dt (s). From the first move beyond :attr:`EPISODE`
    noise bands on, the input is estimated by the Kalman filter of the lag model
    (:func:`lag_kalman`): its set point u, piecewise constant, which the input follows through
    ``settling`` (:data:`NOMINAL_INPUT_SETTLING`, the intake manifold's mixing for the EGR), and
    the sensor's state. A move is followed at once (about x^ = s + (x - s) / a in its first
    cycle), and every reading after it is averaged into the new level: inverting the lag from
    the last reading alone carries 1.69 noise SDs in each cycle (0.016 of EGR, 0.12-0.17 CAD
    through Eqn 71 after a large EGR step; the 0.1-CAD settling band was missed in the 5th
    cycle), the filter's estimate about 0.6 SD by the 5th reading after the step. The
    compensated value is bounded to ``bounds``; the excess is its move beyond the band, and a
    reading with an excess or a new move (``jumped``) is part of a motion episode
    (:attr:`moving`). All this only while the input's changes show its nominal noise
    (:attr:`NoiseScale.nominal`): an exact sensor is a laboratory one, with no lag to undo, and
    is passed as it is (bit for bit as without a lag); before the first move the smoothing is
    the one above.
    """

    def __init__(self, gain: float = 0.2, gate: float = 4.0, window: int = 40,
                 prior_sd: float = 0.0, prior_weight: int = 0, lag: float = 0.0,
                 bounds: tuple[float, float] = (-math.inf, math.inf), settling: float = 0.0):
        self.gain = float(gain)
        self.gate = float(gate)
        self.scale = NoiseScale(window, prior_sd, prior_weight)
        self.lag = float(check_range("lag", lag, 0.0, 10.0, unit="s"))
        self.settling = float(check_range("settling", settling, 0.0, 10.0, unit="s"))
        self.bounds = (float(bounds[0]), float(bounds[1]))
        self.value = math.nan
        self.compensated = math.nan  # x^ of the last reading (= value without lag compensation)
        self._episode = 0  # sign of a lag-compensated motion episode (0: none)
        self._kalman = None  # the lag filter's state (lag_kalman) once a move began
        self._last = math.nan

    EPISODE = 2.0
    """A lag-compensated motion episode begins with a move beyond this many noise bands (twice
    the band: a noise reading just beyond the band is not amplified by 1 / a)."""

    def share(self, dt: float) -> float:
        """Return the lag's share a = 1 - exp(-dt / tau) of a dt-s cycle (1: nothing to undo)."""
        if self.lag <= 0.0 or not dt > 0.0 or not self.scale.nominal:
            return 1.0
        return -math.expm1(-float(dt) / self.lag)

    def _look(self, x: float, dt: float):
        """(smoothed value, compensated value, excess, episode, lag filter state) for ``x``."""
        nu = x - self.value
        sd = self.scale.sd
        band = self.gate * sd
        a = self.share(dt)
        if a < 1.0 and (self._kalman is not None or abs(nu) > self.EPISODE * band):
            state = self._kalman or self._kalman_start(sd)
            state, estimate, jumped = lag_kalman(state, x, dt, self.lag, self.settling, sd,
                                                 self.gain, self.gate)
            lo, hi = self.bounds
            compensated = min(hi, max(lo, estimate))
            move = compensated - self.compensated
            excess = math.copysign(abs(move) - band, move) if abs(move) > band else 0.0
            episode = (1 if move > 0.0 else -1) if excess or jumped else 0
            return state[2], compensated, excess, episode, state
        excess = math.copysign(abs(nu) - band, nu) if abs(nu) > band else 0.0
        if abs(nu) > self.gate * self.scale.observed_sd:
            return x, x, excess, 0, None
        smoothed = self.value + self.gain * nu
        return smoothed, smoothed, excess, 0, None

    def _kalman_start(self, sd: float) -> tuple:
        """Return the lag filter's state at its first move.

        The input, its set point and the sensor at their smoothed values, each with the
        smoothing's residual variance gain / (2 - gain) sd^2 and no correlation.
        """
        v = self.gain / (2.0 - self.gain) * sd * sd
        x0 = self.compensated
        return (x0, x0, self.value, ((v, 0.0, 0.0), (0.0, v, 0.0), (0.0, 0.0, v)))

    def peek(self, x: float, dt: float = 0.0) -> tuple[float, float, float]:
        """Return (previous value, new value, excess) for ``x`` after ``dt`` s; no change.

        The values are the smoothed ones, lag-compensated in a motion episode (see the class
        docstring). The previous value is ``x`` itself for the first reading (no motion yet).
        """
        x = float(x)
        if not math.isfinite(self.value):
            return x, x, 0.0
        _, compensated, excess, _, _ = self._look(x, dt)
        before = self.compensated if math.isfinite(self.compensated) else self.value
        return before, compensated, excess

    @property
    def moving(self) -> bool:
        """Whether the last reading was part of a lag-compensated motion episode."""
        return self._episode != 0

    def restart(self, skip: int = 0) -> None:
        """Start afresh (no smoothed value, no noise known); ignore the next ``skip`` changes."""
        self.value = math.nan
        self.compensated = math.nan
        self._episode = 0
        self._kalman = None
        self._last = math.nan
        self.scale.restart(skip)

    def update(self, x: float, dt: float = 0.0) -> float:
        """Condition the reading ``x`` after ``dt`` s; return the (compensated) value."""
        x = float(x)
        if math.isfinite(self.value):
            value, compensated, _, self._episode, self._kalman = self._look(x, dt)
        else:
            value, compensated, self._episode = x, x, 0
        if math.isfinite(self._last):
            self.scale.add(x - self._last)
        self._last = x
        self.value = value
        self.compensated = compensated
        return compensated


MAP_SPEEDS = (1000.0, 1200.0, 1350.0, 1500.0, 1800.0, 2100.0)
"""Speed breakpoints of the model-error map, rpm (Table A's 1200 and 1500 on cells)."""

MAP_EGRS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
"""EGR breakpoints of the model-error map, mass fraction."""


def _bracket(grid, x: float) -> tuple[int, float]:
    """Index i and weight t of x between grid[i] and grid[i + 1] (clamped to the grid)."""
    x = min(max(float(x), grid[0]), grid[-1])
    for i in range(len(grid) - 1):
        if x <= grid[i + 1]:
            return i, (x - grid[i]) / (grid[i + 1] - grid[i])
    return len(grid) - 2, 1.0


class ModelErrorMap:
    """A learned map of the model error over speed x EGR, as production ECUs keep adaptive maps.

    Cells at :data:`MAP_SPEEDS` x :data:`MAP_EGRS` (42 values: bounded memory), read by
    bilinear interpolation between the four cells around the operating point (clamped at the
    grid's edges). Every cell starts at 0 (the model itself); a cell never learned stays 0.

    Learning moves part of the filter's local estimate into the map: :meth:`learn` with the
    estimate r at the point z changes the four cells around z by their bilinear weights b so
    that the map at z rises by ``rate`` r (cell ij += b_ij rate r / sum b^2), each cell kept
    within +-``limit`` CAD; the combined controller subtracts what the map gained from its
    filter, so their sum, the offset it applies, is unchanged by learning (and a speed move onto
    cells that never learned keeps the old speed's learned value in the filter:
    :meth:`CombinedController._carry_speed`). ``frozen``: the map is
    applied but learns nothing; :meth:`reset` forgets everything.
    """

    def __init__(self, rate: float = 0.1, limit: float = 3.0, frozen: bool = False,
                 speeds=MAP_SPEEDS, egrs=MAP_EGRS):
        self.rate = float(check_range("map_rate", rate, 0.0, 1.0))
        self.limit = float(check_range("map_limit", limit, 0.0, 50.0, unit="CAD"))
        self.frozen = bool(frozen)
        self.speeds, self.egrs = tuple(speeds), tuple(egrs)
        self.reset()

    def reset(self) -> None:
        """Forget what was learned: every cell back to 0."""
        self.values = [[0.0] * len(self.egrs) for _ in self.speeds]
        self.learned = [[0.0] * len(self.egrs) for _ in self.speeds]

    def _cells(self, speed: float, egr: float):
        i, a = _bracket(self.speeds, speed)
        j, b = _bracket(self.egrs, egr)
        return [((i, j), (1 - a) * (1 - b)), ((i + 1, j), a * (1 - b)),
                ((i, j + 1), (1 - a) * b), ((i + 1, j + 1), a * b)]

    def value(self, speed: float, egr: float) -> float:
        """Return the map's model error at (speed rpm, EGR fraction), CAD."""
        return sum(w * self.values[i][j] for (i, j), w in self._cells(speed, egr))

    def known(self, speed: float, egr: float) -> float:
        """How much of the map's value at the point comes from learned cells, 0 .. 1.

        The bilinear weight of the cells around the point that have learned anything
        (sum of b_ij over cells with a learning weight > 0): 0 where no cell around the
        point has learned, 1 where all four have.
        """
        return sum(w for (i, j), w in self._cells(speed, egr) if self.learned[i][j] > 0.0)

    def learn(self, speed: float, egr: float, estimate: float) -> float:
        """Move ``rate`` x ``estimate`` (CAD) into the map at the point; return what it gained.

        Nothing while frozen. The gain can be less than asked where a cell reaches its limit.
        """
        if self.frozen or self.rate <= 0.0 or not math.isfinite(estimate):
            return 0.0
        cells = self._cells(speed, egr)
        norm = sum(w * w for _, w in cells)
        before = self.value(speed, egr)
        step = self.rate * float(estimate) / norm
        for (i, j), w in cells:
            self.values[i][j] = min(self.limit, max(-self.limit, self.values[i][j] + w * step))
            self.learned[i][j] += w
        return self.value(speed, egr) - before


STAND_IN = {"egr": 0.25, "p_ivc": 3.0, "t_ivc": 350.0}
"""Nominal model inputs (fraction, bar, K: Table A's middle point) Eqn 71 uses for an input that
has had no valid value yet (:meth:`CombinedController.stand_in`)."""

CONDITIONED = ("speed", "phi_ng", "phi_di", "egr", "p_ivc", "t_ivc")
"""The measured operating point, in the order of Eqn 71's arguments, each conditioned by an
:class:`InputConditioner`."""


class CombinedController:
    """Eqn 71 plus the model-error filter, with actuator limits and quantisation.

    Per cycle: :meth:`observe` with the previous cycle's measured CA50 and applied SOI, then
    :meth:`command` with this cycle's reference and measured operating point.
    """

    MOTION_VARIANCE = 1.0
    """P_dd (CAD^2) at most, and ``MOTION_NOISE`` (CAD^2) the extra measurement noise, of a
    measurement from a cycle whose EGR estimate was lag-compensated in a move beyond its noise
    band (:class:`InputConditioner`). Its CA50 error carries the compensation's noise and the
    lag model's mismatch; with the motion's P_dd of several hundred CAD^2 the gain would be
    about 1 and the offset would jump by that noise; without any update the offset of the old
    operating point stays in charge for the whole move. With P_dd <= 1 (a model-error change of
    1 CAD SD over the move) and r + 0.1 the gain is about 0.74, and no drift rate is learned
    from such a cycle (``hold`` first). How 1 was chosen, on EGR-step seeds 0-11, and checked on
    seeds 12-23: docs/controllers.md."""

    MOTION_NOISE = 0.1

    WARMUP_CYCLES = 2
    """Fired cycles after motoring whose CA50 the filter does not use: the first fired cycle
    burns a charge whose residual gas is the motored cycle's air (on our engine its CA50 lies
    4-6 CAD from the steady model error), and in the second the EGR loop (transport delay
    0.1 s, manifold lag 0.15 s) still carries motored air, so the EGR estimate (Eqn 69) is off
    by up to 0.3 at EGR 0.4-0.5 and its CA50 by 1-2 CAD. Neither says anything about the model
    error to come: with one cycle skipped, a start at EGR 0.5 overshoots by 0.58 CAD."""

    def __init__(self, coeffs: ModelCoefficients, settings: FilterSettings | None = None,
                 actuator: SoiActuator | None = None, soi_initial: float = -5.0,
                 geometry: EngineGeometry = TABLE1):
        self.coeffs = coeffs
        self.actuator = actuator or SoiActuator()
        self.geometry = geometry
        self.filter = ModelErrorFilter(settings)
        st = self.filter.settings
        self.inputs = {
            name: InputConditioner(st.input_gain, st.input_gate, st.noise_window,
                                   NOMINAL_INPUT_NOISE.get(name, 0.0), st.noise_prior,
                                   NOMINAL_INPUT_LAG.get(name, 0.0) if st.lag_compensation
                                   else 0.0, LAG_BOUNDS.get(name, (-math.inf, math.inf)),
                                   NOMINAL_INPUT_SETTLING.get(name, 0.0))
            for name in CONDITIONED}
        self.soi_prev = float(check_range("soi_initial", soi_initial, geometry.theta_ivc,
                                          geometry.theta_evo, lo_open=True, hi_open=True))
        self.feedforward = math.nan
        self._pending = None  # (h, u) of the last command
        self._warmup = self.WARMUP_CYCLES
        self._stood_in: set = set()
        st = self.filter.settings
        self.map = ModelErrorMap(st.map_rate, st.map_limit, st.map_freeze)
        self._map_point = None  # (speed, egr) of the last command
        self._moving = False  # the last command was made in a motion episode of a lagged input
        self._skipped = False  # measurement updates were left out for such commands

    @property
    def offset(self) -> float:
        """The estimated model error d^, CAD (engine CA50 minus the model's): map + filter."""
        return self._map_value() + self.filter.offset

    def _map_value(self) -> float:
        return 0.0 if self._map_point is None else self.map.value(*self._map_point)

    @property
    def pending(self) -> bool:
        """Whether a command awaits its cycle's CA50."""
        return self._pending is not None

    def command(self, ca50_ref, n, phi_ng, phi_di, egr, p_ivc, t_ivc) -> tuple[float, bool]:
        """SOI for a cycle: Eqn 71 aimed at y_d - d^, limited and quantised; (soi, saturated).

        ValueError (from Eqn 71's input checks) leaves the state unchanged.
        """
        raw = (n, phi_ng, phi_di, egr, p_ivc, t_ivc)
        dt = 120.0 / float(n) if float(n) > 0.0 else 0.0  # s per four-stroke cycle
        looks = [self.inputs[k].peek(v, dt) for k, v in zip(CONDITIONED, raw)]
        point = tuple(v for _, v, _ in looks)
        u_ff = float(feedforward_soi(ca50_ref, *point, self.soi_prev, self.coeffs, self.geometry))
        h = float(ca50_ref) - u_ff
        change = 0.0
        if any(excess for _, _, excess in looks):  # the operating point's motion beyond noise
            before = tuple(p for p, _, _ in looks)
            moved = tuple(p + excess for p, _, excess in looks)
            change = (float(feedforward_soi(ca50_ref, *before, self.soi_prev, self.coeffs,
                                            self.geometry))
                      - float(feedforward_soi(ca50_ref, *moved, self.soi_prev, self.coeffs,
                                              self.geometry)))
        for k, v in zip(CONDITIONED, raw):
            self.inputs[k].update(v, dt)
        self.filter.predict(change)
        self.feedforward = u_ff
        new_point = (point[0], point[3])
        if self._map_point is not None and new_point[0] != self._map_point[0]:
            # A speed move onto cells that never learned: see :meth:`_carry_speed`.
            self._carry_speed(self._map_point[0], new_point)
        self._map_point = new_point
        self._moving = any(self.inputs[k].moving and excess
                           for k, (_, _, excess) in zip(CONDITIONED, looks))
        soi, saturated = self.actuator.apply(u_ff - self.offset)
        self.soi_prev = soi
        self._pending = (h, soi)
        return soi, saturated

    def _carry_speed(self, speed_old: float, point: tuple) -> None:
        """Keep in the filter the learned map value that a speed move leaves behind.

        ``point``: the new (speed rpm, EGR). Map cells that never learned know nothing of the
        model error at their speed; the best guess there is the error learned at the old
        speed. So the share ``1 - known`` (:meth:`ModelErrorMap.known`) of the map's change
        along speed alone, map(speed_old, egr) - map(point), moves into the filter offset: a
        step onto unlearned cells leaves the offset applied as it was, onto learned cells the
        map takes over. A move of the EGR estimate carries nothing (its model error changes
        with EGR far more than with speed: carrying the map value at EGR 0.5 into the step
        to EGR 0.1 raised ``egr_step_speed_step``'s overshoot from 0.37-0.47 to 0.57-0.67 on
        seeds 6-9). Measured on ``egr_step_speed_step`` (default sensors, seeds 6 and 9):
        without it the speed step's first cycle at 1500 rpm ran on the filter's share of the
        1200-rpm offset alone (0.039 of 0.078 CAD) and overshot 0.54 CAD (docs/controllers.md).
        """
        unknown = 1.0 - self.map.known(*point)
        if unknown > 0.0:
            self.filter.offset += unknown * (self.map.value(speed_old, point[1])
                                             - self.map.value(*point))

    def stand_in(self, x: dict) -> tuple[dict, list]:
        """Replace model inputs that have had no valid value yet by :data:`STAND_IN` values.

        ``x``: the step's guarded inputs (NaN where a signal has had no valid value). Returns
        (inputs, names replaced); nothing is replaced unless every other input is valid and the
        engine fires (phi_di > 0). With a stand-in Eqn 71 errs by the input's effect, which the
        filter learns from the measured CA50 as any model error: the loop stays closed. When
        the set of stood-in inputs changes (one is lost or comes back), the model error is
        unknown again and the filter's variance is raised to ``initial_sd``^2.
        """
        missing = [n for n in STAND_IN if math.isnan(x.get(n, 0.0))]
        others = [v for n, v in x.items() if n not in STAND_IN]
        if missing and (any(math.isnan(v) for v in others) or not x.get("phi_di", 0.0) > 0.0):
            missing = []
        if set(missing) != self._stood_in:
            self.filter.variance = max(self.filter.variance, self.filter.settings.initial_sd ** 2)
            self._stood_in = set(missing)
        return {**x, **{n: STAND_IN[n] for n in missing}}, missing

    def motored(self) -> None:
        """Note a motored cycle (no fuel): nothing is pending, the next fired cycle is not used.

        See :data:`WARMUP_CYCLES`.
        """
        self._pending = None
        self._warmup = self.WARMUP_CYCLES
        for conditioner in self.inputs.values():
            conditioner.restart(self.NOISE_SKIP)

    NOISE_SKIP = 2
    """Changes of the inputs after the engine starts firing that the noise estimates leave out:
    the start-up's own transient (the first fired cycles' charge, the EGR loop filling)."""

    def observe(self, y: float, u_applied: float | None = None) -> bool:
        """Measurement update from the measured CA50 of the last commanded cycle.

        ``u_applied``: the SOI the injector actually used (default: the command). Returns False
        (no update) without a pending command or when ``y`` is not finite; the pending command
        is dropped either way.
        """
        if self._pending is None:
            return False
        h, u = self._pending
        self._pending = None
        if u_applied is not None and math.isfinite(u_applied):
            u = float(u_applied)
            self.soi_prev = u
        if not math.isfinite(y):
            self.filter.hold()
            return False
        if self._warmup > 0:
            self._warmup -= 1
            return False
        innovation = float(y) - (u + h + self.offset)
        if self._moving:  # a lagged input was still moving: see :data:`MOTION_VARIANCE`
            self._skipped = True
            self.filter.hold()
            self.filter.variance = min(self.filter.variance, self.MOTION_VARIANCE)
            self.filter.update(innovation, self.MOTION_NOISE)
            return True
        if self._skipped:  # the first update after them: the rate is not learned from it
            self.filter.hold()
            self._skipped = False
        gain = self.filter.update(innovation)
        if 0.0 < gain <= self.filter.settings.map_gain and self._map_point is not None:
            self.filter.offset -= self.map.learn(*self._map_point, self.filter.offset)
        return True

    def calibrate(self, name: str, value: float) -> None:
        """Apply a write of one of its characteristics (``control.characteristics``).

        ``combined_map_freeze``: 1 freezes the map, 0 lets it learn; ``combined_map_reset``: 1
        resets it (:meth:`reset_map`). Other names: ValueError.
        """
        if name == "combined_map_freeze":
            self.map.frozen = bool(value >= 0.5)
        elif name == "combined_map_reset":
            if value >= 0.5:
                self.reset_map()
        else:
            raise ValueError(f"characteristic {name!r} is not the combined controller's")

    def reset_map(self) -> None:
        """Forget the learned model-error map; the offset applied stays (the filter takes it)."""
        self.filter.offset = self.offset
        self.map.reset()

