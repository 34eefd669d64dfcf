"""Compiled Dormand-Prince 5(4) with event location: the integrator of the fast engine.

The algorithm is scipy's ``RK45`` step for step (the same Butcher tableau, error
norm ``RMS(err / (atol + rtol max(|y|, |y_new|)))``, safety 0.9, factors 0.2..10,
exponent -1/5, the same initial-step selection and the same quartic dense
output), and scipy's ``solve_ivp`` event handling (sign change of the event
function between step ends, root by Brent's method on the dense output with
xtol = rtol = 4 eps, the first terminal event ends the segment). With the same
tolerances and ``stiff=False`` it follows the reference engine's step sequence to
round-off, so the two engines agree to far better than the tolerance. With
``stiff=True`` (the default of the fast engine) the resting part of each wall
contact is stepped with Radau IIA (:mod:`magswim.engine._radau`), see :func:`advance`.

Every right-hand side, event function and mode rule is the model's own compiled
kernel (:mod:`magswim.physics.model`); nothing of the physics is restated here.
All quantities SI (time in s, state components as in the model).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics import model as m
from . import _radau

EPS = float(np.finfo(float).eps)
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERR_EXP = -1.0 / 5.0
NS = m.N_STATE

# status codes of one advance
ST_OK = 0
ST_PENETRATED = 1  # fell below z0 - delta_c (EV_EXIT_BOTTOM)
ST_FAILED = 2  # step size too small
ST_TOO_MANY = 3  # too many mode switches / event buffer full

_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


def tableau():
    """(C, A, B, E, P) of scipy's RK45 as used here (for tests)."""
    return _C.copy(), _A.copy(), _B.copy(), _E.copy(), _P.copy()


@njit(cache=True, nogil=True)
def _rms_scaled(v, scale):
    s = 0.0
    for i in range(v.shape[0]):
        q = v[i] / scale[i]
        s += q * q
    return math.sqrt(s / v.shape[0])


