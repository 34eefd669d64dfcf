"""Radau IIA (order 5) for the resting part of the contact phase: the stiff integrator of the
fast engine.

While the flap rests on the wall the contact damper makes eq. (2) stiff: z'' has the term
-(C_c / m-bar) z' with C_c / m-bar ~ 2e4 1/s, and an explicit Dormand-Prince step is held at
its stability limit (h C_c / m-bar ~ 3) although the solution varies slowly. This module is
scipy's ``Radau`` method (three-stage Radau IIA collocation, simplified Newton on the
transformed system with one real and one complex block, the embedded error estimate of
Hairer & Wanner, and their predictive step-size controller), compiled and specialised to the
model's state:

* only (z, z') enter the Newton iteration, with a 2x2 Jacobian J taken by finite differences
  of the model's own ``rhs``; the real and complex 2x2 systems are solved in closed form;
* the running integrals y[2:] never feed back into the dynamics, so their Jacobian rows are
  left out (a W-method in those rows): their stage values are then exactly the collocation
  quadrature h A F of the integrands, and their error estimate the difference between the
  order-5 and the embedded quadrature;
* dense output is the quintic Hermite interpolant of z through (z, z', z'') at both ends of the
  step (z' its derivative), of order 6 in z and 5 in z' (the collocation cubic is of order 3).

Nothing of the physics is restated: every evaluation is ``model.rhs``. SI units.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from ..physics import model as m
from ..physics._jit import inline_kernel, kernel
from ._common import Count, clip_step

S6 = 6.0**0.5
C = np.array([(4 - S6) / 10, (4 + S6) / 10, 1.0])
E = np.array([-13 - 7 * S6, -13 + 7 * S6, -1.0]) / 3
MU_REAL = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
MU_COMPLEX = (3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3))) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
T = np.array([
    [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
    [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
    [1.0, 1.0, 0.0]])
TI = np.array([
    [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
    [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
    [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
P = np.array([
    [13 / 3 + 7 * S6 / 3, -23 / 3 - 22 * S6 / 3, 10 / 3 + 5 * S6],
    [13 / 3 - 7 * S6 / 3, -23 / 3 + 22 * S6 / 3, 10 / 3 - 5 * S6],
    [1 / 3, -8 / 3, 10 / 3]])
NEWTON_MAXITER = 6
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
NS = m.N_STATE


def tableau():
    """(C, A, b) of the three-stage Radau IIA method, A = T diag(1/mu) T^-1 (for tests)."""
    lam = np.array([[MU_REAL, 0, 0], [0, MU_COMPLEX.real, -MU_COMPLEX.imag], [0, MU_COMPLEX.imag, MU_COMPLEX.real]])
    A = T @ np.linalg.inv(lam) @ TI
    return C.copy(), A, A[-1].copy()


@kernel
def jacobian(t, y, f, p, contact, h, atol, rtol, J, work, fw):
    """J[2, 2] = d(z', z'')/d(z, z') at (t, y) by forward differences of ``model.rhs`` (2 evaluations)."""
    for i in range(NS):
        work[i] = y[i]
    for j in range(2):
        scale = max(abs(y[j]), atol[j] / rtol)
        dj = 1e-7 * scale
        work[j] = y[j] + dj
        dj = work[j] - y[j]
        m.rhs(t, work, p, contact, h, fw)
        J[0, j] = (fw[0] - f[0]) / dj
        J[1, j] = (fw[1] - f[1]) / dj
        work[j] = y[j]


@kernel
def _solve2(a00, a01, a10, a11, b0, b1):
    det = a00 * a11 - a01 * a10
    return (a11 * b0 - a01 * b1) / det, (a00 * b1 - a10 * b0) / det


@kernel
def collocation(t, y, hh, p, contact, h, J, Z, F, W, scale, tol, work):
    """Solve the collocation system for the stage increments Z[3, n] (initial guess in Z) by
    scipy's simplified Newton iteration. Returns (converged, iterations, rate)."""
    mr = MU_REAL / hh
    mc = MU_COMPLEX / hh
    n = NS
    for i in range(n):
        for k in range(3):
            W[k, i] = TI[k, 0] * Z[0, i] + TI[k, 1] * Z[1, i] + TI[k, 2] * Z[2, i]
    # (mr I - J) and (mc I - J), 2x2
    r00, r01, r10, r11 = mr - J[0, 0], -J[0, 1], -J[1, 0], mr - J[1, 1]
    c00, c01, c10, c11 = mc - J[0, 0], -J[0, 1] + 0j, -J[1, 0] + 0j, mc - J[1, 1]
    dw_old = -1.0
    rate = -1.0
    converged = False
    k_done = 0
    for k in range(NEWTON_MAXITER):
        k_done = k + 1
        for s in range(3):
            for i in range(n):
                work[i] = y[i] + Z[s, i]
            m.rhs(t + C[s] * hh, work, p, contact, h, F[s])
        finite = True
        for s in range(3):
            for i in range(n):
                if not math.isfinite(F[s, i]):
                    finite = False
        if not finite:
            break
        acc = 0.0
        fr0 = fr1 = 0.0
        fc0 = fc1 = 0j
        for i in range(n):
            f_real = TI[0, 0] * F[0, i] + TI[0, 1] * F[1, i] + TI[0, 2] * F[2, i] - mr * W[0, i]
            tc1 = TI[1, 0] * F[0, i] + TI[1, 1] * F[1, i] + TI[1, 2] * F[2, i]
            tc2 = TI[2, 0] * F[0, i] + TI[2, 1] * F[1, i] + TI[2, 2] * F[2, i]
            f_cplx = (tc1 + 1j * tc2) - mc * (W[1, i] + 1j * W[2, i])
            if i == 0:
                fr0 = f_real
                fc0 = f_cplx
            elif i == 1:
                fr1 = f_real
                fc1 = f_cplx
            else:
                d0 = f_real / mr
                dc = f_cplx / mc
                W[0, i] += d0
                W[1, i] += dc.real
                W[2, i] += dc.imag
                q0 = d0 / scale[i]
                q1 = dc.real / scale[i]
                q2 = dc.imag / scale[i]
                acc += q0 * q0 + q1 * q1 + q2 * q2
        d0a, d0b = _solve2(r00, r01, r10, r11, fr0, fr1)
        dca, dcb = _solve2(c00, c01, c10, c11, fc0, fc1)
        W[0, 0] += d0a
        W[0, 1] += d0b
        W[1, 0] += dca.real
        W[1, 1] += dcb.real
        W[2, 0] += dca.imag
        W[2, 1] += dcb.imag
        s0 = scale[0]
        s1 = scale[1]
        acc += ((d0a / s0) ** 2 + (dca.real / s0) ** 2 + (dca.imag / s0) ** 2
                + (d0b / s1) ** 2 + (dcb.real / s1) ** 2 + (dcb.imag / s1) ** 2)
        dw = math.sqrt(acc / (3 * n))
        if dw_old >= 0.0:
            rate = dw / dw_old
        if rate >= 0.0 and (rate >= 1.0 or rate ** (NEWTON_MAXITER - k) / (1 - rate) * dw > tol):
            break  # diverging or too slow to converge: not converged
        for i in range(n):
            for s in range(3):
                Z[s, i] = T[s, 0] * W[0, i] + T[s, 1] * W[1, i] + T[s, 2] * W[2, i]
        if dw == 0.0 or (rate >= 0.0 and rate / (1 - rate) * dw < tol):
            converged = True
            break
        dw_old = dw
    return converged, k_done, rate


