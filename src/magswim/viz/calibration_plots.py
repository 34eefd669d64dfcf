"""Plots of the calibration results (:mod:`magswim.studies.calibration`), one PNG per report.

Each function takes the result object and a path, writes the figure and returns
the path (or returns the figure when ``path`` is None). Axes are in mm and mN.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .style import COLORS, figure, legend_below, legend_right, plain_log_ticks, save


def _done(fig, path):
    if path is not None:
        return save(fig, path)
    return fig


def plot_dipole_fit(fit, path: str | Path | None = None):
    """Repulsion data and the eq. (11) fit (log-log, top) and the residuals (bottom)."""
    fig, (ax1, ax2) = figure(2, 1, figsize=(6.4, 6.0), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    lo, hi = fit.interval
    dmin_all = min(fit.distance.min(), fit.excluded_distance.min()) if fit.excluded_distance.size else fit.distance.min()
    xs = np.geomspace(dmin_all, fit.distance.max(), 200)
    K = fit.force_at(xs) / fit.moment**2
    ax1.fill_between(xs * 1e3, K * lo**2, K * hi**2, color=COLORS["model"], alpha=0.2, lw=0,
                     label=f"{int(round(fit.confidence * 100))}% interval")
    ax1.loglog(xs * 1e3, fit.force_at(xs), color=COLORS["model"], label=f"eq. (11), m~ = {fit.moment:.4g} A m$^2$")
    ax1.loglog(fit.distance * 1e3, fit.force, "o", ms=4, color=COLORS["exp"], label=f"data used ({fit.n_points})")
    if fit.excluded_distance.size:
        ax1.loglog(fit.excluded_distance * 1e3, fit.excluded_force, "o", ms=4, mfc="none", color="0.5",
                   label=f"left out, delta < {fit.min_distance * 1e3:g} mm")
    ax1.axvline(fit.min_distance * 1e3, color="0.6", ls=":", lw=1)
    ax1.set_ylabel("repulsion force [N]")
    ax1.set_title(f"dipole intensity from {Path(fit.source).name}")
    legend_right(ax1)
    if fit.weighting == "relative":
        ax2.semilogx(fit.distance * 1e3, fit.residuals * 100, "o", ms=4, color=COLORS["exp"])
        ax2.set_ylabel("residual [%]\n(F/F_fit - 1)")
    else:
        ax2.semilogx(fit.distance * 1e3, fit.residuals * 1e3, "o", ms=4, color=COLORS["exp"])
        ax2.set_ylabel("residual [mN]\n(F - F_fit)")
    ax2.axhline(0, color="0.4", lw=1)
    ax2.set_xlabel("centre distance delta [mm]")
    plain_log_ticks(ax1, ax2)
    return _done(fig, path)


def plot_drag_calibration(cal, path: str | Path | None = None):
    """Model amplitude at every C_d solved, the measured amplitude and the solution."""
    fig, ax = figure(1, 1, figsize=(6.4, 4.2))
    pts = sorted(cal.evaluations)
    cd = np.array([p[0] for p in pts])
    a = np.array([p[1] for p in pts])
    ax.semilogx(cd, a * 1e3, "o-", ms=4, color=COLORS["model"], label="model (periodic steady state)")
    ax.axhline(cal.measured_amplitude * 1e3, color=COLORS["exp"], ls="--", lw=1, label="measured")
    if cal.interval is not None:
        ax.axvspan(max(cal.interval[0], cd.min()), cal.interval[1], color=COLORS["paper"], alpha=0.15, lw=0,
                   label="C_d interval (1 sigma)")
    ax.axvline(cal.drag_coefficient, color=COLORS["paper"], lw=1.2, label=f"C_d = {cal.drag_coefficient:.4g}")
    ax.set_xlabel("fluid coefficient C_d")
    what = "flap-magnet" if cal.measured == "magnet" else "tip"
    ax.set_ylabel(f"{what} amplitude, peak-to-peak [mm]")
    ax.set_title(f"{cal.design_name}: C_d from the amplitude at {cal.frequency:g} Hz")
    plain_log_ticks(ax)
    legend_below(ax, ncol=2)
    return _done(fig, path)


def plot_stiffness_check(chk, path: str | Path | None = None):
    """Magnetic force and elastic force k_b d against the deflection (log force axis); they cross at the equilibrium."""
    fig, ax = figure(1, 1, figsize=(6.4, 4.2))
    keep = chk.curve_deflection > 0  # log axis: the elastic force is 0 at rest
    d = chk.curve_deflection[keep]
    tf = chk.tip_factor
    ax.set_yscale("log")
    ax.plot(d * tf * 1e3, chk.curve_force[keep] * 1e3, color=COLORS["F_m"], label=f"F_m, facing magnets ({chk.model} model)")
    ax.plot(d * tf * 1e3, chk.stiffness * d * 1e3, color=COLORS["F_e"], label="k_b d (beam model)")
    ax.plot(d * tf * 1e3, chk.effective_stiffness * d * 1e3, color=COLORS["F_e"], ls="--", lw=1,
            label="stiffness matching the measurement")
    ax.axvline(chk.predicted_deflection * 1e3, color=COLORS["model"], ls=":", label=f"predicted {chk.predicted_deflection * 1e3:.3g} mm")
    ax.axvline(chk.measured_deflection * 1e3, color=COLORS["exp"], ls="--", label=f"measured {chk.measured_deflection * 1e3:.3g} mm")
    ax.set_xlabel(f"static deflection at the {'flap magnet' if chk.at == 'magnet' else 'tip'} [mm]")
    ax.set_ylabel("force [mN]")
    ax.set_title(f"{chk.design_name}: stiffness check, predicted/measured = {chk.ratio:.3g}")
    plain_log_ticks(ax)
    legend_below(ax, ncol=2)
    return _done(fig, path)


def plot_body_drag(cal, path: str | Path | None = None):
    """Drag 1/2 rho C_D A v^2 against speed, with the model thrust and the measured speed."""
    fig, ax = figure(1, 1, figsize=(6.4, 4.2))
    v = np.linspace(0, 1.5 * cal.speed, 100)
    ax.plot(v * 1e3, 0.5 * cal.fluid_density * cal.drag_coefficient * cal.area * v**2 * 1e3, color=COLORS["model"],
            label=f"drag, C_D = {cal.drag_coefficient:.3g}")
    ax.axhline(cal.thrust * 1e3, color=COLORS["paper"], ls="--", label="model thrust")
    ax.axvline(cal.speed * 1e3, color=COLORS["exp"], ls=":", label="measured speed")
    ax.set_xlabel("swimming speed [mm/s]")
    ax.set_ylabel("force [mN]")
    ax.set_title(f"{cal.design_name}: body drag at {cal.frequency:g} Hz")
    legend_below(ax, ncol=3)
    return _done(fig, path)


def plot_magnet_table(table, path: str | Path | None = None):
    """The magpylib force table and the point-dipole force of the Br V/mu0 moments (log-log)."""
    from scipy.constants import mu_0

    fig, ax = figure(1, 1, figsize=(6.4, 4.4))
    d = table.distance
    ma, mb = table.dipole_moments
    ax.loglog(d * 1e3, table.force, "o", ms=3, color=COLORS["exp"], label="magpylib getFT (cuboids)")
    ax.loglog(d * 1e3, 6 * mu_0 / (4 * np.pi) * ma * mb / d**4, color=COLORS["model"], lw=1.2,
              label="point dipoles, m = Br V / mu0")
    ax.set_xlabel("centre distance [mm]")
    ax.set_ylabel("repulsion force [N]")
    ax.set_title("facing cuboid magnets: " + " x ".join(f"{s * 1e3:g}" for s in table.size) + f" mm, Br {table.remanence:g} T")
    plain_log_ticks(ax)
    legend_below(ax, ncol=2)
    return _done(fig, path)
