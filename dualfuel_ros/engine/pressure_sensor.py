"""In-cylinder pressure sensor and crank-angle encoder: the trace as the ECU receives it.

The true cylinder pressure of the closed cycle (:class:`~dualfuel_ros.engine.cycle.CycleResult`,
on the plant's crank grid) is sampled by a crank-angle encoder and a piezoelectric transducer
with a charge amplifier. The chain has the error sources of real indicating systems (Brunt and
Pond 1997; Rogers 2010):

- **encoder resolution**: one sample every ``resolution`` CAD of the encoder's own angle scale;
- **TDC phasing error**: the encoder's zero lies ``tdc_error`` CAD after the true TDC, constant
  over a run (a sample labelled phi was taken at the true angle phi - tdc_error);
- **gain error**: the transducer sensitivity differs from its calibration by ``gain_error``
  (fraction), constant over a run, drawn once from U(-gain_error, +gain_error);
- **offset**: a piezoelectric transducer measures pressure changes only; the charge amplifier's
  output has an unknown offset that drifts from cycle to cycle, a random walk with steps of
  SD ``offset_drift`` bar, bounded to +-``offset_max`` bar;
- **white noise** of SD ``noise`` bar on every sample;
- optionally **thermal shock**: the flame heats the diaphragm and the transducer reads low during
  combustion and expansion, modelled as ``-thermal_shock`` bar times the normalised heat release
  (Rosseel, Sierens and Baert 1999 report 0.5-2 bar for uncooled transducers).

Defaults: 0.2 CAD encoder (0.1-1 CAD is the range of production and lab encoders; Heywood 1988,
sec. 10.2), 0.3 CAD TDC error (a static TDC calibration is good to 0.1-0.5 CAD without a
thermodynamic correction; Brunt and Emtage 1997), +-2 % gain (Kistler's stated sensitivity
tolerance and its drift with temperature), offset up to +-0.3 bar drifting 0.05 bar per cycle,
0.05 bar rms noise (the quantisation step of a 14-bit front end over 0-600 bar is 0.04 bar),
no thermal shock, 600 bar full scale (this engine's peak pressure exceeds 500 bar at Table 2's
earliest SOIs and highest boost).

The sensor draws from its own seeded generator (``seed`` of the plant, spawned for the sensor),
so the plant's other random streams, and therefore its CA50 traces, are the same with and
without a pressure sensor being read.

References
----------
Brunt, M. F. J. and Emtage, A. L. (1997). Evaluation of burn rate routines and analysis errors.
SAE 970037.
Brunt, M. F. J. and Pond, C. R. (1997). Evaluation of techniques for absolute cylinder pressure
correction. SAE 970036.
Heywood, J. B. (1988). Internal Combustion Engine Fundamentals. McGraw-Hill.
Rogers, D. R. (2010). Engine Combustion: Pressure Measurement and Analysis. SAE International.
Rosseel, E., Sierens, R. and Baert, R. S. G. (1999). Evaluating piezo-electric transducer
response to thermal shock from in-cylinder pressure data. SAE 1999-01-0935.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields

import numpy as np

SENSOR_LIMITS = {
    "resolution": (0.1, 1.0, "CAD"),
    "tdc_error": (-2.0, 2.0, "CAD"),
    "gain_error": (0.0, 0.1, ""),
    "offset_max": (0.0, 2.0, "bar"),
    "offset_drift": (0.0, 0.5, "bar"),
    "noise": (0.0, 1.0, "bar"),
    "thermal_shock": (0.0, 5.0, "bar"),
    "full_scale": (50.0, 1000.0, "bar"),
}
"""Allowed range of every :class:`PressureSensorSpec` field (lo, hi, unit)."""

SEED_SALT = 0x5E11
"""Spawn key of the sensor's random stream under the plant's seed."""


@dataclass(frozen=True)
class PressureSensorSpec:
    """Errors of the pressure-sensor and encoder chain (see the module docstring).

    Parameters
    ----------
    resolution : float
        Encoder step, CAD (0.1-1).
    tdc_error : float
        Encoder zero minus true TDC, CAD (constant per run).
    gain_error : float
        Half-width of the uniform distribution of the gain error, fraction (0-0.1).
    offset_max : float
        Bound of the drifting offset, bar.
    offset_drift : float
        SD of the offset's step from one cycle to the next, bar.
    noise : float
        SD of the white noise on each sample, bar.
    thermal_shock : float
        Largest thermal-shock error during combustion, bar (0 = none).
    full_scale : float
        Transducer and amplifier full scale, bar: readings are clipped to it (saturation).
    """

    resolution: float = 0.2
    tdc_error: float = 0.3
    gain_error: float = 0.02
    offset_max: float = 0.3
    offset_drift: float = 0.05
    noise: float = 0.05
    thermal_shock: float = 0.0
    full_scale: float = 600.0

    def __post_init__(self):
        for f in fields(self):
            lo, hi, unit = SENSOR_LIMITS[f.name]
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"cylinder-pressure sensor {f.name}={v!r} must be between "
                                 f"{lo:g} and {hi:g}{' ' + unit if unit else ''}")

    @classmethod
    def ideal(cls, resolution: float = 0.2) -> "PressureSensorSpec":
        """Return a perfect sensor and encoder sampling every ``resolution`` CAD."""
        return cls(resolution=resolution, tdc_error=0.0, gain_error=0.0, offset_max=0.0,
                   offset_drift=0.0, noise=0.0, thermal_shock=0.0, full_scale=1000.0)


def encoder_grid(theta_start: float, theta_end: float, resolution: float) -> np.ndarray:
    """Return the encoder angles inside [theta_start, theta_end], CAD of the encoder's scale.

    They are the multiples of ``resolution`` in that range.

    >>> encoder_grid(-1.0, 1.0, 0.5).tolist()
    [-1.0, -0.5, 0.0, 0.5, 1.0]
    """
    first = math.ceil(theta_start / resolution - 1e-9)
    last = math.floor(theta_end / resolution + 1e-9)
    return np.round(np.arange(first, last + 1) * resolution, 9)


GRID_LABEL = "crank_angle: linspace({start:.6g}, {end:.6g}, {n}) CAD aTDC; {unit}"
_LABEL_RE = re.compile(r"crank_angle: linspace\(([-+0-9.eE]+), ([-+0-9.eE]+), (\d+)\)")


def grid_label(theta: np.ndarray, unit: str = "bar") -> str:
    """Return the layout label that names an equally spaced crank grid (as on the true trace).

    >>> grid_label(np.linspace(-148.4, 137.0, 1428))
    'crank_angle: linspace(-148.4, 137, 1428) CAD aTDC; bar'
    """
    return GRID_LABEL.format(start=float(theta[0]), end=float(theta[-1]), n=theta.size, unit=unit)


def grid_from_label(label: str) -> np.ndarray:
    """Return the crank grid a :func:`grid_label` names; ValueError if it names none."""
    m = _LABEL_RE.search(label)
    if not m:
        raise ValueError(f"layout label {label!r} does not name a crank grid "
                         "('crank_angle: linspace(start, end, n) ...')")
    return np.linspace(float(m.group(1)), float(m.group(2)), int(m.group(3)))


def sample_trace(theta, pressure, angles_true, gain=1.0, offset=0.0, noise=None, shock=None):
    """Return the transducer's reading of one trace at the true angles of the samples.

    Parameters
    ----------
    theta : (K,) array
        True crank grid of ``pressure``, CAD aTDC.
    pressure : (K,) array
        True cylinder pressure, bar.
    angles_true : (J,) array
        True crank angles of the samples, CAD aTDC (encoder angle minus the TDC error).
    gain, offset : float
        Transducer gain (1 = calibrated) and this cycle's offset, bar.
    noise : (J,) array or None
        White noise, bar.
    shock : (J,) array or None
        Thermal-shock error, bar (negative: the transducer reads low).

    Returns
    -------
    (J,) array
        p_meas = gain p(angles_true) + offset + noise + shock, bar.
    """
    p = gain * np.interp(angles_true, theta, pressure) + offset
    if noise is not None:
        p = p + noise
    if shock is not None:
        p = p + shock
    return p


class PressureSensor:
    """The sensor chain of one cylinder over a run: constant TDC and gain errors, drifting offset.

    ``theta`` is the plant's crank grid; :attr:`angles` is the encoder grid the measured trace is
    published on (inside the plant's grid whatever the TDC error). ``seed`` is the plant's seed;
    ``stream`` tells the cylinders of one engine apart (0: a single cylinder), so each has its
    own random stream, drawn from no other generator.
    """

    def __init__(self, spec: PressureSensorSpec, theta: np.ndarray, seed: int = 0,
                 stream: int = 0):
        self.spec = spec
        self.theta = np.asarray(theta, dtype=float)
        key = (SEED_SALT,) if stream == 0 else (SEED_SALT, stream)
        self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))
        self._pcg = None  # the stream's PCG64 state while the compiled plant draws from it
        margin = abs(spec.tdc_error)
        self.angles = encoder_grid(self.theta[0] + margin, self.theta[-1] - margin,
                                   spec.resolution)
        self.gain = 1.0 + spec.gain_error * (2.0 * self.rng.random() - 1.0)
        self.offset = float(np.clip(self.rng.normal(0.0, spec.offset_max / 2.0), -spec.offset_max,
                                    spec.offset_max)) if spec.offset_max > 0 else 0.0
        self.label = grid_label(self.angles)
        # the compiled plant's sampling plan (kernel._finish_cycle): each sample's true angle,
        # the bracket numpy.interp finds for it and its case (0 inside, 1 on a grid point,
        # 2 left of the grid, 3 right of it)
        self.true_angles = np.ascontiguousarray(self.angles - spec.tdc_error)
        j = np.searchsorted(self.theta, self.true_angles, side="right") - 1
        last = self.theta.size - 1
        kind = np.where(j < 0, 2, np.where(j > last, 3, 0))
        jc = np.clip(j, 0, last)
        kind = np.where((kind == 0) & ((jc == last) | (self.theta[jc] == self.true_angles)), 1,
                        kind)
        kind = np.where((jc == last) & (self.true_angles > self.theta[last]), 3, kind)
        self.plan = np.ascontiguousarray(np.stack([jc, kind]).astype(np.int64))
        self._z = np.zeros(self.angles.size)

    @property
    def rng(self) -> np.random.Generator:
        """The sensor's own random stream (numpy's generator, up to date with every draw)."""
        if self._pcg is not None:  # hand the state the compiled plant advanced back to numpy
            state = self._rng.bit_generator.state
            hi, lo, inc_hi, inc_lo = (int(v) for v in self._pcg)
            state["state"] = {"state": (hi << 64) | lo, "inc": (inc_hi << 64) | inc_lo}
            self._rng.bit_generator.state = state
            self._pcg = None
        return self._rng

    def pcg_state(self) -> np.ndarray:
        """Return the stream's PCG64 state for the compiled plant to draw from (and advance).

        (4,) uint64: state and increment, high and low words. While the compiled plant holds it,
        :attr:`rng` hands it back to numpy's generator on the next use. An empty array if the
        stream is not numpy's PCG64 with no buffered 32-bit draw: then :meth:`draw` draws.
        """
        if self._pcg is None:
            state = self._rng.bit_generator.state
            if state.get("bit_generator") != "PCG64" or state.get("has_uint32"):
                return np.zeros(0, dtype=np.uint64)
            s, inc, mask = state["state"]["state"], state["state"]["inc"], (1 << 64) - 1
            self._pcg = np.array([s >> 64, s & mask, inc >> 64, inc & mask], dtype=np.uint64)
        return self._pcg

    def draw(self) -> np.ndarray:
        """Take the random steps of one cycle's :meth:`measure`, for the compiled plant.

        The offset's drift step, then the samples' standard-normal noise into a buffer (the
        same draws from the same stream as :meth:`measure`; the reading is noise x ``z``).
        Returns the buffer (zeros without noise).
        """
        s = self.spec
        if s.offset_drift > 0:
            step = 0.0 + s.offset_drift * self.rng.standard_normal()  # = normal(0, drift)
            self.offset = min(max(self.offset + step, -s.offset_max), s.offset_max)
        if s.noise > 0:
            self.rng.standard_normal(out=self._z)
        return self._z

    def measure(self, pressure: np.ndarray,
                burned_fraction: np.ndarray | None = None) -> np.ndarray:
        """Return the measured trace (bar, on :attr:`angles`) of one cycle.

        Parameters
        ----------
        pressure : (K,) array
            True pressure on :attr:`theta`, bar.
        burned_fraction : (K,) array or None
            Burned fraction on the same grid (0-1): shapes the thermal shock.

        Returns
        -------
        (J,) array
            The reading, bar; the offset takes its next step first.
        """
        s = self.spec
        if s.offset_drift > 0:
            self.offset = float(np.clip(self.offset + self.rng.normal(0.0, s.offset_drift),
                                        -s.offset_max, s.offset_max))
        true_angles = self.angles - s.tdc_error
        noise = self.rng.normal(0.0, s.noise, self.angles.size) if s.noise > 0 else None
        shock = None
        if s.thermal_shock > 0 and burned_fraction is not None:
            xb = np.interp(true_angles, self.theta, burned_fraction)
            shock = -s.thermal_shock * xb / max(float(burned_fraction[-1]), 1e-12)
        p = sample_trace(self.theta, pressure, true_angles, self.gain, self.offset, noise, shock)
        return np.minimum(p, s.full_scale, out=p)
