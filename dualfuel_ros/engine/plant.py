"""The virtual engine, cycle by cycle, and its steady-state map.

:class:`MultiCylinderEngine` is the plant of the closed loop, with 1 to 6 cylinders: each cycle
it takes the operating-point demand (the test bench's speed, manifold state, fuelling and EGR
command), forms every cylinder's trapped charge at IVC through the shared air path, reports what
an ECU can measure before injection (:meth:`MultiCylinderEngine.start_cycle`), then runs each
cylinder's closed cycle with its commanded SOI in firing order
(:meth:`MultiCylinderEngine.finish_cylinder`). :class:`Engine` is its one-cylinder case with the
API of one cylinder. The first cycles are motored (no fuel, no CA50). Sensor noise and
cycle-to-cycle variability come from one seeded generator, so the same seed gives the same cycles.
The cycle's data (:class:`Demand`, :class:`EngineConfig`, :class:`CycleInputs`,
:class:`EngineCycleInputs`, :class:`CycleOutputs`, :class:`CylinderDeviation`) are defined here;
:mod:`dualfuel_ros.engine.multicylinder` draws the cylinders' deviations.

:func:`steady_state` runs the same physics at fixed IVC states, vectorised over operating points,
with the residual gas converged: the data set of the paper's calibration (Table 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from dualfuel_ros.engine import gas_exchange as gx
from dualfuel_ros.engine import kernel, limits
from dualfuel_ros.engine.airpath import EGR_TRANSPORT_DELAY, MANIFOLD_TIME_CONSTANT, EgrPath
from dualfuel_ros.engine.cycle import CycleResult, crank_grid
from dualfuel_ros.engine.description import EngineDescription, load_engine
from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.engine.heat_transfer import T_WALL
from dualfuel_ros.engine.pressure_sensor import PressureSensor, PressureSensorSpec
from dualfuel_ros.engine.sensors import Fault, FaultySensor, SensorSpec
from dualfuel_ros.engine.thermo import X_O2_AIR
from dualfuel_ros.validation import check_range

ATMOSPHERE = 1.01325
"""bar. Table A's intake-manifold pressures are read as gauge (boost) pressures: 2 bar gauge is
3.01 bar absolute, inside Table 2's P_IVC range; 2 bar absolute would lie 30 % below it."""

SOI_WINDOW = (-45.0, 25.0)
"""Injection window of the plant's injector, CAD aTDC: commands outside it are clamped."""

SOI_RESOLUTION = 0.1
"""Injector timing resolution, CAD (the paper's SOI precision)."""

DEMAND_LIMITS = {
    "speed": (600.0, 2400.0, "rpm"),
    "p_im": (1.0, 6.0, "bar abs"),
    "t_im": (250.0, 400.0, "K"),
    "phi_di": (0.05, 0.8, ""),
    "phi_ng": (0.0, 0.9, ""),
    "egr": (0.0, 0.6, ""),
}
"""Validity limits of the plant's operating-point inputs (wider than Table 2, inside the range
where the correlations used stay meaningful)."""


@dataclass(frozen=True)
class Demand:
    """Operating-point demand of one cycle.

    Parameters
    ----------
    speed : float
        Engine speed, rpm.
    p_im : float
        Intake-manifold pressure, bar absolute (default: Table A's 2 bar read as gauge).
    t_im : float
        Intake-manifold temperature, K.
    phi_di, phi_ng : float
        Diesel and natural-gas equivalence ratios (the paper's Eqns 5-6).
    egr : float
        EGR valve command, mass fraction.

    Raises
    ------
    ValueError
        If a value is outside :data:`DEMAND_LIMITS`.
    """

    speed: float = 1200.0
    p_im: float = 2.0 + ATMOSPHERE
    t_im: float = 300.0
    phi_di: float = 0.4
    phi_ng: float = 0.4
    egr: float = 0.25

    def __post_init__(self):
        for name, (lo, hi, unit) in DEMAND_LIMITS.items():
            check_range(name, getattr(self, name), lo, hi, unit=unit)


def compose_charge(demand: Demand, fired: bool, residual_mass: float, residual_t: float,
                   residual_o2: float, r_gas: float, egr: float, x_o2_egr: float,
                   geometry: EngineGeometry = TABLE1, t_wall: float = T_WALL):
    """Trapped charge of one cylinder from the manifold state; T_IVC from mixing with the residual.

    The charge air mixes with the cooled EGR and is heated by the walls during induction
    (:func:`gas_exchange.fresh_charge_temperature`, the exhaust temperature at the cooler
    taken as the residual's), then mixes with the residual gas. T_IVC and the trapped mass
    depend on each other (the residual's share of the mass sets the mixing temperature); the
    fixed point converges in a few steps, iterated here on the ideal-gas mass with the previous
    cycle's gas constant ``r_gas`` (J/(kg K)) before composing the charge once. P_IVC is the
    manifold pressure: the quasi-steady flow loss across the open intake valves near IVC is
    about 1 % (1/2 rho v^2 at the mean valve velocity, Heywood 1988 Sec. 6.3) and the late
    IVC's ram effect recovers part of it.

    Parameters
    ----------
    demand : Demand
        The cylinder's operating point (its own fuelling when cylinders differ).
    fired : bool
        False for a motored cycle (no fuel).
    residual_mass, residual_t, residual_o2 : float
        The gas kept from the previous cycle: kg, K, O2 mass fraction.
    r_gas : float
        Gas constant of the previous cycle's charge, J/(kg K).
    egr, x_o2_egr : float
        EGR mass fraction the cylinder draws and the O2 mass fraction of that recirculated gas.
    geometry : EngineGeometry
        The cylinder's geometry.
    t_wall : float
        The cylinder's wall temperature at the reference load, K.

    Returns
    -------
    (Composition, float)
        The trapped charge and T_IVC, K.
    """
    p_ivc = demand.p_im
    pv = p_ivc * 1e5 * kernel.ivc_volume(geometry)
    t_fresh = float(gx.fresh_charge_temperature(demand.t_im, residual_t, demand.speed,
                                                demand.p_im, demand.phi_di, demand.phi_ng, egr,
                                                t_wall))
    t_ivc = t_fresh
    for _ in range(4):
        y_r = residual_mass * r_gas * t_ivc / pv
        t_ivc = float(kernel.ivc_temperature(t_fresh, residual_t, y_r))
    comp = kernel.trapped_charge(p_ivc, t_ivc, demand.speed, demand.phi_di, demand.phi_ng, egr,
                             x_o2_egr, residual_mass, residual_o2, fired, geometry)
    return comp, t_ivc


