"""Plots of the paper's model figures from :mod:`magswim.studies.figures` data.

``write_figures(all_figures(), "out/")`` writes ``figNN.png`` and ``figNN.csv`` for each.
Reference marks (values the paper states in its text) are drawn in black/grey
with their source in the legend or a footnote; model curves in colour.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

from .style import COLORS, clip_spikes, figure, footnote, legend_below, legend_right, save

MS, MN, MNM, MW, MM = 1e3, 1e3, 1e3, 1e3, 1e3  # SI -> ms, mN, mN m, mW, mm


def _footnote(fig, fd, skip=()):
    lines = []
    for r in fd.references:
        if r.label in skip:
            continue
        lines.append(f"{r.label} [{r.source}]")
    lines += fd.notes
    if lines:
        footnote(fig, "\n".join(textwrap.fill(s, 110) for s in lines))


def _t(fd):
    return fd.data["time"].values * MS


def plot_fig06(fd, path=None):
    ds = fd.data
    fig, (ax1, ax2) = figure(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.plot(_t(fd), ds["displacement"].values * MM, color=COLORS["z"], label="model, z - z0 at the magnet")
    ax1.set_ylabel("displacement z - z0 [mm]")
    ax1.set_title(f"Fig. 6: {fd.title}")
    legend_right(ax1)
    forces = {}
    for key, label in (("F_m", "F_m magnetic"), ("F_e", "F_e elastic"), ("F_f", "F_f fluidic"), ("F_c", "F_c contact")):
        forces[label] = ds[key].values * MN
        ax2.plot(_t(fd), forces[label], color=COLORS[key], label=label)
    ax2.set_ylabel("force [mN]")
    ax2.set_xlabel("time in the steady period [ms]")
    clip_spikes(ax2, _t(fd), forces, unit="mN", xunit="ms")  # the contact impulse must not squash the other forces
    legend_right(ax2)
    _footnote(fig, fd)
    return _out(fig, path)


def plot_fig07(fd, path=None):
    ds = fd.data
    fig, ax = figure(1, 1, figsize=(6.4, 3.8))
    ax.plot(_t(fd), ds["torque_frozen"].values * MNM, color=COLORS["model"], label="model, eq. (10), flap frozen at z0")
    for r in fd.references:
        if r.y is not None:
            ax.axhline(r.y * MNM, color=COLORS["exp"], ls=":", lw=1.2, label=f"{r.label} [{r.source}]")
    ax.set_xlabel("time in the flapping period [ms]")
    ax.set_ylabel("MR torque [mN m]")
    ax.set_title(f"Fig. 7: {fd.title}, f = {fd.data.attrs['frequency_Hz']:g} Hz")
    legend_below(ax)
    _footnote(fig, fd, skip=[r.label for r in fd.references if r.y is not None])
    return _out(fig, path)


def plot_fig08(fd, path=None):
    ds = fd.data
    fig, (ax1, ax2) = figure(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.plot(_t(fd), ds["torque"].values * MNM, color=COLORS["model"], label="model, eq. (10)")
    ax1.plot(_t(fd), ds["torque_complete"].values * MNM, color=COLORS["paper"], lw=1.0, ls="--",
             label="model, with the dipole couples")
    ax1.set_ylabel("MR torque [mN m]")
    ax1.set_title(f"Fig. 8: {fd.title}, f = {ds.attrs['frequency_Hz']:g} Hz")
    legend_right(ax1)
    p = ds["absorbed_power"].values * MW
    ax2.plot(_t(fd), p, color=COLORS["model"], label="model, eq. (12), one flap")
    ax2.axhline(ds.attrs["mean_absorbed_power_per_flap_W"] * MW, color=COLORS["model"], ls="--", lw=1.0,
                label="model, mean over the period")
    drawn = []
    for r in fd.references:
        if r.y is not None:
            ax2.axhline(r.y * MW, color=COLORS["exp"], ls=":", lw=1.4, label=textwrap.fill(f"{r.label} [{r.source}]", 32))
            drawn.append(r.label)
    ax2.set_ylabel("absorbed power [mW]")
    ax2.set_xlabel("time in the steady period [ms]")
    legend_right(ax2)
    _footnote(fig, fd, skip=drawn)
    return _out(fig, path)


def plot_fig10(fd, path=None):
    ds = fd.data
    f = ds["frequency"].values
    fig, ax = figure(1, 1, figsize=(6.4, 4.2))
    ax.plot(f, ds["one_beat_per_magnet"].values, color="0.45", ls="--", lw=1.2, label="60 N_m f (one beat per magnet)")
    ax.plot(f, ds["beats_per_minute"].values, color=COLORS["model"], marker="o", ms=4, label="model (magswim)")
    shades = ("#bbbbbb", "#e0b0b0", "#b0c4e0")
    for r, c in zip([r for r in fd.references if r.x_range], shades):
        ax.axvspan(*r.x_range, color=c, alpha=0.35, lw=0, label=textwrap.fill(f"{r.label} [{r.source}]", 50))
    ax.set_xlabel("spindle frequency f [Hz]")
    ax.set_ylabel("beats per minute [1/min]")
    ax.set_title(f"Fig. 10: {fd.title}")
    legend_below(ax, ncol=2)
    _footnote(fig, fd, skip=[r.label for r in fd.references if r.x_range])
    return _out(fig, path)


def plot_fig12(fd, path=None):
    ds = fd.data
    f = ds["frequency"].values
    tt = ds["thrust_total"].values * MN
    fig, ax = figure(1, 1, figsize=(6.4, 4.2))
    band = next((r for r in fd.references if r.y_range), None)
    if band is not None:
        ax.fill_between(f, tt + band.y_range[0] * MN, tt + band.y_range[1] * MN, color="0.8", alpha=0.6, lw=0,
                        label=textwrap.fill(f"model +/- {band.y_range[1] * MN:g} mN: {band.label} [{band.source}]", 55))
    ax.plot(f, tt, color=COLORS["model"], marker="o", ms=4, label=f"model, {ds['thrust_total'].attrs['long_name']}")
    ax.plot(f, ds["thrust_per_flap"].values * MN, color=COLORS["model"], ls="--", marker=".", label="model, one flap")
    ax.set_xlabel("spindle frequency f [Hz]")
    ax.set_ylabel("mean thrust [mN]")
    ax.set_title(f"Fig. 12: {fd.title}")
    legend_below(ax, ncol=2)
    _footnote(fig, fd, skip=[band.label] if band else [])
    return _out(fig, path)


def plot_fig15(fd, path=None):
    ds = fd.data
    f = ds["frequency"].values
    fig, ax = figure(1, 1, figsize=(6.4, 4.2))
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.plot(f, ds["thrust_change"].values, color=COLORS["model"], marker="o", ms=4, label="model (magswim)")
    drawn = []
    for r in fd.references:
        if r.y is not None:
            ax.axhline(r.y, color=COLORS["exp"], ls=":", lw=1.4, label=textwrap.fill(f"{r.label} [{r.source}]", 55))
            drawn.append(r.label)
    ax.set_xlabel("spindle frequency f [Hz]")
    ax.set_ylabel("thrust change [%]")
    ax.set_title(f"Fig. 15: {fd.title}")
    legend_below(ax, ncol=2)
    _footnote(fig, fd, skip=drawn)
    return _out(fig, path)


PLOTTERS = {"fig06": plot_fig06, "fig07": plot_fig07, "fig08": plot_fig08, "fig10": plot_fig10,
            "fig12": plot_fig12, "fig15": plot_fig15}


def plot_figure(fd, path=None):
    """Plot one :class:`~magswim.studies.figures.FigureData`; returns the path (or the figure)."""
    return PLOTTERS[fd.name](fd, path)


def write_figures(figs: dict, out_dir: str | Path) -> dict[str, list[Path]]:
    """Write ``<name>.png`` and ``<name>.csv`` for every figure into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, fd in figs.items():
        png = plot_figure(fd, out / f"{name}.png")
        csv = fd.to_csv(out / f"{name}.csv")
        files[name] = [Path(png), csv]
    return files


def _out(fig, path):
    if path is not None:
        return save(fig, path)
    return fig