@kernel
def error_vector(f, Z, hh, J, err):
    """scipy's Radau error estimate (mu_real/h I - J)^-1 (f + Z^T E / h); J enters the (z, z')
    block only (the integrals' rows are left out, see the module notes)."""
    mr = MU_REAL / hh
    for i in range(NS):
        err[i] = f[i] + (E[0] * Z[0, i] + E[1] * Z[1, i] + E[2] * Z[2, i]) / hh
    a, b = _solve2(mr - J[0, 0], -J[0, 1], -J[1, 0], mr - J[1, 1], err[0], err[1])
    err[0] = a
    err[1] = b
    for i in range(2, NS):
        err[i] = err[i] / mr


@kernel
def error_refined(t, y, Z, hh, J, err, p, contact, h, work, fw):
    """scipy's second error estimate after a rejection: (mu_real/h I - J)^-1 (f(t, y + err) + Z^T E / h)."""
    for i in range(NS):
        work[i] = y[i] + err[i]
    m.rhs(t, work, p, contact, h, fw)
    error_vector(fw, Z, hh, J, err)


@kernel
def norm_scaled(err, y, y_new, rtol, atol):
    s = 0.0
    for i in range(NS):
        sc = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
        q = err[i] / sc
        s += q * q
    return math.sqrt(s / NS)


