"""Plots of the sensitivity and uncertainty studies (:mod:`magswim.studies.sensitivity`,
:mod:`magswim.studies.uncertainty`). Each takes the study's Dataset and a path, writes a PNG and
returns the path (the figure when ``path`` is None)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .style import COLORS, figure, footnote, legend_below, save, title_above

#: display unit, scale from SI and a short label of the outputs the studies report most
DISPLAY = {
    "thrust_total_N": ("mN", 1e3, "thrust, all flaps"),
    "thrust_per_flap_N": ("mN", 1e3, "thrust, one flap"),
    "energy_per_revolution_robot_J": ("mJ", 1e3, "energy / revolution, robot"),
    "energy_per_revolution_per_flap_J": ("mJ", 1e3, "energy / revolution, one flap"),
    "beats_per_minute": ("1/min", 1.0, "beats per minute"),
    "speed_m_per_s": ("mm/s", 1e3, "swimming speed"),
    "endurance_s": ("min", 1 / 60, "endurance"),
    "amplitude_m": ("mm", 1e3, "flap-magnet amplitude"),
}


def display(name: str, unit: str = "") -> tuple[str, float, str]:
    """(display unit, factor from SI, label) of an output."""
    return DISPLAY.get(name, (unit, 1.0, name))


def _done(fig, path):
    return save(fig, path) if path is not None else fig


def plot_sobol(ds, path: str | Path | None = None, *, title: str | None = None):
    """One panel per output: horizontal bars of S1 and ST per field, with their confidence
    intervals; fields in the same order in every panel (largest total index over all outputs
    first); assumption fields marked '(a)'."""
    outputs = [str(o) for o in ds["output"].values]
    fields = [str(f) for f in ds["field"].values]
    st = np.nan_to_num(ds["ST"].values, nan=0.0)
    order = np.argsort(-st.max(axis=0), kind="stable")
    src = [str(s) for s in ds["source"].values] if "source" in ds.coords else [""] * len(fields)
    labels = [fields[i] + (" (a)" if src[i] in ("assumption", "not given") else "") for i in order]
    no = len(outputs)
    ncol = min(no, 4)
    nrow = math.ceil(no / ncol)
    fig, axes = figure(nrow, ncol, figsize=(3.0 * ncol + 2.2, 0.28 * len(fields) * nrow + 1.6 * nrow), sharey=True,
                       squeeze=False)
    y = np.arange(len(fields))
    h = 0.38
    for k, o in enumerate(outputs):
        ax = axes[k // ncol][k % ncol]
        sub = ds.sel(output=o)
        s1, s1c = sub["S1"].values[order], sub["S1_conf"].values[order]
        stt, stc = sub["ST"].values[order], sub["ST_conf"].values[order]
        unit, fac, lab = display(o, str(sub["output_units"].values))
        ax.barh(y - h / 2, s1, h, xerr=s1c, color=COLORS["model"], ecolor="0.35", capsize=2, label="first order S1")
        ax.barh(y + h / 2, stt, h, xerr=stc, color="#ff7f0e", ecolor="0.35", capsize=2, label="total ST")
        ax.axvline(0, color="0.4", lw=0.8)
        ax.set_xlim(-0.1, 1.05)
        nom = float(sub["nominal_value"].values) if "nominal_value" in sub else math.nan
        head = lab + (f"\nnominal {nom * fac:.4g} {unit}" if math.isfinite(nom) else "")
        ax.set_title(head, fontsize=9)
        ax.set_xlabel("Sobol' index")
        reason = str(sub["reason"].values)
        if not bool(sub["reported"].values):
            ax.text(0.5, 0.5, "not reported:\n" + reason, transform=ax.transAxes, ha="center", va="center", fontsize=7,
                    wrap=True, bbox={"fc": "white", "ec": "0.6"})
        elif bool(sub["constant"].values):
            ax.text(0.5, 0.5, "constant over the box\n(every index 0)", transform=ax.transAxes, ha="center",
                    va="center", fontsize=8, bbox={"fc": "white", "ec": "0.6"})
    for k in range(no, nrow * ncol):
        fig.delaxes(axes[k // ncol][k % ncol])
    for r in range(nrow):
        axes[r][0].set_yticks(y)
        axes[r][0].set_yticklabels(labels, fontsize=8)
        axes[r][0].invert_yaxis()
    if title is None:
        title = (f"{ds.attrs.get('design_name', 'design')} at {ds.attrs.get('frequency_Hz', float('nan')):g} Hz: "
                 f"Sobol' indices, N = {ds.attrs.get('n_base_samples')} ({ds.attrs.get('n_points')} solves)")
    title_above(fig, title, fontsize=10)
    handles, names = axes[0][0].get_legend_handles_labels()
    legend_below(axes[-1][0], handles, names, ncol=2)
    conf = ds.attrs.get("conf_level", 0.95)
    footnote(fig, f"bars: {conf:.0%} bootstrap confidence intervals. (a): an assumption the paper does not state "
                  "(or a value it does not give). "
                  "Each field uniform over its range (docs/sensitivity.md).")
    return _done(fig, path)


def plot_uncertainty(ds, path: str | Path | None = None, *, title: str | None = None):
    """One panel per output: histogram of the Monte Carlo draws, the nominal, the Monte Carlo
    interval (shaded) and the first-order interval (bar above)."""
    outputs = [str(o) for o in ds["output"].values]
    no = len(outputs)
    ncol = min(no, 2)
    nrow = math.ceil(no / ncol)
    fig, axes = figure(nrow, ncol, figsize=(4.8 * ncol, 3.2 * nrow), squeeze=False)
    fig.subplots_adjust(hspace=0.6, wspace=0.3)
    level = float(ds.attrs.get("level", 0.95))
    for k, o in enumerate(outputs):
        ax = axes[k // ncol][k % ncol]
        sub = ds.sel(output=o)
        unit, fac, lab = display(o, str(sub["output_units"].values))
        if not bool(sub["reported"].values):
            ax.text(0.5, 0.5, "not reported:\n" + str(sub["reason"].values), transform=ax.transAxes, ha="center",
                    va="center", fontsize=7, bbox={"fc": "white", "ec": "0.6"})
            ax.set_title(lab, fontsize=9)
            continue
        v = sub["value"].values * fac
        v = v[np.isfinite(v)]
        nom, lo, hi = (float(sub[n].values) * fac for n in ("nominal_value", "lo", "hi"))
        llo, lhi = (float(sub[n].values) * fac for n in ("linear_lo", "linear_hi"))
        span = max(hi - lo, lhi - llo, 1e-12 * max(abs(nom), 1e-300))
        if np.ptp(v) > 0:
            ax.hist(v, bins=min(40, max(8, v.size // 12)), color=COLORS["model"], alpha=0.45, label="Monte Carlo draws")
        ax.axvspan(lo, hi, color=COLORS["model"], alpha=0.15, lw=0, label=f"Monte Carlo {level:.0%}")
        ax.axvline(nom, color="k", lw=1.4, label="nominal")
        top = ax.get_ylim()[1]
        if math.isfinite(llo):
            ax.errorbar([nom], [top * 1.06], xerr=[[nom - llo], [lhi - nom]], fmt="none", ecolor=COLORS["paper"],
                        capsize=4, lw=1.6, label=f"first order {level:.0%}")
        ax.set_ylim(0, top * 1.15)
        left = min(lo, llo if math.isfinite(llo) else lo, float(v.min()) if v.size else lo)
        right = max(hi, lhi if math.isfinite(lhi) else hi, float(v.max()) if v.size else hi)
        ax.set_xlim(left - 0.08 * span, right + 0.08 * span)
        ax.set_xlabel(f"{lab} [{unit}]")
        ax.set_ylabel("draws")
        ax.set_title(f"{lab}: {nom:.4g} [{lo:.4g}, {hi:.4g}] {unit}", fontsize=9)
    for k in range(no, nrow * ncol):
        fig.delaxes(axes[k // ncol][k % ncol])
    if title is None:
        inputs = ", ".join(str(i) for i in ds["input"].values)
        title = (f"{ds.attrs.get('design_name', 'design')} at {ds.attrs.get('frequency_Hz', float('nan')):g} Hz: "
                 f"uncertainty from {inputs} ({ds.attrs.get('n_draws')} draws, {ds.attrs.get('distribution')})")
    title_above(fig, title, fontsize=10)
    first = next((a for row in axes for a in row if a.get_legend_handles_labels()[0]), axes[0][0])
    handles, names = first.get_legend_handles_labels()
    legend_below(axes[-1][0], handles, names, ncol=4)
    return _done(fig, path)


__all__ = ["plot_sobol", "plot_uncertainty"]