def residual_state(res: CycleResult, p_im: float, geometry: EngineGeometry = TABLE1,
                   speed: float = 1200.0):
    """Return the residual mass (kg) and temperature (K) a cylinder keeps from its cycle ``res``.

    :func:`gas_exchange.residual_gas` at the exhaust back-pressure of intake pressure ``p_im``
    plus the gas the valve overlap pushes back into the intake at ``speed`` (rpm) and inducts
    again (:func:`gas_exchange.overlap_backflow`), at the same temperature.
    """
    p_exh = gx.BACKPRESSURE_RATIO * p_im
    m_r, t_r = kernel.residual_gas(res.p_evo, res.t_evo, p_exh, geometry)
    m_bf = gx.overlap_backflow(p_exh, p_im, t_r[0], speed, geometry)
    return float(m_r[0] + m_bf), float(t_r[0])


def limit_quantities(theta, pressure, speed: float, t_ivc: float,
                     geometry: EngineGeometry = TABLE1) -> dict:
    """Return ``p_max``, ``dp_max`` and ``ringing_intensity`` of one cycle's true trace (floats).

    :func:`~dualfuel_ros.engine.limits.trace_quantities` on the closed-cycle grid.
    """
    q = limits.trace_quantities(theta, pressure, speed, t_ivc, geometry)
    return {name: float(q[name][0]) for name in limits.LIMIT_NAMES}


def _applied_soi(steps: int) -> float:
    """Return the SOI the injector applies for ``steps`` x :data:`SOI_RESOLUTION`, CAD aTDC."""
    lo, hi = SOI_WINDOW
    return round(min(max(steps * SOI_RESOLUTION, lo), hi), 6)


_APPLIED_SOI = {k: _applied_soi(k) for k in range(round(SOI_WINDOW[0] / SOI_RESOLUTION) - 1,
                                                  round(SOI_WINDOW[1] / SOI_RESOLUTION) + 2)}
""":func:`_applied_soi` of every step count inside the window (Python's round to 6 digits costs
a microsecond; the same values, computed once)."""


def injector_soi(soi: float) -> tuple[float, bool]:
    """Return the SOI the injector applies for command ``soi`` and whether it was clamped.

    The command (CAD aTDC) is rounded to :data:`SOI_RESOLUTION` and clamped to
    :data:`SOI_WINDOW`.
    """
    lo, hi = SOI_WINDOW
    steps = round(soi / SOI_RESOLUTION)
    applied = _APPLIED_SOI.get(steps)
    return (_applied_soi(steps) if applied is None else applied), not lo <= soi <= hi


def variability_scales(rng: np.random.Generator, config: "EngineConfig") -> tuple[float, float]:
    """Draw one cycle's multipliers on the pilot ignition delay and the diffusion burn duration.

    Each is exp(sigma z) with sigma ``config.ignition_variability`` / ``burn_variability`` (1
    when 0, without drawing).
    """
    scale_ign = math.exp(config.ignition_variability * rng.standard_normal()) \
        if config.ignition_variability > 0 else 1.0
    scale_burn = math.exp(config.burn_variability * rng.standard_normal()) \
        if config.burn_variability > 0 else 1.0
    return scale_ign, scale_burn


WALL_HEAT_SCALE_RANGE = (0.5, 2.0)
"""Allowed range of :attr:`EngineConfig.wall_heat_scale`."""

SENSOR_NAMES = ("p_ivc", "t_ivc", "o2_ambient", "o2_intake", "o2_exhaust", "ca50")


