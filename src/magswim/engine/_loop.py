"""The shared segment and event loop of the compiled engine, over named steppers.

:func:`advance` integrates the hybrid model of :mod:`magswim.physics.model` from t0 to t1
in mode (contact, h): segment by segment, the mode fixed within a segment, every watched
event located inside its step and the segment restarted in the new mode, samples taken
from the steps' dense output. This is scipy's ``solve_ivp`` event handling (sign change of
the event function between step ends, Brent's method on the dense output with
xtol = rtol = 4 eps, the first terminal event ends the segment), compiled.

The steps themselves come from a *stepper* (scipy's ``OdeSolver`` subclasses play this role),
chosen by name through :data:`STEPPERS`:

* ``"dopri5"``: Dormand-Prince 5(4) throughout (:mod:`._dopri5`): scipy's RK45 step for step;
* ``"radau"`` (the default): Dormand-Prince, and once the impact transient of a wall contact
  has decayed (a step accepted with h C_c / m-bar > :data:`SWITCH_HC`), Radau IIA for the
  resting flap (:mod:`._radau`). An event inside a Radau step is located on the step's quintic
  Hermite and the step retaken to end there; if that fails, the segment finishes with
  Dormand-Prince steps.

The contract every engine's ``advance`` keeps (the reference engine's is
:func:`magswim.engine.reference.advance`): arguments
``(p, y, contact, h, t0, t1, rtol, atol, sample_t, stop_on_penetration, ev, samples, y_out,
rec, stepper)`` (types: :data:`ARGS`); events (t, kind, z, z') written to ``ev`` (all counted,
those beyond its length dropped), (z, z') at ``sample_t`` to ``samples``, the final state to
``y_out`` and the record of :class:`Rec` to ``rec``; returns the status code
(:class:`magswim.engine.status.Status`). All SI.

The pipeline above the engine receives the integrator as a *handle* (:func:`handle`): the
address of the compiled :func:`advance`, which compiled code calls through a function pointer
(:func:`advance_of`), or a Python function the interpreter calls. Called by pointer, the loop is
compiled once, in its own module: a direct call would link a copy of it (and of both steppers)
into every compiled caller, to be optimised and emitted again in each.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from enum import IntEnum

import numpy as np
from numba import types as nt

from ..physics import model as m
from ..physics._jit import JIT_ENABLED, inline_kernel, kernel, needs_compile
from . import _dopri5, _radau
from ._common import EPS, N_BRENT, N_COUNT, Count, brent_next, brent_start, clip_step
from .status import Status

#: the steppers, by the name ``solver.contact_stepper`` takes
DOPRI5 = 0
RADAU = 1
#: Radau IIA in every mode: the quasi-static regime (``solver.regime``), where the flap's own
#: oscillation is far faster than the drive and a non-stiff stepper would follow it all along
QUASI_STATIC = 2
STEPPERS = {"dopri5": DOPRI5, "radau": RADAU}


def stepper_code(name: str) -> int:
    """The loop's code for a stepper name: a key of :data:`STEPPERS`, or "quasi_static"."""
    return QUASI_STATIC if name == "quasi_static" else STEPPERS[name]

#: a Dormand-Prince step accepted in contact with h C_c / m-bar above this is at its stability
#: limit (DP5's real stability interval ends at -3.3), so the impact transient has decayed below
#: the tolerance: the rest of the contact segment is stepped with Radau IIA.
SWITCH_HC = 2.0

_ST_OK = int(Status.OK)
_ST_PENETRATED = int(Status.PENETRATED)
_ST_FAILED = int(Status.STEP_FAILED)
_ST_TOO_MANY = int(Status.TOO_MANY_EVENTS)
_ST_BUDGET = int(Status.BUDGET)


