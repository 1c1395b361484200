"""PNG figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, path) -> Path:
    """Lay out, write the PNG (creating its folder) and free the figure."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def parity(actual, predicted, name: str, path, subtitle: str = "", axis_names=None) -> Path:
    """Fig. 4-style parity plot: model vs engine with +-1 CAD dashed lines.

    ``axis_names``: (x, y) axis labels instead of "<name> from the virtual engine/predicted".
    """
    actual, predicted = np.asarray(actual), np.asarray(predicted)
    err = predicted - actual
    lo = float(min(actual.min(), predicted.min())) - 1.0
    hi = float(max(actual.max(), predicted.max())) + 1.0
    fig, ax = plt.subplots(figsize=(5.2, 5.0), dpi=120)
    ax.scatter(actual, predicted, s=6, alpha=0.6, color="tab:green", label=f"{len(actual)} points")
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
    for off in (-1.0, 1.0):
        ax.plot([lo, hi], [lo + off, hi + off], "b--", lw=0.8, label="±1 CAD" if off > 0 else None)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    x_name, y_name = axis_names or (f"{name} from the virtual engine", f"{name} predicted")
    ax.set_xlabel(f"{x_name} (CAD aTDC)")
    ax.set_ylabel(f"{y_name} (CAD aTDC)")
    ax.set_title(f"{name}: error SD {np.std(err):.3f} CAD, "
                 f"max {np.max(np.abs(err)):.3f} CAD\n{subtitle}", fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def controller_color(controller: str) -> str | None:
    """Return the colour of ``controller``'s curves: its registry colour (None: the next one)."""
    from dualfuel_ros.control import registry
    if controller not in registry.names():
        return None
    return registry.get(controller).color or None



def case_figure(case, traces: dict, path) -> Path:
    """Fig. 7 style: CA50 of each controller and the reference on top, the SOI below."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8.0, 6.0), dpi=120, sharex=True,
                                   gridspec_kw={"height_ratios": [2, 1]})
    ref_drawn = False
    for controller, tr in traces.items():
        t = tr["time"]
        if not ref_drawn:
            ax1.step(t, tr["ca50_ref"], where="post", color="tab:red", lw=1.2,
                     label="reference CA50")
            ref_drawn = True
        ax1.plot(t, tr["ca50"], ".-", ms=3, lw=0.8, color=controller_color(controller),
                 label=f"CA50, {controller}")
        ax2.plot(t, tr["soi"], ".-", ms=3, lw=0.8, color=controller_color(controller),
                 label=f"SOI, {controller}")
    for at in case.change_times():
        for ax in (ax1, ax2):
            ax.axvline(at, color="0.6", lw=0.6, ls=":")
    ax1.set_ylabel("CA50 (CAD aTDC)")
    ax1.set_title(case.description, fontsize=9)
    ax1.legend(fontsize=8, loc="lower right")
    ax1.grid(alpha=0.3)
    ax2.set_ylabel("SOI (CAD aTDC)")
    ax2.set_xlabel("time (s)")
    ax2.legend(fontsize=8, loc="lower right")
    ax2.grid(alpha=0.3)
    return _save(fig, path)


def noise_figure(case, traces: dict, path) -> Path:
    """Plot Fig. 8: actual and measured CA50 with sensor noise, one panel per controller.

    ``traces`` maps a controller's name to its run's traces.
    """
    fig, axes = plt.subplots(len(traces), 1, figsize=(8.0, 2.6 * len(traces) + 0.6), dpi=120,
                             sharex=True, squeeze=False)
    for ax, (controller, tr) in zip(axes[:, 0], traces.items()):
        t = tr["time"]
        fired = np.isfinite(tr["ca50"]) & (t >= 1.0)
        sd = float(np.std((tr["ca50"] - tr["ca50_ref"])[fired])) if fired.any() else float("nan")
        ax.step(t, tr["ca50_ref"], where="post", color="tab:red", lw=1.2, label="reference CA50")
        ax.plot(t, tr["ca50_measured"], "x", ms=4, color="0.5", label="measured CA50 (with noise)")
        ax.plot(t, tr["ca50"], ".-", ms=3, lw=0.8, color=controller_color(controller),
                label=f"actual CA50, {controller} (error SD {sd:.3f} CAD from 1 s)")
        ax.set_ylabel("CA50 (CAD aTDC)")
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(case.description, fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    return _save(fig, path)


def tradeoff_figure(points: list[dict], chosen_drift: float, path, step_label: str,
                    target_sd: float, target_settling: int) -> Path:
    """Plot the combined filter's trade-off: noise-test error SD against settling cycles.

    One point per drift setting, one line per operating-point gain rho; settling is counted
    after the step case's ramp.
    """
    fig, ax = plt.subplots(figsize=(7.0, 4.6), dpi=120)
    rhos = sorted({p["model_change_gain"] for p in points}, reverse=True)
    settled = [p["settling_after_ramp"] for p in points if p["settling_after_ramp"] is not None]
    worst = max(settled + [target_settling]) + 3
    for rho, color in zip(rhos, ("tab:purple", "tab:gray", "tab:olive")):
        pts = [p for p in points if p["model_change_gain"] == rho]
        xs = [p["settling_after_ramp"] if p["settling_after_ramp"] is not None else worst
              for p in pts]
        ax.plot(xs, [p["error_sd"] for p in pts], "o-", color=color,
                label=f"rho = {rho:g}"
                + (" (the design)" if rho == rhos[0] else " (plain Kalman)"))
        for p, x in zip(pts, xs):
            ax.annotate(f"K={p['gain']:.2f}", (x, p["error_sd"]), textcoords="offset points",
                        xytext=(4, 3), fontsize=6, color=color)
            if rho == rhos[0] and abs(p["drift_sd"] - chosen_drift) < 1e-12:
                ax.plot([x], [p["error_sd"]], "s", ms=12, mfc="none", mec="tab:red",
                        label=f"default (drift_sd {chosen_drift:g} CAD)")
    ax.axhline(target_sd, color="tab:red", lw=0.8, ls=":", label=f"target SD {target_sd:g} CAD")
    ax.axvline(target_settling, color="tab:orange", lw=0.8, ls=":",
               label=f"target {target_settling} cycles")
    ax.axvline(worst, color="0.7", lw=0.6)
    ax.text(worst, ax.get_ylim()[1], " not settled", fontsize=7, va="top", color="0.4")
    ax.set_xlabel(f"settling cycles, {step_label}")
    ax.set_ylabel("noise test: SD of the actual CA50 error (CAD)")
    ax.set_title("Combined controller: noise rejection against settling (drift_sd swept)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def cylinder_figure(case, traces: dict, path) -> Path:
    """Plot an N-cylinder run: each cylinder's CA50 and the spread.

    One panel per controller with every cylinder's CA50 and the reference; below, the CA50
    spread (max - min over the cylinders) of every cycle.
    """
    names = list(traces)
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(8.0, 2.6 * len(names) + 2.4), dpi=120,
                             sharex=True)
    cmap = plt.get_cmap("tab10")
    for ax, controller in zip(axes, names):
        tr = traces[controller]
        t = tr["time"]
        ax.step(t, tr["ca50_ref"], where="post", color="k", lw=1.0, ls="--", label="reference")
        for c, cyl in sorted(tr["cylinders"].items()):
            ax.plot(t, cyl["ca50"], "-", lw=0.8, color=cmap(c - 1), label=f"cyl {c}")
        ax.set_ylabel("CA50 (CAD aTDC)")
        ax.set_title(f"{controller}", fontsize=9)
        ax.legend(fontsize=7, ncol=7, loc="lower right")
        ax.grid(alpha=0.3)
    ax = axes[-1]
    for controller in names:
        tr = traces[controller]
        ax.semilogy(tr["time"], np.maximum(tr["ca50_spread"], 1e-3), ".-", ms=2, lw=0.8,
                    color=controller_color(controller), label=controller)
    ax.axhline(0.2, color="tab:red", lw=0.8, ls=":", label="0.2 CAD")
    for at in case.change_times():
        for a in axes:
            a.axvline(at, color="0.6", lw=0.6, ls=":")
    ax.set_ylabel("CA50 spread (CAD)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3, which="both")
    axes[0].set_title(f"{case.description}\n{names[0]}", fontsize=9)
    return _save(fig, path)


def analysis_figure(example: dict, path) -> Path:
    """Draw one analysed cycle: the traces on top, heat release and burned fraction below.

    ``example`` is :func:`dualfuel_ros.studies.analyzer.example_cycle`'s result.
    """
    r = example["analysis"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8.0, 6.5), dpi=120, sharex=True)
    theta = example["theta"]
    ax1.plot(theta, example["measured"], color="0.6", lw=0.8,
             label="measured (sensor, encoder angles)")
    ax1.plot(theta, example["pegged"], color="tab:blue", lw=1.0,
             label=f"pegged ({r.offset:+.3f} bar), TDC-corrected "
                   f"({example['tdc_offset']:+.3f} CAD)")
    ax1.set_ylabel("cylinder pressure (bar)")
    ax1.set_xlim(-40.0, 100.0)
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    ax1.set_title(f"cycle {example['cycle']}: CA50 analysed {r.ca50:.2f}, true "
                  f"{example['ca50_true']:.2f} CAD aTDC; IMEP {r.imep:.2f} bar, p_max "
                  f"{r.p_max:.1f} bar at {r.theta_p_max:.1f} CAD",
                  fontsize=9)
    ax2.plot(r.theta, r.heat_release / 1e3, color="tab:red", lw=2.5, alpha=0.5,
             label="cumulative gross heat release (kJ)")
    ax2.set_ylabel("heat release (kJ)")
    ax3 = ax2.twinx()
    ax3.plot(r.theta, r.burned_fraction, color="tab:green", lw=1.0, label="burned fraction")
    for level, angle in ((0.1, r.ca10), (0.5, r.ca50), (0.9, r.ca90)):
        ax3.plot([angle], [level], "ko", ms=4)
    ax3.axvline(example["ca50_true"], color="k", ls=":", lw=0.8, label="true CA50")
    ax3.set_ylabel("burned fraction (-)")
    ax2.set_xlabel("crank angle (CAD aTDC)")
    lines = ax2.get_legend_handles_labels()
    more = ax3.get_legend_handles_labels()
    ax2.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="center right")
    ax2.grid(alpha=0.3)
    return _save(fig, path)