@kernel
def predict_factor(h_abs, h_abs_old, err, err_old):
    """scipy's (Hairer-Wanner/Gustafsson) predictive step-size factor; *_old < 0 means none."""
    if err_old < 0.0 or h_abs_old < 0.0 or err == 0.0:
        mult = 1.0
    else:
        mult = h_abs / h_abs_old * (err_old / err) ** 0.25
    if err == 0.0:
        return MAX_FACTOR
    return min(1.0, mult) * err ** -0.25


@kernel
def extrapolate(t, hh, t_prev, h_prev, y_prev_old, Z_prev, y, Z0):
    """Initial stage guess: the previous step's collocation cubic at t + C h, minus y (scipy)."""
    for s in range(3):
        x = (t + C[s] * hh - t_prev) / h_prev
        x2 = x * x
        x3 = x2 * x
        for i in range(NS):
            q0 = Z_prev[0, i] * P[0, 0] + Z_prev[1, i] * P[1, 0] + Z_prev[2, i] * P[2, 0]
            q1 = Z_prev[0, i] * P[0, 1] + Z_prev[1, i] * P[1, 1] + Z_prev[2, i] * P[2, 1]
            q2 = Z_prev[0, i] * P[0, 2] + Z_prev[1, i] * P[1, 2] + Z_prev[2, i] * P[2, 2]
            Z0[s, i] = y_prev_old[i] + q0 * x + q1 * x2 + q2 * x3 - y[i]


@kernel
def start_guess(have_prev, t, hh, t_prev, h_prev, y_prev_old, Z_prev, y, Z0):
    """Newton's start: :func:`extrapolate` from the previous Radau step if there is one, else zero."""
    if have_prev:
        extrapolate(t, hh, t_prev, h_prev, y_prev_old, Z_prev, y, Z0)
    else:
        for s in range(3):
            for i in range(NS):
                Z0[s, i] = 0.0


@kernel
def attempt(t, y, f, hh, p, contact, h, J, have_prev, t_prev, h_prev, y_prev_old, Z_prev, Z, F, W, scale, work, err_v,
            y_new, rtol, atol, newton_tol):
    """One try of a step hh from (t, y), f = rhs(t, y), with the current Jacobian J: Newton's start
    (:func:`start_guess`), the collocation system, y_new = y + Z[2] and the error vector err_v.
    Returns (converged, Newton iterations, rate, scaled error norm; inf when not converged)."""
    start_guess(have_prev, t, hh, t_prev, h_prev, y_prev_old, Z_prev, y, Z)
    for i in range(NS):
        scale[i] = atol[i] + abs(y[i]) * rtol
    conv, n_iter, rate = collocation(t, y, hh, p, contact, h, J, Z, F, W, scale, newton_tol, work)
    if not conv:
        return False, n_iter, rate, math.inf
    for i in range(NS):
        y_new[i] = y[i] + Z[2, i]
    error_vector(f, Z, hh, J, err_v)
    return True, n_iter, rate, norm_scaled(err_v, y, y_new, rtol, atol)


@kernel
def hermite(tt, t_old, hh, y_old, f_old, y_new, f_new, out):
    """(z, z') at tt from the quintic Hermite interpolant of z with z, z' = f[0], z'' = f[1] at
    both step ends (order 6 in z, 5 in z')."""
    x = (tt - t_old) / hh
    x2 = x * x
    x3 = x2 * x
    x4 = x3 * x
    x5 = x4 * x
    h0 = 1 - 10 * x3 + 15 * x4 - 6 * x5
    h1 = x - 6 * x3 + 8 * x4 - 3 * x5
    h2 = 0.5 * x2 - 1.5 * x3 + 1.5 * x4 - 0.5 * x5
    h3 = 10 * x3 - 15 * x4 + 6 * x5
    h4 = -4 * x3 + 7 * x4 - 3 * x5
    h5 = 0.5 * x3 - x4 + 0.5 * x5
    d0 = -30 * x2 + 60 * x3 - 30 * x4
    d1 = 1 - 18 * x2 + 32 * x3 - 15 * x4
    d2 = x - 4.5 * x2 + 6 * x3 - 2.5 * x4
    d3 = -d0
    d4 = -12 * x2 + 28 * x3 - 15 * x4
    d5 = 1.5 * x2 - 4 * x3 + 2.5 * x4
    za, va, aa = y_old[0], f_old[0], f_old[1]
    zb, vb, ab = y_new[0], f_new[0], f_new[1]
    out[0] = h0 * za + hh * h1 * va + hh * hh * h2 * aa + h3 * zb + hh * h4 * vb + hh * hh * h5 * ab
    out[1] = (d0 * za + d3 * zb) / hh + d1 * va + hh * d2 * aa + d4 * vb + hh * d5 * ab