class Rec(IntEnum):
    """What one :func:`advance` records (float array of :data:`N_REC`)."""

    T = 0  # time reached (t1, or earlier when a terminal event stopped the run)
    CONTACT = 1  # mode at the end
    H = 2
    N_EVENTS = 3  # events that occurred (those beyond the buffer are counted, not stored)
    STOPPED = 4  # 1: a penetration event ended the interval
    NFEV = 5
    NSTEPS = 6
    NREJECTED = 7
    ZMIN = 8  # extrema of z and z' over the interval (step ends and events)
    ZMAX = 9
    ZDMIN = 10
    ZDMAX = 11
    CONTACT_STEPS = 12  # steps taken in contact mode
    RADAU_STEPS = 13
    RADAU_NFEV = 14
    RADAU_FALLBACKS = 15  # Radau steps discarded for an event that could not be located on them
    BUDGET = 16  # read on entry: the most steps + events this run may take (<= 0: no limit)


N_REC = len(Rec)


@kernel
def _event_at(kind, tt, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new):
    """Event function on the dense output of the step: scipy's quartic (Dormand-Prince steps) or,
    with ``herm``, the quintic Hermite of a Radau step (:func:`_radau.hermite`)."""
    if herm:
        _radau.hermite(tt, t_old, hh, y_old, f_old, y_new, f_new, buf)
    else:
        _dopri5.dense(tt, t_old, hh, y_old, Q, np.int64(2), buf)  # (not a literal 2: see advance)
    return m.event_value(kind, tt, buf, p)


@kernel
def _brentq_event(kind, xa, xb, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new, fa_start):
    """The root of event ``kind`` on the step's dense output in [xa, xb]: scipy's brentq
    (xtol = rtol = 4 eps, as ``solve_ivp``), :func:`._common.brent_start`. ``fa_start`` (not
    NaN): the value to take at xa (a guarded segment start, see :func:`advance`)."""
    s = np.empty(N_BRENT)
    if fa_start == fa_start:
        fa = fa_start
    else:
        fa = _event_at(kind, xa, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new)
    fb = _event_at(kind, xb, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new)
    done, x = brent_start(s, xa, xb, fa, fb, 4 * EPS, 4 * EPS)
    while not done:
        done, x = brent_next(s, _event_at(kind, x, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new))
    return x


@kernel
def _same_function(kind, ended):
    """True when event ``kind`` watches the function whose zero ``ended`` the previous segment:
    the torque sign, or z' (contact on/off at z' = 0 in the band, and the recorded extrema)."""
    if ended == m.EV_TORQUE:
        return kind == m.EV_TORQUE
    if ended == m.EV_ENTER_ZD or ended == m.EV_EXIT_ZD:
        return kind == m.EV_ENTER_ZD or kind == m.EV_EXIT_ZD or kind == m.EV_ZMIN or kind == m.EV_ZMAX
    return False


@kernel
def _record_event(ev, n_ev, t, kind, z, zd):
    if n_ev < ev.shape[0]:
        ev[n_ev, 0] = t
        ev[n_ev, 1] = kind
        ev[n_ev, 2] = z
        ev[n_ev, 3] = zd
    return n_ev + 1


@inline_kernel
def _sort_by(n, keys, idx):
    """Sort keys[:n] in place, carrying idx[:n] along (a stable insertion sort: few entries)."""
    for a in range(1, n):
        r = keys[a]
        e = idx[a]
        b = a - 1
        while b >= 0 and keys[b] > r:
            keys[b + 1] = keys[b]
            idx[b + 1] = idx[b]
            b -= 1
        keys[b + 1] = r
        idx[b + 1] = e


