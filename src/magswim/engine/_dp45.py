"""Compiled Dormand-Prince 5(4) with event location: the integrator of the fast engine.

The algorithm is scipy's ``RK45`` step for step (the same Butcher tableau, error
norm ``RMS(err / (atol + rtol max(|y|, |y_new|)))``, safety 0.9, factors 0.2..10,
exponent -1/5, the same initial-step selection and the same quartic dense
output), and scipy's ``solve_ivp`` event handling (sign change of the event
function between step ends, root by Brent's method on the dense output with
xtol = rtol = 4 eps, the first terminal event ends the segment). With the same
tolerances it follows the reference engine's step sequence to round-off, so the
two engines agree to far better than the tolerance.

Every right-hand side, event function and mode rule is the model's own compiled
kernel (:mod:`magswim.physics.model`); nothing of the physics is restated here.
All quantities SI (time in s, state components as in the model).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics import model as m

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
def _event_at(kind, tt, t_old, hh, y_old, Q, p, buf):
    _dense(tt, t_old, hh, y_old, Q, 2, buf)
    return m.event_value(kind, tt, buf, p)


@njit(cache=True, nogil=True)
def _brentq_event(kind, xa, xb, t_old, hh, y_old, Q, p, buf):
    """scipy's brentq (Zeros/brentq.c, xtol = rtol = 4 eps, 100 iterations) on the dense event function."""
    xtol = 4 * EPS
    rtol = 4 * EPS
    xpre = xa
    xcur = xb
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    fpre = _event_at(kind, xpre, t_old, hh, y_old, Q, p, buf)
    fcur = _event_at(kind, xcur, t_old, hh, y_old, Q, p, buf)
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
        fcur = _event_at(kind, xcur, t_old, hh, y_old, Q, p, buf)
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

# ------------------------------------------------------------------ contact phase: exponential RK
@njit(cache=True, nogil=True)
def _phis(x, out):
    """phi_0..phi_5 of x (phi_0 = e^x, phi_{k+1}(x) = (phi_k(x) - 1/k!)/x), by series for |x| < 1."""
    if abs(x) < 1.0:
        fact = 1.0
        for k in range(6):
            if k > 0:
                fact *= k
            term = 1.0 / fact
            s = term
            for j in range(1, 20):
                term *= x / (j + k)
                s += term
            out[k] = s
    else:
        out[0] = math.exp(x)
        fact = 1.0
        for k in range(5):
            if k > 0:
                fact *= k
            out[k + 1] = (out[k] - 1.0 / fact) / x


@njit(cache=True, nogil=True)
def _nonlin(t, y, p, contact, h, c, out):
    """N = f - L y with L the linear part of the contact phase: z' = v exactly, v' = -c v + N_1."""
    m.rhs(t, y, p, contact, h, out)
    out[0] -= y[1]
    out[1] += c * y[1]


@njit(cache=True, nogil=True)
def _phi_vec(s, ph, k, Nv, w, out):
    """out += w * s * Phi_k(sL) N, with ph = phi_0..5(-c s); L = [[0, 1], [0, -c]] on (z, v), 0 elsewhere."""
    fk = 1.0
    for j in range(2, k + 1):
        fk *= j
    out[0] += w * s * (Nv[0] / fk + s * ph[k + 1] * Nv[1])
    out[1] += w * s * ph[k] * Nv[1]
    for i in range(2, Nv.shape[0]):
        out[i] += w * s * Nv[i] / fk


@njit(cache=True, nogil=True)
def _exp_vec(s, ph, y, out):
    """out = E(s) y = exp(sL) y."""
    out[0] = y[0] + s * ph[1] * y[1]
    out[1] = ph[0] * y[1]
    for i in range(2, y.shape[0]):
        out[i] = y[i]


