"""Scalar outputs and time series of a steady run (Sec. III-C): thrust, torque,
absorbed power and energy, beats per minute, amplitude, penetration.

Averages come from the running integrals of the state over whole steady cycles,
so they are as accurate as the integration; peaks come from the samples.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from ..physics import model as m
from .steady import PeriodicRun, count_beats

#: name -> (unit, description) of every scalar output; the name carries the SI unit.
SCALARS = {
    "frequency_Hz": ("Hz", "spindle frequency f"),
    "thrust_per_flap_N": ("N", "mean propulsive thrust of one flap, eq. (9), positive along -x"),
    "thrust_total_N": ("N", "mean thrust of all flaps (n_flaps x per flap; no flap-flap interaction)"),
    "energy_per_revolution_per_flap_J": ("J", "energy absorbed by the spindle per revolution for one flap, eqs. (10, 12)"),
    "energy_per_revolution_robot_J": ("J", "the same for the robot: Heaviside of eq. (12) applied to the summed torque of all flaps"),
    "mean_absorbed_power_per_flap_W": ("W", "mean absorbed power, one flap"),
    "peak_absorbed_power_per_flap_W": ("W", "peak absorbed power, one flap"),
    "peak_torque_moving_Nm": ("N*m", "peak MR (resisting) torque, flap moving, eq. (10)"),
    "mean_torque_moving_Nm": ("N*m", "mean MR torque (paper's eq. 10), flap moving; negative resists"),
    "peak_torque_complete_Nm": ("N*m", "peak resisting torque including the couples on the rotor dipoles"),
    "motor_work_per_revolution_per_flap_J": ("J", "net motor work per revolution with the complete torque (= flap dissipation)"),
    "motor_work_per_revolution_paper_torque_per_flap_J": ("J", "net motor work per revolution with the paper's torque (10)"),
    "flap_dissipation_per_revolution_J": ("J", "energy dissipated by fluid and contact per revolution, one flap"),
    "magnetic_work_per_revolution_J": ("J", "work of F_m on the flap per revolution"),
    "contact_dissipation_per_revolution_J": ("J", "energy dissipated by the contact damper per revolution"),
    "peak_torque_frozen_Nm": ("N*m", "peak MR torque with the flap frozen at rest (Fig. 7)"),
    "energy_per_revolution_frozen_per_flap_J": ("J", "absorbed energy per revolution, flap frozen"),
    "peak_absorbed_power_frozen_W": ("W", "peak absorbed power, flap frozen"),
    "beats_per_minute": ("1/min", "wall contacts per minute, counted as the paper counts beats"),
    "amplitude_m": ("m", "peak-to-peak excursion of the flap magnet z"),
    "max_deflection_m": ("m", "largest deflection z - z0 at the magnet"),
    "tip_amplitude_m": ("m", "peak-to-peak tip displacement"),
    "max_penetration_m": ("m", "deepest excursion below the wall z0 during the run"),
    "contact_damping_Ns_per_m": ("N*s/m", "contact damping C_c used"),
    "initial_phase_rad": ("rad", "rotor angle of the approaching magnet at t = 0"),
    "periods_to_steady_state": ("1", "flapping periods integrated before the steady cycle was found"),
    "cycle_periods": ("1", "periods tau_m per steady cycle"),
    "tau_m_s": ("s", "flapping period 1/(N_m f)"),
    "tau_p_s": ("s", "beam time l/sqrt(E/rho)"),
    "reynolds_estimate": ("1", "the paper's Reynolds estimate"),
    "energy_per_revolution_frozen_robot_J": ("J", "absorbed energy per revolution, every flap frozen, Heaviside on the summed torque"),
}


def frozen_outputs(p: np.ndarray, n: int = 3600):
    """Torque with the flap frozen at z0 over one revolution (Fig. 7).

    Returns (phi, T_paper, T_complete, energy per revolution [J], peak torque [N m], peak
    power [W]): the curves on ``n`` points for plotting, the scalars from
    :func:`magswim.physics.model.frozen_summary` (root-bracketed Gauss-Legendre quadrature).
    """
    phi = (np.arange(n) + 0.5) * (2 * math.pi / n)
    res = m.frozen_torque_series(phi, p)
    energy, peak, ppeak = m.frozen_summary(p)
    return phi, res[:, 1], res[:, 2], float(energy), float(peak), float(ppeak)


def _robot_energy(design, run: PeriodicRun, t_paper: np.ndarray, e_flap_rev: float) -> float:
    """Energy per revolution absorbed by the robot: flaps at angles 2 pi j / n_flaps see the
    flap-0 torque delayed by j/(n_flaps f); the Heaviside acts on the sum."""
    nf = design.body.n_flaps
    f = design.drive.frequency
    T = run.window_end - run.window_start
    shifts = np.array([j / (nf * f) for j in range(nf)])
    cyc = run.cycle * run.tau_m
    frac = shifts / cyc
    if np.allclose(frac, np.round(frac), atol=1e-12):
        return nf * e_flap_rev  # every flap sees the same torque at the same time: exact
    ts = run.sample_t[:-1] - run.window_start
    total = np.zeros_like(ts)
    for s in shifts:
        total += np.interp((ts - s) % T, ts, t_paper[:-1], period=T)
    omega = design.derived.omega
    dt = ts[1] - ts[0]
    e = np.maximum(-total * omega, 0.0).sum() * dt
    return float(e / T / f)


def compute_outputs(design, run: PeriodicRun, contact_damping: float):
    """Scalars (dict, SI, names as in SCALARS) and the time series (xarray.Dataset)."""
    p = run.p
    d = design.derived
    f = design.drive.frequency
    z0 = p[m.P_Z0]
    t = run.sample_t
    zz = run.sample_zzd
    out = m.outputs_series(t, zz[:, 0].copy(), zz[:, 1].copy(), p)
    T = run.window_end - run.window_start
    dy = run.y_end - run.y_start
    rev = 1.0 / f
    per_rev = rev / T
    phi_f, tf_p, tf_c, e_frozen, peak_frozen, ppeak_frozen = frozen_outputs(p)
    col = {name: out[:, i] for i, name in enumerate(m.OUT_NAMES)}
    e_flap_rev = dy[6] * per_rev
    beats = count_beats(run.events, z0, d.beat_threshold, run.window_start, run.window_end)
    zmin, zmax = run.zmin_win, run.zmax_win
    tip = col["tip_displacement"]
    sc = {
        "frequency_Hz": f,
        "thrust_per_flap_N": d.virtual_mass * dy[5] / T,
        "thrust_total_N": design.body.n_flaps * d.virtual_mass * dy[5] / T,
        "energy_per_revolution_per_flap_J": e_flap_rev,
        "energy_per_revolution_robot_J": _robot_energy(design, run, col["T_paper"], e_flap_rev),
        "mean_absorbed_power_per_flap_W": dy[6] / T,
        "peak_absorbed_power_per_flap_W": float(col["P_abs"].max()),
        "peak_torque_moving_Nm": float(max(0.0, -col["T_paper"].min())),
        "mean_torque_moving_Nm": -dy[8] / (d.omega * T),
        "peak_torque_complete_Nm": float(max(0.0, -col["T_complete"].min())),
        "motor_work_per_revolution_per_flap_J": dy[7] * per_rev,
        "motor_work_per_revolution_paper_torque_per_flap_J": dy[8] * per_rev,
        "flap_dissipation_per_revolution_J": (dy[3] + dy[4]) * per_rev,
        "magnetic_work_per_revolution_J": dy[2] * per_rev,
        "contact_dissipation_per_revolution_J": dy[4] * per_rev,
        "peak_torque_frozen_Nm": peak_frozen,
        "energy_per_revolution_frozen_per_flap_J": e_frozen,
        "peak_absorbed_power_frozen_W": ppeak_frozen,
        "beats_per_minute": 60.0 * beats / T,
        "amplitude_m": zmax - zmin,
        "max_deflection_m": zmax - z0,
        "tip_amplitude_m": float(tip.max() - tip.min()),
        "max_penetration_m": max(0.0, z0 - run.zmin_run),
        "contact_damping_Ns_per_m": contact_damping,
        "initial_phase_rad": float(p[m.P_PHI0]),
        "periods_to_steady_state": run.periods,
        "cycle_periods": run.cycle,
        "tau_m_s": d.tau_m,
        "tau_p_s": d.tau_p,
        "reynolds_estimate": d.reynolds,
        "energy_per_revolution_frozen_robot_J": float(m.frozen_robot_energy(p, design.body.n_flaps, e_frozen)),
    }
    units = {
        "z": "m", "zdot": "m/s", "F_m": "N", "F_e": "N", "F_f": "N", "F_c": "N", "T_paper": "N*m", "T_complete": "N*m",
        "U": "J", "deflection": "m", "tip_displacement": "m", "tip_velocity": "m/s", "tip_slope": "1",
        "thrust_integrand": "m^2/s^2", "P_abs": "W", "chi": "1", "phase": "rad", "T_frozen": "N*m",
    }
    desc = {
        "z": "flap-magnet position from the rotor axis", "zdot": "flap-magnet velocity", "F_m": "magnetic force, eq. (4)",
        "F_e": "elastic force k_b (z - z0), eq. (5) (enters eq. 2 with a minus sign)", "F_f": "fluid force, eq. (7)",
        "F_c": "contact force, eq. (8)", "T_paper": "MR torque, x-component of eq. (10)",
        "T_complete": "torque on the rotor including the dipole couples", "U": "magnetic energy",
        "deflection": "z - z0", "tip_displacement": "tip displacement zeta_T", "tip_velocity": "tip velocity",
        "tip_slope": "tan(theta_T)", "thrust_integrand": "bracket of eq. (9)", "P_abs": "absorbed power, eq. (12), positive",
        "chi": "contact indicator of eq. (8)", "phase": "rotor angle of magnet 0", "T_frozen": "MR torque with the flap frozen at z0",
    }
    data = {"z": zz[:, 0], "zdot": zz[:, 1], **{k: v for k, v in col.items()}}
    ds = xr.Dataset(
        {k: ("time", np.asarray(v, float), {"units": units[k], "long_name": desc[k]}) for k, v in data.items()},
        coords={"time": ("time", t, {"units": "s", "long_name": "time since start"})},
    )
    ds = ds.assign_coords(angle=("angle", phi_f, {"units": "rad", "long_name": "rotor angle, flap frozen"}))
    ds["T_frozen_revolution"] = ("angle", tf_p, {"units": "N*m", "long_name": "MR torque over one revolution, flap frozen (Fig. 7)"})
    ds["T_frozen_complete_revolution"] = ("angle", tf_c, {"units": "N*m", "long_name": "complete torque, flap frozen"})
    return sc, ds