@inline_kernel
def _step_events(na, act, roots, kinds, terms, g, guarded, t_old, t, hh, y_old, Q, p, buf, herm, f_old, y, f, ev, n_ev,
                 n):
    """The ``na`` events whose functions changed sign over the step [t_old, t] (indices in ``act``):
    their roots on the step's dense output, in time order, recorded in ``ev`` up to the first
    terminal one, where the state ``y`` is set. Returns (n_ev, index of the terminal event or -1,
    its time, the smallest and largest z at the events)."""
    for a in range(na):
        fa = g[act[a]] if guarded[act[a]] else np.nan
        roots[a] = _brentq_event(kinds[act[a]], t_old, t, t_old, hh, y_old, Q, p, buf, herm, f_old, y, f, fa)
    _sort_by(na, roots, act)
    zmin = np.inf
    zmax = -np.inf
    for a in range(na):
        k = act[a]
        _dopri5.dense(roots[a], t_old, hh, y_old, Q, np.int64(2), buf)
        n_ev = _record_event(ev, n_ev, roots[a], kinds[k], buf[0], buf[1])
        zmin = min(zmin, buf[0])
        zmax = max(zmax, buf[0])
        if terms[k]:
            _dopri5.dense(roots[a], t_old, hh, y_old, Q, n, y)
            return n_ev, k, roots[a], zmin, zmax
    return n_ev, -1, t, zmin, zmax


