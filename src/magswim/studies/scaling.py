"""Scaling the robot down (the paper's motive is the millimetre scale): every length times s.

:func:`scale_design` multiplies every length of a design by ``s`` (flap, magnets, rotor, body,
closest distance, contact band, reference stroke, ...), every mass and magnet moment by ``s^3``
(same materials and magnetisation), and keeps the materials, the fluid and the spindle frequency.
The motor is kept (``motor="kept"``: the same stall torque) or scaled (``motor="scaled"``: stall
torque times ``s^3``, a motor whose air-gap shear stress stays the same, torque = 2 sigma V_rotor).

:func:`scaling_study` solves the scaled designs at one frequency and returns an
``xarray.Dataset`` along ``scale``: the model's outputs (thrust, torque, energy, beats, ...), the
lumped parameters (k_b, m-bar, the natural and first-mode frequencies, the peak magnetic force on
the resting flap) and the model's validity indicators (Reynolds number, tau_p/tau_m, first mode
over the magnet-passing frequency, regime, the torque over the motor's stall torque).

What the geometry alone says (fixed frequency, dipoles at fixed ratios of the geometry):
F_m ~ mu0 m^2 / r^4 ~ s^2, k_b = 3 E I / lambda^3 ~ s, m-bar ~ s^3, so sqrt(k_b/m-bar) ~ 1/s;
the static deflection F_m/k_b ~ s is similar to the geometry; the inertia m-bar z'' ~ s^4 and the
drag C_d rho l w z'^2 ~ s^4 fall faster than the magnetic and elastic forces (~ s^2), so a small
flap is quasi-static; Re ~ s^2; the thrust m_v <zeta_T'^2> ~ s^4, torques and energies ~ s^3.
"""

from __future__ import annotations

import math
import warnings
from typing import Iterable, Sequence

import numpy as np
import xarray as xr

from ..design import Design
from ..errors import DesignError, MagswimWarning
from ..physics.parameters import RE_QUADRATIC, quadratic_drag_holds

#: the exponent of s for each unit of a design field (lengths ~ s; masses, magnet moments ~ s^3:
#: the same densities and magnetisation; moments of inertia ~ s^5; a numeric contact damping
#: C_c ~ m-bar v / delta_c ~ s^3 at a fixed frequency)
EXPONENTS = {"m": 1, "kg": 3, "A*m^2": 3, "kg*m^2": 5, "N*s/m": 3}

#: with motor="scaled": the motor's stall torque ~ s^3 (fixed air-gap shear stress)
MOTOR_EXPONENTS = {"N*m": 3}

#: fields kept whatever their unit: the battery (capacity, mass) is not part of the flap model; it
#: is kept so that battery life compares the same energy store
KEPT = ("drive.battery_mass", "drive.battery_capacity")

MOTORS = ("kept", "scaled")


def _check_scale(s) -> float:
    try:
        s = float(s)
    except (TypeError, ValueError):
        raise DesignError("scale", s, "a number > 0 (the factor on every length)") from None
    if not (math.isfinite(s) and s > 0):
        raise DesignError("scale", s, "a finite number > 0 (the factor on every length)")
    return s


def scale_design(design: Design, s: float, motor: str = "kept") -> Design:
    """``design`` with every length times ``s``, masses and magnet moments times ``s^3``; the
    motor's stall torque kept (``motor="kept"``) or times ``s^3`` (``"scaled"``). Materials, fluid,
    frequencies, counts and solver settings are kept. At ``s = 1`` the design itself."""
    s = _check_scale(s)
    if motor not in MOTORS:
        raise DesignError("motor", motor, "one of " + ", ".join(repr(m) for m in MOTORS))
    exps = dict(EXPONENTS, **(MOTOR_EXPONENTS if motor == "scaled" else {}))
    changes = {}
    for path, spec in Design.numeric_fields().items():
        e = exps.get(spec.unit)
        if e is None or path in KEPT:
            continue
        v = design.get(path)
        if v is None or isinstance(v, str):  # derived by default ('auto' or None): follows the others
            continue
        changes[path] = v * s**e
    if s == 1.0:
        return design
    return design.with_changes(changes, name=f"{design.name} x{s:g}")


def parse_scales(text: str) -> np.ndarray:
    """``"0.1:1:10"`` (start:stop:count, both ends included) or ``"0.25,0.5,1"``."""
    t = text.strip()
    try:
        if ":" in t:
            a, b, n = t.split(":")
            n = int(n)
            if n < 1:
                raise ValueError
            vals = np.linspace(float(a), float(b), n)
        else:
            vals = np.array([float(x) for x in t.split(",") if x.strip()])
    except ValueError:
        raise DesignError("--scales", text, "start:stop:count (e.g. 0.1:1:10) or a list (e.g. 0.25,0.5,1)") from None
    if vals.size == 0 or not np.all(np.isfinite(vals)) or np.any(vals <= 0):
        raise DesignError("--scales", text, "scale factors > 0 (e.g. 0.1:1:10)")
    return vals