@njit(cache=True, nogil=True)
def etd4_step(t, y, Nu, hh, p, contact, h, c, ph1, ph2, out, Na, Nb, Nc, a, b, cc, tmp):
    """One Cox-Matthews ETDRK4 step for the contact phase (exact in the linear damper and z' = v;
    classical RK4 weights for the running integrals). Nu = N(t, y) given; ph1, ph2 = phi_0..5 at
    -c hh and -c hh/2; 3 evaluations."""
    s2 = hh / 2
    _exp_vec(s2, ph2, y, a)
    _phi_vec(s2, ph2, 1, Nu, 1.0, a)
    _nonlin(t + s2, a, p, contact, h, c, Na)
    _exp_vec(s2, ph2, y, b)
    _phi_vec(s2, ph2, 1, Na, 1.0, b)
    _nonlin(t + s2, b, p, contact, h, c, Nb)
    for i in range(y.shape[0]):
        tmp[i] = 2 * Nb[i] - Nu[i]
    _exp_vec(s2, ph2, a, cc)
    _phi_vec(s2, ph2, 1, tmp, 1.0, cc)
    _nonlin(t + hh, cc, p, contact, h, c, Nc)
    _exp_vec(hh, ph1, y, out)
    # F1 = Phi1 - 3 Phi2 + 4 Phi3 ; F2 = Phi2 - 2 Phi3 (on N_a + N_b, times 2) ; F3 = -Phi2 + 4 Phi3
    _phi_vec(hh, ph1, 1, Nu, 1.0, out)
    _phi_vec(hh, ph1, 2, Nu, -3.0, out)
    _phi_vec(hh, ph1, 3, Nu, 4.0, out)
    for i in range(y.shape[0]):
        tmp[i] = Na[i] + Nb[i]
    _phi_vec(hh, ph1, 2, tmp, 2.0, out)
    _phi_vec(hh, ph1, 3, tmp, -4.0, out)
    _phi_vec(hh, ph1, 2, Nc, -1.0, out)
    _phi_vec(hh, ph1, 3, Nc, 4.0, out)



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
def _etd_pair(t, y, f, hh, p, contact, h, c, y_new, f_new, ym, E, PH, rtol, atol):
    """Contact-phase step: ETDRK4 over hh and over two hh/2, Richardson error estimate and local
    extrapolation (y_new = y_2 + (y_2 - y_1)/15); ym = the state at mid-step (for dense output).
    f = rhs(t, y) given; f_new = rhs(t + hh, y_new) returned. Returns scipy's error norm."""
    n = y.shape[0]
    Nu = E[0]
    yf = E[1]
    Nm = E[8]
    for i in range(n):
        Nu[i] = f[i]
    Nu[0] -= y[1]
    Nu[1] += c * y[1]
    _phis(-c * hh, PH[0])
    _phis(-c * hh / 2, PH[1])
    _phis(-c * hh / 4, PH[2])
    etd4_step(t, y, Nu, hh, p, contact, h, c, PH[0], PH[1], yf, E[2], E[3], E[4], E[5], E[6], E[7], Nm)
    etd4_step(t, y, Nu, hh / 2, p, contact, h, c, PH[1], PH[2], ym, E[2], E[3], E[4], E[5], E[6], E[7], Nm)
    _nonlin(t + hh / 2, ym, p, contact, h, c, Nm)
    etd4_step(t + hh / 2, ym, Nm, hh / 2, p, contact, h, c, PH[1], PH[2], y_new, E[2], E[3], E[4], E[5], E[6], E[7], E[0])
    s2 = 0.0
    for i in range(n):
        e = (y_new[i] - yf[i]) / 15.0
        y_new[i] += e
        sc = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
        q = e / sc
        s2 += q * q
    m.rhs(t + hh, y_new, p, contact, h, f_new)
    return math.sqrt(s2 / n)


@njit(cache=True, nogil=True)
def _make_q(use_etd, K, Q, y_old, y_new, ym, f_old, f_new, hh):
    """Dense-output coefficients: scipy's K P for Dormand-Prince steps; for exponential steps the
    quartic through y_old, ym (mid-step), y_new with the slopes f_old, f_new at the ends."""
    n = y_old.shape[0]
    if not use_etd:
        for i in range(n):
            for c in range(4):
                acc = 0.0
                for j in range(7):
                    acc += K[j, i] * _P[j, c]
                Q[i, c] = acc
        return
    for i in range(n):
        f0 = f_old[i]
        a = (y_new[i] - y_old[i]) / hh - f0
        b = (ym[i] - y_old[i]) / hh - f0 / 2
        cc = f_new[i] - f0
        q3 = 2 * cc - 8 * a + 16 * b
        q2 = cc - 2 * a - 2 * q3
        Q[i, 0] = f0
        Q[i, 1] = a - q2 - q3
        Q[i, 2] = q2
        Q[i, 3] = q3


