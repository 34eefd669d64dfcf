"""Plots of one simulation result, in the style of the paper's figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import COLORS, clip_spikes, figure, legend_right, save


def _period_axis(result):
    ts = result.timeseries
    t = ts["time"].values
    return (t - t[0]) * 1e3


def plot_dynamics(result, path: str | Path | None = None):
    """Fig. 6: displacement z - z0 over the steady window (top) and the four forces (bottom)."""
    ts = result.timeseries
    tm = _period_axis(result)
    fig, (ax1, ax2) = figure(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.plot(tm, ts["deflection"].values * 1e3, color=COLORS["z"])
    ax1.set_ylabel("displacement z - z0 [mm]")
    f = result.design.drive.frequency
    ax1.set_title(f"{result.design.name}: flap dynamics at f = {f:g} Hz (cf. paper Fig. 6)")
    forces = {}
    for key, label in (("F_m", "F_m magnetic"), ("F_e", "F_e elastic"), ("F_f", "F_f fluidic"), ("F_c", "F_c contact")):
        forces[label] = ts[key].values * 1e3
        ax2.plot(tm, forces[label], color=COLORS[key], label=label)
    ax2.set_ylabel("force [mN]")
    ax2.set_xlabel("time in the steady period [ms]")
    clip_spikes(ax2, tm, forces, unit="mN", xunit="ms")  # the contact impulse must not squash the other forces
    legend_right(ax2)
    if path is not None:
        return save(fig, path)
    return fig


def plot_torque(result, path: str | Path | None = None):
    """Figs. 7 and 8: MR torque with the flap frozen and moving, and the absorbed power."""
    ts = result.timeseries
    tm = _period_axis(result)
    fig, (ax1, ax2) = figure(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.plot(tm, ts["T_frozen"].values * 1e3, color="0.5", ls="--", label="flap frozen (Fig. 7)")
    ax1.plot(tm, ts["T_paper"].values * 1e3, color=COLORS["model"], label="flap moving, eq. (10) (Fig. 8)")
    ax1.plot(tm, ts["T_complete"].values * 1e3, color=COLORS["paper"], lw=1.0, label="flap moving, with dipole couples")
    ax1.set_ylabel("MR torque [mN m]")
    legend_right(ax1)
    ax2.plot(tm, ts["P_abs"].values * 1e3, color=COLORS["model"])
    ax2.set_ylabel("absorbed power [mW]")
    ax2.set_xlabel("time in the steady period [ms]")
    if path is not None:
        return save(fig, path)
    return fig
