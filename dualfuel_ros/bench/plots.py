"""PNG figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def parity(actual, predicted, name: str, path, subtitle: str = "") -> Path:
    """Fig. 4-style parity plot: model vs engine with +-1 CAD dashed lines."""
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
    ax.set_xlabel(f"{name} from the virtual engine (CAD aTDC)")
    ax.set_ylabel(f"{name} predicted (CAD aTDC)")
    ax.set_title(f"{name}: error SD {np.std(err):.3f} CAD, max {np.max(np.abs(err)):.3f} CAD\n{subtitle}",
                 fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
