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
  fraction (``analyse_cycle``'s passes);
- :func:`analyse`: one whole fired or motored cycle of ``analyse_cycle`` (checks, pegging,
  filter, peaks, release, burn angles, ringing) in one call, on the grid's precomputed tables
  and work space (no allocation, one dispatch instead of some dozen Python calls);
- :func:`fired_cr`: ``fired_compression_ratio``'s one Gauss-Newton step on the clearance
  volume.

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
            r_gas, span, log_v_ratio, p_mot, tmp):
    """Pegging fit on the compression, as ``fit_polytropic``; fills ``p_mot`` (K F), bar.

    F is the running product of each step's exp(x) (a Taylor series, no exp call), the
    reference's exp of the cumulative sum to about 1e-12. ``tmp`` is a work row (at least
    ``comp_ratio.size``). The loops without a carried dependence come first (the compiler
    vectorises them); the running product alone is sequential.

    Returns (offset bar, K bar, polytropic index).
    """
    m = comp_ratio.size
    for i in range(m):  # the polytropic index 1 + gamma(T) - 1 along T = T_est (V_IVC / V)^0.35
        t = t_est * comp_ratio[i]
        tmp[i] = 1.0 + r_gas / ((a2 * t + a1) * t + a0 - r_gas) + gamma_offset
    p_mot[0] = 1.0
    for i in range(1, m):
        # exp(x) of the step x = -n d ln V by its Taylor series to x^5 (|x| < 0.03 on encoder
        # steps up to 1 CAD: relative error under 1e-12 a step)
        x = -0.5 * (tmp[i] + tmp[i - 1]) * comp_dlv[i - 1]
        p_mot[i] = 1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x / 120.0))))
    f = 1.0
    for i in range(1, m):
        f *= p_mot[i]
        p_mot[i] = f
    sx = sy = sxx = sxy = 0.0
    for i in range(peg_len):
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
    return off, k, polytropic_index(p, comp_start, peg_len, span, off, log_v_ratio)


