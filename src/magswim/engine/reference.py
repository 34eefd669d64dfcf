"""The reference engine: scipy's ``solve_ivp`` with RK45 (Dormand-Prince), as in the paper.

:func:`advance` keeps the contract of the compiled loop (:func:`magswim.engine._loop.advance`)
with scipy doing the integration: the model's switches (contact on/off, the Heaviside of the
absorbed power) are modes held fixed inside a segment; ``solve_ivp`` locates each switch as a
terminal event and the integration restarts from there in the new mode, so no step ever
straddles a discontinuity. It is an independent check of the compiled steppers and loop; the
pipeline it runs under (steady state, C_c rule, outputs) is the same source as the fast
engine's (:mod:`magswim.analysis.pipeline`). SI units.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..physics import model as m
from . import _loop
from ._loop import Rec
from .status import Status

_MAX_SEGMENTS = 100000


def _event_functions(p, watched, t_start, ended, ended_dir):
    """The watched events for solve_ivp. A segment starts on the zero of the event that ended
    the previous one (``ended``, crossing in direction ``ended_dir``); the events that watch the
    same function (the torque sign; or z') start where it is zero to round-off with either sign,
    and solve_ivp could "find" that zero again in the first step (flipping the mode back, or
    repeating zero-length segments) and miss the next real crossing. So at the segment's first
    point they take the sign the function has just after that crossing (as the compiled loop)."""
    funcs = []
    for kind, direction, terminal in watched:
        guarded = _loop._same_function(kind, ended)

        def g(tt, yy, kind=kind, guarded=guarded):
            v = m.event_value(kind, tt, yy, p)
            if guarded and tt == t_start:
                return ended_dir * max(abs(v), 1e-300)
            return v
        g.direction = direction
        g.terminal = terminal
        funcs.append(g)
    return funcs


class _BudgetSpent(Exception):
    pass


def advance(p, y_in, contact, h, t0, t1, rtol, atol, sample_t, stop_on_penetration, ev, samples, y_out, rec,
            stepper=0):
    """Integrate from t0 to t1 [s] in mode (contact, h) with ``solve_ivp(method="RK45")``, or
    ``method="Radau"`` in the quasi-static regime (``stepper`` ``_loop.QUASI_STATIC``; the other
    steppers are the compiled engine's own and ignored here). Returns the status code.
    rec[Rec.BUDGET] on entry: the most steps + events (the right-hand-side evaluations are
    bounded by 12 per step of it)."""
    out = np.empty(m.N_STATE)
    mode = [int(contact), int(h)]
    method = "Radau" if int(stepper) == _loop.QUASI_STATIC else "RK45"
    budget = float(rec[Rec.BUDGET])
    calls = [0]

    def f(t, yy):
        calls[0] += 1
        if budget > 0 and calls[0] > 12 * budget:
            raise _BudgetSpent
        m.rhs(t, yy, p, mode[0], mode[1], out)
        return out.copy()

    y = np.array(y_in, dtype=float)
    t = float(t0)
    n_ev = 0
    cap = ev.shape[0]
    zmin = zmax = y[0]
    zdmin = zdmax = y[1]
    nfev = nsteps = 0
    stopped = False
    status = Status.OK
    first_step = None
    ended, ended_dir = -1, 0  # the terminal event that ended the previous segment, its direction
    have_samples = sample_t.shape[0] > 0

    def record(ti, kind, zi, zdi):
        nonlocal n_ev
        if n_ev < cap:
            ev[n_ev] = (ti, kind, zi, zdi)
        n_ev += 1

    for _ in range(_MAX_SEGMENTS):
        if t >= t1:
            break
        watched = m.active_events(mode[0], mode[1], stop_on_penetration)
        try:
            sol = solve_ivp(f, (t, t1), y, method=method, rtol=rtol, atol=atol,
                            events=_event_functions(p, watched, t, ended, ended_dir), dense_output=True, first_step=first_step)
        except _BudgetSpent:
            status = Status.BUDGET
            break
        nfev += sol.nfev
        nsteps += len(sol.t) - 1
        if budget > 0 and nsteps + n_ev >= budget:
            status = Status.BUDGET
        if sol.status == -1:
            status = Status.STEP_FAILED
            break
        t_end = sol.t[-1]
        if have_samples:
            sel = (sample_t >= t) & (sample_t <= t_end)
            if np.any(sel):
                samples[sel] = sol.sol(sample_t[sel])[:2].T
        zmin, zmax = min(zmin, sol.y[0].min()), max(zmax, sol.y[0].max())
        zdmin, zdmax = min(zdmin, sol.y[1].min()), max(zdmax, sol.y[1].max())
        fired = []
        for (kind, _direction, terminal), te, ye in zip(watched, sol.t_events, sol.y_events):
            for ti, yi in zip(te, ye):
                fired.append((float(ti), kind, float(yi[0]), float(yi[1]), terminal))
        fired.sort()
        for ti, kind, zi, zdi, terminal in fired:
            if not terminal:
                record(ti, kind, zi, zdi)
                zmin, zmax = min(zmin, zi), max(zmax, zi)
        y = sol.y[:, -1].copy()
        t = float(t_end)
        if sol.status == 1:  # a terminal event
            ti, kind, zi, zdi, _ = [e for e in fired if e[4]][-1]
            record(ti, kind, zi, zdi)
            zmin, zmax = min(zmin, zi), max(zmax, zi)
            if kind == m.EV_PENETRATION:
                stopped = True
                break
            if kind == m.EV_EXIT_BOTTOM:
                stopped = True
                status = Status.PENETRATED
                break
            ended, ended_dir = kind, dict((k, d) for k, d, _t in watched)[kind]
            mode[0], mode[1] = m.next_mode(kind, mode[0], mode[1])
            # restart with a step of the size the solver was using
            first_step = None
            if len(sol.t) > 2:
                first_step = max(min((sol.t[-2] - sol.t[-3]), (t1 - t)), 1e-14 * max(abs(t), 1.0))
            if t1 - t <= 1e-15 * max(abs(t1), 1.0):
                t = t1
        if status != Status.OK:
            break
    else:
        status = Status.TOO_MANY_EVENTS
    if n_ev > cap and status == Status.OK:
        status = Status.TOO_MANY_EVENTS
    y_out[:] = y
    rec[:] = 0.0
    rec[Rec.T] = t
    rec[Rec.CONTACT] = mode[0]
    rec[Rec.H] = mode[1]
    rec[Rec.N_EVENTS] = n_ev
    rec[Rec.STOPPED] = 1.0 if stopped else 0.0
    rec[Rec.NFEV] = nfev
    rec[Rec.NSTEPS] = nsteps
    rec[Rec.ZMIN], rec[Rec.ZMAX], rec[Rec.ZDMIN], rec[Rec.ZDMAX] = zmin, zmax, zdmin, zdmax
    return int(status)
