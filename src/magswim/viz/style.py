"""One consistent, publication-style look for every magswim figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # headless by default; safe in servers and CI
import matplotlib.pyplot as plt  # noqa: E402

COLORS = {"F_m": "#1f77b4", "F_e": "#d62728", "F_f": "#2ca02c", "F_c": "#9467bd", "model": "#1f77b4",
          "paper": "#d62728", "exp": "#000000", "z": "#1f77b4"}

RC = {
    "figure.dpi": 110, "savefig.dpi": 200, "font.size": 10, "axes.labelsize": 10, "axes.titlesize": 11,
    "legend.fontsize": 9, "axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False,
    "axes.spines.right": False, "lines.linewidth": 1.6,
}


def figure(*args, **kwargs):
    with plt.rc_context(RC):
        return plt.subplots(*args, **kwargs)


def save(fig, path):
    with plt.rc_context(RC):
        fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
