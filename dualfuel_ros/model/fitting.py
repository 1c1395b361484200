"""Calibration of the CA50 model (Eqn 22) on steady-state data.

Batch gradient descent on the CA50 RMSE (the paper's Fig. 3) and Levenberg-Marquardt
(scipy.optimize.least_squares) for comparison; numpy/scipy only. Reference: W. Sui, J. Pulpeiro
González and C. M. Hall, "Modelling and Control of Combustion Phasing in Dual-Fuel Compression
Ignition Engines", Eqns 21-22, Fig. 3, Tables 3-4.

A data set is a mapping of equal-length arrays with the columns of :data:`DATA_COLUMNS`.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from dualfuel_ros.engine.geometry import TABLE1, EngineGeometry
from dualfuel_ros.model import combustion as cm
from dualfuel_ros.model.coefficients import ModelCoefficients

DATA_COLUMNS = {
    "speed_rpm": "engine speed N, rpm",
    "p_ivc_bar": "cylinder pressure at IVC, bar (absolute)",
    "t_ivc_k": "charge temperature at IVC, K",
    "phi_di": "diesel equivalence ratio (Eqn 6)",
    "phi_ng": "natural-gas equivalence ratio (Eqn 5)",
    "egr": "EGR mass fraction, 0-1",
    "x_r": "residual gas mass fraction (Eqn 11), 0-1",
    "soi_cad": "start of diesel injection, CAD aTDC",
    "soc_cad": "start of combustion, CAD aTDC",
    "ca50_cad": "crank angle of 50 % heat release, CAD aTDC",
}
"""Columns of a calibration CSV (one row per steady-state operating point) and their meaning."""


def read_dataset(path) -> dict[str, np.ndarray]:
    """Read a calibration CSV with (at least) the :data:`DATA_COLUMNS`.

    Parameters
    ----------
    path : str or os.PathLike
        CSV file with a header row; one row per steady-state operating point.

    Returns
    -------
    dict of str to numpy.ndarray
        One float array per column of :data:`DATA_COLUMNS` (units as listed there).

    Raises
    ------
    ValueError
        Naming file, line and column, if the file cannot be read, a column is missing or a
        value is not a finite number.
    """
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in DATA_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; "
                                 f"expected {', '.join(DATA_COLUMNS)}")
            rows = list(reader)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc}") from None
    if not rows:
        raise ValueError(f"{path}: no data rows")
    data = {}
    for col in DATA_COLUMNS:
        values = []
        for line, row in enumerate(rows, start=2):
            try:
                values.append(float(row[col]))
            except (TypeError, ValueError):
                raise ValueError(
                    f"{path}:{line}: column {col}={row[col]!r} is not a number") from None
        data[col] = np.array(values)
        if not np.all(np.isfinite(data[col])):
            line = int(np.argmax(~np.isfinite(data[col]))) + 2
            raise ValueError(f"{path}:{line}: column {col} is not finite")
    return data


def write_dataset(data: dict, path) -> Path:
    """Write the :data:`DATA_COLUMNS` of ``data`` as a CSV that :func:`read_dataset` reads.

    Parameters
    ----------
    data : dict of str to array_like
        Equal-length columns, at least those of :data:`DATA_COLUMNS`.
    path : str or os.PathLike
        Output file; parent directories are created. Values keep 6 significant digits.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(list(DATA_COLUMNS))
        for row in zip(*(np.asarray(data[c]) for c in DATA_COLUMNS)):
            writer.writerow([f"{v:.6g}" for v in row])
    return path


def predict(data, coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1):
    """Predict SOC (Eqn 21) and CA50 (Eqn 22) for every row of a data set.

    Parameters
    ----------
    data : dict of str to numpy.ndarray
        Columns of :data:`DATA_COLUMNS` (``soc_cad`` and ``ca50_cad`` are not used).
    coeffs : ModelCoefficients
        Coefficient set.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    soc, ca50 : numpy.ndarray
        Predicted SOC and CA50, CAD aTDC.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 21-22.
    """
    soc = cm.soc_simplified(data["soi_cad"], data["p_ivc_bar"], data["t_ivc_k"], data["speed_rpm"],
                            data["egr"], data["phi_ng"], data["phi_di"], coeffs, geometry)
    ca50 = cm.ca50_from_soc(soc, data["egr"], data["x_r"], data["phi_ng"], data["phi_di"], coeffs)
    return soc, ca50