@kernel
def fixed_steps(p, y0, contact, h, t0, t1, nsteps):
    """nsteps equal Radau IIA steps in a fixed mode, Newton to round-off (order test). Returns y(t1)."""
    y = y0.copy()
    f = np.empty(NS)
    J = np.empty((2, 2))
    Z = np.zeros((3, NS))
    F = np.empty((3, NS))
    W = np.empty((3, NS))
    work = np.empty(NS)
    fw = np.empty(NS)
    atol = np.full(NS, 1e-12)
    scale = np.ones(NS)
    hh = (t1 - t0) / nsteps
    for k in range(nsteps):
        t = t0 + k * hh
        m.rhs(t, y, p, contact, h, f)
        jacobian(t, y, f, p, contact, h, atol, 1e-8, J, work, fw)
        for s in range(3):
            for i in range(NS):
                Z[s, i] = 0.0
        for i in range(NS):
            scale[i] = 1e-13 * abs(y[i]) + 1e-30
        # Newton restarted from its last iterate until converged to round-off (the running
        # integrals are updated from the stages of the previous iterate, so they lag by one)
        for _ in range(4):
            conv, _it, _rate = collocation(t, y, hh, p, contact, h, J, Z, F, W, scale, 1.0, work)
        for i in range(NS):
            y[i] += Z[2, i]
    return y


# ------------------------------------------------------------------ the stepper of the shared loop
class RS(IntEnum):
    """Controller state of the Radau stepper within one segment (float array of :data:`N_RS`)."""

    HAVE_PREV = 0  # 1 once a step of this segment was accepted (Newton's start extrapolates it)
    H_OLD = 1  # size of the last accepted step (-1: none), for the predictive controller
    ERR_OLD = 2  # its error norm
    JAC_CURRENT = 3  # 1 when J was evaluated at the current point
    T_PREV = 4  # start of the last accepted step
    H_PREV = 5  # its size


N_RS = len(RS)


@kernel
def workspace():
    """(J, Z, Z_prev, F, W, err, scale, fw, y_prev_old, rs): the arrays a Radau segment works in
    (passed to the kernels one by one: unpacking a tuple of arrays in every step costs reference
    counting)."""
    rs = np.zeros(N_RS)
    return (np.empty((2, 2)), np.zeros((3, NS)), np.zeros((3, NS)), np.empty((3, NS)), np.empty((3, NS)),
            np.empty(NS), np.empty(NS), np.empty(NS), np.empty(NS), rs)


@inline_kernel
def start_segment(rs):
    """Forget the previous steps (a new segment, or the switch from Dormand-Prince)."""
    rs[RS.HAVE_PREV] = 0.0
    rs[RS.H_OLD] = -1.0
    rs[RS.ERR_OLD] = -1.0
    rs[RS.JAC_CURRENT] = 0.0
    rs[RS.T_PREV] = 0.0
    rs[RS.H_PREV] = 1.0


@inline_kernel
def _try(t, y, f, hh, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, work, rtol, atol, newton_tol):
    return attempt(t, y, f, hh, p, contact, h, J, rs[RS.HAVE_PREV] != 0.0, rs[RS.T_PREV], rs[RS.H_PREV], yp_old, Zp,
                   Z, F, W, sc_v, work, err_v, y_new, rtol, atol, newton_tol)


