"""Figures of a sweep (PNG, matplotlib Agg).

Metric distributions per variant and controller; errors against each perturbation.
"""

from __future__ import annotations

import math
from pathlib import Path

from dualfuel_ros.sim.figures import _save, plt

DISTRIBUTION_METRICS = (("abs_steady_state_error", "|steady-state error|, CAD"),
                        ("error_sd", "CA50 error SD, CAD"), ("overshoot", "overshoot, CAD"),
                        ("settling_cycles", "settling, cycles"))
MAX_SCATTER_KEYS = 12


def _finite(values):
    return [v for v in values if v is not None and math.isfinite(v)]


def distributions(rows, variants, controllers, path) -> Path:
    """Box plots of each metric per variant, one box per controller."""
    width_in = min(16.0, max(6.0, 0.5 * len(variants) * len(controllers) + 2))
    fig, axes = plt.subplots(len(DISTRIBUTION_METRICS), 1, dpi=110, figsize=(width_in, 11))
    width = 0.8 / len(controllers)
    for ax, (metric, label) in zip(axes, DISTRIBUTION_METRICS):
        for j, ctrl in enumerate(controllers):
            data = [_finite(r[metric] for r in rows
                            if r["variant"] == v and r["controller"] == ctrl) or [math.nan]
                    for v in variants]
            pos = [i + (j - (len(controllers) - 1) / 2) * width for i in range(len(variants))]
            bp = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True,
                            showfliers=True, flierprops={"markersize": 2})
            for box in bp["boxes"]:
                box.set_facecolor(f"C{j}")
                box.set_alpha(0.6)
            ax.plot([], [], color=f"C{j}", lw=6, alpha=0.6, label=ctrl)
        ax.set_xticks(range(len(variants)))
        ax.set_xticklabels(variants, rotation=30, ha="right", fontsize=7)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title("distribution over scenarios and operating conditions", fontsize=9)
    return _save(fig, path)


def against_perturbations(rows, keys, controllers, path) -> Path:
    """Steady-state error against the drawn value of each perturbation, per controller."""
    n = len(keys)
    cols = min(3, n)
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(nrows, cols, dpi=110, figsize=(4.2 * cols, 3.2 * nrows),
                             squeeze=False)
    for ax, key in zip(axes.flat, keys):
        for j, ctrl in enumerate(controllers):
            sel = [r for r in rows if r["controller"] == ctrl]
            ax.scatter([r.get(key, 0.0) for r in sel], [r["steady_state_error"] for r in sel],
                       s=4, alpha=0.4, color=f"C{j}", label=ctrl)
        ax.set_xlabel(key.removeprefix("pert."), fontsize=8)
        ax.set_ylabel("steady-state error, CAD", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7, markerscale=3)
    return _save(fig, path)


def figures(rows, sweep, folder) -> list[Path]:
    """Every figure of the sweep into ``folder``."""
    ok = [r for r in rows if not r.get("error")]
    if not ok:
        return []
    folder = Path(folder)
    variants = [v.name for v in sweep.variants if any(r["variant"] == v.name for r in ok)]
    out = [distributions(ok, variants, list(sweep.controllers), folder / "distributions.png")]
    keys = [f"pert.{k}" for k in sweep.perturbation_keys()]
    varying = [k for k in keys if len({r.get(k, 0.0) for r in ok}) > 1
               and not k.endswith("seed")][:MAX_SCATTER_KEYS]
    inputs = [k for k in ok[0] if k.startswith("in.") and len({r[k] for r in ok}) > 1]
    if varying or inputs:
        keys = varying + inputs[:max(0, MAX_SCATTER_KEYS - len(varying))]
        out.append(against_perturbations(ok, keys, list(sweep.controllers),
                                         folder / "error_vs_perturbation.png"))
    return out
