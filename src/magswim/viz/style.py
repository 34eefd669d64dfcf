"""One consistent, publication-style look for every magswim figure.

Layout helpers keep legends and notes off the data: :func:`legend_right` (beside an
axes), :func:`legend_below` (under the lowest axes' x label), :func:`footnote` (under
everything), :func:`clip_spikes` (a y range set by the bulk of the curves, a narrow
spike drawn off scale with its peak labelled) and :func:`plain_log_ticks`
("2", "5", "10" on log axes instead of "2x10^0").
"""

from __future__ import annotations

import sys

import matplotlib

if "ipykernel" not in sys.modules:  # headless by default (servers, CI); a notebook keeps its inline backend
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import LogFormatterSciNotation  # noqa: E402

COLORS = {"F_m": "#1f77b4", "F_e": "#d62728", "F_f": "#2ca02c", "F_c": "#9467bd", "model": "#1f77b4",
          "paper": "#d62728", "exp": "#000000", "z": "#1f77b4"}

RC = {
    "figure.dpi": 110, "savefig.dpi": 200, "font.size": 10, "axes.labelsize": 10, "axes.titlesize": 11,
    "legend.fontsize": 9, "axes.grid": True, "grid.alpha": 0.3, "axes.spines.top": False,
    "axes.spines.right": False, "lines.linewidth": 1.6,
}

LEGEND_FONTSIZE = 7.5
PAD_PT = 6.0  # gap between stacked blocks (axes, legend, footnote), points


def figure(*args, **kwargs):
    with plt.rc_context(RC):
        return plt.subplots(*args, **kwargs)


def save(fig, path):
    with plt.rc_context(RC):
        fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- layout
def _renderer(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _bottom(fig, artists) -> float:
    """Lowest edge (figure fraction) of ``artists`` as drawn, tick labels and x labels included."""
    r = _renderer(fig)
    y = min(a.get_tightbbox(r).y0 for a in artists)
    return fig.transFigure.inverted().transform((0.0, y))[1]


def _top(fig, artists) -> float:
    """Highest edge (figure fraction) of ``artists`` as drawn, their titles included."""
    r = _renderer(fig)
    y = max(a.get_tightbbox(r).y1 for a in artists)
    return fig.transFigure.inverted().transform((0.0, y))[1]


def title_above(fig, text: str, **kwargs):
    """The figure's title (``fig.suptitle``) above everything drawn so far, the axes' own titles
    included (a fixed position overlaps two-line panel titles)."""
    y = _top(fig, fig.axes) + _pad(fig)
    return fig.suptitle(text, y=y, va="bottom", **kwargs)


def _pad(fig, pt=PAD_PT) -> float:
    return pt / 72.0 / fig.get_figheight()


def legend_right(ax, **kwargs):
    """The legend of ``ax`` beside it, outside the axes (top-aligned, no frame)."""
    kwargs.setdefault("fontsize", LEGEND_FONTSIZE)
    kwargs.setdefault("frameon", False)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


def legend_below(ax, handles=None, labels=None, ncol=1, **kwargs):
    """The legend of ``ax`` under the figure's lowest axes, clear of its tick labels and x label.

    The legend belongs to ``ax`` (``ax.get_legend()``) but is anchored in figure coordinates,
    centred on ``ax``; its entries are ``ax``'s unless ``handles``/``labels`` are given.
    """
    fig = ax.figure
    y = _bottom(fig, fig.axes) - _pad(fig)
    box = ax.get_position()
    kwargs.setdefault("fontsize", LEGEND_FONTSIZE)
    kwargs.setdefault("frameon", False)
    args = () if handles is None else (handles, labels)
    return ax.legend(*args, loc="upper center", bbox_to_anchor=((box.x0 + box.x1) / 2, y), bbox_transform=fig.transFigure,
                     borderaxespad=0.0, ncol=ncol, **kwargs)


def footnote(fig, text: str, **kwargs):
    """Small grey text under everything drawn so far (axes, their labels and legends)."""
    if not text:
        return None
    y = _bottom(fig, fig.axes + fig.legends) - _pad(fig)
    kwargs = {"ha": "left", "va": "top", "fontsize": 7.5, "color": "0.25", **kwargs}
    return fig.text(0.01, y, text, **kwargs)


def clip_spikes(ax, x, series: dict, ratio: float = 1.6, unit: str = "", xunit: str = "", fmt: str = ".3g"):
    """Set the y range of ``ax`` by the bulk of ``series`` ({label: values}), not by a narrow spike.

    Each series' bulk is its 2nd-98th percentile; when all the values span more than ``ratio``
    times the bulk of all series, the y range is the extent of the points within a quarter of
    that bulk span of it (padded 6 %), and every series with points beyond it gets its peak
    marked on the axes edge and labelled with its value above the axes ("F_c peak 266 mN at
    43.6 ms, off scale"). Returns the labelled peaks as ``[(label, x, y)]`` (empty when
    nothing is clipped; the y range is then left to autoscale).
    """
    x = np.asarray(x, float)
    vals = {k: np.asarray(v, float) for k, v in series.items()}
    allv = np.concatenate([v[np.isfinite(v)] for v in vals.values()])
    if allv.size == 0:
        return []
    core_lo = min(np.nanpercentile(v, 2) for v in vals.values())
    core_hi = max(np.nanpercentile(v, 98) for v in vals.values())
    span = core_hi - core_lo
    if not span > 0 or allv.max() - allv.min() <= ratio * span:
        return []
    near = allv[(allv >= core_lo - 0.25 * span) & (allv <= core_hi + 0.25 * span)]
    lo, hi = float(near.min()), float(near.max())
    m = 0.06 * (hi - lo)
    lo, hi = lo - m, hi + m
    ax.set_ylim(lo, hi)
    peaks = []
    for label, v in vals.items():
        off = np.isfinite(v) & ((v > hi) | (v < lo))
        if not off.any():
            continue
        i = int(np.nanargmax(np.where(off, np.abs(v - (lo + hi) / 2), -np.inf)))
        peaks.append((label, float(x[i]), float(v[i])))
    texts = []
    for label, xp, yp in peaks:
        top = yp > hi
        edge = hi if top else lo
        color = next((ln.get_color() for ln in ax.get_lines() if ln.get_label() == label), "0.2")
        ax.plot([xp], [edge], marker="^" if top else "v", ms=6, color=color, clip_on=False, zorder=5)
        word = "peak" if top else "minimum"
        texts.append(f"{label} {word} {yp:{fmt}}{' ' + unit if unit else ''} at {xp:{fmt}}{' ' + xunit if xunit else ''}, "
                     "off scale")
    if texts:
        ax.annotate("; ".join(texts), xy=(1.0, 1.0), xycoords="axes fraction", xytext=(0, 3), textcoords="offset points",
                    ha="right", va="bottom", fontsize=LEGEND_FONTSIZE, color="0.2")
    return peaks


# --------------------------------------------------------------------------- log axes
def _plain(x: float) -> str:
    return f"{x:.6g}"


class PlainLogFormatter(LogFormatterSciNotation):
    """Log-axis tick labels as plain numbers ("0.01", "2", "20"), labelling the same ticks
    matplotlib's default log formatter would label."""

    def __call__(self, x, pos=None):
        s = super().__call__(x, pos)
        return self.fix_minus(_plain(x)) if s else ""


def plain_log_ticks(*axes):
    """Plain-number tick labels on every log-scaled axis of ``axes`` (call after the last plot)."""
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_formatter(PlainLogFormatter(labelOnlyBase=False))
                axis.set_minor_formatter(PlainLogFormatter(labelOnlyBase=False))