@dataclass(frozen=True)
class EngineConfig:
    """Everything about the plant that is not the operating point.

    Parameters
    ----------
    engine : EngineDescription
        The nominal engine: geometry, firing order, wall temperature (default: the engine file
        ``config/engines/table1.yaml``, :func:`~dualfuel_ros.engine.description.load_engine`).
    motored_cycles : int
        Cycles without fuel at the start of a run, >= 0.
    initial_soi : float
        SOI at which the warm engine ran before the run, CAD aTDC (sets the initial air-path
        and residual state).
    seed : int
        Seed of the generator behind noise and variability.
    ignition_variability, burn_variability : float
        Standard deviation of the log of a per-cycle multiplier on the pilot ignition delay /
        diffusion burn duration, in [0, 10] (0 = deterministic, as the paper's GT-ISE plant).
    egr_delay, manifold_time_constant : float
        EGR transport delay and manifold mixing time constant, s, in [0, 10].
    sensors : dict
        Maps names of :data:`SENSOR_NAMES` to :class:`SensorSpec` (default: perfect sensors).
    faults : tuple of Fault
        Faults injected during the run.

    cylinder_pressure : PressureSensorSpec
        The pressure sensor and crank encoder that deliver :attr:`CycleOutputs.pressure_measured`
        (their own random stream under ``seed``: the other streams do not change with them).
    wall_heat_scale : float
        Multiplier on the wall heat transfer of every closed cycle, in
        :data:`WALL_HEAT_SCALE_RANGE` (1 = Woschni's correlation): the model mismatch the
        combustion analyzer, which knows only its own heat-loss model, has to live with.

    Raises
    ------
    ValueError
        If a sensor name is unknown or a value is outside its range.
    """

    engine: EngineDescription = field(default_factory=load_engine)
    motored_cycles: int = 2
    initial_soi: float = -5.0
    seed: int = 0
    ignition_variability: float = 0.0
    burn_variability: float = 0.0
    egr_delay: float = EGR_TRANSPORT_DELAY
    manifold_time_constant: float = MANIFOLD_TIME_CONSTANT
    sensors: dict = field(default_factory=dict)
    faults: tuple = ()
    cylinder_pressure: PressureSensorSpec = field(default_factory=PressureSensorSpec)
    wall_heat_scale: float = 1.0

    @property
    def geometry(self) -> EngineGeometry:
        """The engine file's slider-crank geometry and valve timing."""
        return self.engine.geometry

    def __post_init__(self):
        lo, hi = WALL_HEAT_SCALE_RANGE
        w = self.wall_heat_scale
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not (
                math.isfinite(w) and lo <= w <= hi):
            raise ValueError(f"wall_heat_scale={w!r} must be between {lo:g} and {hi:g}")
        if not isinstance(self.engine, EngineDescription):
            raise ValueError(f"engine must be an EngineDescription (load_engine), got "
                             f"{self.engine!r}")
        unknown = set(self.sensors) - set(SENSOR_NAMES)
        if unknown:
            raise ValueError(f"unknown sensor(s) {sorted(unknown)}; "
                             f"known: {', '.join(SENSOR_NAMES)}")
        for f in self.faults:
            if not isinstance(f, Fault):
                raise ValueError(f"faults must be Fault objects, got {f!r}")
            if f.sensor and f.sensor not in SENSOR_NAMES:
                raise ValueError(f"fault on unknown sensor {f.sensor!r}; "
                                 f"known: {', '.join(SENSOR_NAMES)}")
        if self.motored_cycles < 0:
            raise ValueError(f"motored_cycles={self.motored_cycles} must be >= 0")
        for name in ("ignition_variability", "burn_variability", "egr_delay",
                     "manifold_time_constant"):
            check_range(name, getattr(self, name), 0.0, 10.0)


@dataclass
class CycleInputs:
    """What the plant reports at IVC of a cycle, before injection.

    Measured values (``p_ivc`` bar, ``t_ivc`` K, the ``o2_*`` mass fractions) carry the sensors'
    lag, bias and noise; ``egr`` and ``x_r`` are ground truth.

    Attributes
    ----------
    index : int
        Cycle number from 0.
    time : float
        Simulated time at IVC, s.
    speed : float
        Engine speed, rpm.
    phi_di, phi_ng : float
        Equivalence ratios (0 for a motored cycle).
    fired : bool
        Whether fuel is injected this cycle.
    """

    index: int
    time: float
    speed: float
    phi_di: float
    phi_ng: float
    p_ivc: float
    t_ivc: float
    o2_ambient: float
    o2_intake: float
    o2_exhaust: float
    egr: float
    x_r: float
    fired: bool


@dataclass
class CycleOutputs:
    """Results of a finished cycle (NaN CA50/SOC for a motored cycle or misfire).

    Attributes
    ----------
    soi : float
        SOI applied, CAD aTDC (after clamping and rounding).
    soc, ca50, ca50_measured : float
        CAD aTDC.
    imep : float
        Gross closed-cycle IMEP, bar.
    pressure : numpy.ndarray
        Cylinder pressure on :func:`~dualfuel_ros.engine.cycle.crank_grid`, bar.
    pressure_measured : numpy.ndarray
        The same cycle as the pressure sensor delivers it, bar, on the encoder grid
        ``Engine.pressure_sensor.angles``.
    """

    index: int
    time: float
    soi: float
    soi_clamped: bool
    soi_lost: bool
    soc: float
    ca50: float
    ca50_measured: float
    imep: float
    pressure: np.ndarray
    p_ivc_true: float
    t_ivc_true: float
    x_o2_exhaust: float
    pressure_measured: np.ndarray | None = None
    p_max: float = math.nan              # bar, of the true trace (engine.limits)
    dp_max: float = math.nan             # bar/CAD
    ringing_intensity: float = math.nan  # MW/m^2, Eng (2002)


CYLINDER_SENSORS = ("p_ivc", "t_ivc", "ca50")
"""Sensors every cylinder has its own of (the O2 sensors are shared)."""

SHARED_SENSORS = ("o2_ambient", "o2_intake", "o2_exhaust")

@dataclass(frozen=True)
class CylinderDeviation:
    """One cylinder's fixed deviations from the nominal cylinder (all 0 = nominal).

    injector_timing CAD (added to the commanded SOI; the ECU does not know it), pilot_quantity
    and ng_maldistribution relative (fraction, e.g. 0.04 = +4 % fuel), compression_ratio (added
    to the geometry's), egr_maldistribution relative (the cylinder draws EGR x (1 + value)),
    wall_temperature K (added to the wall temperature of the heat transfer).
    """

    injector_timing: float = 0.0
    pilot_quantity: float = 0.0
    compression_ratio: float = 0.0
    egr_maldistribution: float = 0.0
    ng_maldistribution: float = 0.0
    wall_temperature: float = 0.0


