"""Compiled loops of the combustion analysis (numba): pegging fit, filter, heat release.

The same equations as the numpy code of :mod:`dualfuel_ros.control.combustion_analysis` (the
reference, kept), written as plain loops over the samples so that one fired cycle costs a few
passes over about 1200 samples instead of some hundred small numpy calls:

- :func:`peg_fit`: the least-squares pegging p = K F(theta) + offset, ln F = -int gamma(T)
  d ln V on T = T_est (V_IVC / V)^0.35 (:func:`~combustion_analysis.fit_polytropic`), with the
  polytropic index of the pegged compression;
- :func:`smooth`: the centred moving average of the pegged trace
  (:func:`~combustion_analysis.smooth_window`);
- :func:`release`: the gross (or net) apparent heat release with Hohenberg's wall heat and its
  combustion term, gamma's composition from the first pass, then the normalised burned
  fraction (``analyse_cycle``'s passes).

The results equal the numpy reference's to rounding (test/test_combustion_analysis.py checks
CA50 to 1e-9 CAD). numba compiles on first use and caches on disk (``cache=True``); if numba
cannot be imported, or ``DUALFUEL_ANALYZER_KERNEL=numpy`` is set, :func:`kernels` returns None
and the numpy reference runs.
"""

from __future__ import annotations

import functools
import math
import os

import numpy as np

KERNEL_ENV = "DUALFUEL_ANALYZER_KERNEL"
"""Environment variable choosing the implementation: ``numba`` (default) or ``numpy``."""


def peg_fit(p, comp_start, peg_len, comp_ratio, comp_dlv, t_est, a2, a1, a0, gamma_offset,
            r_gas, span, log_v_ratio, p_mot):
    """Pegging fit on the compression, as ``fit_polytropic``; fills ``p_mot`` (K F), bar.

    F is the product of each step's exp(x) (a Taylor series, no exp call), the reference's
    exp of the cumulative sum to about 1e-12.

    Returns (offset bar, K bar, polytropic index).
    """
    m = comp_ratio.size
    f = 1.0
    t = t_est * comp_ratio[0]
    n_prev = 1.0 + r_gas / ((a2 * t + a1) * t + a0 - r_gas) + gamma_offset
    sx = sy = sxx = sxy = 0.0
    p_mot[0] = 1.0
    for i in range(m):
        if i > 0:
            t = t_est * comp_ratio[i]
            n_i = 1.0 + r_gas / ((a2 * t + a1) * t + a0 - r_gas) + gamma_offset
            # F_i = F_(i-1) exp(x): exp of the small step x by its Taylor series to x^5
            # (|x| < 0.03 on encoder steps up to 1 CAD: relative error under 1e-12 a step)
            x = -0.5 * (n_i + n_prev) * comp_dlv[i - 1]
            f *= 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x / 120.0))))
            n_prev = n_i
            p_mot[i] = f
        if i < peg_len:
            x = p_mot[i]
            y = p[comp_start + i]
            sx += x
            sy += y
            sxx += x * x
            sxy += x * y
    k = (peg_len * sxy - sx * sy) / (peg_len * sxx - sx * sx)
    off = (sy - k * sx) / peg_len
    for i in range(m):
        p_mot[i] *= k
    s1 = s2 = 0.0
    for i in range(span):
        s1 += p[comp_start + i]
        s2 += p[comp_start + peg_len - span + i]
    p1 = s1 / span - off
    p2 = s2 / span - off
    n = math.log(p2 / p1) / log_v_ratio if p1 > 0.0 and p2 > 0.0 else math.nan
    return off, k, n


def smooth(p, start, stop, width, offset, out):
    """Centred moving average of ``p - offset`` over ``width`` samples on [start, stop)."""
    h = width // 2
    inv = 1.0 / width
    for i in range(stop - start):
        s = 0.0
        j0 = start - h + i
        for j in range(width):
            s += p[j0 + j] * inv
        out[i] = s - offset