def model_and_jacobian(vector, data, geometry: EngineGeometry = TABLE1):
    """SOC (Eqn 21), CA50 (Eqn 22) and their analytic derivatives by the coefficients.

    Analytic, so the fits need no differencing.

    Parameters
    ----------
    vector : sequence of float
        The 11 fitted coefficients in :data:`COEFFICIENT_NAMES` order.
    data : dict of str to numpy.ndarray
        Columns of :data:`DATA_COLUMNS`, M rows.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    soc, ca50 : numpy.ndarray
        (M,) predictions, CAD aTDC.
    jac_soc, jac_ca50 : numpy.ndarray
        (M, 11) derivatives of SOC and CA50 by each coefficient.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqns 19-22.
    """
    c1, c2, c3, c4, c5, c6, c8, c9, c10, c11, k_c = vector
    soi, n, egr = data["soi_cad"], data["speed_rpm"], data["egr"]
    png, pdi = data["phi_ng"], data["phi_di"]
    ln_r = np.log(geometry.volume(geometry.theta_ivc) / geometry.volume(soi))
    ln_p = np.log(data["p_ivc_bar"]) + k_c * ln_r
    t = data["t_ivc_k"] * np.exp((k_c - 1.0) * ln_r)
    pw = np.exp(c6 * ln_p)
    x = c5 * pw / t
    ex = np.exp(x)
    lin = c1 * egr + c2
    s1 = png ** c3 + pdi ** c4
    a = lin * n * s1 * ex
    xd1 = 1.0 + egr + data["x_r"]
    g = xd1 ** c8
    s2 = png ** c9 + pdi ** c10
    b = c11 * g * s2
    zero = np.zeros_like(a)
    jac_soc = np.column_stack([
        egr * n * s1 * ex, n * s1 * ex,
        lin * n * png ** c3 * np.log(png) * ex, lin * n * pdi ** c4 * np.log(pdi) * ex,
        a * pw / t, a * x * ln_p, zero, zero, zero, zero, a * x * ln_r * (c6 - 1.0)])
    jac_burn = np.column_stack([
        zero, zero, zero, zero, zero, zero,
        b * np.log(xd1), c11 * g * png ** c9 * np.log(png), c11 * g * pdi ** c10 * np.log(pdi),
        g * s2, zero])
    return soi + a, soi + a + b, jac_soc, jac_soc + jac_burn


OBJECTIVES = ("soc+ca50", "ca50")
"""Fit objectives. "ca50": the CA50 RMSE alone, as the paper's Fig. 3 states. "soc+ca50": the
RMSE of SOC and CA50 errors together (both in CAD). CA50 alone cannot tell the ignition-delay
term of Eqn 22 from the burn term (only their sum is observed), so a CA50-only fit may trade one
for the other and predict SOC badly; the paper's SOC errors (Fig. 4a) show its coefficients
predict both, which the joint objective enforces."""


def _residuals(vector, data, objective, geometry):
    soc, ca50, j_soc, j_ca50 = model_and_jacobian(vector, data, geometry)
    r_ca50 = ca50 - data["ca50_cad"]
    if objective == "ca50":
        return r_ca50, j_ca50
    return np.concatenate([soc - data["soc_cad"], r_ca50]), np.vstack([j_soc, j_ca50])


def _check_objective(objective):
    if objective not in OBJECTIVES:
        raise ValueError(f"objective={objective!r} must be one of {', '.join(OBJECTIVES)}")


