"""One engine cycle of each ECU function, without ROS: what a node does with a cycle's inputs.

The nodes (``dualfuel_ros.nodes``) and the loop without DDS (``sim/loop.py``) call the
same classes, so a run through the graph and a run of the loop compute the same SOIs.

Signals are named, not given as topics: ``ca50_ref``, ``speed``, ``phi_ng``, ``phi_di``,
``p_ivc``, ``t_ivc``, ``egr`` (the EGR *estimate*), ``ca50`` (the *measured* CA50),
``soi_applied`` and each controller's output (``soi_feedforward``, ``soi_adaptive``, ...). A
signal with a lag of 1 carries the previous cycle's value (None in cycle 0).

Each controller step is registered by the name case files use, through a descriptor of
:mod:`dualfuel_ros.control.registry` (the built-in ones in :mod:`dualfuel_ros.control.builtin`);
docs/controllers.md gives the protocol a step follows.
"""

from __future__ import annotations

import math

from dualfuel_ros.control.actuator import SoiActuator
from dualfuel_ros.control.adaptive import AdaptiveController, model_parameters
from dualfuel_ros.control.combined import CombinedController, FilterSettings
from dualfuel_ros.control.egr_estimator import EgrEstimator
from dualfuel_ros.control.feedforward import FeedforwardController
from dualfuel_ros.control.input_guard import PLAUSIBLE, InputGuard
from dualfuel_ros.control.limit_supervisor import LimitSupervisor
from dualfuel_ros.control.supervisor import FeedbackSupervisor
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.engine.limits import LIMIT_NAMES
from dualfuel_ros.model.coefficients import ModelCoefficients