@njit(cache=True, nogil=True)
def advance(p, y_in, contact, h, t0, t1, rtol, atol, sample_t, stop_on_penetration, ev, samples, y_out, extrema, stiff=False):
    """Integrate the hybrid model from t0 to t1 [s] in mode (contact, h), restarting at every
    terminal event in the new mode (the reference engine's loop, compiled).

    ev: (cap, 4) buffer for events (t, kind, z, zd); samples: (len(sample_t), 2) filled with
    (z, z') at sample_t; y_out: final state; extrema: (4,) or (5,) out zmin, zmax, zdmin, zdmax [, steps taken in contact mode].
    stiff: in contact mode, step with the exponential pair of :func:`_etd_pair` instead of
    Dormand-Prince (exact in the stiff damper term; a different step sequence from scipy's).
    Returns (t_reached, contact, h, n_events, stopped, status, nfev, nsteps, nrejected).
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
    ym = np.empty(n)
    f_old = np.empty(n)
    E = np.empty((9, n))  # ETD work vectors
    PH = np.empty((3, 6))  # phi functions at -c h, -c h/2, -c h/4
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
        use_etd = stiff and contact != 0 and p[m.P_CC] > 0.0
        cdamp = p[m.P_CC] / p[m.P_MBAR]
        seg_steps = 0
        h_prev = 0.0  # size of the step before the current one
        h_last = 0.0
        terminated = False
        term_kind = -1
        while True:
            # ---- one scipy RK45 step
            min_step = 10 * abs(np.nextafter(t, np.inf) - t)
            if h_abs < min_step:
                h_abs = min_step
            rejected = False
            failed = False
            while True:
                if h_abs < min_step:
                    failed = True
                    break
                t_new = t + h_abs
                if t_new - t1 > 0:
                    t_new = t1
                hh = t_new - t
                h_abs = abs(hh)
                if use_etd:
                    err = _etd_pair(t, y, f, hh, p, contact, h, cdamp, y_new, f_new, ym, E, PH, rtol, atol)
                    nfev += 11
                else:
                    err = rk_step(t, y, f, hh, p, contact, h, K, y_new, f_new, work, rtol, atol)
                    nfev += 6
                if err < 1:
                    if err == 0:
                        factor = MAX_FACTOR
                    else:
                        factor = min(MAX_FACTOR, SAFETY * err ** ERR_EXP)
                    if rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    break
                h_abs *= max(MIN_FACTOR, SAFETY * err ** ERR_EXP)
                rejected = True
                nrej += 1
            if failed:
                status = ST_FAILED
                break
            nsteps += 1
            seg_steps += 1
            if contact:
                csteps += 1
            h_prev = h_last
            h_last = hh
            t_old = t
            # y_old lives in `work` from here on (dense output)
            for i in range(n):
                work[i] = y[i]
                y[i] = y_new[i]
                f_old[i] = f[i]
                f[i] = f_new[i]
            t = t_new
            t_end = t
            have_q = False
            # ---- events
            for k in range(nw):
                if kinds[k] == m.EV_TORQUE and not use_etd and p[m.P_OMEGA] > 0.0:
                    # the torque at the step end is in the FSAL derivative: f[8] = -T_paper omega
                    # (same sign, so the same events; the root itself is found on event_value)
                    g_new[k] = -f[8] / p[m.P_OMEGA]
                else:
                    g_new[k] = m.event_value(kinds[k], t, y, p)
            na = 0
            for k in range(nw):
                up = g[k] <= 0 and g_new[k] >= 0
                down = g[k] >= 0 and g_new[k] <= 0
                if (up and dirs[k] > 0) or (down and dirs[k] < 0) or ((up or down) and dirs[k] == 0):
                    act[na] = k
                    na += 1
            if na > 0:
                _make_q(use_etd, K, Q, work, y, ym, f_old, f, hh)
                have_q = True
                for a in range(na):
                    roots[a] = _brentq_event(kinds[act[a]], t_old, t, t_old, hh, work, Q, p, buf)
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
            # ---- samples in [t_old, t_end]
            while isamp < ns and sample_t[isamp] <= t_end:
                if not have_q:
                    _make_q(use_etd, K, Q, work, y, ym, f_old, f, hh)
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
    return t, contact, h, n_ev, stopped, status, nfev, nsteps, nrej


@njit(cache=True, nogil=True)
def etd_fixed_steps(p, y0, contact, h, t0, t1, nsteps):
    """nsteps equal ETDRK4 steps in a fixed mode (order test of the contact-phase scheme)."""
    n = y0.shape[0]
    c = p[m.P_CC] / p[m.P_MBAR] if contact else 0.0
    y = y0.copy()
    Nu = np.empty(n)
    out = np.empty(n)
    Na = np.empty(n)
    Nb = np.empty(n)
    Nc = np.empty(n)
    a = np.empty(n)
    b = np.empty(n)
    cc = np.empty(n)
    tmp = np.empty(n)
    hh = (t1 - t0) / nsteps
    ph1 = np.empty(6)
    ph2 = np.empty(6)
    _phis(-c * hh, ph1)
    _phis(-c * hh / 2, ph2)
    for k in range(nsteps):
        _nonlin(t0 + k * hh, y, p, contact, h, c, Nu)
        etd4_step(t0 + k * hh, y, Nu, hh, p, contact, h, c, ph1, ph2, out, Na, Nb, Nc, a, b, cc, tmp)
        for i in range(n):
            y[i] = out[i]
    return y