def polytropic_index(p, comp_start, peg_len, span, off, log_v_ratio):
    """Polytropic index between the first and the last ``span`` samples of the pegging window.

    n = ln(p2 / p1) / ln(V1 / V2) (``log_v_ratio``), the window means less the pegging offset
    ``off`` (bar); NaN if either is not positive.
    """
    s1 = s2 = 0.0
    for i in range(span):
        s1 += p[comp_start + i]
        s2 += p[comp_start + peg_len - span + i]
    p1 = s1 / span - off
    p2 = s2 / span - off
    return math.log(p2 / p1) / log_v_ratio if p1 > 0.0 and p2 > 0.0 else math.nan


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
            model, gamma_offset, burned_offset, gross, q, xb, hohenberg_v, ws):
    """Apparent heat release and burned fraction of a pegged, filtered trace (``analyse_cycle``).

    ``heat_factor`` is heat_scale (S_p + 1.4)^0.8 / N, ``k_comb`` the combustion term's k and
    ``inv_p_ref`` 1 / MAP (``combustion_rise``); ``gross`` False gives the net release (one
    pass). ``model`` holds the analysis' constants (``combustion_analysis._MODEL``: c_p of air
    and of the products, R, the wall temperature); ``burned_offset`` is added to gamma - 1
    times the burned fraction (the burned gas's offset, ``combustion_analysis.burned_gamma_fit``).
    Fills ``q`` (cumulative release, J) and ``xb`` (burned fraction on ``keep`` samples);
    ``ws`` is a work space of 9 rows of at least ``p.size`` (no allocation: rows 0, 1, 3, 7, 8
    keep T, the work terms, the products fraction, the release per step and the burned
    fraction per step of the last pass, for :func:`tail_fit`). Returns (start index, end
    index, total release J).
    ``hohenberg_v`` is the grid's Hohenberg factor times (V_m 1e5)^-0.4: Hohenberg's
    p^0.8 T^-0.4 through the ideal gas, T = p V / (m R), is p^0.4 (V / (m R))^-0.4; p^0.4 is
    the running product of :func:`pow04_step`.

    The loops without a carried dependence (divisions, square roots) are separate from the
    sequential ones (running sums and products), so that the compiler vectorises them.
    """
    mr04 = mass_r ** 0.4
    inv_mr = 1.0 / mass_r
    n = p.size - 1
    a2, a1, a0 = model[0], model[1], model[2]
    d2, d1, d0 = model[3] - a2, model[4] - a1, model[5] - a0
    r_gas, t_wall = model[6], model[7]
    t = ws[0, :n]
    work = ws[1, :n]
    base = ws[2, :n]
    f = ws[3, :n]
    mid = ws[4, :n]
    rise = ws[5, :n]
    step04 = ws[6, :n]
    dq = ws[7, :n]
    xbm = ws[8, :n]
    for i in range(n):
        pm = (p[i + 1] + p[i]) * 0.5
        mid[i] = pm
        t[i] = pm * vm5[i] * inv_mr
        pdv = pm * dv5[i]
        work[i] = pdv + vm5[i] * (p[i + 1] - p[i])
        base[i] = pdv
        f[i] = 0.0
        xbm[i] = 0.0
    if gross:
        for i in range(n):
            mot = (pm_mot[i + 1] + pm_mot[i]) * 0.5
            rise[i] = max(mid[i] - mot, 0.0) / math.sqrt(mot * inv_p_ref) * inv_p_ref
        step04[0] = math.nan
        for i in range(1, n):
            step04[i] = pow04_step(mid[i], mid[i - 1])
        y = math.nan  # mid^0.4, a running product where the steps are small
        for i in range(n):
            s = step04[i]
            y = y * s if s == s and y == y else math.exp(0.4 * math.log(mid[i]))
            step04[i] = y
        c = mr04 * heat_factor
        for i in range(n):
            wall = step04[i] * hohenberg_v[i] * c * (t[i] - t_wall)
            base[i] += wall * (1.0 + k_comb * rise[i])
        for i in range(n):
            if not (mid[i] > 1e-3 and t[i] > 50.0):  # the reference's bounds on p and T
                pw = max(mid[i], 1e-3)
                tw = max(t[i], 50.0)
                wall = math.exp(0.8 * math.log(pw) - 0.4 * math.log(tw)) * hohenberg[i] \
                    * heat_factor * (tw - t_wall)
                base[i] = mid[i] * dv5[i] + wall * (1.0 + k_comb * rise[i])
    passes = 2 if gross else 1
    j0 = j_end = 0
    total = 0.0
    for k in range(passes):
        for i in range(n):
            ti = t[i]
            # work / (gamma - 1), gamma - 1 = R / (c_p - R) + offset: one division
            cp = (a2 * ti + a1) * ti + a0 + f[i] * ((d2 * ti + d1) * ti + d0) - r_gas
            dq[i] = work[i] * cp / (r_gas + (gamma_offset + burned_offset * xbm[i]) * cp) \
                + base[i]
        q[0] = 0.0
        acc = 0.0
        for i in range(n):
            acc += dq[i]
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
        if total > 0.0:
            inv = 1.0 / total
            for i in range(j0):
                xb[i] = 0.0
            for i in range(j0, j_end):
                xb[i] = (q[i] - q[j0]) * inv
        else:
            for i in range(j_end):
                xb[i] = 0.0
        for i in range(j_end, keep):
            xb[i] = 1.0
        if k == passes - 1:
            break  # f and xbm stay those of this pass
        inv_lam = 1.0 / lam
        for i in range(keep - 1):
            xbm[i] = 0.5 * (xb[i + 1] + xb[i])
        for i in range(keep - 1, n):
            xbm[i] = 1.0
        for i in range(n):
            f[i] = min(xbm[i] * inv_lam, 1.0)
    return j0, j_end, total