@dataclass
class EngineCycleInputs:
    """What the plant reports at the start of engine cycle k.

    The engine-wide values (measured O2 fractions, the manifold's true EGR) and each cylinder's
    :class:`CycleInputs` (index 0 =
    cylinder 1; their ``egr`` is what that cylinder draws).
    """

    index: int
    time: float
    speed: float
    phi_di: float
    phi_ng: float
    o2_ambient: float
    o2_intake: float
    o2_exhaust: float
    egr: float
    fired: bool
    cylinders: list


class _Cylinder:
    """The state one cylinder keeps between cycles."""

    def __init__(self, number: int, deviation: CylinderDeviation, config: EngineConfig):
        self.number = number
        self.deviation = deviation
        base = config.geometry
        self.geometry = base if deviation.compression_ratio == 0.0 else replace(
            base, compression_ratio=base.compression_ratio + deviation.compression_ratio)
        self.t_wall = config.engine.wall_temperature + deviation.wall_temperature
        self.wall_scale = config.wall_heat_scale
        self.residual_mass, self.residual_t, self.residual_o2 = 0.0, 800.0, X_O2_AIR
        self.r_gas = 290.0
        self.x_o2_exhaust = X_O2_AIR
        self.soi = config.initial_soi
        self.sensors: dict[str, FaultySensor] = {}
        self.pending = None
        self.fast = None  # the compiled cycle's arrays (MultiCylinderEngine._fast_setup)

    def demand(self, d: Demand) -> Demand:
        """Return the cylinder's own fuelling: the demand with its pilot and gas deviations."""
        dev = self.deviation
        if dev.pilot_quantity == 0.0 and dev.ng_maldistribution == 0.0:
            return d
        lo_di, hi_di, _ = DEMAND_LIMITS["phi_di"]
        lo_ng, hi_ng, _ = DEMAND_LIMITS["phi_ng"]
        return replace(d, phi_di=min(max(d.phi_di * (1.0 + dev.pilot_quantity), lo_di), hi_di),
                       phi_ng=min(max(d.phi_ng * (1.0 + dev.ng_maldistribution), lo_ng), hi_ng))

    def compose(self, d: Demand, fired: bool, airpath: EgrPath):
        """Trapped charge and T_IVC of this cylinder's next cycle."""
        egr = airpath.egr
        if self.deviation.egr_maldistribution != 0.0:
            egr = min(max(egr * (1.0 + self.deviation.egr_maldistribution), 0.0), 0.95)
        comp, t_ivc = compose_charge(self.demand(d), fired, self.residual_mass, self.residual_t,
                                     self.residual_o2, self.r_gas, egr,
                                     airpath.x_o2_of_egr_in_manifold, self.geometry,
                                     self.t_wall)
        self.r_gas = float(comp.charge.r_gas[0])
        return comp, t_ivc, egr

    def compose_fast(self, d: Demand, fired: bool, airpath: EgrPath) -> tuple[float, float,
                                                                              float]:
        """:meth:`compose` through the compiled :func:`kernel._compose_cycle` (same bits).

        The charge goes to ``self.fast.comp``; returns (T_IVC K, the EGR fraction drawn, the
        charge's residual mass fraction x_r). The EGR cooler's and the induction's
        effectiveness (numpy's exp and power, as the reference) are kept while the EGR
        fraction, speed and manifold pressure stay the same.
        """
        egr = airpath.egr
        if self.deviation.egr_maldistribution != 0.0:
            egr = min(max(egr * (1.0 + self.deviation.egr_maldistribution), 0.0), 0.95)
        f = self.fast
        if d is not f.demand:  # the cylinder's fuelling of this demand, as floats (kept)
            dd = self.demand(d)
            f.demand, f.fuelling = d, (float(dd.p_im), float(dd.t_im), float(dd.speed),
                                       float(dd.phi_di), float(dd.phi_ng))
        p_im, t_im, speed, phi_di, phi_ng = f.fuelling
        if egr != f.eff_egr or speed != f.eff_speed or p_im != f.eff_p_im:
            f.eff = (float(gx.egr_cooler_effectiveness(egr, speed, p_im)),
                     float(gx.induction_effectiveness(speed, p_im)))
            f.eff_egr, f.eff_speed, f.eff_p_im = egr, speed, p_im
        # airpath.x_o2_of_egr_in_manifold, without the property's call
        a_egr = airpath.egr
        x_o2_egr = airpath.x_o2_egr if a_egr <= 1e-9 else (
            airpath.x_o2_intake - (1.0 - a_egr) * X_O2_AIR) / a_egr
        # the state's values are floats (the compiled calls' results; the entry point converts
        # a Python int as numba's dispatcher would)
        args = (f.buf, f.k, f.j, p_im, t_im, speed, phi_di, phi_ng, egr, x_o2_egr,
                self.residual_mass, self.residual_t, self.residual_o2, self.r_gas, fired, *f.eff)
        if f.compose is None:
            f.compose = kernel.compiled_entry(kernel._compose_plant, args)
        t_ivc, self.r_gas, x_r = f.compose(*args)
        return t_ivc, egr, x_r

    def composition(self):
        """Return the pending cycle's trapped charge (:class:`gas_exchange.Composition`)."""
        comp = self.pending[0]
        return comp if comp is not None else kernel.composition_from(self.fast.comp)

    def run(self, comp, soi_applied: float, theta, delay_scale=1.0, burn_scale=1.0):
        """Run the closed cycle with the injector's own timing offset on the applied SOI."""
        return kernel.closed_cycle(comp.charge, soi_applied + self.deviation.injector_timing,
                                   self.geometry, theta, delay_scale=delay_scale,
                                   burn_scale=burn_scale, t_wall=self.t_wall,
                                   wall_scale=self.wall_scale)


