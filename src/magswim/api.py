"""The Python entry points: ``simulate`` one design."""

from __future__ import annotations

import time

from .analysis.contact_rule import choose_contact_damping
from .analysis.outputs import compute_outputs
from .analysis.steady import run_periodic
from .design import Design
from .engine import engine_for
from .physics import model as m
from .result import SimulationResult


def resolve_contact(design: Design, engine, phase0: float):
    """The C_c to use: the design's value, or the paper's rule when it is 'auto'."""
    if design.contact.damping == "auto":
        rule = choose_contact_damping(design, engine, phase0)
        return rule.damping, rule
    return float(design.contact.damping), None


def initial_phase(design: Design) -> float:
    if design.drive.initial_phase == "auto":
        return m.auto_initial_phase(m.pack_parameters(design, 0.0, 0.0))
    return float(design.drive.initial_phase)


def simulate(design: Design, *, engine: str | None = None, frequency: float | str | None = None,
             rtol: float | None = None) -> SimulationResult:
    """Solve the paper's flap model for ``design`` to its periodic steady state.

    Keywords override the design: ``engine`` ("fast", the default, or "reference"), ``frequency``
    (Hz, or a string with units such as ``"5.2 Hz"``), ``rtol``.
    """
    changes = {}
    if frequency is not None:
        changes["drive.frequency"] = frequency
    if engine is not None:
        changes["solver.engine"] = engine
    if rtol is not None:
        changes["solver.rtol"] = rtol
    if changes:
        design = design.with_changes(changes)
    t_start = time.perf_counter()
    eng = engine_for(design)
    phase0 = initial_phase(design)
    cc, rule = resolve_contact(design, eng, phase0)
    p = m.pack_parameters(design, cc, phase0)
    run = run_periodic(design, eng, p)
    solver = {
        "engine": eng.name, "method": getattr(eng, "method", "RK45 (Dormand-Prince 5(4))"), "rtol": design.solver.rtol,
        "steady_path": run.stats.extra.get("steady_path", "march"),
        "nfev": run.stats.nfev, "nsteps": run.stats.nsteps, "nevents": run.stats.nevents,
        "contact_rule_solves": rule.solves if rule else 0,
    }
    if run.status in ("penetrated", "failed", "stopped") or len(run.sample_t) == 0:
        import xarray as xr

        solver["wall_time_s"] = time.perf_counter() - t_start
        return SimulationResult(design, {"frequency_Hz": design.drive.frequency, "contact_damping_Ns_per_m": cc}, xr.Dataset(),
                                run.status, run.message, False, solver)
    scalars, ds = compute_outputs(design, run, cc)
    solver["wall_time_s"] = time.perf_counter() - t_start
    return SimulationResult(design, scalars, ds, run.status, run.message, run.steady, solver)
