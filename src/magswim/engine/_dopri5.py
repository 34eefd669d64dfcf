"""Dormand-Prince 5(4), scipy's ``RK45``, as a stepper of the shared loop (:mod:`._loop`).

The method is data (the Butcher tableau ``_C, _A, _B``, the error estimator ``_E``, the
dense-output matrix ``_P``, order 5 with an order-4 error estimate), one step :func:`rk_step`
and the step-size control :func:`control`, which the loop combines into an accepted step with
scipy's error control: error norm
``RMS(err / (atol + rtol max(|y|, |y_new|)))``, safety 0.9, factors 0.2..10, exponent -1/5,
scipy's initial-step selection and its quartic dense output. With the same tolerances it
follows ``solve_ivp(method="RK45")`` step for step. Every evaluation is the model's own
``rhs``; nothing of the physics is restated here. SI units.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics import model as m
from ..physics._jit import kernel

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERR_EXP = -1.0 / 5.0
NS = m.N_STATE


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


@kernel
def initial_step(t0, y0, t_bound, f0, rtol, atol, p, contact, h, work, f1):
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


@kernel
def dense(tt, t_old, hh, y_old, Q, ncomp, out):
    """scipy's RkDenseOutput: y_old + h Q (x, x^2, x^3, x^4), x = (t - t_old)/h, first ncomp components."""
    x = (tt - t_old) / hh
    x2 = x * x
    x3 = x2 * x
    x4 = x3 * x
    for i in range(ncomp):
        out[i] = y_old[i] + hh * (Q[i, 0] * x + Q[i, 1] * x2 + Q[i, 2] * x3 + Q[i, 3] * x4)


@kernel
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

@kernel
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


@kernel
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
    make_q(K, Q, n)
    dense(t0 + x * hh, t0, hh, y0, Q, n, out)
    return out


@kernel
def make_q(K, Q, n):
    """Dense-output coefficients of a step: scipy's K P."""
    for i in range(n):
        for c in range(4):
            acc = 0.0
            for j in range(7):
                acc += K[j, i] * _P[j, c]
            Q[i, c] = acc


@kernel
def control(err, h_abs, rejected):
    """scipy's RK45 step-size control after a step of size h_abs with error norm ``err``:
    (accepted, the next step size). Scalars only: the loop calls :func:`rk_step` itself, so that
    no array passes through an extra call level in every step (numba counts references there)."""
    if err < 1:
        if err == 0:
            factor = MAX_FACTOR
        else:
            factor = min(MAX_FACTOR, SAFETY * err ** ERR_EXP)
        if rejected:
            factor = min(1.0, factor)
        return True, h_abs * factor
    return False, h_abs * max(MIN_FACTOR, SAFETY * err ** ERR_EXP)
