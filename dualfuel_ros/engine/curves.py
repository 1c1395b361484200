"""Row-wise operations on curves sampled on a shared crank-angle grid (M curves, K points)."""

from __future__ import annotations

import numpy as np


def crossing_angle(theta, curve, level):
    """First crank angle where each row of ``curve`` (M, K), non-decreasing, reaches ``level``;
    linear interpolation inside a step; NaN where it never does."""
    above = curve >= level
    reached = above[:, -1]
    idx = np.clip(np.argmax(above, axis=1), 1, len(theta) - 1)
    rows = np.arange(curve.shape[0])
    c0, c1 = curve[rows, idx - 1], curve[rows, idx]
    frac = np.clip((level - c0) / np.maximum(c1 - c0, 1e-300), 0.0, 1.0)
    out = theta[idx - 1] + frac * (theta[idx] - theta[idx - 1])
    return np.where(reached & (curve[:, 0] < level), out, np.nan)


def interp_rows(x, grid, values):
    """Row-wise linear interpolation of values (M, K) on a shared grid at x (M,)."""
    i = np.clip(np.searchsorted(grid, x) - 1, 0, len(grid) - 2)
    w = (x - grid[i]) / (grid[i + 1] - grid[i])
    rows = np.arange(values.shape[0])
    return values[rows, i] * (1.0 - w) + values[rows, i + 1] * w
