"""The fast engine: the reference engine's algorithm, compiled with numba, stiff-stable at the wall.

:class:`FastEngine` implements :meth:`Engine.advance` with the compiled
Dormand-Prince 5(4) of :mod:`magswim.engine._dp45` (scipy's RK45 error control,
dense output and event location), and, once the impact transient of a wall contact
has decayed, Radau IIA for the resting flap (:mod:`magswim.engine._radau`), calling
the model's own kernels. The whole periodic-steady-state run and the batch path are
compiled as well (:mod:`magswim.engine._periodic`).
"""

from __future__ import annotations

import numpy as np

from ..physics import model as m
from . import _dp45, _periodic
from .base import Advance, Engine, state_scales

_STATUS = {_dp45.ST_OK: "ok", _dp45.ST_PENETRATED: "penetrated", _dp45.ST_FAILED: "failed",
           _dp45.ST_TOO_MANY: "failed"}
_MESSAGE = {
    _dp45.ST_OK: "",
    _dp45.ST_PENETRATED: "the flap magnet went through the wall (below z0 - delta_c): raise contact.damping",
    _dp45.ST_FAILED: "required step size is less than spacing between numbers",
    _dp45.ST_TOO_MANY: "too many mode switches in one interval",
}
_NO_SAMPLES = np.zeros(0)


class FastEngine(Engine):
    """Compiled Dormand-Prince 5(4), scipy's error control, exact event location (SI).

    ``shooting``: secant-Newton acceleration of the steady-state march. ``stiff`` (default):
    once a contact's impact transient has decayed, step the resting flap with Radau IIA
    (:mod:`magswim.engine._radau`); ``stiff=False`` is scipy's RK45 step for step."""

    name = "fast"
    @property
    def method(self):
        if self.stiff:
            return "RK45 (Dormand-Prince 5(4)) + Radau IIA (5) in the resting contact phase, compiled"
        return "RK45 (Dormand-Prince 5(4)), compiled"

    def advance(self, p, y, contact, h, t0, t1, sample_times=None, stop_on_penetration=False) -> Advance:
        p = np.ascontiguousarray(p, dtype=float)
        atol = self.rtol * state_scales(p)
        st = _NO_SAMPLES if sample_times is None else np.ascontiguousarray(sample_times, dtype=float)
        samples = np.full((st.shape[0], 2), np.nan)
        y_out = np.empty(m.N_STATE)
        ext = np.empty(4)
        cap = 256
        while True:
            ev = np.empty((cap, 4))
            t, c, hh, n_ev, stopped, status, nfev, nsteps, nrej = _dp45.advance(
                p, np.asarray(y, dtype=float), int(contact), int(h), float(t0), float(t1), float(self.rtol), atol, st,
                bool(stop_on_penetration), ev, samples, y_out, ext, bool(self.stiff))
            if n_ev <= cap:
                break
            cap = 2 * n_ev
        events = [(float(ev[i, 0]), int(ev[i, 1]), float(ev[i, 2]), float(ev[i, 3])) for i in range(n_ev)]
        return Advance(y=y_out, contact=int(c), h=int(hh), t=float(t), events=events,
                       samples=samples if sample_times is not None else None,
                       zmin=float(ext[0]), zmax=float(ext[1]), zdmin=float(ext[2]), zdmax=float(ext[3]),
                       stopped=bool(stopped), nfev=int(nfev), nsteps=int(nsteps), nrejected=int(nrej),
                       status=_STATUS[status], message=_MESSAGE[status])

    # ---------------------------------------------------------------- whole runs, compiled
    def __init__(self, rtol: float = 1e-8, shooting: bool = True, stiff: bool = True):
        super().__init__(rtol)
        self.shooting = shooting
        self.stiff = stiff

    def run_periodic(self, design, p, stop_on_penetration=False, with_window=True):
        """analysis.steady.run_periodic, compiled (see :mod:`magswim.engine._periodic`).

        The march is accelerated by secant-Newton shooting unless ``shooting=False`` or
        ``stop_on_penetration`` (the C_c rule checks the whole transient, as the reference does).
        The path taken is in ``run.stats.extra["steady_path"]``."""
        from ..analysis.steady import PeriodicRun
        from ..engine.base import EngineStats

        sol = design.solver
        tau = design.derived.tau_m
        p = np.ascontiguousarray(p, dtype=float)
        atol = self.rtol * state_scales(p)
        shoot = self.shooting and not stop_on_penetration
        y = np.empty(m.N_STATE)
        info = np.empty(12)
        spp = int(sol.samples_per_period) if with_window else 0
        maxc = int(sol.max_cycle)
        ring_s = np.empty((maxc, spp, 2))
        ring_y = np.empty((maxc + 1, m.N_STATE))
        rng = np.empty((int(sol.max_periods), 4))
        cap = 1024
        while True:
            ev = np.empty((cap, 4))
            st = _periodic.steady(p, float(self.rtol), atol, tau, int(sol.max_periods), float(sol.steady_tolerance),
                                  maxc, bool(stop_on_penetration), bool(shoot), ev, y, info, bool(self.stiff),
                                  spp, ring_s, ring_y, rng)
            if int(info[9]) <= cap:
                break
            cap = 2 * int(info[9])
        n, cycle, n_ev = int(info[0]), int(info[1]), int(info[9])
        events = [(float(ev[i, 0]), int(ev[i, 1]), float(ev[i, 2]), float(ev[i, 3])) for i in range(n_ev)]
        stats = EngineStats(nfev=int(info[7]), nsteps=int(info[8]), nevents=n_ev)
        stats.extra["steady_path"] = "shooting" if int(info[10]) == _periodic.PATH_SHOOTING else "march"
        zmin_run, zmax_run = float(info[5]), float(info[6])
        status = _periodic.RUN_STATUS[st]
        if st in (_periodic.RS_STOPPED, _periodic.RS_PENETRATED, _periodic.RS_FAILED):
            msg = {"stopped": "stopped at the first penetration beyond the tolerance",
                   "penetrated": _MESSAGE[_dp45.ST_PENETRATED], "failed": "integration failed"}[status]
            t_end = float(info[11])
            return PeriodicRun(p, status, msg, n, 0, False, tau, t_end, t_end, y, y, np.zeros(0), np.zeros((0, 2)), events,
                               zmin_run, zmax_run, zmin_run, zmax_run, stats)
        steady = cycle > 0
        message = (f"periodic steady state (cycle of {cycle} period(s)) after {n} periods" if steady
                   else f"no periodic steady state within solver.max_periods = {sol.max_periods}")
        if not steady:
            cycle = min(sol.max_cycle, n)
        if not with_window:
            return PeriodicRun(p, status, message, n, cycle, steady, tau, n * tau, n * tau, y, y, np.zeros(0),
                               np.zeros((0, 2)), events, zmin_run, zmax_run, zmin_run, zmax_run, stats)
        ev_tail = np.empty((max(256, 64 * cycle * sol.average_cycles), 4))
        (times, samples, y_start, y_end, zmin_win, zmax_win, t0, t1, ne, nf, nsv, ast) = _periodic.steady_window(
            p, float(self.rtol), atol, tau, n, cycle, int(sol.average_cycles), spp, maxc, int(info[3]), int(info[4]), y,
            ring_s, ring_y, rng, ev_tail, bool(self.stiff))
        if ne > ev_tail.shape[0]:
            raise RuntimeError("too many events in the averaging window")
        stats.nfev += int(nf)
        stats.nsteps += int(nsv)
        stats.nevents += int(ne)
        events.extend((float(ev_tail[i, 0]), int(ev_tail[i, 1]), float(ev_tail[i, 2]), float(ev_tail[i, 3]))
                      for i in range(ne))
        if ast != _dp45.ST_OK:
            status, message = _STATUS[ast], _MESSAGE[ast]
        return PeriodicRun(p, status, message, n, cycle, steady, tau, t0, t1, y_start, y_end, times, samples, events,
                           min(zmin_run, zmin_win), max(zmax_run, zmax_win), zmin_win, zmax_win, stats)


