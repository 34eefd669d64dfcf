"""Compiled periodic steady state, the paper's C_c rule and the scalar outputs (fast engine).

These functions restate, in compiled form, the *drivers* of
:mod:`magswim.analysis.steady` (period-by-period march, ``_steady_cycle``,
``count_beats``), :mod:`magswim.analysis.contact_rule` and the numerics of
:mod:`magswim.analysis.outputs`; tests in ``tests/physics/test_fast_engine.py``
and ``tests/unit/test_batch.py`` check them against those Python definitions,
which stay the definition. The physics is never restated: every force law is the
model's kernel, called through :func:`magswim.engine._dp45.advance`.

Steady state ("shooting"): besides the plain march, the one-period map
x -> F(x) of (z, z') is solved for its fixed point by Newton's method with the
secant Jacobian J = [d_n, d_{n-1}] [d_{n-1}, d_{n-2}]^-1 built from the last
three march increments d_k = x_k - x_{k-1} (no extra solves):
x* = x_n + (I - J)^-1 J d_n. The next period, integrated from x*, is both the
Newton check (F(x*) = x* to ``steady_tolerance``) and, when the map is not
smooth enough for the secant model, simply the next march period (the
fallback). All SI.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..physics import model as m
from . import _dp45

PATH_MARCH = 0
PATH_SHOOTING = 1

# run status codes
RS_OK = 0
RS_NOT_PERIODIC = 1
RS_PENETRATED = 2
RS_STOPPED = 3
RS_FAILED = 4
RUN_STATUS = ("ok", "not_periodic", "penetrated", "stopped", "failed")


@njit(cache=True, nogil=True)
def _steady_cycle(sz, szd, smode, rng, n, tol, max_cycle, first_valid):
    """Port of analysis.steady._steady_cycle on arrays: states 0..n, ranges 1..n (row k-1)."""
    for pc in range(1, max_cycle + 1):
        if n - pc < 1 or n - pc < first_valid:
            break
        if smode[n - pc] != smode[n]:
            continue
        zmx = -np.inf
        zmn = np.inf
        zdmx = -np.inf
        zdmn = np.inf
        for k in range(n - pc, n):
            zmn = min(zmn, rng[k, 0])
            zmx = max(zmx, rng[k, 1])
            zdmn = min(zdmn, rng[k, 2])
            zdmx = max(zdmx, rng[k, 3])
        rz = zmx - zmn
        rzd = zdmx - zdmn
        if rz <= 0 or rzd <= 0:
            if rz == 0:
                rz = 1.0
            if rzd == 0:
                rzd = 1.0
        err = max(abs(sz[n] - sz[n - pc]) / rz, abs(szd[n] - szd[n - pc]) / rzd)
        if err <= tol:
            return pc
    return 0


@njit(cache=True, nogil=True)
def _extrapolate(sz, szd, n, rz, rzd, out):
    """Secant-Newton fixed point of the period map from states n-3..n (scaled by the ranges).
    Returns True and writes (z*, z'*) to ``out`` when the secant model is usable."""
    d = np.empty((3, 2))
    for k in range(3):
        d[k, 0] = (sz[n - 2 + k] - sz[n - 3 + k]) / rz
        d[k, 1] = (szd[n - 2 + k] - szd[n - 3 + k]) / rzd
    nd2 = math.hypot(d[2, 0], d[2, 1])
    nd1 = math.hypot(d[1, 0], d[1, 1])
    nd0 = math.hypot(d[0, 0], d[0, 1])
    if nd2 == 0.0 or not nd2 < 0.9 * nd0:
        return False  # not clearly contracting over two periods: leave it to the march
    # J D0 = D1 with D0 = [d0 d1], D1 = [d1 d2] (columns)
    a, b, c, e = d[0, 0], d[1, 0], d[0, 1], d[1, 1]
    det = a * e - b * c
    jn = 0.0
    if abs(det) > 1e-6 * (a * a + b * b + c * c + e * e):
        i00, i01, i10, i11 = e / det, -b / det, -c / det, a / det
        j00 = d[1, 0] * i00 + d[2, 0] * i10
        j01 = d[1, 0] * i01 + d[2, 0] * i11
        j10 = d[1, 1] * i00 + d[2, 1] * i10
        j11 = d[1, 1] * i01 + d[2, 1] * i11
        # (I - J) s = J d2
        r0 = j00 * d[2, 0] + j01 * d[2, 1]
        r1 = j10 * d[2, 0] + j11 * d[2, 1]
        m00, m01, m10, m11 = 1 - j00, -j01, -j10, 1 - j11
        dm = m00 * m11 - m01 * m10
        tr = j00 + j11
        dj = j00 * j11 - j01 * j10
        disc = tr * tr / 4 - dj
        if disc >= 0:
            rho = max(abs(tr / 2 + math.sqrt(disc)), abs(tr / 2 - math.sqrt(disc)))
        else:
            rho = math.sqrt(dj) if dj > 0 else 0.0
        if rho >= 0.98 or abs(dm) < 1e-3:
            return False
        s0 = (m11 * r0 - m01 * r1) / dm
        s1 = (-m10 * r0 + m00 * r1) / dm
        jn = math.hypot(s0, s1)
    else:  # increments collinear: one dominant multiplier (Aitken)
        rho = (d[2, 0] * d[1, 0] + d[2, 1] * d[1, 1]) / (nd1 * nd1)
        if not abs(rho) < 0.98:
            return False
        s0 = rho / (1 - rho) * d[2, 0]
        s1 = rho / (1 - rho) * d[2, 1]
        jn = math.hypot(s0, s1)
    if jn > 100.0 * nd2 or not math.isfinite(jn):
        return False
    out[0] = sz[n] + s0 * rz
    out[1] = szd[n] + s1 * rzd
    return True


@njit(cache=True, nogil=True)
def steady(p, rtol, atol, tau, max_periods, tol, max_cycle, stop_pen, shoot, ev, y_out, info, stiff,
           spp, ring_s, ring_y, rng):
    """The period-by-period search of analysis.steady.run_periodic.

    ev: (cap, 4) event buffer of the whole run; y_out: state at the end; info (float, 12):
    [periods, cycle, status, contact, h, zmin_run, zmax_run, nfev, nsteps, n_events, path, t_end].
    spp > 0: period j is sampled at analysis.steady.period_times into ring_s[(j-1) % max_cycle]
    ((max_cycle, spp, 2)); ring_y[j % (max_cycle+1)] holds the state after period j (after a
    Newton update, the updated state); rng (max_periods, 4) gets each period's ranges.
    """
    n_st = m.N_STATE
    y = np.zeros(n_st)
    y[0] = p[m.P_Z0]
    contact, h = m.initial_mode(0.0, y, p)
    sz = np.empty(max_periods + 1)
    szd = np.empty(max_periods + 1)
    smode = np.empty(max_periods + 1, np.int64)
    sz[0] = y[0]
    szd[0] = y[1]
    smode[0] = 2 * contact + h
    zmin_run = y[0]
    zmax_run = y[0]
    y_new = np.empty(n_st)
    ext = np.empty(5)
    nosamp = np.zeros(0)
    samp = np.zeros((0, 2))
    stimes = np.empty(spp)
    nring = max_cycle + 1
    if spp > 0:
        for i in range(n_st):
            ring_y[0, i] = y[i]
    xs = np.empty(2)
    cap = ev.shape[0]
    n_ev = 0
    nfev = 0
    nsteps = 0
    status = RS_NOT_PERIODIC
    cycle = 0
    path = PATH_MARCH
    first_valid = 0
    jumped = False
    n = 0
    t_end = 0.0
    for n in range(1, max_periods + 1):
        evv = ev[min(n_ev, cap):]
        if spp > 0:
            for i in range(spp):
                stimes[i] = (n - 1) * tau + i * (tau / spp)
            t, c2, h2, ne, stopped, st, nf, nsv, nr = _dp45.advance(
                p, y, contact, h, (n - 1) * tau, n * tau, rtol, atol, stimes, stop_pen, evv,
                ring_s[(n - 1) % max_cycle], y_new, ext, stiff)
        else:
            t, c2, h2, ne, stopped, st, nf, nsv, nr = _dp45.advance(
                p, y, contact, h, (n - 1) * tau, n * tau, rtol, atol, nosamp, stop_pen, evv, samp, y_new, ext, stiff)
        n_ev += ne
        nfev += nf
        nsteps += nsv
        zmin_run = min(zmin_run, ext[0])
        zmax_run = max(zmax_run, ext[1])
        t_end = t
        if stopped or st != _dp45.ST_OK:
            if st == _dp45.ST_OK:
                status = RS_STOPPED
            elif st == _dp45.ST_PENETRATED:
                status = RS_PENETRATED
            else:
                status = RS_FAILED
            for i in range(n_st):
                y_out[i] = y_new[i]
            cycle = 0
            break
        for i in range(n_st):
            y[i] = y_new[i]
        if spp > 0:
            for i in range(n_st):
                ring_y[n % nring, i] = y[i]
        contact, h = c2, h2
        sz[n] = y[0]
        szd[n] = y[1]
        smode[n] = 2 * contact + h
        rng[n - 1, 0] = ext[0]
        rng[n - 1, 1] = ext[1]
        rng[n - 1, 2] = ext[2]
        rng[n - 1, 3] = ext[3]
        # after a Newton update only the one-period cycle it solved for is accepted, until
        # the march has run long enough to see longer cycles on its own
        mc = 1 if (jumped and n - first_valid <= 2 * max_cycle) else max_cycle
        cycle = _steady_cycle(sz, szd, smode, rng, n, tol, mc, first_valid)
        if cycle and not (jumped and n == first_valid + 1):
            status = RS_OK
            if jumped:
                path = PATH_SHOOTING
            break
        # right after a Newton update, F(x*) = x* is checked once more by the next period
        # (the verification period; a repeating state that is not attracting fails it)
        cycle = 0
        if shoot and n >= 3 and n - 3 >= first_valid and n < max_periods:
            if smode[n] == smode[n - 1] and smode[n] == smode[n - 2] and smode[n] == smode[n - 3]:
                rz = rng[n - 1, 1] - rng[n - 1, 0]
                rzd = rng[n - 1, 3] - rng[n - 1, 2]
                if rz > 0 and rzd > 0 and _extrapolate(sz, szd, n, rz, rzd, xs):
                    # Newton update of (z, z'); the running integrals are not part of the map
                    y[0] = xs[0]
                    y[1] = xs[1]
                    if spp > 0:
                        ring_y[n % nring, 0] = y[0]
                        ring_y[n % nring, 1] = y[1]
                    sz[n] = y[0]
                    szd[n] = y[1]
                    first_valid = n
                    jumped = True
    for i in range(n_st):
        if status == RS_OK or status == RS_NOT_PERIODIC:
            y_out[i] = y[i]
    info[0] = n
    info[1] = cycle
    info[2] = status
    info[3] = contact
    info[4] = h
    info[5] = zmin_run
    info[6] = zmax_run
    info[7] = nfev
    info[8] = nsteps
    info[9] = n_ev
    info[10] = path
    info[11] = t_end
    return status


@njit(cache=True, nogil=True)
def steady_window(p, rtol, atol, tau, n, cycle, avg, spp, max_cycle, contact, h, y_march, ring_s, ring_y, rng, ev_tail,
                  stiff):
    """The averaging window of analysis.steady.run_periodic from the march's ring buffers: the last
    ``cycle`` periods, then cycle*(avg-1) more periods integrated here.

    Returns (times (ns+1,), samples (ns+1, 2), y_start, y_end, zmin_win, zmax_win, t0, t1,
    n_events, nfev, nsteps, status)."""
    extra = cycle * (avg - 1)
    ns = (cycle + extra) * spp
    times = np.empty(ns + 1)
    samples = np.empty((ns + 1, 2))
    for idx in range(cycle):
        j = n - cycle + 1 + idx
        src = ring_s[(j - 1) % max_cycle]
        for i in range(spp):
            times[idx * spp + i] = (j - 1) * tau + i * (tau / spp)
            samples[idx * spp + i, 0] = src[i, 0]
            samples[idx * spp + i, 1] = src[i, 1]
    y_start = ring_y[(n - cycle) % (max_cycle + 1)].copy()
    zmin = np.inf
    zmax = -np.inf
    for k in range(n - cycle, n):
        zmin = min(zmin, rng[k, 0])
        zmax = max(zmax, rng[k, 1])
    y_end = y_march.copy()
    ne = 0
    nf = 0
    nsv = 0
    ast = _dp45.ST_OK
    if extra > 0:
        m0 = cycle * spp
        st_x = np.empty(extra * spp)
        for idx in range(extra):
            j = n + 1 + idx
            for i in range(spp):
                st_x[idx * spp + i] = (j - 1) * tau + i * (tau / spp)
        sm_x = np.full((extra * spp, 2), np.nan)
        ext = np.empty(5)
        t, c2, h2, ne, stopped, ast, nf, nsv, nr = _dp45.advance(
            p, y_march, contact, h, n * tau, (n + extra) * tau, rtol, atol, st_x, False, ev_tail, sm_x, y_end, ext, stiff)
        for i in range(extra * spp):
            times[m0 + i] = st_x[i]
            samples[m0 + i, 0] = sm_x[i, 0]
            samples[m0 + i, 1] = sm_x[i, 1]
        zmin = min(zmin, ext[0])
        zmax = max(zmax, ext[1])
    times[ns] = (n + extra) * tau
    samples[ns, 0] = y_end[0]
    samples[ns, 1] = y_end[1]
    return times, samples, y_start, y_end, zmin, zmax, (n - cycle) * tau, (n + extra) * tau, ne, nf, nsv, ast


@njit(cache=True, nogil=True)
def contact_rule(p0, rtol, atol, tau, max_periods, tol, max_cycle, c0, prec, ev, res, stiff=False):
    """Port of analysis.contact_rule.choose_contact_damping (march, early stop at penetration).

    p0: parameters (its C_c entry is overwritten in a copy). res (4,): [C_c, penetration,
    solves, inactive]. Returns 0, or -1 when no C_c prevents penetration."""
    p = p0.copy()
    z0 = p[m.P_Z0]
    no_ring_s = np.zeros((1, 0, 2))
    no_ring_y = np.zeros((1, m.N_STATE))
    rng = np.empty((max_periods, 4))
    y_out = np.empty(m.N_STATE)
    info = np.empty(12)
    solves = 0
    lo = -1.0
    hi = -1.0
    pen_hi = 0.0
    c = c0
    for _ in range(60):
        solves += 1
        p[m.P_CC] = c
        stt = steady(p, rtol, atol, tau, max_periods, tol, max_cycle, True, False, ev, y_out, info, stiff,
                     0, no_ring_s, no_ring_y, rng)
        fail = stt == RS_STOPPED or stt == RS_PENETRATED
        pen = max(0.0, z0 - info[5])
        if fail:
            lo = c
            if hi >= 0:
                break
            c *= 4.0
        else:
            hi = c
            pen_hi = pen
            if lo >= 0:
                break
            if c < c0 * 1e-4:
                res[0] = c
                res[1] = pen
                res[2] = solves
                res[3] = 1.0
                return 0
            c /= 4.0
    if hi < 0:
        res[0] = c
        res[2] = solves
        return -1
    while hi / lo > 1.0 + prec:
        c = math.sqrt(lo * hi)
        solves += 1
        p[m.P_CC] = c
        stt = steady(p, rtol, atol, tau, max_periods, tol, max_cycle, True, False, ev, y_out, info, stiff,
                     0, no_ring_s, no_ring_y, rng)
        fail = stt == RS_STOPPED or stt == RS_PENETRATED
        if fail:
            lo = c
        else:
            hi = c
            pen_hi = max(0.0, z0 - info[5])
    res[0] = hi
    res[1] = pen_hi
    res[2] = solves
    res[3] = 0.0
    return 0


@njit(cache=True, nogil=True)
def count_beats(ev, n_ev, z0, threshold, t_start, t_end):
    """Port of analysis.steady.count_beats (events already in time order)."""
    risen = False
    beats = 0
    for i in range(n_ev):
        kind = int(ev[i, 1])
        if kind == m.EV_ZMAX and ev[i, 2] - z0 > threshold:
            risen = True
        elif kind == m.EV_ENTER_TOP or kind == m.EV_ENTER_ZD:
            if risen and t_start <= ev[i, 0] < t_end:
                beats += 1
            risen = False
    return beats


@njit(cache=True, nogil=True)
def _interp_periodic(x, xp, fp, period):
    """np.interp(x, xp, fp, period=period) for sorted xp in [0, period)."""
    xm = x % period
    nx = xp.shape[0]
    if xm < xp[0]:
        x0 = xp[nx - 1] - period
        return fp[nx - 1] + (fp[0] - fp[nx - 1]) * (xm - x0) / (xp[0] - x0)
    if xm >= xp[nx - 1]:
        x1 = xp[0] + period
        return fp[nx - 1] + (fp[0] - fp[nx - 1]) * (xm - xp[nx - 1]) / (x1 - xp[nx - 1])
    j = np.searchsorted(xp, xm, side="right") - 1
    if xp[j] == xm:
        return fp[j]
    return fp[j] + (fp[j + 1] - fp[j]) * (xm - xp[j]) / (xp[j + 1] - xp[j])


# ----------------------------------------------------------------- one design, compiled
# per-design settings row q (float64)
Q_F, Q_NF, Q_MV, Q_BEAT, Q_TAU, Q_TAUP, Q_RE, Q_C0, Q_PREC, Q_AUTO, Q_CC, Q_MAXP, Q_STOL, Q_MAXC, Q_AVG, Q_SPP, Q_RTOL, Q_SHOOT, Q_STIFF = range(19)
N_Q = 19
N_SC = 31  # len(analysis.outputs.SCALARS), same order
# design status codes of the batch
DS_OK, DS_NOT_PERIODIC, DS_PENETRATED, DS_STOPPED, DS_FAILED, DS_NO_CC, DS_EVENTS = range(7)


@njit(cache=True, nogil=True)
def state_scales(p):
    """engine.base.state_scales, compiled (same formula; a test checks they agree)."""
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


@njit(cache=True, nogil=True)
def solve_design(p_in, q, ev, sc, stats):
    """C_c (rule when q[Q_AUTO]), steady state, window and the scalar outputs of one design.

    sc (N_SC,): scalars in the order of analysis.outputs.SCALARS (NaN where undefined);
    stats (8,): [status, periods, cycle, path, nfev, nsteps, cc_solves, n_events].
    Returns the design status code (DS_*)."""
    p = p_in.copy()
    for i in range(sc.shape[0]):
        sc[i] = np.nan
    rtol = q[Q_RTOL]
    atol = rtol * state_scales(p)
    tau = q[Q_TAU]
    maxp = int(q[Q_MAXP])
    stol = q[Q_STOL]
    maxc = int(q[Q_MAXC])
    sc[0] = q[Q_F]
    cc_solves = 0
    if q[Q_AUTO] != 0.0:
        res = np.zeros(4)
        r = contact_rule(p, rtol, atol, tau, maxp, stol, maxc, q[Q_C0], q[Q_PREC], ev, res, q[Q_STIFF] != 0.0)
        cc_solves = int(res[2])
        stats[6] = cc_solves
        if r != 0:
            sc[0] = np.nan
            stats[0] = DS_NO_CC
            return DS_NO_CC
        p[m.P_CC] = res[0]
    cc = p[m.P_CC]
    sc[23] = cc
    y = np.empty(m.N_STATE)
    info = np.empty(12)
    spp = int(q[Q_SPP])
    ring_s = np.empty((maxc, spp, 2))
    ring_y = np.empty((maxc + 1, m.N_STATE))
    rng = np.empty((maxp, 4))
    st = steady(p, rtol, atol, tau, maxp, stol, maxc, False, q[Q_SHOOT] != 0.0, ev, y, info, q[Q_STIFF] != 0.0,
                spp, ring_s, ring_y, rng)
    n = int(info[0])
    cycle = int(info[1])
    n_ev = int(info[9])
    stats[1] = n
    stats[2] = cycle
    stats[3] = info[10]
    stats[4] = info[7]
    stats[5] = info[8]
    if st == RS_PENETRATED or st == RS_STOPPED or st == RS_FAILED:
        code = DS_PENETRATED if st == RS_PENETRATED else (DS_STOPPED if st == RS_STOPPED else DS_FAILED)
        stats[0] = code
        return code
    code = DS_OK if st == RS_OK else DS_NOT_PERIODIC
    if cycle == 0:
        cycle = min(maxc, n)
    cap = ev.shape[0]
    evv = ev[min(n_ev, cap):]
    (stimes, samples, y_start, y_end, zmin_win, zmax_win, t0, t1, ne, nf, nsv, ast) = steady_window(
        p, rtol, atol, tau, n, cycle, int(q[Q_AVG]), spp, maxc, int(info[3]), int(info[4]), y, ring_s, ring_y, rng,
        evv, q[Q_STIFF] != 0.0)
    stats[4] += nf
    stats[5] += nsv
    n_ev += ne
    stats[7] = n_ev
    if ast != _dp45.ST_OK:
        code = DS_PENETRATED if ast == _dp45.ST_PENETRATED else DS_FAILED
        stats[0] = code
        return code
    if n_ev > cap:
        stats[0] = DS_EVENTS
        return DS_EVENTS
    zmin_run = info[5]
    if zmin_win < zmin_run:
        zmin_run = zmin_win
    y = y_start
    z0 = p[m.P_Z0]
    f = q[Q_F]
    T = t1 - t0
    per_rev = (1.0 / f) / T
    d2 = y_end[2] - y[2]
    d3 = y_end[3] - y[3]
    d4 = y_end[4] - y[4]
    d5 = y_end[5] - y[5]
    d6 = y_end[6] - y[6]
    d7 = y_end[7] - y[7]
    d8 = y_end[8] - y[8]
    omega = p[m.P_OMEGA]
    # samples -> outputs (the model's kernel)
    ns = stimes.shape[0]
    o = np.empty(m.N_OUT)
    pabs_max = -np.inf
    tp_min = np.inf
    tc_min = np.inf
    tip_max = -np.inf
    tip_min = np.inf
    tps = np.empty(ns)
    for i in range(ns):
        m.outputs(stimes[i], samples[i, 0], samples[i, 1], p, o)
        pabs_max = max(pabs_max, o[12])
        tp_min = min(tp_min, o[4])
        tc_min = min(tc_min, o[5])
        tip_max = max(tip_max, o[8])
        tip_min = min(tip_min, o[8])
        tps[i] = o[4]
    e_flap = d6 * per_rev
    # robot energy (analysis.outputs._robot_energy)
    nfl = int(q[Q_NF])
    cyc = cycle * tau
    trivial = True
    for j in range(nfl):
        fr = (j / (nfl * f)) / cyc
        if abs(fr - round(fr)) > 1e-12 + 1e-5 * abs(round(fr)):
            trivial = False
    if trivial:
        e_robot = nfl * e_flap
    else:
        nt = ns - 1
        ts = np.empty(nt)
        for i in range(nt):
            ts[i] = stimes[i] - t0
        tot = np.zeros(nt)
        for j in range(nfl):
            s = j / (nfl * f)
            for i in range(nt):
                tot[i] += _interp_periodic((ts[i] - s) % T, ts, tps[:nt], T)
        dt = ts[1] - ts[0]
        e = 0.0
        for i in range(nt):
            e += max(-tot[i] * omega, 0.0)
        e_robot = e * dt / T / f
    e_fr, peak_fr, ppeak_fr = m.frozen_summary(p)
    beats = count_beats(ev, min(n_ev, cap), z0, q[Q_BEAT], t0, t1)
    mv = q[Q_MV]
    sc[1] = mv * d5 / T
    sc[2] = nfl * mv * d5 / T
    sc[3] = e_flap
    sc[4] = e_robot
    sc[5] = d6 / T
    sc[6] = pabs_max
    sc[7] = max(0.0, -tp_min)
    sc[8] = -d8 / (omega * T)
    sc[9] = max(0.0, -tc_min)
    sc[10] = d7 * per_rev
    sc[11] = d8 * per_rev
    sc[12] = (d3 + d4) * per_rev
    sc[13] = d2 * per_rev
    sc[14] = d4 * per_rev
    sc[15] = peak_fr
    sc[16] = e_fr
    sc[17] = ppeak_fr
    sc[18] = 60.0 * beats / T
    sc[19] = zmax_win - zmin_win
    sc[20] = zmax_win - z0
    sc[21] = tip_max - tip_min
    sc[22] = max(0.0, z0 - zmin_run)
    sc[24] = p[m.P_PHI0]
    sc[25] = n
    sc[26] = cycle
    sc[27] = tau
    sc[28] = q[Q_TAUP]
    sc[29] = q[Q_RE]
    sc[30] = m.frozen_robot_energy(p, nfl, e_fr)
    stats[0] = code
    return code


@njit(cache=True, nogil=True, parallel=True)
def solve_batch(P, Q, ev_cap, SC, STATS):
    """solve_design for every row of P (parameters, padded) and Q (settings), in parallel."""
    nd = P.shape[0]
    # one event buffer per block of designs, not per design: a large allocation per design
    # (mmap/munmap and page faults) serialises the threads
    nblock = min(nd, max(64, nd // 16))
    for b in prange(nblock):
        ev = np.empty((ev_cap, 4))
        for i in range(b * nd // nblock, (b + 1) * nd // nblock):
            solve_design(P[i], Q[i], ev, SC[i], STATS[i])


@njit(cache=True, nogil=True)
def solve_batch_serial(P, Q, ev_cap, SC, STATS):
    """solve_batch on one thread."""
    nd = P.shape[0]
    ev = np.empty((ev_cap, 4))
    for i in range(nd):
        solve_design(P[i], Q[i], ev, SC[i], STATS[i])
