"""The combustion analyzer's cycle, without ROS: one cylinder's analysis and its estimates.

:class:`AnalyzerStep` is what the ``combustion_analyzer`` node does with a cycle's inputs (the
measured trace with its grid label, MAP, charge-temperature estimate, speed, equivalence
ratios), and what the loop without DDS (``sim/loop.py``) calls for each cylinder, so
the two give the same analysed CA50 bit for bit.

Per-cylinder estimation from the compression curve (Klein and Eriksson 2005; Tunestål 2009):

- from the **motored** cycles (no fuel), kept in a buffer of the last :data:`MOTORED_MEMORY`:
  the encoder's TDC offset (thermodynamic loss angle), the compression ratio (clearance volume),
  the heat-loss multiplier and an offset on gamma, all four by one least-squares closure of the
  first law
  (:func:`~dualfuel_ros.control.combustion_analysis.fit_motored`), re-fitted at every motored
  cycle; the first estimate is made when :attr:`AnalyzerStep.tdc_cycles` motored cycles came, or
  at the first fired cycle if fewer came;
- from the **fired** cycles, every :data:`FIRED_CR_EVERY`-th: the compression ratio from the
  compression before combustion
  (:func:`~dualfuel_ros.control.combustion_analysis.fired_compression_ratio`), an
  exponentially weighted mean over :data:`FIRED_CR_MEMORY` estimates that starts from the
  motored cycles' estimate (each motored fit restarts it) and is the published estimate; the
  analysis' grid follows it when it moves by more than :data:`CR_REBUILD` from the grid's;
- from **every valid fired** cycle (gross release): the burned gas's gamma offset that keeps the
  release flat after combustion
  (:func:`~dualfuel_ros.control.combustion_analysis.burned_gamma_fit`), an exponentially
  weighted mean over :data:`BURNED_GAMMA_MEMORY` cycles (the first fit starts it), used by the
  next cycle's analysis: the analysis' gamma(T, lambda) of the burned gas has an error of its
  own that follows the temperature of the expansion, and so EGR (without it the analysed CA50
  moved by -0.5 CAD per unit EGR on this testbed);
- from **every** cycle, motored and fired: the pegging offset and the polytropic index of the
  compression (:func:`~dualfuel_ros.control.combustion_analysis.fit_polytropic`); the published
  index is their exponentially weighted mean (memory :data:`INDEX_MEMORY` cycles).

Memory is bounded: a fixed number of motored traces and a handful of floats.

References
----------
Klein, M. and Eriksson, L. (2005). Compression estimation from simulated and measured cylinder
pressure. SAE 2002-01-0843.
Tunestål, P. (2009). TDC offset estimation from motored cylinder pressure data based on heat
release shaping. Oil & Gas Science and Technology 66(4), 705-716.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from dualfuel_ros.control import combustion_analysis as ca
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.engine.pressure_sensor import grid_from_label

MOTORED_MEMORY = 4
"""Motored traces the estimator keeps (the oldest is dropped)."""

INDEX_MEMORY = 10.0
"""Cycles of the exponentially weighted mean of the polytropic index."""

TDC_LIMIT = 2.0
"""|TDC offset| above this, CAD, is refused as implausible."""

GAMMA_OFFSET_LIMIT = 0.03
"""|gamma offset| above this is refused as implausible (the correlation's own error is under
0.01 over 300-2500 K; EGR and fuel vapour in the charge move it by a few thousandths)."""

FIRED_CR_EVERY = 20
"""Fired cycles per fired-cycle compression-ratio estimate (its cost is spread over them)."""

FIRED_CR_MEMORY = 10.0
"""Estimates of the exponentially weighted mean of the fired-cycle compression ratio (one
estimate scatters by 0.05-0.1 on the default sensor)."""

BURNED_GAMMA_MEMORY = 10.0
"""Cycles of the exponentially weighted mean of the burned gas's gamma offset (one cycle's fit
scatters by 0.002-0.006 on the default sensor)."""

BURNED_GAMMA_LIMIT = 0.06
"""|burned gas's gamma offset| above this is refused as implausible (lean products' gamma
differs from air's by 0.03-0.05 at 1000-1500 K)."""