def tail_fit(theta, ws, model, gamma_offset, burned_offset, theta_start, keep, min_samples):
    """Return the burned gas's gamma offset that makes the gross release flat after combustion.

    One Gauss-Newton step from ``burned_offset`` on the cumulative release of the steps from
    ``theta_start`` (CAD aTDC) to the end of the ``keep`` samples, less its mean (a flat, not
    a zero, release): d(dQ)/d(delta) = -W / (gamma - 1)^2 per step (W the work terms, gamma - 1
    with its burned-fraction share of delta), as ``combustion_analysis.burned_gamma_fit``.
    ``ws`` are :func:`release`'s rows after its last pass. Returns the offset; NaN with fewer
    than ``min_samples`` steps.
    """
    a2, a1, a0 = model[0], model[1], model[2]
    d2, d1, d0 = model[3] - a2, model[4] - a1, model[5] - a0
    r_gas = model[6]
    t, work, f, dq, xbm = ws[0], ws[1], ws[3], ws[7], ws[8]
    cnt = 0
    acc_r = acc_s = 0.0
    sr = ss = srs = sss = 0.0
    for i in range(keep - 1):
        if 0.5 * (theta[i] + theta[i + 1]) < theta_start:
            continue
        ti = t[i]
        cp = (a2 * ti + a1) * ti + a0 + f[i] * ((d2 * ti + d1) * ti + d0) - r_gas
        g = r_gas / cp + gamma_offset + burned_offset * xbm[i]
        acc_r += dq[i]
        acc_s -= work[i] / (g * g)
        cnt += 1
        sr += acc_r
        ss += acc_s
        srs += acc_r * acc_s
        sss += acc_s * acc_s
    if cnt < min_samples:
        return math.nan
    cov = srs - sr * ss / cnt
    var = sss - ss * ss / cnt
    if not var > 0.0:
        return math.nan
    return burned_offset - cov / var


def pow04_step(x, x_prev):
    """Return (x / x_prev)^0.4 for x within 4 % of x_prev > 0, else NaN (no pow call).

    r^0.4 = exp(u), u = 0.4 ln r, ln r = 2 atanh(z), z = (x - x_prev) / (x + x_prev),
    |z| < 0.02, |u| < 0.016, by their series to z^9 and u^6 (relative error under 1e-16 a step;
    consecutive mid-step pressures of a filtered trace; their running product drifts by about
    1e-13 over a cycle).
    """
    z = (x - x_prev) / (x + x_prev)
    z2 = z * z
    u = 0.8 * z * (1.0 + z2 * (1.0 / 3.0 + z2 * (0.2 + z2 * (1.0 / 7.0 + z2 * (1.0 / 9.0)))))
    r = 1.0 + u * (1.0 + u * (0.5 + u * (1.0 / 6.0 + u * (
        1.0 / 24.0 + u * (1.0 / 120.0 + u * (1.0 / 720.0))))))
    ok = (x_prev > 0.0) & (z > -0.02) & (z < 0.02)  # no branch: the loop vectorises
    return r if ok else math.nan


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


def crossings(theta, xb, levels, out, run):
    """Return how often the burned fraction crosses 0.5; fill ``out`` with the burn angles.

    ``out[k]``: the first angle at which the running maximum of ``xb`` reaches ``levels[k]``
    (``numpy.interp``'s rule, NaN outside), as ``combustion_analysis.crossing_angles``;
    ``run`` (at least ``xb.size``) receives the running maximum.
    """
    n = xb.size
    count = 0
    for i in range(1, n):
        if (xb[i] >= 0.5) != (xb[i - 1] >= 0.5):
            count += 1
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


