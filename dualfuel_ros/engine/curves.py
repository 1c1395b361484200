"""Row-wise operations on curves sampled on a shared crank-angle grid (M curves, K points)."""

from __future__ import annotations

import numpy as np


def crossing_angle(theta, curve, level):
    """First crank angle where each row of a non-decreasing curve reaches ``level``.

    Linear interpolation inside a step.

    Parameters
    ----------
    theta : numpy.ndarray
        (K,) increasing crank-angle grid, CAD aTDC.
    curve : numpy.ndarray
        (M, K) non-decreasing rows on ``theta``.
    level : float
        Level to reach.

    Returns
    -------
    numpy.ndarray
        (M,) crossing angles, CAD aTDC; NaN where a row never reaches ``level`` or starts at or
        above it.

    Examples
    --------
    >>> import numpy as np
    >>> theta = np.linspace(0.0, 10.0, 11)
    >>> crossing_angle(theta, np.array([theta / 10.0]), 0.55)
    array([5.5])
    """
    above = curve >= level
    reached = above[:, -1]
    idx = np.clip(np.argmax(above, axis=1), 1, len(theta) - 1)
    rows = np.arange(curve.shape[0])
    c0, c1 = curve[rows, idx - 1], curve[rows, idx]
    frac = np.clip((level - c0) / np.maximum(c1 - c0, 1e-300), 0.0, 1.0)
    out = theta[idx - 1] + frac * (theta[idx] - theta[idx - 1])
    return np.where(reached & (curve[:, 0] < level), out, np.nan)


def interp_rows(x, grid, values):
    """Row-wise linear interpolation of values on a shared grid.

    Parameters
    ----------
    x : numpy.ndarray
        (M,) abscissae, one per row (linear extrapolation outside the grid).
    grid : numpy.ndarray
        (K,) increasing grid.
    values : numpy.ndarray
        (M, K) ordinates.

    Returns
    -------
    numpy.ndarray
        (M,) row m interpolated at x[m].
    """
    i = np.clip(np.searchsorted(grid, x) - 1, 0, len(grid) - 2)
    w = (x - grid[i]) / (grid[i + 1] - grid[i])
    rows = np.arange(values.shape[0])
    return values[rows, i] * (1.0 - w) + values[rows, i + 1] * w