@kernel
def advance(p, y_in, contact, h, t0, t1, rtol, atol, sample_t, stop_on_penetration, ev, samples, y_out, rec, stepper):
    """Integrate from t0 to t1 [s] starting in mode (contact, h), restarting at every terminal
    event in the new mode; ``stepper`` is a value of :data:`STEPPERS` (see the module's
    docstring for the contract). Returns the status code."""
    n = m.N_STATE
    budget = rec[Rec.BUDGET]
    y = y_in.copy()
    y_new = np.empty(n)
    f = np.empty(n)
    f_new = np.empty(n)
    work = np.empty(n)
    y_old = np.empty(n)
    f_old = np.empty(n)
    buf = np.zeros(n)
    K = np.empty((7, n))
    Q = np.empty((n, 4))
    J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs = _radau.workspace()
    cnt = np.zeros(N_COUNT, np.int64)
    newton_tol = max(10 * EPS / rtol, min(0.03, rtol**0.5))
    kinds = np.zeros(8, np.int64)
    dirs = np.zeros(8, np.int64)
    terms = np.zeros(8, np.int64)
    g = np.empty(8)
    g_new = np.empty(8)
    roots = np.empty(8)
    act = np.zeros(8, np.int64)
    guarded = np.zeros(8, np.bool_)  # g[k] at the segment start is the guarded value
    nt_t = np.empty(8)  # record-only events inside a Radau step: time, kind, z, z'
    nt_k = np.zeros(8, np.int64)
    nt_z = np.empty(8)
    nt_zd = np.empty(8)
    nt_order = np.zeros(8, np.int64)
    # the integer flags and counters passed to other kernels start as np.int64, not as literal
    # constants: numba would compile a Literal[int] specialisation of each callee beside its int64 one
    n_ev = np.int64(0)
    ns = sample_t.shape[0]
    isamp = 0
    while isamp < ns and sample_t[isamp] < t0:
        isamp += 1
    t = t0
    zmin = zmax = y[0]
    zdmin = zdmax = y[1]
    nsteps = 0
    csteps = 0
    stopped = False
    status = _ST_OK
    first_step = -1.0
    ok_loop = False
    cdamp = p[m.P_CC] / p[m.P_MBAR]
    n_radau = 0
    n_radau_fev = 0
    n_fallback = 0
    terminated = False
    term_kind = np.int64(-1)
    term_dir = 0
    r_dir = 0
    for _seg in range(100000):
        if t >= t1:
            ok_loop = True
            break
        nw = m.watched_events(contact, h, stop_on_penetration, kinds, dirs, terms)
        m.rhs(t, y, p, contact, h, f)
        cnt[Count.NFEV] += 1
        if first_step > 0.0:
            h_abs = first_step
        else:
            h_abs = _dopri5.initial_step(t, y, t1, f, rtol, atol, p, contact, h, work, f_new)
            cnt[Count.NFEV] += 1
        for k in range(nw):
            g[k] = m.event_value(kinds[k], t, y, p)
            if _same_function(kinds[k], term_kind):
                # the segment starts on the zero of this function that ended the last one, where it
                # is zero to round-off with either sign: take the sign it has just after that
                # crossing, or the same zero is found again (and the mode flipped back, or a
                # zero-length segment repeated) and a second zero in the first step is missed
                g[k] = term_dir * max(abs(g[k]), 1e-300)
                guarded[k] = True
            else:
                guarded[k] = False
        may_radau = (stepper == RADAU and contact != 0 and cdamp > 0.0) or stepper == QUASI_STATIC
        radau = False
        _radau.start_segment(rs)
        if stepper == QUASI_STATIC:
            radau = True
            _radau.begin(t, y, f, p, contact, h, atol, rtol, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, work, cnt)
        seg_steps = 0
        h_prev = 0.0  # size of the step before the current one
        h_last = 0.0
        terminated = False
        term_kind = np.int64(-1)  # (read above: the event that ended the previous segment)
        while True:
            min_step = 10 * abs(np.nextafter(t, np.inf) - t)
            if h_abs < min_step:
                h_abs = min_step
            step_radau = radau
            nf_before = cnt[Count.NFEV]
            recompute_jac = False
            if step_radau:
                ok, t_new, hh, h_next, recompute_jac = _radau.step(t, y, f, h_abs, t1, min_step, p, contact, h, J, Z, Zp, F,
                                                                   W, err_v, sc_v, fw, yp_old, rs, y_new, f_new, work,
                                                                   rtol, atol, newton_tol, cnt)
            else:
                # one accepted Dormand-Prince step: the method (rk_step) and scipy's control
                ok = True
                rejected = False
                while True:
                    if h_abs < min_step:
                        ok = False
                        break
                    t_new, hh = clip_step(t, h_abs, t1)
                    h_abs = hh
                    err = _dopri5.rk_step(t, y, f, hh, p, contact, h, K, y_new, f_new, work, rtol, atol)
                    cnt[Count.NFEV] += 6
                    accepted, h_next = _dopri5.control(err, h_abs, rejected)
                    if accepted:
                        break
                    h_abs = h_next
                    rejected = True
                    cnt[Count.NREJ] += 1
            if not ok:
                status = _ST_FAILED
                break
            h_abs = hh
            # ---- event functions at the step end
            for k in range(nw):
                if kinds[k] == m.EV_TORQUE and p[m.P_OMEGA] > 0.0:
                    # the torque at the step end is in the derivative: f[8] = -T_paper omega
                    # (same sign, so the same events; the root itself is found on event_value)
                    g_new[k] = -f_new[8] / p[m.P_OMEGA]
                else:
                    g_new[k] = m.event_value(kinds[k], t_new, y_new, p)
            na = 0
            for k in range(nw):
                up = g[k] <= 0 and g_new[k] >= 0
                down = g[k] >= 0 and g_new[k] <= 0
                if (up and dirs[k] > 0) or (down and dirs[k] < 0) or ((up or down) and dirs[k] == 0):
                    act[na] = k
                    na += 1
            if step_radau:
                n_radau_fev += cnt[Count.NFEV] - nf_before
            r_event = np.int64(-1)
            n_nt = 0
            if step_radau and na > 0:
                # events inside a Radau step: their roots on the step's quintic Hermite; the first
                # terminal one ends the step, which is taken again to end exactly there (order 5 at
                # the event); the record-only ones before it are kept with their (z, z')
                t_e = np.inf
                for a in range(na):
                    fa = g[act[a]] if guarded[act[a]] else np.nan
                    r = _brentq_event(kinds[act[a]], t, t_new, t, hh, y, Q, p, buf, step_radau, f, y_new, f_new, fa)
                    if terms[act[a]]:
                        if r < t_e:
                            t_e = r
                            r_event = kinds[act[a]]
                            r_dir = dirs[act[a]]
                    else:
                        _radau.hermite(r, t, hh, y, f, y_new, f_new, buf)
                        nt_t[n_nt] = r
                        nt_order[n_nt] = n_nt
                        nt_k[n_nt] = kinds[act[a]]
                        nt_z[n_nt] = buf[0]
                        nt_zd[n_nt] = buf[1]
                        n_nt += 1
                located = r_event < 0
                if not located:
                    h_e = t_e - t
                    if h_e > 0.0:
                        nf_before = cnt[Count.NFEV]
                        if _radau.restep(t, y, f, t_e, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, f_new, work, rtol, atol,
                                         newton_tol, cnt):
                            located = True
                            t_new = t_e
                            hh = h_e
                            recompute_jac = False
                        n_radau_fev += cnt[Count.NFEV] - nf_before
                if not located:
                    # discard the step and finish the segment with Dormand-Prince steps, which
                    # locate the event as the reference does
                    radau = False
                    may_radau = False
                    h_abs = min(h_abs, SWITCH_HC / cdamp) if cdamp > 0.0 else h_abs
                    r_event = np.int64(-1)
                    n_fallback += 1
                    continue
                na = 0
            nsteps += 1
            seg_steps += 1
            if budget > 0 and nsteps + n_ev >= budget:
                status = _ST_BUDGET
            if contact:
                csteps += 1
            h_prev = h_last
            h_last = hh
            t_old = t
            if step_radau:
                n_radau += 1
                _radau.accept(t, hh, y, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, t_new, y_new, f_new, p, contact, h, atol, rtol,
                              recompute_jac, work, cnt)
            for i in range(n):
                y_old[i] = y[i]
                y[i] = y_new[i]
                f_old[i] = f[i]
                f[i] = f_new[i]
            t = t_new
            t_end = t
            h_abs = h_next
            have_q = False
            # ---- events inside a Dormand-Prince step, then the samples in [t_old, t_end] (written out
            # here: a kernel taking these arrays would cost reference counting in every step)
            if na > 0:
                _dopri5.make_q(K, Q, n)
                have_q = True
                n_ev, i_term, t_term, ez_min, ez_max = _step_events(na, act, roots, kinds, terms, g, guarded, t_old,
                                                                    t, hh, y_old, Q, p, buf, step_radau, f_old, y, f,
                                                                    ev, n_ev, n)
                zmin = min(zmin, ez_min)
                zmax = max(zmax, ez_max)
                if i_term >= 0:
                    terminated = True
                    term_kind = kinds[i_term]
                    term_dir = dirs[i_term]
                    t_end = t_term
            if n_nt > 0:
                # the record-only events of a Radau step (before its terminal one), in time order
                _sort_by(n_nt, nt_t, nt_order)
                for b in range(n_nt):
                    a = nt_order[b]
                    if nt_t[b] <= t:
                        n_ev = _record_event(ev, n_ev, nt_t[b], nt_k[a], nt_z[a], nt_zd[a])
                        zmin = min(zmin, nt_z[a])
                        zmax = max(zmax, nt_z[a])
            if r_event >= 0:
                n_ev = _record_event(ev, n_ev, t, r_event, y[0], y[1])
                terminated = True
                term_kind = r_event
                term_dir = r_dir
            while isamp < ns and sample_t[isamp] <= t_end:
                if step_radau:
                    _radau.hermite(sample_t[isamp], t_old, hh, y_old, f_old, y, f, buf)
                else:
                    if not have_q:
                        _dopri5.make_q(K, Q, np.int64(2))  # the samples need (z, z') only
                        have_q = True
                    _dopri5.dense(sample_t[isamp], t_old, hh, y_old, Q, np.int64(2), buf)
                samples[isamp, 0] = buf[0]
                samples[isamp, 1] = buf[1]
                isamp += 1
            zmin = min(zmin, y[0])
            zmax = max(zmax, y[0])
            zdmin = min(zdmin, y[1])
            zdmax = max(zdmax, y[1])
            if terminated:
                t = t_end
                break
            if status != _ST_OK:
                break
            for k in range(nw):
                g[k] = g_new[k]
                guarded[k] = False
            if t - t1 >= 0:
                break
            if may_radau and not radau and hh * cdamp > SWITCH_HC:
                radau = True
                _radau.begin(t, y, f, p, contact, h, atol, rtol, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, work, cnt)
        if status != _ST_OK:
            break
        if n_ev > ev.shape[0]:
            status = _ST_TOO_MANY
            break
        if terminated:
            if term_kind == m.EV_PENETRATION:
                stopped = True
                ok_loop = True
                break
            if term_kind == m.EV_EXIT_BOTTOM:
                stopped = True
                status = _ST_PENETRATED
                break
            contact, h = m.mode_after(term_kind, contact, h)
            first_step = -1.0
            if seg_steps >= 2:
                first_step = max(min(h_prev, t1 - t), 1e-14 * max(abs(t), 1.0))
                if first_step > t1 - t:
                    first_step = t1 - t
            if t1 - t <= 1e-15 * max(abs(t1), 1.0):
                t = t1
    if not ok_loop and status == _ST_OK:
        status = _ST_TOO_MANY
    for i in range(n):
        y_out[i] = y[i]
    rec[Rec.T] = t
    rec[Rec.CONTACT] = contact
    rec[Rec.H] = h
    rec[Rec.N_EVENTS] = n_ev
    rec[Rec.STOPPED] = 1.0 if stopped else 0.0
    rec[Rec.NFEV] = cnt[Count.NFEV]
    rec[Rec.NSTEPS] = nsteps
    rec[Rec.NREJECTED] = cnt[Count.NREJ]
    rec[Rec.ZMIN] = zmin
    rec[Rec.ZMAX] = zmax
    rec[Rec.ZDMIN] = zdmin
    rec[Rec.ZDMAX] = zdmax
    rec[Rec.CONTACT_STEPS] = csteps
    rec[Rec.RADAU_STEPS] = n_radau
    rec[Rec.RADAU_NFEV] = n_radau_fev
    rec[Rec.RADAU_FALLBACKS] = n_fallback
    return status