def release(p, pm_mot, vm5, dv5, hohenberg, heat_factor, k_comb, inv_p_ref, mass_r, lam, keep,
            cp_air, cp_products, r_gas, t_wall, gamma_offset, gross, q, xb, pm04, hohenberg_v):
    """Apparent heat release and burned fraction of a pegged, filtered trace (``analyse_cycle``).

    ``heat_factor`` is heat_scale (S_p + 1.4)^0.8 / N, ``k_comb`` the combustion term's k and
    ``inv_p_ref`` 1 / MAP (``combustion_rise``); ``gross`` False gives the net release (one
    pass). Fills ``q`` (cumulative release, J) and ``xb`` (burned fraction on ``keep``
    samples). Returns (start index, end index, total release J). ``pm04`` is the mid-step
    pressure to the power 0.4 (numpy's vectorised exp and log are faster than these loops')
    and ``hohenberg_v`` the grid's Hohenberg factor times (V_m 1e5)^-0.4: Hohenberg's
    p^0.8 T^-0.4 through the ideal gas, T = p V / (m R), is p^0.4 (V / (m R))^-0.4.
    """
    mr04 = mass_r ** 0.4
    n = p.size - 1
    a2, a1, a0 = cp_air[0], cp_air[1], cp_air[2]
    d2, d1, d0 = cp_products[0] - a2, cp_products[1] - a1, cp_products[2] - a0
    t = np.empty(n)
    work = np.empty(n)
    base = np.empty(n)
    f = np.zeros(n)
    for i in range(n):
        pm = (p[i + 1] + p[i]) * 0.5
        ti = pm * vm5[i] * (1.0 / mass_r)
        t[i] = ti
        pdv = pm * dv5[i]
        work[i] = pdv + vm5[i] * (p[i + 1] - p[i])
        if gross:
            if pm > 1e-3 and ti > 50.0:
                wall = pm04[i] * hohenberg_v[i] * mr04 * heat_factor * (ti - t_wall)
            else:  # the reference's bounds on p and T
                pw = max(pm, 1e-3)
                tw = max(ti, 50.0)
                wall = math.exp(0.8 * math.log(pw) - 0.4 * math.log(tw)) * hohenberg[i] \
                    * heat_factor * (tw - t_wall)
            mot = (pm_mot[i + 1] + pm_mot[i]) * 0.5
            rise = max(pm - mot, 0.0) / math.sqrt(mot * inv_p_ref) * inv_p_ref
            base[i] = pdv + wall * (1.0 + k_comb * rise)
        else:
            base[i] = pdv
    passes = 2 if gross else 1
    j0 = j_end = 0
    total = 0.0
    for _ in range(passes):
        q[0] = 0.0
        acc = 0.0
        for i in range(n):
            ti = t[i]
            cp = (a2 * ti + a1) * ti + a0 + f[i] * ((d2 * ti + d1) * ti + d0)
            acc += work[i] / (r_gas / (cp - r_gas) + gamma_offset) + base[i]
            q[i + 1] = acc
        j_end = 0
        for i in range(keep):
            if q[i] > q[j_end]:
                j_end = i
        j0 = 0
        for i in range(j_end + 1):
            if q[i] < q[j0]:
                j0 = i
        total = q[j_end] - q[j0]
        inv = 1.0 / total if total > 0.0 else 0.0
        for i in range(keep):
            if i < j0 or total <= 0.0:
                xb[i] = 0.0
            else:
                xb[i] = (q[i] - q[j0]) * inv
            if i >= j_end:
                xb[i] = 1.0
        for i in range(n):
            fi = 0.5 * (xb[i + 1] + xb[i]) if i < keep - 1 else 1.0
            f[i] = min(fi * (1.0 / lam), 1.0)
    return j0, j_end, total


def trace_stats(p, trapezoid):
    """Return max, min, samples within 1e-9 of the max and dot(p, trapezoid) of a trace.

    Max and min are NaN if any sample is not finite.
    """
    top = -math.inf
    bottom = math.inf
    work = 0.0
    for i in range(p.size):
        x = p[i]
        if not math.isfinite(x):
            return math.nan, math.nan, 0, math.nan
        top = max(top, x)
        bottom = min(bottom, x)
        work += x * trapezoid[i]
    at_top = 0
    for i in range(p.size):
        if p[i] >= top - 1e-9:
            at_top += 1
    return top, bottom, at_top, work


def window_stats(p, keep, volume):
    """Return min of ``p``, and on its first ``keep`` samples: argmax, largest rise, max p V."""
    low = math.inf
    for i in range(p.size):
        low = min(low, p[i])
    i_max = 0
    dp_max = -math.inf
    pv_max = -math.inf
    for i in range(keep):
        if p[i] > p[i_max]:
            i_max = i
        if i > 0:
            dp_max = max(dp_max, p[i] - p[i - 1])
        pv_max = max(pv_max, p[i] * volume[i])
    return low, i_max, dp_max, pv_max


def crossings(theta, xb, levels, out):
    """Return how often the burned fraction crosses 0.5; fill ``out`` with the burn angles.

    ``out[k]``: the first angle at which the running maximum of ``xb`` reaches ``levels[k]``
    (``numpy.interp``'s rule, NaN outside), as ``combustion_analysis.crossing_angles``.
    """
    n = xb.size
    count = 0
    for i in range(1, n):
        if (xb[i] >= 0.5) != (xb[i - 1] >= 0.5):
            count += 1
    run = np.empty(n)
    m = -math.inf
    for i in range(n):
        m = max(m, xb[i])
        run[i] = m
    for k in range(levels.size):
        x = levels[k]
        if x < run[0] or x > run[n - 1] or math.isnan(x):
            out[k] = math.nan
        elif x == run[n - 1]:
            out[k] = theta[n - 1]
        else:
            j = np.searchsorted(run, x, side="right") - 1
            slope = (theta[j + 1] - theta[j]) / (run[j + 1] - run[j])
            out[k] = slope * (x - run[j]) + theta[j]
    return count


_KERNELS = ("peg_fit", "smooth", "release", "trace_stats", "window_stats", "crossings")
"""The functions above that numba compiles on first use."""


@functools.lru_cache(maxsize=None)
def kernels():
    """Return the compiled kernels as a dict (name: dispatcher), or None for the numpy path.

    None when ``DUALFUEL_ANALYZER_KERNEL=numpy`` or numba cannot be imported.
    """
    if os.environ.get(KERNEL_ENV, "numba").strip().lower() == "numpy":
        return None
    try:
        from numba import njit
    except Exception:  # not installed, or a numba/numpy/llvmlite mismatch
        return None
    return {name: njit(cache=True)(globals()[name]) for name in _KERNELS}
