"""Small compiled helpers shared by the steppers and the loop (SI)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ..physics import model as m
from ..physics._jit import kernel

EPS = float(np.finfo(float).eps)


class Count(IntEnum):
    """Counters a stepper adds to while it steps (int64 array of :data:`N_COUNT`)."""

    NFEV = 0  # right-hand-side evaluations
    NREJ = 1  # rejected step attempts


N_COUNT = len(Count)


@kernel
def clip_step(t, h_abs, t1):
    """(t_new, h) of a step of size h_abs from t that must not pass t1."""
    t_new = t + h_abs
    if t_new - t1 > 0:
        t_new = t1
    return t_new, t_new - t


# ------------------------------------------------------------------ Brent's root finder
# scipy's brentq (scipy/optimize/Zeros/brentq.c) in reverse communication: the caller evaluates
# the function wherever :func:`brent_next` asks, so one copy of the algorithm serves every
# compiled root search (events on a step's dense output, the initial rotor phase).
B_XPRE, B_XCUR, B_XBLK, B_FPRE, B_FCUR, B_FBLK, B_SPRE, B_SCUR, B_XTOL, B_RTOL, B_ITER = range(11)
N_BRENT = 11
BRENT_MAXITER = 100


@kernel
def brent_start(s, xa, xb, fa, fb, xtol, rtol):
    """Start a search on [xa, xb] with f(xa) = fa, f(xb) = fb. Returns (done, x): done with the
    root x when an end is a root or the signs agree (x = xb), else the next point to evaluate
    (pass f there to :func:`brent_next`)."""
    s[B_XPRE] = xa
    s[B_XCUR] = xb
    s[B_XBLK] = 0.0
    s[B_FBLK] = 0.0
    s[B_SPRE] = 0.0
    s[B_SCUR] = 0.0
    s[B_FPRE] = fa
    s[B_FCUR] = fb
    s[B_XTOL] = xtol
    s[B_RTOL] = rtol
    s[B_ITER] = 0.0
    if fa == 0.0:
        return True, xa
    if fb == 0.0:
        return True, xb
    if (fa < 0.0) == (fb < 0.0):
        return True, xb
    return _brent_iterate(s)


@kernel
def brent_next(s, fx):
    """Continue with f at the point last asked for. Returns (done, x) as :func:`brent_start`."""
    s[B_FCUR] = fx
    return _brent_iterate(s)


@kernel
def _brent_iterate(s):
    xpre, xcur, xblk = s[B_XPRE], s[B_XCUR], s[B_XBLK]
    fpre, fcur, fblk = s[B_FPRE], s[B_FCUR], s[B_FBLK]
    spre, scur = s[B_SPRE], s[B_SCUR]
    if s[B_ITER] >= BRENT_MAXITER:
        return True, xcur
    s[B_ITER] += 1.0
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
    delta = (s[B_XTOL] + s[B_RTOL] * abs(xcur)) / 2
    sbis = (xblk - xcur) / 2
    if fcur == 0.0 or abs(sbis) < delta:
        return True, xcur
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
    s[B_XPRE], s[B_XCUR], s[B_XBLK] = xpre, xcur, xblk
    s[B_FPRE], s[B_FCUR], s[B_FBLK] = fpre, fcur, fblk
    s[B_SPRE], s[B_SCUR] = spre, scur
    return False, xcur


@kernel
def state_scales(p):
    """Absolute-tolerance scales of the state components (atol_i = rtol * scale_i)."""
    z0 = p[m.P_Z0]
    w = p[m.P_OMEGA] * p[m.P_NM]
    energy = p[m.P_KB] * z0 * z0
    s = np.empty(m.N_STATE)
    s[0] = z0
    s[1] = z0 * w
    s[2] = energy
    s[3] = energy
    s[4] = energy
    s[5] = (z0 * w) ** 2 / w
    s[6] = energy
    s[7] = energy
    s[8] = energy
    return s