class _FastCycle:
    """One cylinder's preallocated arrays of the compiled cycle (kernel._plant_finish).

    One buffer (:func:`kernel.plant_buffer`) holds the grid, the constants, the scratch rows,
    the charge, the results and the sensor's samples: the compiled calls unbox one array for
    them all. ``grid``, ``par``, ``scratch``, ``comp``, ``res`` and ``z`` are numpy views of it.
    """

    def __init__(self, theta, cyl: _Cylinder):
        sensor = cyl.pressure_sensor
        self.k, self.j = theta.shape[0], sensor.true_angles.shape[0]
        self.buf = kernel.plant_buffer(theta, cyl.geometry, float(cyl.t_wall),
                                       float(cyl.wall_scale), sensor)
        (self.grid, self.scratch, self.par, self.comp, self.res, self.z,
         self.angles) = kernel.buffer_views(self.buf, self.k, self.j)
        self.v_ivc = float(self.par[2])
        self.t_wall, self.wall_scale = float(cyl.t_wall), float(cyl.wall_scale)
        # the kernel's arguments as closed_cycle passes them: grid rows, bore, displacement, V_IVC
        self.rows = (*(self.grid[i] for i in range(9)), *self.par[:3].tolist())
        self.traces = tuple(self.scratch[i] for i in range(4))
        self.demand, self.fuelling = None, ()  # the last demand and its floats (compose_fast)
        # the EGR cooler's and the induction's effectiveness and the (EGR, speed, p_im) of them
        self.eff, self.eff_egr, self.eff_speed, self.eff_p_im = (0.0, 0.0), None, None, None
        # the compiled functions' entry points for this cylinder's argument types (set on the
        # first call: kernel.compiled_entry)
        self.compose = self.cycle = None