class ControllerStep:
    """Per-cycle logic shared by the SOI controllers: input guard, motored hold, actuator.

    Subclasses set :attr:`OUTPUT` (the signal name of their SOI), :attr:`INPUTS` and
    :attr:`LAGS`, and implement :meth:`compute`.

    Parameters
    ----------
    coeffs : ModelCoefficients
        Coefficients of the CA50 model (Eqn 22) the control law uses.
    actuator : SoiActuator
        SOI limits and resolution of the commands.
    soi_initial : float
        SOI (CAD aTDC) answered while the engine is motored and before the first command.
    geometry : EngineGeometry, optional
        The nominal engine the control law's model uses: the geometry of the run's engine file
        (``engine.description.load_engine(case.engine).geometry``; default Table 1).
    """

    OUTPUT = ""
    INPUTS: tuple = ()
    LAGS: dict = {}
    limit_supervisor: LimitSupervisor | None = None
    """The shared limit supervisor, set with :meth:`supervise` (None: the reference as given)."""
    egr_initial: float | None = None
    """With :meth:`use_previous_egr`: cycle 0's EGR estimate (None: this cycle's estimate)."""

    def __init__(self, coeffs: ModelCoefficients, actuator: SoiActuator | None = None,
                 soi_initial: float = -5.0, geometry: EngineGeometry | None = None):
        self.coeffs = coeffs
        self.geometry = geometry or TABLE1
        self.actuator = actuator or SoiActuator()
        self.soi_initial = float(soi_initial)
        self.soi = self.soi_initial
        self.guard = InputGuard()

    def supervise(self, limits: dict | None) -> "ControllerStep":
        """Bound the reference by the engine's limits (``control.limit_supervisor``); returns self.

        With a supervisor the step also reads the previous cycle's measured ``p_max``,
        ``dp_max`` and ``ringing_intensity`` and tracks max(reference, bound).
        """
        self.limit_supervisor = LimitSupervisor(limits)
        return self

    def use_previous_egr(self, egr_initial: float = 0.0) -> "ControllerStep":
        """Read the previous cycle's EGR estimate (case key ``egr_estimate: previous_cycle``).

        Cycle k's ``egr`` is then the estimate Eqn 69 made from cycle k - 1's O2 readings (a lag
        of 1, as a real ECU uses its continuously updated estimate), and cycle 0's is
        ``egr_initial`` (the estimator's value before its first reading: its ``egr_initial``,
        0.0 by default). Returns self.
        """
        self.egr_initial = float(egr_initial)
        return self

    def inputs(self) -> tuple[tuple, dict]:
        """(signal names, signal -> lag) of the cycle this controller needs."""
        names, lags = tuple(self.INPUTS), dict(self.LAGS)
        if self.egr_initial is not None and "egr" in names:  # the previous cycle's estimate
            lags["egr"] = 1
        if self.limit_supervisor is not None:   # the previous cycle's quantities and CA50
            extra = tuple(n for n in (*LIMIT_NAMES, "ca50") if n not in names)
            names += extra
            lags.update({n: 1 for n in extra})
        return names, lags

    def step(self, k: int, named: dict) -> tuple[float, str, str]:
        """Cycle ``k``: (SOI in CAD aTDC, health level "ok"/"warn", health message).

        With a limit supervisor the reference is bounded first, the same for every controller.
        """
        named = dict(named)
        if self.egr_initial is not None and named.get("egr", 0.0) is None:  # cycle 0
            named["egr"] = self.egr_initial
        sup = self.limit_supervisor
        if sup is not None:
            ca50 = named.get("ca50") if "ca50" in self.INPUTS else named.pop("ca50", None)
            sup.update({n: named.pop(n, None) for n in LIMIT_NAMES}, ca50=ca50)
            if named.get("ca50_ref") is not None:
                named["ca50_ref"] = sup.reference(float(named["ca50_ref"]))
        soi, level, message = self.compute(k, named)
        self.soi = soi
        if sup is not None and sup.active and level == "ok":
            level, message = "warn", (f"cycle {k}: CA50 bounded at {sup.limit:.2f} CAD by the "
                                      "engine's limits")
        return soi, level, message

    def compute(self, k: int, named: dict) -> tuple[float, str, str]:
        """Compute the control law of cycle ``k`` (subclasses)."""
        raise NotImplementedError

    def usable_inputs(self, k: int, named: dict):
        """Check the cycle's inputs: (inputs after the plausibility guard, problems, hold).

        ``hold`` is None, or the (soi, level, message) to answer with instead of computing: the
        engine is motored (no fuel, level "ok"), or an input has had no valid value yet (level
        "error": the SOI stays where it is for as long as that lasts). Rejected values are
        replaced by their last good value, small excursions clipped to their bound
        (``control.input_guard``); both are named in ``problems``.
        """
        if named["phi_ng"] <= 0.0 and named["phi_di"] <= 0.0 and math.isfinite(named["phi_di"]):
            return {}, [], (self.soi, "ok", f"cycle {k}: motored, holding SOI")
        x, problems = {}, []
        guard = self.guard
        # a plain float inside its PLAUSIBLE range: what InputGuard.check does with it (keep it
        # as the last good value, accept it as it is), inline; anything else goes to check()
        last = guard.last if type(guard) is InputGuard else None
        nan = False
        for name, value in named.items():
            if value is None:
                continue
            if last is not None and type(value) is float:
                bounds = PLAUSIBLE.get(name)
                if bounds is not None and bounds[0] <= value <= bounds[1]:
                    last[name] = x[name] = value
                    continue
            res = guard.check(name, value)
            x[name] = v = res.value
            nan = nan or v != v
            if res.reason:  # rejected (the last good value held) or clipped to its bound
                problems.append(res.reason)
        if x.get("phi_di", 0.0) <= 0.0 or nan:
            why = "; ".join(problems)
            return x, problems, (self.soi, "error",
                                 f"cycle {k}: no valid input yet ({why}): holding SOI")
        return x, problems, None