def peak_magnetic_force(design: Design, n_phase: int = 2048) -> float:
    """The largest repulsion F_m [N] of the rotor on the flap magnet held at its rest position z0,
    over a turn of the rotor (the model's magnetic law, ``magnets.model``)."""
    from ..analysis.frozen import peak_push
    from ..physics import model as m

    return peak_push(m.pack_parameters(design, 0.0, 0.0), n_phase)


#: the modes of the Galerkin beam behind :func:`first_mode_with_magnet` (for the prototype four give
#: the first frequency within 1.2e-5 of sixteen's: docs/model.md, "The modal beam")
MODAL_MODES = 4


def first_mode_with_magnet(design: Design) -> float:
    """The first bending frequency [Hz] of the flap with its magnet as a point mass at lambda (the
    modal beam, :func:`magswim.analysis.modal.natural_frequencies`: 16.72 Hz for the prototype,
    against the bare beam's 25 Hz): the mode the magnet-passing frequency must stay below. The
    modal beam is the cantilever's; another ``flap.support`` gives the bare beam's first mode
    (``derived.first_mode_frequency``)."""
    if design.flap.support != "clamped-free":
        return float(design.derived.first_mode_frequency)
    from ..analysis.modal import natural_frequencies

    return float(natural_frequencies(design, MODAL_MODES)[0])


def lumped(design: Design) -> dict[str, float]:
    """The lumped parameters and the model's validity indicators of one design (SI)."""
    from ..analysis.pipeline import quasi_static

    d = design.derived
    passing = design.rotor.n_magnets * design.drive.frequency  # magnets passing the flap per second
    f1 = first_mode_with_magnet(design)
    return {
        "stiffness_N_per_m": d.stiffness,
        "equivalent_mass_kg": d.equivalent_mass,
        "natural_frequency_Hz": d.natural_frequency,
        "first_mode_frequency_Hz": f1,
        "bare_first_mode_frequency_Hz": d.first_mode_frequency,
        "peak_magnetic_force_N": peak_magnetic_force(design),
        "reynolds": d.reynolds,
        "tau_p_over_tau_m": d.tau_p / d.tau_m,
        "first_mode_over_passing": f1 / passing,
        "natural_over_passing": d.natural_frequency / passing,
        "quasi_static": float(quasi_static(design)),
    }


#: name -> (units, meaning) of the variables :func:`lumped` adds to the study
LUMPED = {
    "stiffness_N_per_m": ("N/m", "flap stiffness k_b"),
    "equivalent_mass_kg": ("kg", "equivalent mass m-bar"),
    "natural_frequency_Hz": ("Hz", "lumped natural frequency sqrt(k_b/m-bar)/2pi"),
    "first_mode_frequency_Hz": ("Hz", "first bending mode of the flap with its magnet (modal beam)"),
    "bare_first_mode_frequency_Hz": ("Hz", "first bending mode of the bare flap (no magnet)"),
    "peak_magnetic_force_N": ("N", "largest repulsion F_m on the flap magnet held at z0, over a turn"),
    "reynolds": ("1", "the paper's Reynolds estimate l_ref s_ref / (nu tau_m/2)"),
    "tau_p_over_tau_m": ("1", "beam time over the magnet-passing time (the lumped model needs << 1)"),
    "first_mode_over_passing": ("1", "first-mode frequency (flap with its magnet) over the magnet-passing frequency "
                                "N_m f (needs >> 1)"),
    "natural_over_passing": ("1", "lumped natural frequency over N_m f"),
    "quasi_static": ("1", "1 when the design is solved in the quasi-static regime"),
}