@njit(cache=True, nogil=True)
def _initial_step(t0, y0, t_bound, f0, rtol, atol, p, contact, h, work, f1):
    """scipy.integrate._ivp.common.select_initial_step (order 4, max_step = inf)."""
    n = y0.shape[0]
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    s0 = 0.0
    s1 = 0.0
    for i in range(n):
        sc = atol[i] + abs(y0[i]) * rtol
        s0 += (y0[i] / sc) ** 2
        s1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(s0 / n)
    d1 = math.sqrt(s1 / n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(n):
        work[i] = y0[i] + h0 * f0[i]
    m.rhs(t0 + h0, work, p, contact, h, f1)
    s2 = 0.0
    for i in range(n):
        sc = atol[i] + abs(y0[i]) * rtol
        s2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(s2 / n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100 * h0, h1, interval)


@njit(cache=True, nogil=True)
def _dense(tt, t_old, hh, y_old, Q, ncomp, out):
    """scipy's RkDenseOutput: y_old + h Q (x, x^2, x^3, x^4), x = (t - t_old)/h, first ncomp components."""
    x = (tt - t_old) / hh
    x2 = x * x
    x3 = x2 * x
    x4 = x3 * x
    for i in range(ncomp):
        out[i] = y_old[i] + hh * (Q[i, 0] * x + Q[i, 1] * x2 + Q[i, 2] * x3 + Q[i, 3] * x4)


@njit(cache=True, nogil=True)
def _event_at(kind, tt, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new):
    """Event function on the dense output of the step: scipy's quartic (Dormand-Prince steps) or,
    with ``herm``, the quintic Hermite of a Radau step (:func:`_radau.hermite`)."""
    if herm:
        _radau.hermite(tt, t_old, hh, y_old, f_old, y_new, f_new, buf)
    else:
        _dense(tt, t_old, hh, y_old, Q, 2, buf)
    return m.event_value(kind, tt, buf, p)


@njit(cache=True, nogil=True)
def _brentq_event(kind, xa, xb, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new):
    """scipy's brentq (Zeros/brentq.c, xtol = rtol = 4 eps, 100 iterations) on the dense event function."""
    xtol = 4 * EPS
    rtol = 4 * EPS
    xpre = xa
    xcur = xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _event_at(kind, xpre, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new)
    fcur = _event_at(kind, xcur, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if (fpre < 0.0) == (fcur < 0.0):
        return xcur  # no sign change (cannot happen for an active event)
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and ((fpre < 0.0) != (fcur < 0.0)):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _event_at(kind, xcur, t_old, hh, y_old, Q, p, buf, herm, f_old, y_new, f_new)
    return xcur


@njit(cache=True, nogil=True)
def rk_step(t, y, f, hh, p, contact, h, K, y_new, f_new, work, rtol, atol):
    """One Dormand-Prince step of size hh from (t, y) with f = rhs(t, y) (scipy's rk_step):
    fills K (7, n) and y_new, f_new; returns scipy's error norm with atol + rtol max(|y|, |y_new|)."""
    n = y.shape[0]
    for i in range(n):
        K[0, i] = f[i]
    for s in range(1, 6):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += K[j, i] * _A[s, j]
            work[i] = y[i] + acc * hh
        m.rhs(t + _C[s] * hh, work, p, contact, h, K[s])
    for i in range(n):
        acc = 0.0
        for j in range(6):
            acc += K[j, i] * _B[j]
        y_new[i] = y[i] + hh * acc
    m.rhs(t + hh, y_new, p, contact, h, f_new)
    for i in range(n):
        K[6, i] = f_new[i]
    s2 = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(7):
            acc += K[j, i] * _E[j]
        sc = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
        q = acc * hh / sc
        s2 += q * q
    return math.sqrt(s2 / n)

@njit(cache=True, nogil=True)
def fixed_steps(p, y0, contact, h, t0, t1, nsteps):
    """Integrate with nsteps equal Dormand-Prince steps in a fixed mode, no events (for the
    order-of-convergence test). Returns the state at t1."""
    n = y0.shape[0]
    y = y0.copy()
    f = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    work = np.empty(n)
    K = np.empty((7, n))
    atol = np.ones(n)
    hh = (t1 - t0) / nsteps
    m.rhs(t0, y, p, contact, h, f)
    for k in range(nsteps):
        rk_step(t0 + k * hh, y, f, hh, p, contact, h, K, y_new, f_new, work, 1.0, atol)
        for i in range(n):
            y[i] = y_new[i]
            f[i] = f_new[i]
    return y


@njit(cache=True, nogil=True)
def dense_eval(p, y0, contact, h, t0, hh, x):
    """Take one step of size hh from (t0, y0) and evaluate the dense output at t0 + x hh."""
    n = y0.shape[0]
    f = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    work = np.empty(n)
    K = np.empty((7, n))
    Q = np.empty((n, 4))
    out = np.empty(n)
    m.rhs(t0, y0, p, contact, h, f)
    rk_step(t0, y0, f, hh, p, contact, h, K, y_new, f_new, work, 1.0, np.ones(n))
    for i in range(n):
        for c in range(4):
            acc = 0.0
            for j in range(7):
                acc += K[j, i] * _P[j, c]
            Q[i, c] = acc
    _dense(t0 + x * hh, t0, hh, y0, Q, n, out)
    return out


@njit(cache=True, nogil=True)
def _make_q(K, Q, n):
    """Dense-output coefficients of a Dormand-Prince step: scipy's K P."""
    for i in range(n):
        for c in range(4):
            acc = 0.0
            for j in range(7):
                acc += K[j, i] * _P[j, c]
            Q[i, c] = acc


@njit(cache=True, nogil=True)
def _clip_step(t, h_abs, t1):
    """(t_new, h) of a step of size h_abs from t that must not pass t1."""
    t_new = t + h_abs
    if t_new - t1 > 0:
        t_new = t1
    return t_new, t_new - t


#: a Dormand-Prince step accepted in contact with h C_c / m-bar above this is at its stability
#: limit (DP5's real stability interval ends at -3.3), so the impact transient has decayed below
#: the tolerance: the rest of the contact segment is stepped with Radau IIA (stiff=True).
SWITCH_HC = 2.0


@njit(cache=True, nogil=True)
def advance(p, y_in, contact, h, t0, t1, rtol, atol, sample_t, stop_on_penetration, ev, samples, y_out, extrema, stiff=False):
    """Integrate the hybrid model from t0 to t1 [s] in mode (contact, h), restarting at every
    terminal event in the new mode (the reference engine's loop, compiled).

    ev: (cap, 4) buffer for events (t, kind, z, zd); samples: (len(sample_t), 2) filled with
    (z, z') at sample_t; y_out: final state; extrema: (4,), (5,) or (8,) out zmin, zmax, zdmin, zdmax
    [, steps taken in contact mode [, Radau steps, their evaluations, Radau steps discarded for an event]].
    stiff: once the impact transient of a contact segment has decayed (a Dormand-Prince step
    accepted with h C_c / m-bar > SWITCH_HC), step the rest of the segment with Radau IIA
    (:mod:`magswim.engine._radau`). When a watched event changes sign across a Radau step, its
    root is found on the step's quintic Hermite and the step is retaken to end there; should
    that retaken step fail (Newton or error test), the step is discarded and the segment
    finishes with Dormand-Prince steps, which locate the event as the reference does.
    stiff=False: scipy's RK45 throughout, step for step.
    Returns (t_reached, contact, h, n_event, stopped, status, nfev, nsteps, nrejected).
    """
    n = NS
    y = y_in.copy()
    y_new = np.empty(n)
    f = np.empty(n)
    f_new = np.empty(n)
    work = np.empty(n)
    K = np.empty((7, n))
    Q = np.empty((n, 4))
    buf = np.zeros(n)
    f_old = np.empty(n)
    # Radau work
    J = np.empty((2, 2))
    Z = np.zeros((3, n))
    Zp = np.zeros((3, n))
    F = np.empty((3, n))
    W = np.empty((3, n))
    err_v = np.empty(n)
    sc_v = np.empty(n)
    fw = np.empty(n)
    yp_old = np.empty(n)
    newton_tol = max(10 * EPS / rtol, min(0.03, rtol**0.5))
    kinds = np.zeros(8, np.int64)
    dirs = np.zeros(8, np.int64)
    terms = np.zeros(8, np.int64)
    g = np.empty(8)
    g_new = np.empty(8)
    roots = np.empty(8)
    act = np.zeros(8, np.int64)
    cap = ev.shape[0]
    n_ev = 0
    ns = sample_t.shape[0]
    isamp = 0
    while isamp < ns and sample_t[isamp] < t0:
        isamp += 1
    t = t0
    zmin = zmax = y[0]
    zdmin = zdmax = y[1]
    nfev = 0
    nsteps = 0
    nrej = 0
    csteps = 0
    stopped = False
    status = ST_OK
    first_step = -1.0
    ok_loop = False
    cdamp = p[m.P_CC] / p[m.P_MBAR]
    n_radau = 0
    n_radau_fev = 0
    n_fallback = 0
    for _seg in range(100000):
        if t >= t1:
            ok_loop = True
            break
        nw = m.watched_events(contact, h, stop_on_penetration, kinds, dirs, terms)
        m.rhs(t, y, p, contact, h, f)
        nfev += 1
        if first_step > 0.0:
            h_abs = first_step
        else:
            h_abs = _initial_step(t, y, t1, f, rtol, atol, p, contact, h, work, f_new)
            nfev += 1
        for k in range(nw):
            g[k] = m.event_value(kinds[k], t, y, p)
        may_radau = stiff and contact != 0 and cdamp > 0.0
        radau = False
        r_have_prev = False  # a previous Radau step of this segment (for the Newton start)
        r_h_old = -1.0
        r_err_old = -1.0
        r_jac_current = False
        tp_prev = 0.0
        hp_prev = 1.0
        seg_steps = 0
        h_prev = 0.0  # size of the step before the current one
        h_last = 0.0
        terminated = False
        term_kind = -1
        while True:
            min_step = 10 * abs(np.nextafter(t, np.inf) - t)
            if h_abs < min_step:
                h_abs = min_step
            rejected = False
            failed = False
            step_radau = radau
            nf_before = nfev
            if step_radau:
                # ---- one Radau IIA step, scipy's controller
                r_safety = 0.9
                while True:
                    if h_abs < min_step:
                        failed = True
                        break
                    t_new, hh = _clip_step(t, h_abs, t1)
                    h_abs = hh
                    conv, n_iter, rate, err = _radau.attempt(t, y, f, hh, p, contact, h, J, r_have_prev, tp_prev, hp_prev,
                                                             yp_old, Zp, Z, F, W, sc_v, work, err_v, y_new, rtol, atol,
                                                             newton_tol)
                    nfev += 3 * n_iter
                    if not conv and not r_jac_current:  # slow Newton: a fresh Jacobian, then try again
                        _radau.jacobian(t, y, f, p, contact, h, atol, rtol, J, work, fw)
                        nfev += 2
                        r_jac_current = True
                        conv, n_iter, rate, err = _radau.attempt(t, y, f, hh, p, contact, h, J, r_have_prev, tp_prev,
                                                                 hp_prev, yp_old, Zp, Z, F, W, sc_v, work, err_v, y_new,
                                                                 rtol, atol, newton_tol)
                        nfev += 3 * n_iter
                    if not conv:
                        h_abs *= 0.5
                        continue
                    r_safety = 0.9 * (2 * _radau.NEWTON_MAXITER + 1) / (2 * _radau.NEWTON_MAXITER + n_iter)
                    if rejected and err > 1:
                        _radau.error_refined(t, y, Z, hh, J, err_v, p, contact, h, work, fw)
                        nfev += 1
                        err = _radau.norm_scaled(err_v, y, y_new, rtol, atol)
                    if err > 1:
                        fac = _radau.predict_factor(h_abs, r_h_old, err, r_err_old)
                        h_abs *= max(_radau.MIN_FACTOR, r_safety * fac)
                        rejected = True
                        nrej += 1
                        continue
                    break
                if not failed:
                    recompute_jac = n_iter > 2 and rate > 1e-3
                    fac = min(_radau.MAX_FACTOR, r_safety * _radau.predict_factor(h_abs, r_h_old, err, r_err_old))
                    m.rhs(t_new, y_new, p, contact, h, f_new)
                    nfev += 1
                    r_h_old = h_abs
                    r_err_old = err
                    h_next = h_abs * fac
            else:
                # ---- one scipy RK45 step
                while True:
                    if h_abs < min_step:
                        failed = True
                        break
                    t_new, hh = _clip_step(t, h_abs, t1)
                    h_abs = hh
                    err = rk_step(t, y, f, hh, p, contact, h, K, y_new, f_new, work, rtol, atol)
                    nfev += 6
                    if err < 1:
                        if err == 0:
                            factor = MAX_FACTOR
                        else:
                            factor = min(MAX_FACTOR, SAFETY * err ** ERR_EXP)
                        if rejected:
                            factor = min(1.0, factor)
                        h_next = h_abs * factor
                        break
                    h_abs *= max(MIN_FACTOR, SAFETY * err ** ERR_EXP)
                    rejected = True
                    nrej += 1
            if failed:
                status = ST_FAILED
                break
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
                n_radau_fev += nfev - nf_before
            r_event = -1
            if step_radau and na > 0:
                # an event inside a Radau step: its root on the step's quintic Hermite, then the
                # step is taken again to end exactly there (order 5 at the event)
                all_term = True
                for a in range(na):
                    if not terms[act[a]]:
                        all_term = False
                located = False
                if all_term:
                    t_e = t_new
                    for a in range(na):
                        r = _brentq_event(kinds[act[a]], t, t_new, t, hh, y, Q, p, buf, True, f, y_new, f_new)
                        if a == 0 or r < t_e:
                            t_e = r
                            r_event = kinds[act[a]]
                    h_e = t_e - t
                    if h_e > 0.0:
                        nf_before = nfev
                        conv, n_iter, rate, err = _radau.attempt(t, y, f, h_e, p, contact, h, J, r_have_prev, tp_prev,
                                                                 hp_prev, yp_old, Zp, Z, F, W, sc_v, work, err_v, y_new,
                                                                 rtol, atol, newton_tol)
                        nfev += 3 * n_iter
                        if conv and err <= 1.0:
                            m.rhs(t_e, y_new, p, contact, h, f_new)
                            nfev += 1
                            located = True
                            t_new = t_e
                            hh = h_e
                            recompute_jac = False
                        n_radau_fev += nfev - nf_before
                if not located:
                    # discard the step and finish the segment with Dormand-Prince steps, which
                    # locate the event as the reference does
                    radau = False
                    may_radau = False
                    h_abs = min(h_abs, SWITCH_HC / cdamp)
                    n_fallback += 1
                    continue
                na = 0
            nsteps += 1
            seg_steps += 1
            if contact:
                csteps += 1
            h_prev = h_last
            h_last = hh
            t_old = t
            # y_old lives in `work` from here on (dense output)
            if step_radau:
                n_radau += 1
                for i in range(n):
                    yp_old[i] = y[i]
                    for s_ in range(3):
                        Zp[s_, i] = Z[s_, i]
                tp_prev = t
                hp_prev = hh
                r_have_prev = True
                if recompute_jac:
                    _radau.jacobian(t_new, y_new, f_new, p, contact, h, atol, rtol, J, work, fw)
                    nfev += 2
                    r_jac_current = True
                else:
                    r_jac_current = False
            for i in range(n):
                work[i] = y[i]
                y[i] = y_new[i]
                f_old[i] = f[i]
                f[i] = f_new[i]
            t = t_new
            t_end = t
            h_abs = h_next
            have_q = False
            # ---- events (Dormand-Prince steps only)
            if na > 0:
                _make_q(K, Q, n)
                have_q = True
                for a in range(na):
                    roots[a] = _brentq_event(kinds[act[a]], t_old, t, t_old, hh, work, Q, p, buf, False, f_old, y, f)
                # sort the active events by root (insertion sort, few entries)
                for a in range(1, na):
                    r = roots[a]
                    e = act[a]
                    b = a - 1
                    while b >= 0 and roots[b] > r:
                        roots[b + 1] = roots[b]
                        act[b + 1] = act[b]
                        b -= 1
                    roots[b + 1] = r
                    act[b + 1] = e
                for a in range(na):
                    k = act[a]
                    _dense(roots[a], t_old, hh, work, Q, 2, buf)
                    if n_ev < cap:
                        ev[n_ev, 0] = roots[a]
                        ev[n_ev, 1] = kinds[k]
                        ev[n_ev, 2] = buf[0]
                        ev[n_ev, 3] = buf[1]
                    n_ev += 1
                    zmin = min(zmin, buf[0])
                    zmax = max(zmax, buf[0])
                    if terms[k]:
                        terminated = True
                        term_kind = kinds[k]
                        t_end = roots[a]
                        _dense(t_end, t_old, hh, work, Q, n, y)
                        break
            if r_event >= 0:
                if n_ev < cap:
                    ev[n_ev, 0] = t
                    ev[n_ev, 1] = r_event
                    ev[n_ev, 2] = y[0]
                    ev[n_ev, 3] = y[1]
                n_ev += 1
                terminated = True
                term_kind = r_event
            # ---- samples in [t_old, t_end]
            while isamp < ns and sample_t[isamp] <= t_end:
                if step_radau:
                    _radau.hermite(sample_t[isamp], t_old, hh, work, f_old, y, f, buf)
                else:
                    if not have_q:
                        _make_q(K, Q, n)
                        have_q = True
                    _dense(sample_t[isamp], t_old, hh, work, Q, 2, buf)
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
            for k in range(nw):
                g[k] = g_new[k]
            if t - t1 >= 0:
                break
            if may_radau and not radau and hh * cdamp > SWITCH_HC:
                radau = True
                _radau.jacobian(t, y, f, p, contact, h, atol, rtol, J, work, fw)
                nfev += 2
                r_jac_current = True
        if status != ST_OK:
            break
        if n_ev > cap:
            status = ST_TOO_MANY
            break
        if terminated:
            if term_kind == m.EV_PENETRATION:
                stopped = True
                ok_loop = True
                break
            if term_kind == m.EV_EXIT_BOTTOM:
                stopped = True
                status = ST_PENETRATED
                break
            contact, h = m.mode_after(term_kind, contact, h)
            first_step = -1.0
            if seg_steps >= 2:
                first_step = max(min(h_prev, t1 - t), 1e-14 * max(abs(t), 1.0))
                if first_step > t1 - t:
                    first_step = t1 - t
            if t1 - t <= 1e-15 * max(abs(t1), 1.0):
                t = t1
    if not ok_loop and status == ST_OK:
        status = ST_TOO_MANY
    for i in range(n):
        y_out[i] = y[i]
    extrema[0] = zmin
    extrema[1] = zmax
    extrema[2] = zdmin
    extrema[3] = zdmax
    if extrema.shape[0] > 4:
        extrema[4] = csteps
    if extrema.shape[0] > 7:
        extrema[5] = n_radau
        extrema[6] = n_radau_fev
        extrema[7] = n_fallback
    return t, contact, h, n_ev, stopped, status, nfev, nsteps, nrej