# ------------------------------------------------------------------ the loop as a handle
_F1 = nt.float64[::1]
_F2 = nt.float64[:, ::1]
#: the argument types of :func:`advance` as the pipeline calls it
ARGS = (_F1, _F1, nt.int64, nt.int64, nt.float64, nt.float64, nt.float64, _F1, _F1, nt.boolean, _F2, _F2, _F1, _F1,
        nt.int64)
#: :func:`advance` as a first-class function type (the status code is an int64)
FUNCTION = nt.FunctionType(nt.int64(*ARGS))


def handle(meanwhile=None):
    """The compiled loop as the pipeline's integrator handle: the address of :func:`advance`
    compiled for :data:`ARGS` (compiled, or loaded from the on-disk cache, on the first call);
    :func:`advance` itself when compiling is off (``MAGSWIM_NO_JIT=1`` or ``NUMBA_DISABLE_JIT=1``).
    Never pass the compiled pipeline an integer that this function did not return: compiled
    code jumps to it (:func:`check_handle` is the check for Python callers).

    ``meanwhile``: a function that compiles the caller's own kernels (which call the loop through
    a pointer, so they compile without it). When the loop is not in the disk cache and there is
    more than one CPU, a second Python process compiles the loop into the cache while this one
    runs ``meanwhile``: the first run's compile takes the longer of the two instead of their sum.
    Otherwise ``meanwhile`` is not called (the caller's kernels compile when first called)."""
    if not JIT_ENABLED:
        return advance
    with _LOCK:  # one helper process, one compile, whatever the threads
        if meanwhile is not None and not advance.overloads and _helper_allowed() and needs_compile([advance]):
            with _compiling_beside():
                meanwhile()
        return _address()