def analyse(p_raw, table, rows, ints, gf, model, ws, curves, t_est, p_map, speed, lam,
            heat_factor, k_comb, fired, gross, manifold, full_scale, min_release, burned_offset,
            tail_margin, tail_min):
    """One cycle of ``combustion_analysis.analyse_cycle`` (methods gross and net), compiled.

    ``table`` holds the grid's arrays as rows (``rows`` gives their indices, in the order of
    ``AnalysisGrid``'s ``_TABLE_ROWS``), ``ints`` its indices (comp start, peg length, hr start,
    hr stop, filter width, keep, hr start in comp, manifold samples, index span) and ``gf`` its
    floats (log V ratio of the pegging window, gamma offset, manifold shape, dV total,
    displacement, step, V_IVC). ``model`` holds the analysis' constants (``_MODEL``). ``ws`` is the
    grid's work space (14 rows), ``curves`` (2, keep) receives the burned fraction and the
    cumulative release.

    ``burned_offset`` is the burned gas's gamma offset, ``tail_margin`` and ``tail_min`` the
    window of its fit (:func:`tail_fit`, gross only, from CA90 + ``tail_margin``).

    Returns (status, values): status 0 analysed, 1 samples not finite, 2 flatline, 3 saturated,
    4 implausible compression, 5 motored (not analysed further), 6 misfire, 7 not one 0.5
    crossing; values (top, bottom, at_top, offset, K, n, imep, p_max, theta_p_max, dp_max,
    ringing, q_total, ca10, ca50, ca90, crossings, burned gamma fit).
    """
    nan = math.nan
    vals = np.full(17, nan)
    top, bottom, at_top, dot_pv = trace_stats(p_raw, table[rows[0]])
    vals[0], vals[1], vals[2] = top, bottom, at_top
    if not (math.isfinite(top) and math.isfinite(bottom)):
        return 1, vals
    if top - bottom < model[10]:
        return 2, vals
    if top >= full_scale or at_top > 3:
        return 3, vals
    comp_start, peg_len, hr_start, hr_stop, width, keep, in_comp, n_man, span = (
        ints[0], ints[1], ints[2], ints[3], ints[4], ints[5], ints[6], ints[7], ints[8])
    n_comp = hr_stop - comp_start
    p_mot = ws[0, :n_comp]
    off, k_poly, n = peg_fit(p_raw, comp_start, peg_len, table[rows[1], :n_comp],
                             table[rows[2], :n_comp - 1], t_est, model[0], model[1], model[2],
                             gf[1], model[6], span, gf[0], p_mot, ws[3])
    if manifold:
        s = 0.0
        for i in range(n_man):
            s += p_raw[i]
        off = s / n_man - p_map * gf[2]
        n = polytropic_index(p_raw, comp_start, peg_len, span, off, gf[0])
    vals[3], vals[4], vals[5] = off, k_poly, n
    m = hr_stop - hr_start
    p = ws[1, :m]
    smooth(p_raw, hr_start, hr_stop, width, off, p)
    low, i_max, dp_top, pv_max = window_stats(p, keep, table[rows[3], :keep])
    if not (low > 0.0 and k_poly > 0.0 and model[8] <= n <= model[9]):  # NaN fails too
        return 4, vals
    theta = table[rows[4], :keep]
    vals[6] = (dot_pv - off * gf[3]) / gf[4]
    vals[7] = p[i_max]
    vals[8] = theta[i_max]
    vals[9] = dp_top / gf[5]
    # ringing intensity (Eng 2002) with T_max from the ideal gas at the trapped mass of IVC
    t_max = pv_max * t_est / (p_map * gf[6])
    dpdt = max(vals[9], 0.0) * 1e5 * 6.0 * speed
    c = math.sqrt(model[11] * model[12] * t_max) if t_max >= 0.0 else nan
    vals[10] = (model[13] * dpdt) ** 2 / (2.0 * model[11] * vals[7] * 1e5) * c * 1e-6
    if not fired:
        return 5, vals
    mass_r = p_map * 1e5 * gf[6] / t_est
    q = ws[2, :m]
    xb = curves[0]
    j0, j_end, total = release(p, p_mot[in_comp:in_comp + m], table[rows[5], :m - 1],
                               table[rows[6], :m - 1], table[rows[7], :m - 1], heat_factor,
                               k_comb, 1.0 / p_map, mass_r, lam, keep, model, gf[1],
                               burned_offset, gross, q, xb, table[rows[8], :m - 1], ws[4:13])
    vals[11] = total
    if total < min_release:
        return 6, vals
    angles = ws[13, :3]
    count = crossings(theta, xb, model[14:17], angles, ws[3, :keep])
    vals[15] = count
    if count != 1:
        return 7, vals
    vals[12], vals[13], vals[14] = angles[0], angles[1], angles[2]
    if gross:
        vals[16] = tail_fit(theta, ws[4:13], model, gf[1], burned_offset, angles[2] + tail_margin,
                            keep, tail_min)
    heat = curves[1]
    for i in range(keep):
        heat[i] = q[i] - q[j0]
    return 0, vals