@dataclass
class FitResult:
    """Outcome of a calibration.

    Attributes
    ----------
    method : str
        "gradient descent" or "Levenberg-Marquardt".
    objective : str
        One of :data:`OBJECTIVES`.
    coeffs : ModelCoefficients
        The fitted set (``x_r_mean`` copied from the initial guess).
    rmse : float
        RMSE of the objective's residuals at the end, CAD.
    iterations : int
        Iterations (gradient descent) or function evaluations (Levenberg-Marquardt).
    history : list of float
        RMSE after each accepted gradient step (empty for Levenberg-Marquardt).
    """

    method: str
    objective: str
    coeffs: ModelCoefficients
    rmse: float
    iterations: int
    history: list


def _rmse(residual):
    return float(np.sqrt(np.mean(residual ** 2)))


def _scales(initial, data, objective, geometry):
    """Diagonal preconditioner of the fits.

    Each coefficient is scaled so that a unit change of the scaled coordinate moves the residual
    vector by one unit (Jacobian column norms at the start).
    """
    _, jac = _residuals(np.array(initial.as_vector()), data, objective, geometry)
    norms = np.sqrt(np.mean(jac ** 2, axis=0))
    base = np.abs(np.array(initial.as_vector()))
    return np.where(norms > 0, 1.0 / np.maximum(norms, 1e-300), np.where(base > 0, base, 1.0))


def fit_gradient_descent(data, initial: ModelCoefficients, objective: str = "soc+ca50",
                         geometry: EngineGeometry = TABLE1, max_iter: int = 20000,
                         tol: float = 1e-9, progress: Callable[[int, float], None] | None = None
                         ) -> FitResult:
    """Batch gradient descent on the RMSE (paper, Fig. 3).

    Each iteration evaluates the model and the RMSE gradient over the whole batch and steps
    against the gradient. The coefficients span eight orders of magnitude, so the descent runs in
    coordinates preconditioned by the Jacobian's column norms at the initial guess; the step
    length adapts (x1.2 after an accepted step, halved until the RMSE decreases). It stops when the
    RMSE can no longer be decreased (relative gain below ``tol`` over 50 iterations) or after
    ``max_iter`` iterations.

    Parameters
    ----------
    data : dict of str to numpy.ndarray
        Columns of :data:`DATA_COLUMNS`.
    initial : ModelCoefficients
        Initial guess.
    objective : str, optional
        One of :data:`OBJECTIVES` (default "soc+ca50").
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).
    max_iter : int, optional
        Largest number of iterations.
    tol : float, optional
        Relative RMSE gain over 50 iterations below which the descent stops.
    progress : callable, optional
        Called as ``progress(iteration, rmse)`` every 1000 iterations.

    Returns
    -------
    FitResult

    Raises
    ------
    ValueError
        If ``objective`` is not one of :data:`OBJECTIVES`.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Eqn 22 and Fig. 3.
    """
    _check_objective(objective)
    scale = _scales(initial, data, objective, geometry)
    z = np.array(initial.as_vector()) / scale

    def evaluate(zv):
        r, jac = _residuals(zv * scale, data, objective, geometry)
        rmse = _rmse(r)
        return rmse, (jac * scale).T @ r / (len(r) * max(rmse, 1e-300))

    rmse, grad = evaluate(z)
    step, history = 1e-2, [rmse]
    it = 0
    for it in range(1, max_iter + 1):
        accepted = False
        while step > 1e-14:
            z_new = z - step * grad
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                rmse_new, grad_new = evaluate(z_new)
            if np.isfinite(rmse_new) and rmse_new < rmse:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            break
        z, rmse, grad = z_new, rmse_new, grad_new
        step *= 1.2
        history.append(rmse)
        if progress and it % 1000 == 0:
            progress(it, rmse)
        if it > 50 and (history[-51] - rmse) / rmse < tol:
            break
    return FitResult("gradient descent", objective, initial.with_vector(z * scale), rmse, it,
                     history)