class MultiCylinderEngine:
    """The virtual engine with N cylinders (1 for :class:`Engine`).

    The cylinders share the manifold, the EGR path and the O2 sensors, each has its own charge,
    residual gas, closed cycle, IVC and CA50 sensors and :class:`CylinderDeviation`. Timing: the
    cylinders fire in the engine file's firing order (``EngineConfig.engine``), 720/N CAD
    apart. The air path moves once per engine cycle: every cylinder of cycle k draws the
    manifold state of cycle k (the manifold's mixing time constant, 0.15 s, is 11 firing
    intervals at 1500 rpm, so the state changes by under 9 % of a step between two firings),
    and the exhaust of the cycle (the arithmetic mean of the cylinders' exhaust O2: the exhaust
    manifold mixes them; the trapped masses differ by ~1 %) enters the EGR loop. Cycle k:
    :meth:`start_cycle` (every cylinder's IVC), then :meth:`finish_cylinder` for each cylinder
    in firing order.

    Parameters
    ----------
    demand : Demand, optional
        The first operating point.
    config : EngineConfig, optional
        Plant settings shared by the cylinders (sensor specs and faults apply to every
        cylinder's own sensor of that name).
    cylinders : int
        1-6.
    deviations : tuple of CylinderDeviation, optional
        One per cylinder (index 0 = cylinder 1); default
        :func:`~dualfuel_ros.engine.multicylinder.draw_deviations` with its defaults and seed.
    """

    def __init__(self, demand: Demand | None = None, config: EngineConfig | None = None,
                 cylinders: int = 1, deviations: tuple | None = None):
        self.config = config or EngineConfig()
        self.demand = demand or Demand()
        self.order = self.config.engine.order_for(cylinders)
        self.n = cylinders
        if deviations is None:  # the default set (engine.multicylinder draws deviations)
            from dualfuel_ros.engine.multicylinder import draw_deviations
            deviations = draw_deviations(cylinders)
        deviations = tuple(deviations)
        if len(deviations) != cylinders:
            raise ValueError(f"{len(deviations)} deviations for {cylinders} cylinders")
        self.geometry = self.config.geometry
        self.theta = crank_grid(self.geometry)
        self.rng = np.random.default_rng(self.config.seed)
        self.index = 0
        self.time = 0.0
        self.cylinders = {c: _Cylinder(c, deviations[c - 1], self.config)
                          for c in range(1, cylinders + 1)}
        self._ordered = self._in_order()  # the cylinders in firing order
        # a warm engine: air path and residuals converged for fired operation at the first
        # demand and ``initial_soi``; the first cycles of the run are then motored
        self.airpath = self._new_airpath(X_O2_AIR)
        for _ in range(6):
            for cyl in self._in_order():
                comp, t_ivc, _ = cyl.compose(self.demand, True, self.airpath)
                res = cyl.run(comp, self.config.initial_soi, self.theta)
                cyl.residual_mass, cyl.residual_t = residual_state(
                    res, self.demand.p_im, cyl.geometry, self.demand.speed)
                cyl.residual_o2 = cyl.x_o2_exhaust = float(comp.x_o2_exhaust[0])
                cyl.t_ivc0 = t_ivc
            self.airpath = self._new_airpath(self._exhaust_o2())
        self._x_o2_exhaust = self._exhaust_o2()
        specs = {name: self.config.sensors.get(name, SensorSpec()) for name in
                 (*CYLINDER_SENSORS, *SHARED_SENSORS)}

        def sensor(name, initial):
            return FaultySensor(specs[name], self.rng, initial,
                                [f for f in self.config.faults if f.sensor == name])

        for cyl in self.cylinders.values():
            cyl.sensors = {"p_ivc": sensor("p_ivc", self.demand.p_im),
                           "t_ivc": sensor("t_ivc", cyl.t_ivc0), "ca50": sensor("ca50", 0.0)}
        self.sensors = {"o2_ambient": sensor("o2_ambient", X_O2_AIR),
                        "o2_intake": sensor("o2_intake", self.airpath.x_o2_intake),
                        "o2_exhaust": sensor("o2_exhaust", self._x_o2_exhaust)}
        # every sensor perfect and without faults (FaultySensor._plain): a reading is the true
        # value + 0.0 (what read_at returns; such a sensor keeps no state a reading depends on)
        self._perfect_sensors = all(s._plain for s in self.sensors.values()) and all(
            s._plain for cyl in self.cylinders.values() for s in cyl.sensors.values())
        for c, cyl in self.cylinders.items():  # own streams: the other draws do not change
            stream = c if cylinders > 1 else 0
            cyl.pressure_sensor = PressureSensor(self.config.cylinder_pressure, self.theta,
                                                 self.config.seed, stream=stream)
        self._started = None
        self._finished: list[int] = []
        self._soi_faults = tuple(f for f in self.config.faults if f.type == "soi_loss")
        self._variable = self.config.ignition_variability > 0 or self.config.burn_variability > 0
        self._fast_ready = False

    def _fast(self) -> bool:
        """Whether this cycle runs compiled (kernel.fused); sets the cylinders' arrays up."""
        if not kernel.fused():
            return False
        if self._fast_ready:
            return True
        for cyl in self.cylinders.values():
            if cyl.fast is None:
                cyl.fast = _FastCycle(self.theta, cyl)
        self._fast_ready = True
        return True

    def _new_airpath(self, x_o2_exhaust: float) -> EgrPath:
        return EgrPath(self.demand.egr, x_o2_exhaust, self.config.egr_delay,
                       self.config.manifold_time_constant)

    def _in_order(self):
        return [self.cylinders[c] for c in self.order]

    def _exhaust_o2(self) -> float:
        if self.n == 1:
            return self._ordered[0].x_o2_exhaust
        xs = [cyl.x_o2_exhaust for cyl in self._ordered]
        return math.fsum(xs) / len(xs)

    @property
    def soi(self) -> dict[int, float]:
        """The SOI each cylinder's injector last applied (CAD aTDC, by cylinder number)."""
        return {c: cyl.soi for c, cyl in self.cylinders.items()}

    def start_cycle(self, demand: Demand | None = None) -> EngineCycleInputs:
        """Advance to engine cycle k's IVCs with ``demand`` (default: the previous one)."""
        cylinders, wide = self._start(demand)
        return EngineCycleInputs(self.index, self.time, self.demand.speed, cylinders[0].phi_di,
                                 cylinders[0].phi_ng, *wide, self.airpath.egr,
                                 cylinders[0].fired, cylinders)

    def _start(self, demand: Demand | None) -> tuple[list, tuple]:
        """Start engine cycle k: every cylinder's charge and IVC readings in firing order.

        Returns the cylinders' :class:`CycleInputs` (index 0 = cylinder 1) and the engine-wide
        O2 readings (ambient, intake, exhaust), read after the cylinders' own sensors.
        """
        if self._started is not None:
            raise RuntimeError("start_cycle called twice: finish every cylinder first")
        if demand is not None:
            self.demand = demand
        d = self.demand
        fired = self.index >= self.config.motored_cycles
        dt = 120.0 / float(d.speed)  # geometry.cycle_period, the same division
        t = self.time
        fast = self._fast()
        airpath = self.airpath
        read = []
        for cyl in self._ordered:
            if fast:
                t_ivc, egr, x_r = cyl.compose_fast(d, fired, airpath)
                comp = None
            else:
                comp, t_ivc, egr = cyl.compose(d, fired, airpath)
                x_r = float(comp.x_r[0])
            cyl.pending = (comp, t_ivc)
            if self._perfect_sensors:  # FaultySensor.read_at of a perfect sensor: x + 0.0
                read.append((cyl.number, d.p_im + 0.0, t_ivc + 0.0, egr, x_r))
                continue
            s = cyl.sensors
            read.append((cyl.number, s["p_ivc"].read_at(d.p_im, dt, t),
                         s["t_ivc"].read_at(t_ivc, dt, t), egr, x_r))
        if self._perfect_sensors:
            wide = (X_O2_AIR + 0.0, airpath.x_o2_intake + 0.0, self._x_o2_exhaust + 0.0)
        else:
            s = self.sensors
            wide = (s["o2_ambient"].read_at(X_O2_AIR, dt, t),
                    s["o2_intake"].read_at(airpath.x_o2_intake, dt, t),
                    s["o2_exhaust"].read_at(self._x_o2_exhaust, dt, t))
        phi_di, phi_ng = (d.phi_di, d.phi_ng) if fired else (0.0, 0.0)
        cylinders = [None] * self.n
        for number, p_ivc, t_ivc, egr, x_r in read:
            cylinders[number - 1] = CycleInputs(self.index, t, d.speed, phi_di, phi_ng, p_ivc,
                                                t_ivc, *wide, egr, x_r, fired)
        self._started = dt
        self._finished = []
        return cylinders, wide

    @property
    def next_time(self) -> float:
        """Return the start time of the next engine cycle, s (the current time between cycles)."""
        return self.time + self._started if self._started is not None else self.time

    @property
    def next_cylinder(self) -> int | None:
        """The cylinder whose cycle is to be finished next (firing order), None between cycles."""
        if self._started is None:
            return None
        return self.order[len(self._finished)]

    def finish_cylinder(self, cylinder: int, soi: float) -> CycleOutputs:
        """Run ``cylinder``'s closed cycle of the started engine cycle with SOI command ``soi``.

        Cylinders are finished in firing order (:attr:`next_cylinder`); the random draws follow
        that order, so the same seed gives the same cycles whatever order commands arrive in.
        After the last cylinder the engine cycle ends: exhaust to the EGR loop, time advances.
        """
        if self._started is None:
            raise RuntimeError("finish_cylinder called before start_cycle")
        if cylinder != self.order[len(self._finished)]:
            raise RuntimeError(f"cylinder {cylinder} finished out of firing order "
                               f"(next: {self.next_cylinder})")
        if not math.isfinite(soi):
            raise ValueError(f"soi={soi!r} is not finite")
        cyl = self.cylinders[cylinder]
        comp, t_ivc = cyl.pending
        dt = self._started
        lost = any(f.active(self.time) for f in self._soi_faults) if self._soi_faults else False
        if lost:
            soi = cyl.soi  # the command never reached the injector: it holds the previous SOI
        steps = round(soi / SOI_RESOLUTION)  # injector_soi, its table's values inline
        applied = _APPLIED_SOI.get(steps)
        if applied is None:
            applied = _applied_soi(steps)
        clamped = not SOI_WINDOW[0] <= soi <= SOI_WINDOW[1]
        scale_ign, scale_burn = variability_scales(self.rng, self.config) \
            if self._variable else (1.0, 1.0)
        if comp is None:  # the compiled cycle (start_cycle composed it into cyl.fast)
            out = self._finish_fast(cyl, t_ivc, dt, applied, clamped, lost, scale_ign, scale_burn)
        else:
            out = self._finish_reference(cyl, comp, t_ivc, dt, applied, clamped, lost,
                                         scale_ign, scale_burn)
        cyl.soi = applied
        cyl.pending = None
        self._finished.append(cylinder)
        if len(self._finished) == self.n:
            self._x_o2_exhaust = self._exhaust_o2()
            self.time += dt
            self.airpath.advance(self.time, dt, self.demand.egr, self._x_o2_exhaust)
            self.index += 1
            self._started = None
        return out

    def _finish_fast(self, cyl, t_ivc, dt, applied, clamped, lost, scale_ign, scale_burn):
        """Run the closed cycle, then the pressure sensor, limits and residual, compiled.

        :func:`kernel._plant_finish` (:func:`kernel._plant_cycle` on the cylinder's buffer):
        :func:`kernel._march` as :func:`kernel.closed_cycle` calls it, then
        :func:`kernel._finish_cycle`; only the published traces are new arrays.
        """
        f = cyl.fast
        sensor = cyl.pressure_sensor
        st = sensor._pcg  # the sensor's draws are taken in the compiled call
        if st is None:
            st = sensor.pcg_state()
            if not st.shape[0]:  # not numpy's PCG64 stream: numpy draws, the kernel reads z
                f.z[:] = sensor.draw()
        p, p_meas = np.empty(f.k), np.empty(f.j)
        speed, p_im = f.fuelling[2], self.demand.p_im  # the demand's speed as a float
        # floats but for the demand's p_im (a Demand may hold ints): the entry point takes the
        # types of the first call
        args = (f.buf, sensor.plan, st, p, p_meas, applied + cyl.deviation.injector_timing,
                scale_ign, scale_burn, kernel.CORRECTIONS, sensor.offset, speed, float(p_im),
                t_ivc)
        if f.cycle is None:
            f.cycle = kernel.compiled_entry(kernel._plant_finish, args)
        soc, ca50, imep, p_max, dp_max, ring, m_r, t_r, offset, x_o2 = f.cycle(*args)
        # positional, in the field order (binding 17 keywords costs more than the rest here):
        # index, time, soi, soi_clamped, soi_lost, soc, ca50, ca50_measured, imep, pressure,
        # p_ivc_true, t_ivc_true, x_o2_exhaust, pressure_measured, p_max, dp_max,
        # ringing_intensity
        out = CycleOutputs(self.index, self.time, applied, clamped, lost, soc, ca50,
                           ca50 + 0.0 if self._perfect_sensors else
                           cyl.sensors["ca50"].read_at(ca50, dt, self.time), imep, p, p_im,
                           t_ivc, x_o2, p_meas, p_max, dp_max, ring)
        cyl.residual_mass, cyl.residual_t, sensor.offset = m_r, t_r, offset
        cyl.residual_o2 = cyl.x_o2_exhaust = x_o2
        return out

    def _finish_reference(self, cyl, comp, t_ivc, dt, applied, clamped, lost, scale_ign,
                          scale_burn):
        """Run the same cycle through the numpy helpers around the compiled (or numpy) kernel."""
        res = cyl.run(comp, applied, self.theta, scale_ign, scale_burn)
        ca50 = float(res.ca50[0])
        out = CycleOutputs(
            index=self.index, time=self.time, soi=applied, soi_clamped=clamped,
            soc=float(res.soc[0]), ca50=ca50,
            ca50_measured=cyl.sensors["ca50"].read_at(ca50, dt, self.time), soi_lost=lost,
            imep=float(res.imep[0]), pressure=res.pressure[0], p_ivc_true=self.demand.p_im,
            t_ivc_true=t_ivc, x_o2_exhaust=float(comp.x_o2_exhaust[0]),
            pressure_measured=cyl.pressure_sensor.measure(res.pressure[0],
                                                          res.burned_fraction[0]),
            **limit_quantities(self.theta, res.pressure[0], self.demand.speed, t_ivc,
                               cyl.geometry))
        cyl.residual_mass, cyl.residual_t = residual_state(res, self.demand.p_im, cyl.geometry,
                                                           self.demand.speed)
        cyl.residual_o2 = cyl.x_o2_exhaust = float(comp.x_o2_exhaust[0])
        return out

    def finish_cycle(self, soi) -> dict[int, CycleOutputs]:
        """Finish every cylinder: ``soi`` a mapping cylinder -> SOI command, or one SOI for all."""
        sois = soi if isinstance(soi, dict) else {c: soi for c in self.order}
        return {c: self.finish_cylinder(c, sois[c]) for c in self.order}

    def run_cycle(self, soi, demand: Demand | None = None):
        """start_cycle + finish_cycle with SOIs fixed in advance."""
        inputs = self.start_cycle(demand)
        return inputs, self.finish_cycle(soi)


