"""The metrics of docs/metrics.md, per controller and operating condition of a case.

With e(k) = CA50(k) - CA50_ref(k):
- steady-state error: min and max (and mean) of e over the last 1 s before the condition ends;
- settling cycles: cycles from the start of the condition (the first fired cycle, or the first
  cycle after a change begins) until e stays inside +-0.1 CAD of its final steady-state value
  (the mean of e over that last second);
- overshoot: the largest excursion of CA50 beyond the reference after the change, in the
  direction of approach (reference changes and the start), or either way (disturbances);
- transient extremes: min and max CA50 from the change until settling;
- CA50 error SD: standard deviation of e over the condition's fired cycles.
"""

from __future__ import annotations

import math

import numpy as np

SETTLING_BAND = 0.1
STEADY_WINDOW = 1.0


def condition_windows(time, fired, change_times, duration):
    """(start index, end index exclusive, t_end) of each operating condition."""
    idx_first = int(np.argmax(fired)) if np.any(fired) else len(time)
    bounds = [(idx_first, None)]
    for at in change_times:
        bounds.append((int(np.searchsorted(time, at + 1e-9, side="left")), None))
    out = []
    for i, (start, _) in enumerate(bounds):
        end = bounds[i + 1][0] if i + 1 < len(bounds) else len(time)
        t_end = change_times[i] if i < len(change_times) else duration
        out.append((start, end, t_end))
    return out