def design_rows(design, phase0=None, stiff=None):
    """(p, q): packed parameters and the settings row of :func:`_periodic.solve_design` (SI).

    ``p`` carries the design's C_c (0 when 'auto': the rule sets it). ``stiff``: Radau IIA in the
    resting contact phase; None follows ``solver.contact_stepper``."""
    from ..api import initial_phase

    d = design.derived
    if phase0 is None:
        phase0 = initial_phase(design)
    auto = design.contact.damping == "auto"
    cc = 0.0 if auto else float(design.contact.damping)
    p = m.pack_parameters(design, cc, phase0)
    q = np.zeros(_periodic.N_Q)
    sol = design.solver
    v = max(design.fluid.reference_stroke, d.contact_band) / (d.tau_m / 2)
    q[_periodic.Q_F] = design.drive.frequency
    q[_periodic.Q_NF] = design.body.n_flaps
    q[_periodic.Q_MV] = d.virtual_mass
    q[_periodic.Q_BEAT] = d.beat_threshold
    q[_periodic.Q_TAU] = d.tau_m
    q[_periodic.Q_TAUP] = d.tau_p
    q[_periodic.Q_RE] = d.reynolds
    q[_periodic.Q_C0] = d.equivalent_mass * v / d.contact_band
    q[_periodic.Q_PREC] = design.contact.damping_precision
    q[_periodic.Q_AUTO] = 1.0 if auto else 0.0
    q[_periodic.Q_CC] = cc
    q[_periodic.Q_MAXP] = sol.max_periods
    q[_periodic.Q_STOL] = sol.steady_tolerance
    q[_periodic.Q_MAXC] = sol.max_cycle
    q[_periodic.Q_AVG] = sol.average_cycles
    q[_periodic.Q_SPP] = sol.samples_per_period
    q[_periodic.Q_RTOL] = sol.rtol
    q[_periodic.Q_SHOOT] = 1.0
    if stiff is None:
        stiff = sol.stiff_contact
    q[_periodic.Q_STIFF] = 1.0 if stiff else 0.0
    return p, q