CR_REBUILD = 0.02
"""Change of the compression ratio in use after which the analysis' grid is rebuilt."""

CR_LIMITS = (0.85, 1.15)
"""Plausible compression ratio, relative to the nominal one."""

ESTIMATES = ("compression_ratio_estimate", "tdc_offset_estimate", "heat_loss_scale",
             "gamma_offset", "polytropic_index", "peg_offset")
"""Per-cycle estimates of :class:`AnalyzerCycle` (topics engine/combustion/<name>)."""


@dataclass
class AnalyzerCycle:
    """What :meth:`AnalyzerStep.step` gives for a cycle.

    ``result`` is None when the cycle could not be analysed at all (bad grid label or IVC
    state); ``problem`` says why a fired cycle has no CA50 (empty when it has one); ``events``
    are (level, message, values) health reports from the estimator; ``estimates`` maps the
    names of :data:`ESTIMATES` to this cycle's values.
    """

    result: ca.CycleAnalysis | None
    problem: str
    fired: bool
    estimates: dict = field(default_factory=dict)
    events: list = field(default_factory=list)

    @property
    def ca50(self) -> float:
        """The analysed CA50, CAD aTDC; NaN without a valid one."""
        r = self.result
        return float(r.ca50) if r is not None and r.valid else math.nan


