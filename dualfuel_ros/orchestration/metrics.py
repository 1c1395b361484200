"""The metrics of docs/metrics.md, per controller and operating condition of a case.

With e(k) = CA50(k) - CA50_ref(k):
- steady-state error: min and max (and mean) of e over the last 1 s before the condition ends;
- settling cycles: cycles from the start of the condition (the first fired cycle, or the first
  cycle after a change begins) until e stays inside +-0.1 CAD of its final steady-state value
  (the mean of e over that last second);
- overshoot: the largest excursion of CA50 beyond the reference after the change, in the
  direction of approach (reference changes and the start), or either way (disturbances);
- transient extremes: min and max CA50 from the change until settling.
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
    settled = settle < int(np.argmax(window))  # settled before the steady-state window ends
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