class Engine(MultiCylinderEngine):
    """The single-cylinder engine: :class:`MultiCylinderEngine` with one nominal cylinder.

    The same warm-up, cycle start and cycle finish (it is the N = 1 case), with the API of one
    cylinder: :meth:`start_cycle` returns that cylinder's :class:`CycleInputs` (with the engine's
    O2 readings), :meth:`finish_cycle` takes one SOI and returns its :class:`CycleOutputs`.

    Parameters
    ----------
    demand : Demand, optional
        Operating point of the first cycle (default: ``Demand()``, Table A case 1).
    config : EngineConfig, optional
        Plant configuration (default: ``EngineConfig()``).
    """

    def __init__(self, demand: Demand | None = None, config: EngineConfig | None = None):
        super().__init__(demand, config, cylinders=1, deviations=(CylinderDeviation(),))

    @property
    def soi(self) -> float:
        """The SOI the injector last applied, CAD aTDC."""
        return self.cylinders[1].soi

    @property
    def pressure_sensor(self) -> PressureSensor:
        """The cylinder's pressure sensor and crank encoder."""
        return self.cylinders[1].pressure_sensor

    def start_cycle(self, demand: Demand | None = None) -> CycleInputs:
        """Advance to the next cycle's IVC with ``demand`` (default: the previous one).

        Returns what the ECU can measure before injection; RuntimeError if the previous cycle
        was not finished.
        """
        return self._start(demand)[0][0]

    def finish_cycle(self, soi: float) -> CycleOutputs:
        """Run the started cycle with SOI command ``soi`` (CAD aTDC; clamped and rounded).

        RuntimeError if no cycle was started, ValueError if ``soi`` is not finite.
        """
        return self.finish_cylinder(1, soi)