def scaling_study(design: Design, scales: Sequence[float] | Iterable[float] | None = None, frequency=None,
                  motor: str = "kept", n_workers: int | None = None) -> xr.Dataset:
    """Solve ``design`` scaled by each of ``scales`` (default 0.1 to 1 in 10 steps) at one spindle
    ``frequency`` (default the design's; Hz or a string with units), motor ``"kept"`` or
    ``"scaled"``. Returns a Dataset along ``scale``: every scalar output of the model
    (:data:`magswim.analysis.outputs.SCALARS`), ``status``/``message``, the lumped parameters and
    validity indicators (:data:`LUMPED`), ``torque_over_stall`` (peak moving torque of the robot's
    flaps over ``drive.stall_torque``) and ``drag_law_valid`` (Re >= :data:`RE_QUADRATIC`)."""
    from ..batch import simulate_many

    scales = np.round(np.linspace(0.1, 1.0, 10), 12) if scales is None else np.array(list(scales), dtype=float)
    if scales.size == 0:
        raise DesignError("scales", [], "at least one scale factor")
    for s in scales:
        _check_scale(s)
    if frequency is not None:
        design = design.with_changes({"drive.frequency": frequency})
    with warnings.catch_warnings():  # the plausible ranges are a centimetre robot's: leaving them is the point
        warnings.simplefilter("ignore", MagswimWarning)
        designs = [scale_design(design, s, motor) for s in scales]
    ds = simulate_many(designs, n_workers=n_workers)
    keep = [v for v in ds.data_vars]
    out = xr.Dataset({k: ("scale", ds[k].values, ds[k].attrs) for k in keep}, coords={"scale": scales})
    rows = [lumped(d) for d in designs]
    for k, (unit, meaning) in LUMPED.items():
        out[k] = ("scale", np.array([r[k] for r in rows]), {"units": unit, "long_name": meaning})
    stall = np.array([d.drive.stall_torque for d in designs])
    if "peak_torque_robot_Nm" in out:
        peak, what = out["peak_torque_robot_Nm"].values, "peak resisting torque of the robot (all flaps)"
    else:
        peak, what = out["peak_torque_moving_Nm"].values * design.body.n_flaps, "n_flaps x the flap's peak torque"
    out["stall_torque_Nm"] = ("scale", stall, {"units": "N*m", "long_name": "motor stall torque"})
    out["torque_over_stall"] = ("scale", peak / stall, {"units": "1", "long_name": f"{what} over the stall torque"})
    out["drag_law_valid"] = ("scale", quadratic_drag_holds(out["reynolds"].values).astype(float),
                             {"units": "1", "long_name": f"1 when Re >= {RE_QUADRATIC:g} (eq. 7's quadratic drag regime)"})
    out["scale"].attrs.update({"units": "1", "long_name": "factor on every length"})
    out.attrs.update({"design": design.name, "frequency_Hz": design.drive.frequency, "motor": motor,
                      "laws": "F_m ~ s^2, k_b ~ s, m-bar ~ s^3, natural frequency ~ 1/s, Re ~ s^2 (fixed frequency)"})
    return out


#: the validity criteria :func:`limits_first` checks: (variable, test, what fails)
CRITERIA = (
    ("reynolds", quadratic_drag_holds,
     f"Re < {RE_QUADRATIC:g}: eq. (7)'s quadratic drag leaves its regime (viscous drag takes over)"),
    ("tau_p_over_tau_m", lambda v: v < 0.1, "tau_p/tau_m >= 0.1: the flap's shape no longer follows the load"),
    ("first_mode_over_passing", lambda v: v >= 3.0,
     "first bending mode below 3 x the magnet-passing frequency N_m f (the lumped shape is marginal)"),
    ("torque_over_stall", lambda v: v <= 1.0, "peak torque of the flaps above the motor's stall torque"),
    ("status", lambda v: np.array([str(x) == "ok" for x in v]), "no periodic steady state"),
)


def limits_first(ds: xr.Dataset) -> list[str]:
    """Which validity criteria (:data:`CRITERIA`) fail where in the study: first those that hold at
    the largest scale and fail as the robot shrinks, the one that fails first (at the largest scale)
    first; then those failing at every scale, then those that only hold at the smaller scales."""
    sc = ds["scale"].values
    order = np.argsort(sc)[::-1]  # largest scale first
    shrink, always, grow = [], [], []
    for var, test, what in CRITERIA:
        ok = np.asarray(test(ds[var].values), dtype=bool)[order]
        s = sc[order]
        if ok.all():
            continue
        if not ok.any():
            always.append(f"{what}: at every scale from {s[-1]:g} to {s[0]:g}" if s.size > 1 else
                          f"{what}: at s = {s[0]:g}")
        elif ok[0]:
            k = int(np.argmin(ok))  # the first failing scale going down
            shrink.append((s[k], f"{what}: from s = {s[k]:g} down (holds at s = {s[k - 1]:g})"))
        else:
            k = int(np.argmax(ok))
            grow.append(f"{what}: at s >= {s[k - 1]:g} (holds from s = {s[k]:g} down)")
    shrink.sort(key=lambda t: -t[0])
    return [t for _s, t in shrink] + always + grow