@inline_kernel
def step(t, y, f, h_abs, t1, min_step, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, f_new, work, rtol, atol, newton_tol,
         cnt):
    """One accepted Radau IIA step from (t, y), f = rhs(t, y), trying h_abs first, with scipy's
    ``Radau._step_impl`` control (a fresh Jacobian when Newton is slow, halving when it fails,
    the refined error estimate after a rejection, the predictive controller).
    Returns (ok, t_new, h, h_next, recompute_jac); ok is False when h fell below ``min_step``."""
    r_safety = 0.9
    rejected = False
    n_iter = 0
    rate = 0.0
    err = 0.0
    t_new = t
    hh = 0.0
    while True:
        if h_abs < min_step:
            return False, t, 0.0, h_abs, False
        t_new, hh = clip_step(t, h_abs, t1)
        h_abs = hh
        conv, n_iter, rate, err = _try(t, y, f, hh, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, work, rtol, atol,
                                       newton_tol)
        cnt[Count.NFEV] += 3 * n_iter
        if not conv and rs[RS.JAC_CURRENT] == 0.0:  # slow Newton: a fresh Jacobian, then try again
            jacobian(t, y, f, p, contact, h, atol, rtol, J, work, fw)
            cnt[Count.NFEV] += 2
            rs[RS.JAC_CURRENT] = 1.0
            conv, n_iter, rate, err = _try(t, y, f, hh, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, work, rtol, atol,
                                       newton_tol)
            cnt[Count.NFEV] += 3 * n_iter
        if not conv:
            h_abs *= 0.5
            continue
        r_safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        if rejected and err > 1:
            error_refined(t, y, Z, hh, J, err_v, p, contact, h, work, fw)
            cnt[Count.NFEV] += 1
            err = norm_scaled(err_v, y, y_new, rtol, atol)
        if err > 1:
            fac = predict_factor(h_abs, rs[RS.H_OLD], err, rs[RS.ERR_OLD])
            h_abs *= max(MIN_FACTOR, r_safety * fac)
            rejected = True
            cnt[Count.NREJ] += 1
            continue
        break
    recompute_jac = n_iter > 2 and rate > 1e-3
    fac = min(MAX_FACTOR, r_safety * predict_factor(h_abs, rs[RS.H_OLD], err, rs[RS.ERR_OLD]))
    m.rhs(t_new, y_new, p, contact, h, f_new)
    cnt[Count.NFEV] += 1
    rs[RS.H_OLD] = h_abs
    rs[RS.ERR_OLD] = err
    return True, t_new, hh, h_abs * fac, recompute_jac


@inline_kernel
def restep(t, y, f, t_e, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, f_new, work, rtol, atol, newton_tol, cnt):
    """Take the step again from (t, y) to end at t_e (an event located inside it).
    Returns True when the shorter step converged and passed the error test."""
    h_e = t_e - t
    conv, n_iter, rate, err = _try(t, y, f, h_e, p, contact, h, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, y_new, work, rtol, atol,
                                   newton_tol)
    cnt[Count.NFEV] += 3 * n_iter
    if conv and err <= 1.0:
        m.rhs(t_e, y_new, p, contact, h, f_new)
        cnt[Count.NFEV] += 1
        return True
    return False


@inline_kernel
def accept(t, hh, y, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, t_new, y_new, f_new, p, contact, h, atol, rtol, recompute_jac, work,
           cnt):
    """Book-keeping after an accepted step from (t, y): keep its stages for the next Newton start,
    and a fresh Jacobian at the new point when Newton was slow."""
    for i in range(NS):
        yp_old[i] = y[i]
        for s_ in range(3):
            Zp[s_, i] = Z[s_, i]
    rs[RS.T_PREV] = t
    rs[RS.H_PREV] = hh
    rs[RS.HAVE_PREV] = 1.0
    if recompute_jac:
        jacobian(t_new, y_new, f_new, p, contact, h, atol, rtol, J, work, fw)
        cnt[Count.NFEV] += 2
        rs[RS.JAC_CURRENT] = 1.0
    else:
        rs[RS.JAC_CURRENT] = 0.0


@inline_kernel
def begin(t, y, f, p, contact, h, atol, rtol, J, Z, Zp, F, W, err_v, sc_v, fw, yp_old, rs, work, cnt):
    """Switch to Radau inside a segment: a Jacobian at the current point."""
    jacobian(t, y, f, p, contact, h, atol, rtol, J, work, fw)
    cnt[Count.NFEV] += 2
    rs[RS.JAC_CURRENT] = 1.0