_LOCK = threading.RLock()


def check_handle(h):
    """``h`` if it is a handle the pipeline may take: :func:`handle`'s address of the compiled
    loop, or a Python function; else TypeError (an integer that is not that address would be
    called as code)."""
    if callable(h):
        return h
    if isinstance(h, int) and not isinstance(h, bool) and _address.cache_info().currsize and h == _address():
        return h
    raise TypeError(f"integrator handle {h!r}: expected engine._loop.handle() or an advance function")


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _helper_allowed() -> bool:
    """A helper process is started only with a second CPU, from a Python interpreter (not an
    application that embeds one: its ``sys.executable`` is that application), and unless
    ``MAGSWIM_COMPILE_HELPER=0``."""
    import sys

    return (_cpus() > 1 and os.environ.get("MAGSWIM_COMPILE_HELPER", "1") != "0"
            and os.path.basename(sys.executable or "").lower().startswith("python"))


@contextlib.contextmanager
def _compiling_beside(timeout: float = 300.0):
    """Compile the loop into the disk cache in a second Python process during the ``with`` block,
    and wait for it at the end (at most ``timeout`` s; on any failure this process compiles the
    loop itself, in :func:`_address`)."""
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # holds magswim/
    # -P: not the current folder first; this package's folder only if it is not on the path
    # already (ahead of the standard library); and nothing compiled unless the helper imports
    # this very package (another copy would fill another cache folder)
    code = ("import os, sys\n"
            f"root = {root!r}\n"
            "if root not in sys.path: sys.path.insert(0, root)\n"
            "import magswim\n"
            "if os.path.dirname(os.path.dirname(os.path.abspath(magswim.__file__))) == root:\n"
            "    from magswim.engine._loop import handle; handle()\n")
    try:
        proc = subprocess.Popen([sys.executable, "-P", "-c", code], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        proc = None
    try:
        yield
        if proc is not None:
            proc.wait(timeout=timeout)
    except BaseException:  # an error, an interrupt or the timeout: the helper's work is not wanted
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        if not isinstance(sys.exc_info()[1], subprocess.TimeoutExpired):
            raise


@functools.cache
def _address() -> int:
    advance.compile(ARGS)
    cres = advance.overloads[ARGS]
    if cres.signature.return_type != nt.int64:  # the type FUNCTION declares
        raise TypeError(f"advance returns {cres.signature.return_type}, not int64")
    return cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)


def advance_of(h):
    """The integrator a handle stands for. Run by the interpreter a handle is the function
    itself; compiled, an integer handle is the address of the compiled :func:`advance`, called
    through a function pointer of type :data:`FUNCTION` (:func:`_pointer`)."""
    return h


if JIT_ENABLED:
    from llvmlite import ir
    from numba.core import cgutils
    from numba.extending import intrinsic, overload

    @intrinsic
    def _pointer(typingctx, address):
        """A :data:`FUNCTION` value calling the compiled code at ``address`` (numba's own calling
        convention, so errors propagate as from a direct call)."""
        if not isinstance(address, nt.Integer):
            return None

        def codegen(context, builder, sig, args):
            fn = cgutils.create_struct_proxy(FUNCTION)(context, builder)
            null = ir.Constant(context.get_value_type(nt.voidptr), None)
            fn.c_addr = null  # no C wrapper: the call goes through jit_addr
            fn.py_addr = null
            fn.jit_addr = builder.inttoptr(args[0], context.get_value_type(nt.voidptr))
            return fn._getvalue()

        return FUNCTION(address), codegen

    @overload(advance_of)
    def _advance_of(h):
        if isinstance(h, nt.Integer):
            return lambda h: _pointer(h)
        return None