class FeedforwardStep(ControllerStep):
    """The feedforward controller's cycle: Eqn 71 from the IVC state and the EGR estimate."""

    OUTPUT = "soi_feedforward"
    INPUTS = ("ca50_ref", "speed", "phi_ng", "phi_di", "p_ivc", "t_ivc", "egr")

    def __init__(self, coeffs: ModelCoefficients, actuator: SoiActuator | None = None,
                 soi_initial: float = -5.0, geometry: EngineGeometry | None = None):
        super().__init__(coeffs, actuator, soi_initial, geometry)
        self.law = FeedforwardController(coeffs, self.actuator, soi_initial=self.soi_initial,
                                         geometry=self.geometry)

    def compute(self, k, named):
        """Eqn 71, limited and quantised; holds the SOI when the inputs are unusable."""
        x, problems, hold = self.usable_inputs(k, named)
        if hold:
            return hold
        phi_ng = max(x["phi_ng"], 1e-6)
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], phi_ng, x["phi_di"],
                                              x["egr"], x["p_ivc"], x["t_ivc"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if problems:
            return soi, "warn", f"cycle {k}: " + "; ".join(problems)
        if saturated:
            return soi, "warn", f"cycle {k}: SOI saturated at {soi:.1f} CAD"
        return soi, "ok", "controlling"


ADAPTIVE_NOMINAL = {"soi": -5.0, "p_ivc": 3.0, "t_ivc": 350.0, "egr": 0.25}
"""Operating point (CAD aTDC, bar, K, fraction) at which the adaptive controller's initial
alpha_bar, beta_bar are computed from Eqns 24-25."""


class AdaptiveStep(ControllerStep):
    """The adaptive controller's cycle: Eqns 29, 40, 41 from the previous cycle's measured CA50.

    Besides the cycle's reference and operating point it needs the previous cycle's measured
    CA50 and the SOI the injector applied to it (the observer learns from that SOI, so a lost or
    clamped command, or another controller driving in shadow mode, cannot wind it up); with
    ``fallback_to_feedforward``, the feedforward controller's SOI of this cycle, which takes the
    injector (bumplessly) while the CA50 feedback is lost.

    Parameters
    ----------
    coeffs, actuator, soi_initial
        As :class:`ControllerStep`.
    error_signal : str
        Observer error: "reference" (y - y_d, Eqns 40-41) or "prediction" (y - y_bar, Eqn 30).
    nominal : dict, optional
        soi, p_ivc, t_ivc, egr of the initial alpha_bar, beta_bar (default
        :data:`ADAPTIVE_NOMINAL`).
    fallback_to_feedforward : bool
        Hand the injector to ``soi_feedforward`` when the feedback is lost.
    feedback_loss_cycles : int
        Cycles without a valid CA50 after which the feedback counts as lost.
    handover_decay : float
        Per-cycle decay of the bumpless handover's SOI offset.
    """

    OUTPUT = "soi_adaptive"
    INPUTS = ("ca50_ref", "speed", "phi_ng", "phi_di", "ca50", "soi_applied")
    LAGS = {"ca50": 1, "soi_applied": 1}

    def __init__(self, coeffs: ModelCoefficients, actuator: SoiActuator | None = None,
                 soi_initial: float = -5.0, error_signal: str = "reference",
                 nominal: dict | None = None, fallback_to_feedforward: bool = False,
                 feedback_loss_cycles: int = 3, handover_decay: float = 0.8,
                 geometry: EngineGeometry | None = None):
        super().__init__(coeffs, actuator, soi_initial, geometry)
        n = {**ADAPTIVE_NOMINAL, **(nominal or {})}
        alpha0, beta0 = model_parameters(n["soi"], n["p_ivc"], n["t_ivc"], n["egr"],
                                         coeffs.x_r_mean, coeffs, self.geometry)
        self.law = AdaptiveController(coeffs, float(alpha0), float(beta0), self.actuator,
                                      error_signal)
        self.fallback_enabled = bool(fallback_to_feedforward)
        self.supervisor = FeedbackSupervisor(loss_cycles=feedback_loss_cycles,
                                             decay=handover_decay)
        self._realign = False

    def inputs(self):
        """Name the signals of :attr:`INPUTS`, plus ``soi_feedforward`` with the fallback."""
        names, lags = super().inputs()
        if self.fallback_enabled:
            names += (FeedforwardStep.OUTPUT,)
        return names, lags

    def compute(self, k, named):
        """Observe the previous cycle's CA50, then command this cycle's SOI (Eqn 29)."""
        notes = []
        y = named.pop("ca50")
        u_applied = named.pop("soi_applied", None)
        u_ff = named.pop(FeedforwardStep.OUTPUT, None)
        if y is not None and self.law.pending:
            valid = self.guard.check("ca50", y).ok
            if self.supervisor.feedback(valid) == "returned":
                self._realign = True  # align to the applied SOI once this cycle's inputs are known
                self.law.observe(math.nan)
            elif not self.law.observe(y if valid else math.nan, u_applied):
                notes.append(f"no valid CA50 for cycle {k - 1} ({y!r}): no adaptation")
        return self._command(k, named, notes, u_ff)

    def _command(self, k, named, notes, u_ff=None):
        x, problems, hold = self.usable_inputs(k, named)
        if hold:
            return hold
        notes += problems
        phi_ng = max(x["phi_ng"], 1e-6)
        if self._realign:
            self._realign = False
            self.law.align(self.soi, x["ca50_ref"], x["speed"], phi_ng, x["phi_di"])
            notes.append("CA50 feedback returned: adaptive control resumed from the applied SOI")
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], phi_ng, x["phi_di"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if self.supervisor.fallback:
            if self.fallback_enabled and u_ff is not None and math.isfinite(u_ff):
                soi, _ = self.actuator.apply(self.supervisor.command(soi, u_ff))
                notes.append(f"CA50 feedback lost for {self.supervisor.missing} cycles: injector "
                             f"on the feedforward SOI (offset {self.supervisor.offset:+.2f} CAD, "
                             "decaying)")
            else:
                notes.append(f"CA50 feedback lost for {self.supervisor.missing} cycles: open loop "
                             "on the last adapted parameters")
        if saturated:
            notes.append(f"SOI saturated at {soi:.1f} CAD (observer uses the applied SOI)")
        if notes:
            return soi, "warn", f"cycle {k}: " + "; ".join(notes)
        return soi, "ok", "controlling"


class CombinedStep(ControllerStep):
    """The combined controller's cycle: Eqn 71 plus the Kalman filter on the model error.

    The previous cycle's measured CA50 and applied SOI update the model-error estimate first
    (``dualfuel_ros.control.combined``), then Eqn 71 aimed at the reference minus that estimate
    gives this cycle's SOI. A CA50 the guard rejects gives no update (the offset is held); after
    ``feedback_loss_cycles`` of them the feedforward part, with the last offset, is in charge.

    Parameters
    ----------
    coeffs, actuator, soi_initial
        As :class:`ControllerStep`.
    settings : FilterSettings, optional
        Tuning of the model-error filter (default ``FilterSettings()``).
    feedback_loss_cycles : int
        Cycles without a valid CA50 after which the feedback counts as lost (reported).
    """

    OUTPUT = "soi_combined"
    INPUTS = ("ca50_ref", "speed", "phi_ng", "phi_di", "p_ivc", "t_ivc", "egr", "ca50",
              "soi_applied")
    LAGS = {"ca50": 1, "soi_applied": 1}

    def __init__(self, coeffs: ModelCoefficients, actuator: SoiActuator | None = None,
                 soi_initial: float = -5.0, settings: FilterSettings | None = None,
                 feedback_loss_cycles: int = 3, geometry: EngineGeometry | None = None):
        super().__init__(coeffs, actuator, soi_initial, geometry)
        self.law = CombinedController(coeffs, settings, self.actuator,
                                      soi_initial=self.soi_initial, geometry=self.geometry)
        self.supervisor = FeedbackSupervisor(loss_cycles=feedback_loss_cycles)

    def compute(self, k, named):
        """Measurement update from cycle k - 1, then the command of cycle k."""
        notes = []
        y = named.pop("ca50")
        u_applied = named.pop("soi_applied")
        if y is not None and self.law.pending:
            valid = self.guard.check("ca50", y).ok
            if self.supervisor.feedback(valid) == "returned":
                notes.append("CA50 feedback returned: filter resumed")
            self.law.observe(y if valid else math.nan, u_applied)
            if not valid:
                notes.append(f"no valid CA50 for cycle {k - 1} ({y!r}): offset held")
        x, problems, hold = self.usable_inputs(k, named)
        if hold and hold[1] == "error":  # a model input without any valid value yet
            x, missing = self.law.stand_in(x)
            if missing:
                hold = None
                notes.append(f"no valid {', '.join(missing)} yet: Eqn 71 on nominal "
                             f"{', '.join(missing)}, the loop closed on CA50 (the filter "
                             "learns the difference)")
        else:
            self.law.stand_in(x)
        if hold:
            self.law.motored()
            return hold
        notes += problems
        try:
            soi, saturated = self.law.command(x["ca50_ref"], x["speed"], max(x["phi_ng"], 1e-6),
                                              x["phi_di"], x["egr"], x["p_ivc"], x["t_ivc"])
        except ValueError as exc:
            return self.soi, "warn", f"cycle {k}: {exc}: holding SOI"
        if self.supervisor.fallback:
            notes.append(f"CA50 feedback lost for {self.supervisor.missing} cycles: feedforward "
                         f"with the last model-error offset {self.law.offset:+.2f} CAD")
        if saturated:
            notes.append(f"SOI saturated at {soi:.1f} CAD (the filter uses the applied SOI)")
        if notes:
            return soi, "warn", f"cycle {k}: " + "; ".join(notes)
        return soi, "ok", "controlling"


def supervise(step, limits: dict | None):
    """Bound a controller's reference by the engine's limits (:meth:`ControllerStep.supervise`).

    The limit supervisor is part of :class:`ControllerStep`; a step of the protocol alone cannot
    have one (ValueError naming it, so a case with ``limits:`` refuses it in one line).
    """
    if not hasattr(step, "supervise"):
        raise ValueError(f"{type(step).__name__} is not a ControllerStep: it has no limit "
                         "supervisor, so it cannot run with the case key limits")
    return step.supervise(limits)


def use_previous_egr(step, egr_initial: float = 0.0):
    """Make a controller's step read the previous cycle's EGR estimate; return it.

    A :class:`ControllerStep` does it through :meth:`ControllerStep.use_previous_egr`. A step of
    the protocol alone (``inputs()`` and ``step(k, named)``, docs/controllers.md) that reads
    ``egr`` gets the same on the instance: its ``inputs()`` then give ``egr`` a lag of 1 and its
    ``step`` sees ``egr_initial`` in cycle 0 (where the lag gives None). A step that reads no
    ``egr`` is returned as it is.
    """
    if "egr" not in step.inputs()[0]:
        return step
    if hasattr(step, "use_previous_egr"):
        return step.use_previous_egr(egr_initial)
    inputs, compute, initial = step.inputs, step.step, float(egr_initial)

    def lagged_inputs():
        names, lags = inputs()
        return names, {**lags, "egr": 1}

    def lagged_step(k, named):
        if named.get("egr") is None:   # cycle 0
            named = {**named, "egr": initial}
        return compute(k, named)

    step.inputs, step.step = lagged_inputs, lagged_step
    return step


class EgrStep:
    """The EGR estimator's cycle: Eqn 69 from the three O2 sensors, held while undefined."""

    INPUTS = ("o2_ambient", "o2_intake", "o2_exhaust")
    OUTPUT = "egr"

    def __init__(self, egr_initial: float = 0.0, egr_max: float = 0.9):
        self.estimator = EgrEstimator(egr_initial=egr_initial, egr_max=egr_max)

    def step(self, k: int, o2_ambient: float, o2_intake: float,
             o2_exhaust: float) -> tuple[float, str, str]:
        """Cycle ``k``: (EGR estimate, health level, health message)."""
        egr, status = self.estimator.update(o2_ambient, o2_intake, o2_exhaust)
        if status == "ok":
            return egr, "ok", "estimating"
        return egr, "warn", f"cycle {k}: {status}"