def _f(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def condition_metrics(time, ca50, ref, start, end, t_end, direction):
    """Compute the metrics of one operating condition, cycles ``start`` to ``end`` (exclusive).

    Parameters
    ----------
    time, ca50, ref : (K,) arrays
        Cycle times (s), CA50 and reference CA50 (CAD aTDC) of the whole run.
    start, end : int
        Index of the condition's first cycle and one past its last.
    t_end : float
        Time the condition ends (s); the steady-state window is the last
        :data:`STEADY_WINDOW` seconds before it.
    direction : float
        Sign of the approach to the reference (+1 or -1, for the start and reference changes),
        or 0 for a disturbance, where an excursion either way counts as overshoot.

    Returns
    -------
    dict
        ``start_time``, ``end_time`` (s), ``cycles``, ``steady_state_error`` (``min``, ``max``,
        ``mean`` of e in the steady-state window, CAD), ``settling_cycles`` (None if e does not
        stay within +-:data:`SETTLING_BAND` of its final value before that window begins),
        ``overshoot`` (CAD), ``transient_min`` and ``transient_max`` (CA50 until settling),
        ``max_abs_error`` and ``error_sd`` (CAD). Only ``cycles``, ``steady_state_error`` and
        ``settling_cycles`` (both None) when no finite cycle falls in the steady-state window.
    """
    t, y, r = time[start:end], ca50[start:end], ref[start:end]
    e = y - r
    ok = np.isfinite(e)
    window = ok & (t > t_end - STEADY_WINDOW - 1e-9)
    if not window.any():
        return {"cycles": int(end - start), "steady_state_error": None, "settling_cycles": None}
    ew = e[window]
    final = float(np.mean(ew))
    outside = np.nonzero(~ok | (np.abs(e - final) > SETTLING_BAND))[0]
    settle = 0 if outside.size == 0 else int(outside[-1] + 1)
    settled = settle < int(np.argmax(window))  # settled before the steady-state window begins
    transient = slice(0, max(settle, 1))
    et, yt = e[transient][ok[transient]], y[transient][ok[transient]]
    if direction == 0:
        peak = float(et[np.argmax(np.abs(et))]) if et.size else 0.0
        overshoot = abs(peak)
    else:
        peak = float(np.max(direction * e[ok])) if ok.any() else 0.0
        overshoot = max(0.0, peak)
    return {
        "start_time": float(t[0]), "end_time": float(t_end), "cycles": int(end - start),
        "steady_state_error": {"min": float(ew.min()), "max": float(ew.max()), "mean": final},
        "settling_cycles": settle if settled else None,
        "overshoot": overshoot,
        "transient_min": _f(float(yt.min())) if yt.size else None,
        "transient_max": _f(float(yt.max())) if yt.size else None,
        "max_abs_error": float(np.max(np.abs(e[ok]))) if ok.any() else None,
        "error_sd": float(np.std(e[ok])) if ok.any() else None,
    }


def run_metrics(time, ca50, ref, soi, fired, case) -> dict:
    """Metrics of one controller's run of ``case`` from per-cycle arrays."""
    time, ca50, ref = (np.asarray(a, dtype=float) for a in (time, ca50, ref))
    fired = np.asarray(fired, dtype=bool)
    windows = condition_windows(time, fired, case.change_times(), case.duration)
    conditions = []
    for i, (start, end, t_end) in enumerate(windows):
        if i == 0:
            y0 = ca50[start] if start < len(ca50) else math.nan
            direction = float(np.sign(ref[start] - y0)) if math.isfinite(y0) else 0.0
        else:
            prev_ref = ref[start - 1] if start > 0 else ref[start]
            final_ref = ref[end - 1] if end > start else prev_ref
            direction = float(np.sign(final_ref - prev_ref))
        conditions.append(condition_metrics(time, ca50, ref, start, end, t_end, direction))
    e = (ca50 - ref)[fired & np.isfinite(ca50)]
    return {"cycles": int(len(time)), "fired_cycles": int(fired.sum()), "conditions": conditions,
            "error_sd": float(np.std(e)) if e.size else None,
            "error_max": float(np.max(np.abs(e))) if e.size else None,
            "soi_min": float(np.nanmin(soi)), "soi_max": float(np.nanmax(soi))}


BALANCE_SPREAD = 0.2
"""CA50 spread (max - min over the cylinders), CAD, inside which an engine counts as balanced."""


def cylinder_metrics(time, ca50, imep, ref, fired, case) -> dict:
    """Engine-wide metrics of an N-cylinder run, per operating condition.

    Parameters
    ----------
    time, ref : (K,) arrays
        Cycle times (s) and the reference CA50 (CAD aTDC).
    ca50, imep : (N, K) arrays
        Each cylinder's CA50 (CAD aTDC) and IMEP (bar), row i = cylinder i + 1.
    fired : (K,) bool array
    case : Case

    Returns
    -------
    dict
        ``conditions``: per condition ``ca50_spread`` (max - min over the cylinders of their
        steady-state mean CA50, CAD), ``imep_spread_pct`` (max - min of the steady-state mean
        IMEPs, % of their mean), ``max_abs_error`` (largest |e| of any cylinder in the
        steady-state window), ``balanced_cycles`` (cycles from the start of the condition until
        every cylinder stays within +-:data:`SETTLING_BAND` of the reference and the spread
        within :data:`BALANCE_SPREAD` until the condition ends; None if never);
        ``spread``: the CA50 spread of every cycle (list, CAD).
    """
    time, ref = np.asarray(time, dtype=float), np.asarray(ref, dtype=float)
    ca50, imep = np.asarray(ca50, dtype=float), np.asarray(imep, dtype=float)
    fired = np.asarray(fired, dtype=bool)
    spread = np.ptp(ca50, axis=0)
    good = np.all(np.abs(ca50 - ref[None, :]) <= SETTLING_BAND, axis=0) \
        & (spread <= BALANCE_SPREAD)
    conditions = []
    for start, end, t_end in condition_windows(time, fired, case.change_times(), case.duration):
        t = time[start:end]
        window = (t > t_end - STEADY_WINDOW - 1e-9) \
            & np.all(np.isfinite(ca50[:, start:end]), axis=0)
        if not window.any():
            conditions.append({"ca50_spread": None, "imep_spread_pct": None, "max_abs_error": None,
                               "balanced_cycles": None})
            continue
        y = ca50[:, start:end][:, window]
        p = imep[:, start:end][:, window]
        means, imeps = y.mean(axis=1), p.mean(axis=1)
        bad = np.nonzero(~good[start:end])[0]
        balanced = 0 if bad.size == 0 else int(bad[-1] + 1)
        conditions.append({
            "ca50_spread": float(np.ptp(means)),
            "imep_spread_pct": float(100.0 * np.ptp(imeps) / np.mean(imeps)),
            "max_abs_error": float(np.max(np.abs(y - ref[start:end][window][None, :]))),
            "balanced_cycles": balanced if balanced < end - start else None,
            "steady_mean_ca50": [float(v) for v in means],
        })
    return {"conditions": conditions, "spread": [_f(v) for v in spread]}


def ramp_cycles(case, traces, condition_index):
    """Cycles of the ramp that begins condition ``condition_index`` (0 for the start or a step)."""
    if condition_index == 0:
        return 0
    ch = case.changes[condition_index - 1]
    t = traces["time"]
    inside = int(np.sum((t > ch.at + 1e-9) & (t < ch.at + ch.ramp - 1e-9)))
    return inside + (1 if ch.ramp > 0 else 0)