class AnalyzerStep:
    """One cylinder's combustion analysis, cycle by cycle (see the module docstring).

    Parameters
    ----------
    method, peg : str
        Heat-release and pegging methods (``combustion_analysis.METHODS`` / ``PEG_METHODS``).
    tdc_offset : float
        Encoder zero minus true TDC used until (or instead of) the estimate, CAD.
    estimate_tdc : bool
        Estimate TDC offset, compression ratio, heat-loss multiplier and gamma offset from
        motored cycles.
    tdc_cycles : int
        Motored cycles of the first estimate.
    full_scale : float
        Transducer full scale, bar.
    geometry : EngineGeometry
        Nominal geometry (the engine file's).
    estimate_gamma : bool
        Fit the gamma offset with the other three (False: it stays 0, the correlation alone,
        and the compression ratio takes the correlation's error).
    combustion_loss : float
        Coefficient of the combustion heat-loss term, m/s
        (``combustion_analysis.COMBUSTION_LOSS``).
    estimate_burned_gamma : bool
        Estimate the burned gas's gamma offset on the expansion of the fired cycles (gross
        release; False: it stays 0, the correlation alone).
    """

    def __init__(self, method: str = "gross", peg: str = "polytropic", tdc_offset: float = 0.0,
                 estimate_tdc: bool = True, tdc_cycles: int = 2,
                 full_scale: float = ca.FULL_SCALE, geometry: EngineGeometry = TABLE1,
                 estimate_gamma: bool = True, combustion_loss: float = ca.COMBUSTION_LOSS,
                 estimate_burned_gamma: bool = True):
        if method not in ca.METHODS:
            raise ValueError(f"method={method!r} must be one of {', '.join(ca.METHODS)}")
        if peg not in ca.PEG_METHODS:
            raise ValueError(f"peg={peg!r} must be one of {', '.join(ca.PEG_METHODS)}")
        self.method, self.peg = method, peg
        self.tdc_offset = float(tdc_offset)
        self.compression_ratio = float(geometry.compression_ratio)
        self.fired_compression_ratio = self.compression_ratio
        self.fired_cycles = 0
        self.heat_scale = 0.55
        self.gamma_offset = 0.0
        self.estimate_gamma = bool(estimate_gamma)
        self.combustion_loss = float(combustion_loss)
        self.estimate_burned_gamma = bool(estimate_burned_gamma)
        self.burned_gamma_offset = 0.0
        self.burned_gamma_fits = 0
        self.polytropic_index = ca.PEG_EXPONENT
        self.estimate_tdc = bool(estimate_tdc)
        self.tdc_cycles = int(tdc_cycles)
        self.full_scale = float(full_scale)
        self.geometry = geometry
        self.motored: deque = deque(maxlen=MOTORED_MEMORY)
        self.estimated = False
        self.fits = 0
        self.label = ""
        self.angles: np.ndarray | None = None
        self.grid: ca.AnalysisGrid | None = None

    def _grid(self, label: str) -> ca.AnalysisGrid:
        if self.grid is None or label != self.label:
            self.angles = grid_from_label(label)
            self.label = label
            self._rebuild()
        return self.grid

    def _rebuild(self) -> None:
        self.grid = ca.AnalysisGrid(self.angles, self.tdc_offset, self.geometry,
                                    self.compression_ratio, self.gamma_offset)

    def _estimate(self, events: list) -> None:
        """Fit TDC offset, CR, heat-loss multiplier and gamma offset on the motored buffer."""
        self.estimated = True
        if not self.motored:
            events.append(("warn", f"no motored cycle to estimate TDC from: using tdc_offset "
                           f"{self.tdc_offset:+.3f} CAD",
                           {"tdc_offset": f"{self.tdc_offset:.3f}"}))
            return
        traces, p_map, t_est, speed = (np.array(x) for x in zip(*self.motored))
        tdc, cr, scale, dgam, rms = ca.fit_motored(
            self.angles, traces, p_map, t_est, speed, self.geometry,
            (self.tdc_offset, self.compression_ratio, self.heat_scale, self.gamma_offset),
            estimate_gamma=self.estimate_gamma)
        nominal = self.geometry.compression_ratio
        lo, hi = (nominal * c for c in CR_LIMITS)
        if not (math.isfinite(tdc) and abs(tdc) <= TDC_LIMIT and lo <= cr <= hi
                and 0.05 <= scale <= 5.0 and abs(dgam) <= GAMMA_OFFSET_LIMIT):
            events.append(("warn", f"compression-curve estimate implausible (TDC {tdc!r} CAD, "
                           f"CR {cr!r}, heat-loss scale {scale!r}): keeping TDC offset "
                           f"{self.tdc_offset:+.3f} CAD, CR {self.compression_ratio:.3f}", {}))
            return
        self.tdc_offset, self.compression_ratio, self.heat_scale = tdc, cr, scale
        self.fired_compression_ratio = cr
        self.gamma_offset = dgam
        self.fits += 1
        self._rebuild()
        events.append(("ok", f"TDC offset {tdc:+.3f} CAD, compression ratio {cr:.3f}, heat-loss "
                       f"scale {scale:.3f}, gamma offset {dgam:+.4f} from {len(self.motored)} "
                       "motored cycles",
                       {"tdc_offset": f"{tdc:.4f}", "compression_ratio": f"{cr:.4f}"}))

    def step(self, k: int, label: str, trace, p_ivc: float, t_ivc: float, speed: float,
             phi_di: float, phi_ng: float) -> AnalyzerCycle:
        """Analyse cycle ``k``.

        Parameters
        ----------
        k : int
            Cycle number.
        label : str
            Layout label of the trace (names its encoder grid).
        trace : (J,) array
            Measured trace, bar.
        p_ivc, t_ivc : float
            Manifold pressure at IVC (bar absolute) and charge-temperature estimate (K).
        speed : float
            Engine speed, rpm.
        phi_di, phi_ng : float
            Equivalence ratios (both 0: a motored cycle).

        Returns
        -------
        AnalyzerCycle
        """
        trace = np.asarray(trace, dtype=float)
        fired = phi_di > 0.0 or phi_ng > 0.0
        events: list = []
        try:
            grid = self._grid(label)
        except ValueError as exc:
            return AnalyzerCycle(None, f"cycle {k}: {exc}", fired, self._estimates(None))
        if not (0.0 < p_ivc < math.inf and 0.0 < t_ivc < math.inf
                and 0.0 < speed < math.inf):  # NaN fails too
            return AnalyzerCycle(None, f"cycle {k}: IVC state not usable (p_ivc {p_ivc!r}, "
                                 f"t_ivc {t_ivc!r}, speed {speed!r})", fired,
                                 self._estimates(None))
        if self.estimate_tdc:
            if not fired and trace.shape == grid.angles.shape and bool(
                    np.all(np.isfinite(trace))):
                self.motored.append((trace, p_ivc, t_ivc, speed))
                if self.estimated or len(self.motored) >= self.tdc_cycles:
                    self._estimate(events)
            elif fired and not self.estimated:
                self._estimate(events)
            grid = self.grid
        lam = 1.0 / (phi_di + phi_ng) if fired else 1.0
        result = ca.analyse_cycle(trace, grid, p_ivc, t_ivc, speed, self.method, fired=fired,
                                  full_scale=self.full_scale, peg=self.peg, lam=lam,
                                  heat_scale=self.heat_scale,
                                  combustion_loss=self.combustion_loss,
                                  burned_gamma_offset=self.burned_gamma_offset)
        if self.estimate_tdc and fired and result.valid:
            self._fired_estimate(trace, p_ivc, t_ivc, speed, result)
        if self.estimate_burned_gamma and fired and result.valid:
            self._burned_gamma(result.burned_gamma_fit)
        n = result.polytropic_index
        if math.isfinite(n):
            self.polytropic_index += (n - self.polytropic_index) / INDEX_MEMORY
        problem = "" if result.valid or not fired else f"cycle {k}: {result.reason}"
        return AnalyzerCycle(result, problem, fired, self._estimates(result), events)

    def _fired_estimate(self, trace, p_ivc: float, t_ivc: float, speed: float,
                        result: ca.CycleAnalysis) -> None:
        """Update the compression ratio from a fired cycle's compression.

        Every :data:`FIRED_CR_EVERY`-th valid fired cycle.
        """
        self.fired_cycles += 1
        if self.fired_cycles % FIRED_CR_EVERY:
            return
        end = min(ca.FIRED_CR_WINDOW[1], result.ca10 - ca.FIRED_CR_MARGIN)
        cr = ca.fired_compression_ratio(trace, self.grid, p_ivc, t_ivc, speed, self.heat_scale,
                                        result.offset, end)
        lo, hi = (self.geometry.compression_ratio * c for c in CR_LIMITS)
        if not lo <= cr <= hi:  # NaN fails too
            return
        self.fired_compression_ratio += (cr - self.fired_compression_ratio) / FIRED_CR_MEMORY
        if abs(self.fired_compression_ratio - self.compression_ratio) > CR_REBUILD:
            self.compression_ratio = self.fired_compression_ratio
            self._rebuild()

    def _burned_gamma(self, fit: float) -> None:
        """Update the burned gas's gamma offset from this cycle's fit (NaN, implausible: kept)."""
        if not abs(fit) <= BURNED_GAMMA_LIMIT:  # NaN fails too
            return
        self.burned_gamma_fits += 1
        if self.burned_gamma_fits == 1:
            self.burned_gamma_offset = fit
        else:
            self.burned_gamma_offset += (fit - self.burned_gamma_offset) / BURNED_GAMMA_MEMORY

    def _estimates(self, result) -> dict:
        nan = math.nan
        return {"compression_ratio_estimate": self.fired_compression_ratio,
                "tdc_offset_estimate": self.tdc_offset, "heat_loss_scale": self.heat_scale,
                "gamma_offset": self.gamma_offset,
                "polytropic_index": self.polytropic_index,
                "peg_offset": result.offset if result is not None else nan}