def fit_levenberg_marquardt(data, initial: ModelCoefficients, objective: str = "soc+ca50",
                            geometry: EngineGeometry = TABLE1) -> FitResult:
    """Levenberg-Marquardt on the residuals of :func:`fit_gradient_descent`.

    scipy.optimize.least_squares (method 'lm') with the analytic Jacobian, in the same
    preconditioned coordinates as the gradient descent.

    Parameters
    ----------
    data, initial, objective, geometry
        As in :func:`fit_gradient_descent`.

    Returns
    -------
    FitResult

    Raises
    ------
    ValueError
        If ``objective`` is not one of :data:`OBJECTIVES`.
    """
    from scipy.optimize import least_squares  # here, not at import (scipy.optimize: ~0.6 s CPU)

    _check_objective(objective)
    scale = _scales(initial, data, objective, geometry)

    last = {}

    def evaluate(zv):
        # residuals and Jacobian come from one evaluation, and MINPACK's lmder asks for the
        # Jacobian only at the point whose residuals it evaluated last: keep that one (keyed by
        # the exact bytes of zv, so the result is the same as evaluating again)
        key = zv.tobytes()
        if last.get("key") != key:
            last.update(key=key, value=_residuals(zv * scale, data, objective, geometry))
        return last["value"]

    def residual(zv):
        return evaluate(zv)[0].copy()

    def jacobian(zv):
        return evaluate(zv)[1] * scale

    z0 = np.array(initial.as_vector()) / scale
    sol = least_squares(residual, z0, jac=jacobian, method="lm", xtol=1e-12, ftol=1e-12,
                        max_nfev=5000)
    coeffs = initial.with_vector(sol.x * scale)
    return FitResult("Levenberg-Marquardt", objective, coeffs, _rmse(sol.fun), int(sol.nfev), [])


def prediction_errors(data, coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1) -> dict:
    """Statistics of the SOC (Eqn 21) and CA50 (Eqn 22) prediction errors (predicted - data).

    Parameters
    ----------
    data : dict of str to numpy.ndarray
        Columns of :data:`DATA_COLUMNS`.
    coeffs : ModelCoefficients
        Coefficient set.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).

    Returns
    -------
    dict of str to float
        ``soc_sd``, ``soc_max``, ``soc_mean``, ``ca50_sd``, ``ca50_max``, ``ca50_mean`` and
        ``ca50_rmse``, CAD (``_max`` is the largest absolute error; cf. the paper's Fig. 4).
    """
    soc, ca50 = predict(data, coeffs, geometry)
    e_soc, e_ca50 = soc - data["soc_cad"], ca50 - data["ca50_cad"]
    return {"soc_sd": float(np.std(e_soc)), "soc_max": float(np.max(np.abs(e_soc))),
            "ca50_sd": float(np.std(e_ca50)), "ca50_max": float(np.max(np.abs(e_ca50))),
            "ca50_rmse": _rmse(e_ca50), "soc_mean": float(np.mean(e_soc)),
            "ca50_mean": float(np.mean(e_ca50))}


def split_holdout(n: int, share: float, seed: int):
    """Split n points at random into training and held-out indices.

    Parameters
    ----------
    n : int
        Number of points.
    share : float
        Fraction held out, in [0, 1).
    seed : int
        Seed of the random permutation.

    Returns
    -------
    train, test : numpy.ndarray
        Sorted index arrays; ``test`` holds round(share n) indices.

    Raises
    ------
    ValueError
        If ``share`` is outside [0, 1).
    """
    if not 0.0 <= share < 1.0:
        raise ValueError(f"holdout={share} must be in [0, 1)")
    order = np.random.default_rng(seed).permutation(n)
    n_test = int(round(share * n))
    return np.sort(order[n_test:]), np.sort(order[:n_test])


def subset(data, idx):
    """Return some rows of every column of a data set.

    Parameters
    ----------
    data : dict of str to array_like
        Equal-length columns.
    idx : array_like
        Index array or boolean mask.

    Returns
    -------
    dict of str to numpy.ndarray
    """
    return {k: np.asarray(v)[idx] for k, v in data.items()}