def fired_cr(p_raw, lo, hi, width, offset, vm5, dv5, hohenberg, heat_factor, mass_r, model,
             gamma_offset, clearance, displacement, ws):
    """``combustion_analysis.fired_compression_ratio`` on samples [lo, hi), compiled.

    ``vm5``, ``dv5``, ``hohenberg`` are the grid's rows on the steps of [lo, hi), ``heat_factor``
    heat_scale (S_p + 1.4)^0.8 / N; ``ws`` a work space of at least hi - lo. Returns the
    compression ratio, NaN when not finite.
    """
    m = hi - lo
    p = ws[:m]
    smooth(p_raw, lo, hi, width, offset, p)
    a2, a1, a0, r_gas, t_wall = model[0], model[1], model[2], model[6], model[7]
    q = sens = 0.0
    qs = ss = 0.0
    for i in range(m - 1):
        pm = (p[i + 1] + p[i]) * 0.5
        ti = pm * vm5[i] * (1.0 / mass_r)
        pdv = pm * dv5[i]
        dp = p[i + 1] - p[i]
        gm1 = r_gas / ((a2 * ti + a1) * ti + a0 - r_gas) + gamma_offset
        pw = max(pm, 1e-3)
        tw = max(ti, 50.0)
        wall = math.exp(0.8 * math.log(pw) - 0.4 * math.log(tw)) * hohenberg[i] * heat_factor \
            * (tw - t_wall)
        q += (pdv + vm5[i] * dp) / gm1 + pdv + wall
        sens += dp * 1e5 / gm1
        qs += q * sens
        ss += sens * sens
    if not ss > 0.0:
        return math.nan
    vc = clearance - qs / ss
    cr = 1.0 + displacement / vc if vc > 0.0 else math.nan
    return cr if math.isfinite(cr) else math.nan


_KERNELS = ("pow04_step", "polytropic_index", "peg_fit", "smooth", "release", "tail_fit",
            "trace_stats", "window_stats", "crossings", "analyse", "fired_cr")
"""The functions above that numba compiles on first use."""

ENTRY_POINTS = ("analyse", "fired_cr", "peg_fit", "smooth")
"""The kernels called from Python (the others are called from these: compiled into them, and
loaded with them from numba's cache)."""


@functools.lru_cache(maxsize=None)
def kernels():
    """Return the compiled kernels as a dict (name: dispatcher), or None for the numpy path.

    None when ``DUALFUEL_ANALYZER_KERNEL=numpy`` or numba cannot be imported. The module's
    functions are replaced by their dispatchers (so that :func:`analyse` calls the compiled
    ones), compiled on first call and cached on disk.
    """
    if os.environ.get(KERNEL_ENV, "numba").strip().lower() == "numpy":
        return None
    try:
        from numba import njit
    except Exception:  # not installed, or a numba/numpy/llvmlite mismatch
        return None
    names = globals()
    for name in _KERNELS:
        if not hasattr(names[name], "py_func"):
            names[name] = njit(cache=True, error_model="numpy", fastmath={"contract", "arcp"},
                               inline="always" if name == "pow04_step" else "never")(names[name])
    return {name: names[name] for name in _KERNELS}
