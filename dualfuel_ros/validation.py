"""Input checks shared by the pure layers.

Every public physics or control function checks its inputs with :func:`check_range` so that bad
input (NaN, a value outside the documented range) raises a :class:`ValueError` that names the
input and its allowed range, instead of propagating a silent NaN.
"""

from __future__ import annotations

import math

import numpy as np


def _bound_text(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


def check_range(name: str, value, lo: float = -np.inf, hi: float = np.inf, *,
                lo_open: bool = False, hi_open: bool = False, unit: str = "") -> np.ndarray:
    """Return ``value`` as a float array after checking it is finite and inside its range.

    Parameters
    ----------
    name : str
        Name of the input as the caller's signature spells it (``"phi_ng"``).
    value : float or array_like
        The input.
    lo, hi : float
        Bounds of the allowed range.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    unit : str
        Unit shown in the message.

    Raises
    ------
    ValueError
        If any element is NaN, infinite or outside the range. The message names the input, the
        first offending value and the allowed range.
    """
    # scalar fast path (controllers call this every cycle)
    if type(value) in (float, int, np.float64):
        v = float(value)
        ok = (math.isfinite(v) and (v > lo if lo_open else v >= lo)
              and (v < hi if hi_open else v <= hi))
        if ok:
            return np.float64(v)
    arr = np.asarray(value, dtype=float)
    bad = ~np.isfinite(arr)
    if np.isfinite(lo):
        bad |= (arr <= lo) if lo_open else (arr < lo)
    if np.isfinite(hi):
        bad |= (arr >= hi) if hi_open else (arr > hi)
    if np.any(bad):
        first = arr[bad].flat[0] if arr.ndim else float(arr)
        suffix = f" {unit}" if unit else ""
        raise ValueError(
            f"{name}={first!r}{suffix} is outside its allowed range "
            f"{_bound_text(lo, hi, lo_open, hi_open)}{suffix}"
        )
    return arr