MEASUREMENT_ERRORS = (
    # (label, column, kind, value): the rows of the paper's Table 4
    ("P_IVC", "p_ivc_bar", "add", +0.05), ("P_IVC", "p_ivc_bar", "add", -0.05),
    ("T_IVC", "t_ivc_k", "add", +5.0), ("T_IVC", "t_ivc_k", "add", -5.0),
    ("EGR", "egr", "add", +0.05), ("EGR", "egr", "add", -0.05),
    ("phi_DI", "phi_di", "scale", +0.10), ("phi_DI", "phi_di", "scale", -0.10),
    ("phi_NG", "phi_ng", "scale", +0.10), ("phi_NG", "phi_ng", "scale", -0.10),
    ("X_r", "x_r", "add", +0.03), ("X_r", "x_r", "add", -0.03),
)
"""Table 4's error sources. EGR +-5 % is read as +-5 percentage points of EGR (0.05 as a fraction):
Table 2 states EGR in %, and an O2-based EGR estimate errs by an absolute amount (at zero EGR a
relative error would be no error at all). The equivalence ratios' +-10 % are relative."""


def perturb(data, column: str, kind: str, value: float):
    """Return a copy of ``data`` with one model input perturbed (a Table 4 error source).

    Parameters
    ----------
    data : dict of str to numpy.ndarray
        Columns of :data:`DATA_COLUMNS`.
    column : str
        Column to perturb.
    kind : str
        "add" (absolute error, the column's unit) or "scale" (relative error, x (1 + value)).
    value : float
        The error.

    Returns
    -------
    dict of str to numpy.ndarray
        The perturbed copy; ``egr`` and ``x_r`` are clipped to [0, 0.99].
    """
    out = dict(data)
    x = np.asarray(data[column], dtype=float)
    x = x + value if kind == "add" else x * (1.0 + value)
    if column in ("egr", "x_r"):
        x = np.clip(x, 0.0, 0.99)
    out[column] = x
    return out


def measurement_error_study(data, coeffs: ModelCoefficients, geometry: EngineGeometry = TABLE1,
                            errors=MEASUREMENT_ERRORS) -> list[dict]:
    """Table 4: CA50 prediction error statistics with one input error at a time.

    Parameters
    ----------
    data : dict of str to numpy.ndarray
        Columns of :data:`DATA_COLUMNS` (the truth).
    coeffs : ModelCoefficients
        Coefficient set.
    geometry : EngineGeometry, optional
        Slider-crank geometry (default: Table 1).
    errors : sequence of tuple, optional
        (label, column, kind, value) error sources (default: :data:`MEASUREMENT_ERRORS`).

    Returns
    -------
    list of dict
        One row per error source, the first without error: ``source``, ``error`` (text),
        ``sd`` and ``max`` (largest absolute error) of predicted - true CA50, CAD.

    References
    ----------
    .. [1] W. Sui, J. Pulpeiro González and C. M. Hall, "Modelling and Control of Combustion
       Phasing in Dual-Fuel Compression Ignition Engines", Table 4.
    """
    rows = [dict(source="No error", error="-", **_ca50_stats(data, coeffs, geometry))]
    for label, column, kind, value in errors:
        text = (f"{value:+g} bar" if column == "p_ivc_bar"
                else f"{value:+g} K" if column == "t_ivc_k"
                else f"{value * 100:+g} %" if kind == "scale" else
                f"{value * 100:+g} % (points)" if column == "egr" else f"{value:+g}")
        rows.append(dict(source=label, error=text,
                         **_ca50_stats(perturb(data, column, kind, value), coeffs, geometry,
                                       data)))
    return rows


def _ca50_stats(inputs, coeffs, geometry, truth=None):
    truth = inputs if truth is None else truth
    _, ca50 = predict(inputs, coeffs, geometry)
    e = ca50 - truth["ca50_cad"]
    return {"sd": float(np.std(e)), "max": float(np.max(np.abs(e)))}