STEADY_COLUMNS = ("speed", "p_ivc", "t_ivc", "phi_di", "phi_ng", "egr", "soi")


def steady_state(speed, p_ivc, t_ivc, phi_di, phi_ng, egr, soi, geometry: EngineGeometry = TABLE1,
                 iterations: int = 4, t_wall: float = T_WALL) -> dict:
    """Steady-state cycles at fixed IVC states, vectorised over M operating points.

    The recirculated and residual gas are the cycle's own exhaust, iterated to convergence
    (``iterations`` passes). Inputs: speed rpm, p_ivc bar, t_ivc K, phi_di, phi_ng, egr (mass
    fraction), soi CAD aTDC; outputs: a dict of (M,) arrays with those inputs and ``soc``,
    ``ca50``, ``x_r``, ``imep``, ``ignition_delay_ms``, ``ng_integral_at_soi``,
    ``combustion_efficiency``, ``x_o2_intake``, ``x_o2_exhaust``.

    Parameters
    ----------
    speed, p_ivc, t_ivc, phi_di, phi_ng, egr, soi : float or array_like
        Operating points (broadcast), units as above; Table 2 spans the paper's data.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).
    iterations : int, optional
        Passes of the residual/EGR composition fixed point.
    t_wall : float, optional
        Wall temperature of the heat loss, K (default the Table 1 engine file's).

    Returns
    -------
    dict of str to numpy.ndarray
        Keys of :data:`STEADY_COLUMNS` and the outputs above (CAD aTDC, bar, ms, fractions).

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Table 2.
    """
    cols = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float))
                                 for v in (speed, p_ivc, t_ivc, phi_di, phi_ng, egr, soi)))
    speed, p_ivc, t_ivc, phi_di, phi_ng, egr, soi = cols
    theta = crank_grid(geometry)
    p_exh = gx.BACKPRESSURE_RATIO * p_ivc
    x_o2 = np.full(speed.shape, 0.12)
    m_r, _ = kernel.residual_gas(np.full(speed.shape, 9.0), np.full(speed.shape, 1000.0), p_exh,
                                 geometry)
    for _ in range(iterations):
        comp = kernel.trapped_charge(p_ivc, t_ivc, speed, phi_di, phi_ng, egr, x_o2, m_r, x_o2,
                                     True, geometry)
        res = kernel.closed_cycle(comp.charge, soi, geometry, theta, t_wall=t_wall)
        m_r, t_r = kernel.residual_gas(res.p_evo, res.t_evo, p_exh, geometry)
        m_r = m_r + gx.overlap_backflow(p_exh, p_ivc, t_r, speed, geometry)
        x_o2 = comp.x_o2_exhaust
    out = dict(zip(STEADY_COLUMNS, cols))
    out.update(soc=res.soc, ca50=res.ca50, x_r=comp.x_r, imep=res.imep,
               ignition_delay_ms=res.ignition_delay_ms, ng_integral_at_soi=res.ng_integral_at_soi,
               combustion_efficiency=comp.combustion_efficiency, x_o2_intake=comp.x_o2_intake,
               x_o2_exhaust=comp.x_o2_exhaust)
    q = limits.trace_quantities(theta, res.pressure, speed, t_ivc, geometry)
    out.update(p_max=q["p_max"], dp_max=q["dp_max"], ringing_intensity=q["ringing_intensity"])
    return out

