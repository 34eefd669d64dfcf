"""The model pipeline, written once: march and shooting to the periodic steady state, the
paper's C_c rule, the averaging window and every scalar output of one design.

The functions here are numba-compatible and call the engine only through the ``advance``
contract (:mod:`magswim.engine._loop`). The fast engine runs them compiled with the compiled
loop; the reference engine runs *the same functions* through the Python interpreter with
scipy's ``solve_ivp`` as the integrator (:func:`interpreted`), so the reference is an
independent check of the integration, not of a second copy of the analysis.

**Steady state.** The state (z, z') and the mode are compared at multiples of the flapping
period tau_m = 1/(N_m f): steady with cycle pc when the state after a period equals the one pc
periods earlier to ``solver.steady_tolerance`` times the range of z and z' over the cycle
(pc = 1 first, then up to ``solver.max_cycle``). The march is accelerated by secant-Newton
shooting on the one-period map x -> F(x) of (z, z'): the secant Jacobian
J = [d_n, d_{n-1}] [d_{n-1}, d_{n-2}]^-1 from the last three march increments
d_k = x_k - x_{k-1} (no extra solves), x* = x_n + (I - J)^-1 J d_n; the period integrated from
x* is both the Newton check and, when the map is not smooth enough, the next march period.

**Window.** The cycle just found (its periods were sampled while integrated, S =
``solver.samples_per_period`` samples each at (j-1) tau_m + i tau_m / S), then
``average_cycles - 1`` more cycles; the window's last sample is its end state.

**C_c rule** (Sec. III-A6, "C_c is increased until the no-penetration condition is obtained"):
the smallest C_c, to ``contact.damping_precision``, for which the flap magnet never goes more
than ``contact.penetration_tolerance`` below the wall during the whole run from rest (a march,
no shooting), on the grid c0 (1 + precision)^k (see :func:`contact_rule`; docs/model.md). The
chosen run is the design's result (a march at that C_c). In a batch each design starts from its
neighbours' thresholds, extrapolated, and slope (:func:`solve_block`, :func:`solve_batch`).

All SI. Packed arrays have named layouts: :class:`Q` (settings), :class:`Info` (one steady
run), :class:`Stats` (one design), :class:`magswim.analysis.outputs.SC` (the scalars).
"""

from __future__ import annotations

import functools
import math
import types
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from enum import IntEnum

import numba
import numpy as np

from ..engine import get_engine
from ..engine._common import state_scales
from ..engine._loop import N_REC, QUASI_STATIC, Rec, advance_of, check_handle, stepper_code
from ..engine.status import Status, describe
from ..physics import model as m
from ..physics._jit import kernel
from ..physics.beam import support_tip_displacement
from ..physics.power import absorbed_power
from ..physics.parameters import THRUST_NOTES
from .frozen import frozen_robot_energy, frozen_robot_peak, frozen_summary, initial_phase, mean_attraction
from .outputs import N_SC, SC, scalars_from_row

PATH_MARCH = 0
PATH_SHOOTING = 1

_OK = int(Status.OK)
_NOT_PERIODIC = int(Status.NOT_PERIODIC)
_PENETRATED = int(Status.PENETRATED)
_STOPPED = int(Status.STOPPED)
_NO_DAMPING = int(Status.NO_DAMPING)
_TOO_MANY = int(Status.TOO_MANY_EVENTS)
_BUDGET = int(Status.BUDGET)


class Q(IntEnum):
    """The settings row of one design (float array of :data:`N_Q`), see :func:`settings`."""

    FREQUENCY = 0
    N_FLAPS = 1
    VIRTUAL_MASS = 2
    BEAT_THRESHOLD = 3
    TAU_M = 4
    TAU_P = 5
    REYNOLDS = 6
    CC_GUESS = 7  # the C_c rule's physical first guess [N s/m]
    PRECISION = 8  # contact.damping_precision
    AUTO = 9  # 1: C_c by the rule
    MAX_PERIODS = 10
    STEADY_TOL = 11
    MAX_CYCLE = 12
    AVERAGE_CYCLES = 13
    SPP = 14  # samples per period
    RTOL = 15
    SHOOT = 16  # 1: secant-Newton shooting (fixed C_c)
    STEPPER = 17  # engine._loop.STEPPERS
    PHASE_AUTO = 18  # 1: the initial phase from frozen.initial_phase
    MAX_STEPS = 19  # solver.max_steps: the work budget of the whole solve (steps + located events)


N_Q = len(Q)


class Info(IntEnum):
    """What one steady run records (float array of :data:`N_INFO`)."""

    PERIODS = 0
    CYCLE = 1
    CONTACT = 2  # mode at the end
    H = 3
    ZMIN_RUN = 4
    ZMAX_RUN = 5
    NFEV = 6
    NSTEPS = 7
    N_EVENTS = 8
    PATH = 9
    T_END = 10
    ZDMIN_RUN = 11  # fastest motion towards the wall [m/s]
    BUDGET = 12  # set by the caller: the most steps + events the run may take (<= 0: no limit)


N_INFO = len(Info)


class Stats(IntEnum):
    """What the solve of one design records (float array of :data:`N_STATS`)."""

    STATUS = 0
    PERIODS = 1
    CYCLE = 2
    PATH = 3
    NFEV = 4
    NSTEPS = 5
    CC_SOLVES = 6
    N_EVENTS = 7
    N_SAMPLES = 8  # window samples written (0 when the buffer was too small)
    WINDOW_START = 9
    WINDOW_END = 10
    CC_SLOPE = 11  # b of pen ~ C_c^-b near the threshold (warm start of the next design)
    CC_INACTIVE = 12  # 1: no C_c needed (the flap never penetrates)
    PENETRATION = 13  # deepest penetration of the chosen run [m]
    CC_LAST = 14  # the last C_c the rule tried (its message when no C_c prevents penetration)
    T_END = 15  # time the last run reached [s]
    Z_END = 16  # z there [m] (where a failed run stopped)
    ZD_END = 17  # z' there [m/s]
    CC_THRESHOLD = 18  # the rule's estimate of the threshold itself, between the grid points (warm start)


N_STATS = len(Stats)


class Rule(IntEnum):
    """What the C_c rule reports (float array of :data:`N_RULE`, zeros on entry)."""

    CC = 0  # the chosen C_c; the last one tried when none prevents penetration
    SOLVES = 1  # runs
    INACTIVE = 2  # 1: the floor (c0 / 4^7; quasi-static: QS_DAMPING_FLOOR) already passes
    SLOPE = 3  # b of D ~ C_c^-b, for the next design's warm start
    NFEV = 4  # right-hand-side evaluations of all the runs
    NSTEPS = 5  # steps of all the runs
    WORK = 6  # steps + located events of all the runs (the budget's measure)
    THRESHOLD = 7  # the threshold between the grid points, from the chosen run's depth (warm start)


N_RULE = len(Rule)


class Static(IntEnum):
    """What a block of a batch carries from one design to the next (float array of
    :data:`N_STATIC`, NaN: not computed): the analyses of the magnetic kernel alone
    (:mod:`.frozen`), which read the parameters but not the drive frequency, C_c or the phase.
    In a frequency sweep each is computed once per block; a design whose other parameters
    differ from its predecessor's starts afresh (:func:`_same_magnets`). The same computation
    on the same numbers: the values are the ones the design would get alone, to the last bit."""

    PHASE = 0  # initial_phase(p)
    E_FR = 1  # frozen_summary(p): energy per revolution, flap frozen [J]
    PEAK_FR = 2  # its peak torque [N m] (the peak power is this times omega)
    NFL = 3  # the n_flaps of the two robot values below
    E_FR_ROBOT = 4  # frozen_robot_energy [J]
    PEAK_FR_ROBOT = 5  # frozen_robot_peak [N m]


N_STATIC = len(Static)


@kernel
def _same_magnets(p, p_prev):
    """True when p and p_prev differ at most in omega, C_c and the initial phase (so every
    :class:`Static` value of one is the other's)."""
    if p.shape[0] != p_prev.shape[0]:
        return False
    for i in range(p.shape[0]):
        if i == m.P_OMEGA or i == m.P_CC or i == m.P_PHI0:
            continue
        if p[i] != p_prev[i]:
            return False
    return True


def settings(design, stepper: str | None = None) -> np.ndarray:
    """The settings row :class:`Q` of ``design`` (SI)."""
    d = design.derived
    sol = design.solver
    q = np.zeros(N_Q)
    v = max(design.fluid.reference_stroke, d.contact_band) / (d.tau_m / 2)
    q[Q.FREQUENCY] = design.drive.frequency
    q[Q.N_FLAPS] = design.body.n_flaps
    q[Q.VIRTUAL_MASS] = d.virtual_mass
    q[Q.BEAT_THRESHOLD] = d.beat_threshold
    q[Q.TAU_M] = d.tau_m
    q[Q.TAU_P] = d.tau_p
    q[Q.REYNOLDS] = d.reynolds
    # a physical first guess for the rule: stop a flap arriving at ~ the stroke speed within the band
    q[Q.CC_GUESS] = d.equivalent_mass * v / d.contact_band
    q[Q.PRECISION] = design.contact.damping_precision
    q[Q.AUTO] = 1.0 if design.contact.damping == "auto" else 0.0
    q[Q.MAX_PERIODS] = sol.max_periods
    q[Q.STEADY_TOL] = sol.steady_tolerance
    q[Q.MAX_CYCLE] = sol.max_cycle
    q[Q.AVERAGE_CYCLES] = sol.average_cycles
    q[Q.SPP] = sol.samples_per_period
    q[Q.RTOL] = sol.rtol
    q[Q.SHOOT] = 1.0
    q[Q.STEPPER] = stepper_code(stepper or ("quasi_static" if quasi_static(design) else sol.contact_stepper))
    q[Q.PHASE_AUTO] = 1.0 if design.drive.initial_phase == "auto" else 0.0
    q[Q.MAX_STEPS] = sol.max_steps
    return q


#: ``solver.regime = "auto"`` solves a design as quasi-static when the lumped flap's natural
#: frequency times the flapping period tau_m is at least this (its own oscillation 50 times faster
#: than the drive: a non-stiff stepper would resolve it all along, the stiff one steps over it)
QUASI_STATIC_RATIO = 50.0


#: the C_c rule's floor in the quasi-static regime, as a fraction of the flap's own critical damping
#: 2 sqrt(K m-bar): the lumped model damps the flap's fast oscillation only by the contact damper
#: and the fluid's quadratic drag, so below about this it rings for hundreds of periods (a steady
#: state the march cannot reach, and that a PDMS flap, with a loss factor of several per cent,
#: does not have). Where even this floor keeps the flap out, the rule reports it, inactive.
QS_DAMPING_FLOOR = 0.01


def quasi_static(design) -> bool:
    """True when ``design`` is solved in the quasi-static regime (``solver.regime``)."""
    regime = design.solver.regime
    if regime == "auto":
        return design.derived.natural_frequency * design.derived.tau_m >= QUASI_STATIC_RATIO
    return regime == "quasi_static"


def parameters(design) -> np.ndarray:
    """The packed parameters of ``design``: C_c 0 when 'auto' (the rule sets it), the initial
    phase 0 when 'auto' (the solve sets it)."""
    cc = 0.0 if design.contact.damping == "auto" else float(design.contact.damping)
    phase = 0.0 if design.drive.initial_phase == "auto" else float(design.drive.initial_phase)
    return m.pack_parameters(design, cc, phase)


@kernel
def _off(q):
    """False, typed as a plain bool (q is a settings row, never NaN). A constant passed to a
    compiled function makes numba compile a specialisation for that literal value; the
    integrator is large (about 15 s to compile), so its flags are passed through this instead."""
    return q[0] != q[0]


@kernel
def _slow_velocity(p, z, t):
    """dz/dt of the quasi-static balance F_m(z, t) = F_e(z) through (z, t): -G_t / G_z, with
    G = F_m - F_e (central differences); 0 where the balance is not stable (G_z >= 0). The
    quasi-static regime starts from it, so that the flap's own fast oscillation is not excited."""
    dz = 1e-6 * max(p[m.P_RM], abs(z))
    dt = 1e-6 / max(p[m.P_OMEGA], 1e-300)
    gz = (m.magnetic(z + dz, t, p)[0] - m.magnetic(z - dz, t, p)[0]) / (2 * dz) - p[m.P_KB]
    gt = (m.magnetic(z, t + dt, p)[0] - m.magnetic(z, t - dt, p)[0]) / (2 * dt)
    if not gz < 0.0:
        return 0.0
    return -gt / gz


@kernel
def _steady_cycle(sz, szd, smode, rng, n, tol, max_cycle, first_valid):
    """The smallest cycle pc <= max_cycle (in periods) after which the state repeats: the state
    after period n equals the one pc periods earlier, in the same mode, to ``tol`` times the range
    of z and z' over those periods; 0 when none. States 0..n, ranges of period k in row k-1; the
    initial state and those before ``first_valid`` (a Newton update) are never compared."""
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


@kernel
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



@kernel
def count_beats(ev, n_ev, z0, threshold, t_start, t_end):
    """Wall contacts in [t_start, t_end), counted as the paper counts beats: a return of the flap
    into the contact band (contact switched on) after it rose more than ``threshold`` above z0
    since the previous beat. ``ev`` rows (t, kind, z, z') in time order."""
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


@kernel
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




@kernel
def steady(p, q, stop_pen, shoot, spp, ev, y_out, info, ring_s, ring_y, rng, adv):
    """March (with shooting when ``shoot``) from rest at z0 to the periodic steady state.

    ev: (cap, 4) events of the whole run (t, kind, z, z'); y_out: the state at the end; info
    (:class:`Info`). spp > 0: period j is sampled into ring_s[(j-1) % max_cycle] ((max_cycle,
    spp, 2)), ring_y[j % (max_cycle+1)] holds the state after period j (after a Newton update,
    the updated state); rng (max_periods, 4) gets each period's ranges (zmin, zmax, z'min, z'max).
    ``stop_pen``: stop at the first penetration beyond the tolerance; ``adv``: the integrator's
    handle (:func:`magswim.engine._loop.handle`). Returns the status code."""
    advance = advance_of(adv)
    n_st = m.N_STATE
    rtol = q[Q.RTOL]
    atol = rtol * state_scales(p)
    tau = q[Q.TAU_M]
    max_periods = int(q[Q.MAX_PERIODS])
    tol = q[Q.STEADY_TOL]
    max_cycle = int(q[Q.MAX_CYCLE])
    stepper = int(q[Q.STEPPER])
    budget = info[Info.BUDGET]
    y = np.zeros(n_st)
    y[0] = p[m.P_Z0]
    if stepper == QUASI_STATIC:
        y[1] = _slow_velocity(p, y[0], 0.0)
    contact, h = m.initial_mode(0.0, y, p)
    sz = np.empty(max_periods + 1)
    szd = np.empty(max_periods + 1)
    smode = np.empty(max_periods + 1, np.int64)
    sz[0] = y[0]
    szd[0] = y[1]
    smode[0] = 2 * contact + h
    zmin_run = y[0]
    zmax_run = y[0]
    zdmin_run = y[1]
    y_new = np.empty(n_st)
    rec = np.empty(N_REC)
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
    status = _NOT_PERIODIC
    cycle = 0
    path = PATH_MARCH
    first_valid = np.int64(0)  # not a literal: _steady_cycle would be compiled for Literal[int](0) too
    jumped = False
    n = 0
    t_end = 0.0
    for n in range(1, max_periods + 1):
        evv = ev[min(n_ev, cap):]
        rec[Rec.BUDGET] = budget - (nsteps + n_ev) if budget > 0 else 0.0
        if spp > 0:
            for i in range(spp):
                stimes[i] = (n - 1) * tau + i * (tau / spp)
            st = advance(p, y, contact, h, (n - 1) * tau, n * tau, rtol, atol, stimes, stop_pen, evv,
                         ring_s[(n - 1) % max_cycle], y_new, rec, stepper)
        else:
            st = advance(p, y, contact, h, (n - 1) * tau, n * tau, rtol, atol, nosamp, stop_pen, evv, samp, y_new,
                         rec, stepper)
        n_ev += int(rec[Rec.N_EVENTS])
        nfev += int(rec[Rec.NFEV])
        nsteps += int(rec[Rec.NSTEPS])
        zmin_run = min(zmin_run, rec[Rec.ZMIN])
        zmax_run = max(zmax_run, rec[Rec.ZMAX])
        zdmin_run = min(zdmin_run, rec[Rec.ZDMIN])
        t_end = rec[Rec.T]
        if rec[Rec.STOPPED] != 0.0 or st != _OK:
            status = _STOPPED if st == _OK else st
            for i in range(n_st):
                y_out[i] = y_new[i]
            cycle = 0
            break
        for i in range(n_st):
            y[i] = y_new[i]
        if spp > 0:
            for i in range(n_st):
                ring_y[n % nring, i] = y[i]
        contact, h = int(rec[Rec.CONTACT]), int(rec[Rec.H])
        sz[n] = y[0]
        szd[n] = y[1]
        smode[n] = 2 * contact + h
        rng[n - 1, 0] = rec[Rec.ZMIN]
        rng[n - 1, 1] = rec[Rec.ZMAX]
        rng[n - 1, 2] = rec[Rec.ZDMIN]
        rng[n - 1, 3] = rec[Rec.ZDMAX]
        # after a Newton update only the one-period cycle it solved for is accepted, until
        # the march has run long enough to see longer cycles on its own
        mc = 1 if (jumped and n - first_valid <= 2 * max_cycle) else max_cycle
        cycle = _steady_cycle(sz, szd, smode, rng, n, tol, mc, first_valid)
        if cycle and not (jumped and n == first_valid + 1):
            status = _OK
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
    if status == _OK or status == _NOT_PERIODIC:
        for i in range(n_st):
            y_out[i] = y[i]
    if n_ev > cap and (status == _OK or status == _NOT_PERIODIC):
        status = _TOO_MANY
    info[Info.PERIODS] = n
    info[Info.CYCLE] = cycle
    info[Info.CONTACT] = contact
    info[Info.H] = h
    info[Info.ZMIN_RUN] = zmin_run
    info[Info.ZMAX_RUN] = zmax_run
    info[Info.NFEV] = nfev
    info[Info.NSTEPS] = nsteps
    info[Info.N_EVENTS] = n_ev
    info[Info.PATH] = path
    info[Info.T_END] = t_end
    info[Info.ZDMIN_RUN] = zdmin_run
    return status


@kernel
def steady_window(p, q, n, cycle, contact, h, y_march, ring_s, ring_y, rng, ev_tail, win_t, win_s, y_ends, rec, adv):
    """The averaging window after a steady run of n periods with cycle ``cycle``: the last
    ``cycle`` periods from the ring buffers, then cycle*(average_cycles-1) more periods
    integrated here. Writes the window's sample times and (z, z') to win_t, win_s (length
    (cycle*average_cycles)*spp + 1), its start and end states to y_ends (2, N_STATE), the
    record of the extra integration to ``rec`` (:class:`Rec`; zeros when there is none) and
    returns (status, zmin_win, zmax_win). rec[Rec.BUDGET] on entry: the extra integration's budget."""
    tau = q[Q.TAU_M]
    spp = int(q[Q.SPP])
    max_cycle = int(q[Q.MAX_CYCLE])
    extra = cycle * (int(q[Q.AVERAGE_CYCLES]) - 1)
    ns = (cycle + extra) * spp
    for idx in range(cycle):
        j = n - cycle + 1 + idx
        src = ring_s[(j - 1) % max_cycle]
        for i in range(spp):
            win_t[idx * spp + i] = (j - 1) * tau + i * (tau / spp)
            win_s[idx * spp + i, 0] = src[i, 0]
            win_s[idx * spp + i, 1] = src[i, 1]
    for i in range(m.N_STATE):
        y_ends[0, i] = ring_y[(n - cycle) % (max_cycle + 1), i]
        y_ends[1, i] = y_march[i]
    zmin = np.inf
    zmax = -np.inf
    for k in range(n - cycle, n):
        zmin = min(zmin, rng[k, 0])
        zmax = max(zmax, rng[k, 1])
    budget = rec[Rec.BUDGET]
    for i in range(rec.shape[0]):
        rec[i] = 0.0
    rec[Rec.BUDGET] = budget
    st = _OK
    if extra > 0:
        rtol = q[Q.RTOL]
        m0 = cycle * spp
        for idx in range(extra):
            j = n + 1 + idx
            for i in range(spp):
                win_t[m0 + idx * spp + i] = (j - 1) * tau + i * (tau / spp)
        y_end = np.empty(m.N_STATE)
        advance = advance_of(adv)
        st = advance(p, y_march, contact, h, n * tau, (n + extra) * tau, rtol, rtol * state_scales(p),
                     win_t[m0:ns], _off(q), ev_tail, win_s[m0:ns], y_end, rec, int(q[Q.STEPPER]))
        for i in range(m.N_STATE):
            y_ends[1, i] = y_end[i]
        zmin = min(zmin, rec[Rec.ZMIN])
        zmax = max(zmax, rec[Rec.ZMAX])
    win_t[ns] = (n + extra) * tau
    win_s[ns, 0] = y_ends[1, 0]
    win_s[ns, 1] = y_ends[1, 1]
    return st, zmin, zmax


@kernel
def _rule_run(p, q, c, ev, y, info, ring_s, ring_y, rng, stop, adv):
    """One run of the rule at C_c = c: a sampled march from rest. Returns (status, depth): the
    deepest excursion into the contact band after the start, (z0 + delta_c) - min z [m], from
    the run's minima of z (the events where z' turns positive); inf when the flap went through
    the band, -inf when it never came down to a minimum. ``stop``: end the run at the first
    penetration beyond the tolerance (a run expected to fail; its depth is then NaN)."""
    p[m.P_CC] = c
    # quasi-static: the run starts on the slow balance, so its transient is the steady motion
    # itself; shooting there skips only the slow decay of the flap's own ringing
    st = steady(p, q, stop, int(q[Q.STEPPER]) == QUASI_STATIC, int(q[Q.SPP]), ev, y, info, ring_s, ring_y, rng, adv)
    if st == _PENETRATED:
        return st, np.inf
    if st == _STOPPED:
        return _PENETRATED, np.nan
    if st != _OK and st != _NOT_PERIODIC:
        # a failed run (the caller reports it) has no depth; its event count may exceed the
        # buffer's rows (steady reports an overflow only for a run that did not fail otherwise)
        return st, np.nan
    n_ev = int(info[Info.N_EVENTS])  # <= the buffer's rows: steady turns an overflow into TOO_MANY
    zmin = np.inf
    for i in range(n_ev):
        kind = int(ev[i, 1])
        if (kind == m.EV_EXIT_ZD or kind == m.EV_ZMIN) and ev[i, 0] > 0.0:  # not the start at rest
            zmin = min(zmin, ev[i, 2])
    return st, p[m.P_Z0] + p[m.P_BAND] - zmin


@kernel
def _aim(k, depth, target_depth, b, flat, flat_seen, x_pass, kl, kh, k_floor, lr, c0, c_wall, big):
    """The C_c rule's next grid index after a run at index k with ``depth`` (NaN: a fail stopped at
    its first penetration; inf: through the wall; -inf: never came down), and whether that run is
    expected to fail (then it stops at its first penetration). The aim is the first grid point at
    or above the threshold the power law D ~ C_c^-b predicts, taken from the fail side when the run
    just made passed (so that the answer's run comes last); it stays inside the bracket (kl, kh)
    of the indices known to fail and to pass, and bisects it when the aim leaves it. ``c_wall``:
    the damper estimate m-bar |v| / D* from the run's fastest approach. ``flat_seen``: the depth
    did not follow C_c in an earlier pair of runs, so there is no power law to aim by: inside a
    bracket, each run stops at its first penetration (a failing depth is not needed) and aims at
    ``x_pass`` (the grid index where the depth, linear in log C_c through the last two passing
    runs, reaches the limit; NaN: none), taken from the fail side, or else bisects the bracket."""
    step4 = int(math.ceil(math.log(4.0) / lr))
    if flat_seen and kl > -big and kh < big:
        if x_pass == x_pass:
            k_est = int(math.ceil(x_pass))
            k_next = k_est - 1 if k_est - 1 > kl else k_est
            if kl < k_next < kh:
                return k_next, True
        k_next = (kl + kh) // 2
        return (k_next if k_next > kl else kl + 1), True
    expect_fail = False
    if depth != depth:
        k_next = k + 1  # a stopped fail: the next grid point up
    elif 0.0 < depth < np.inf and not flat:
        x_est = k + math.log(depth / target_depth) / (b * lr)
        k_next = int(math.ceil(x_est))
        if k_next - 1 > kl and k_next - 1 != k:
            k_next -= 1  # the expected fail first, so that the answer's run comes last
            expect_fail = True
        elif k_next == k and depth <= target_depth:
            k_next = k - 1  # this run is the candidate: check the point below it
            expect_fail = True
        k_next = min(max(k_next, k - 4 * step4), k + 4 * step4)
    elif depth > target_depth:
        k_next = k + step4
        if depth == np.inf and c_wall > 0.0:  # through the wall: at least the damper estimate
            k_next = max(k_next, int(math.ceil(math.log(c_wall / c0) / lr)))
    elif depth > 0.0:
        # passes; flat: the depth is the static balance's, not an impact's, and damping does
        # not set it: the floor next (where it passes too, no damping is needed)
        k_next = k_floor if flat else k - step4
        expect_fail = flat  # then only whether the floor passes matters
    else:
        k_next = k_floor  # never came down: no damping may be needed
    if k_next <= kl or k_next >= kh:
        if kl > -big and kh < big:
            k_next = (kl + kh) // 2
            if k_next <= kl:
                k_next = kl + 1
        elif k_next <= kl:
            k_next = kl + 1
        else:
            k_next = kh - 1
    return k_next, expect_fail


#: a warm start's first run is at the grid point below ceil(x + WARM_BIAS), x the grid position of
#: the guess (the threshold extrapolated from the neighbours, :func:`solve_block`). When the guess
#: is within -WARM_BIAS..1 - WARM_BIAS grid steps of the threshold, that run is at the answer or
#: just below it, and two runs (a fail just below, a pass at it, in either order) usually settle
#: it (measured over sweeps: docs/performance.md). Only the number of runs depends on it.
WARM_BIAS = 0.5

#: a cold start's first run (far from the threshold, there only to aim the next by its depth) is
#: a probe at this looser tolerance when the design's own is tighter: about a quarter of the work
#: of a run at rtol 1e-8, its depth right to about 2e-3 of itself (a fifth of a grid step at 1 %;
#: both measured over the prototype at 2-7 Hz: docs/performance.md); it counts as a run but
#: brackets nothing, so the answer is still a pass at its own tolerance beside a fail one below.
PROBE_RTOL = 1e-5
#: ... and steady to this (a tighter steady test at the probe's tolerance can take many more
#: periods: at rtol 1e-6 and the default 1e-6, one probe took twice the work of a full run)
PROBE_STEADY_TOL = 1e-4
#: the next run is a probe too when the aim moves C_c by more than this in log (a factor 1.35): the
#: power law's slope is then not yet measured near the threshold, and the aim may be far off
PROBE_JUMP = 0.3
#: no probes on a grid where PROBE_JUMP spans fewer grid points than this (on a coarse grid the
#: first run is rarely more than a few points from the answer, and a probe beside a probe only
#: bounces between the two)
PROBE_MIN_STEPS = 4
#: at most this many probes in one search
MAX_PROBES = 8

#: b of D ~ C_c^-b before two runs measure it: 1 for a pure damper; the spring and the rotor's
#: pull make it steeper (1.10 at 2-4 Hz for the prototype, 0.7 at 7 Hz). Only the number of runs
#: depends on it.
DEFAULT_SLOPE = 1.1


@kernel
def _put_back(dst, src):
    """dst[:len(src)] = src, for 1-d arrays."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@kernel
def contact_rule(p, q, ev, y, info, ring_s, ring_y, rng, guess, slope, res, adv):
    """The paper's rule for C_c (see the module's docstring); p[P_CC] is overwritten.

    The answer is a point of the fixed grid g_k = c0 (1 + precision)^k (c0 = q[CC_GUESS], the
    design's physical scale): the smallest g_k whose run passes, shown by a passing run at g_k and
    a failing one at g_(k-1), within one precision step above the threshold. Where pass/fail is
    monotone in C_c it is a property of the design alone, whatever the search path (a warm start,
    either engine); with very weak rotors, whose flap also creeps in at high C_c, the passing
    values form islands and another start can end on another island.

    The search predicts the threshold from the depth D of the deepest excursion into the band,
    measured from its top z0 + delta_c (a fail is D > delta_c + tolerance, i.e. more than the
    tolerance below z0): a damper stopping a mass m-bar arriving at speed v needs
    D ~ m-bar v / C_c, so D ~ C_c^-b, b near 1, is smooth (and monotone, but for very weak
    rotors), and the secant in (log C_c, log D) lands within a grid step or two. Runs through
    the band give no depth: the next C_c is 4x larger, or the damper estimate m-bar |v| / D*
    from the fastest approach.
    ``guess`` > 0: the threshold predicted from neighbouring designs (:func:`solve_block`); the
    first run is at the grid point below ceil(x + WARM_BIAS), x the guess's grid position, and
    stops at its first penetration. Else (cold) the first run is one grid step below the creep
    estimate F_a tau_m / D* (F_a the mean attraction on the resting flap: the damping that lets it
    creep in by D* in one flapping period), or at c0 when nothing attracts it; it is a *probe*,
    a run at the looser PROBE_RTOL and PROBE_STEADY_TOL whose depth only aims the next run, and
    so is any run outside a bracket aimed more than PROBE_JUMP (in log C_c) from the one before
    (no probes on a grid where PROBE_JUMP spans fewer than PROBE_MIN_STEPS points, at an rtol
    already that loose, or quasi-static). A probe counts as a run but never brackets: the answer, the run
    kept and NO_DAMPING come only from runs at the design's own tolerance (the lowest point where
    a probe passed bounds the aim until a run there fails).
    ``slope`` > 0: the b to use before two runs measure it (else DEFAULT_SLOPE). The start changes
    the number of runs, never the answer.

    res (:class:`Rule`, zeros): the chosen C_c (the last one tried when none is found), runs,
    inactive (1: the floor c0 / 4^7, or in the quasi-static regime :data:`QS_DAMPING_FLOOR` of
    the flap's critical damping, already passes: no damping is needed), b, the
    right-hand-side evaluations and steps of all the runs, and the threshold between the grid
    points (where the power law through the chosen run's depth reaches the limit). On return
    the buffers hold the run at the chosen C_c (it is kept when a failing run or a probe comes
    after it).
    Returns the status of the chosen run, or NO_DAMPING."""
    tol = p[m.P_PENTOL]
    band = p[m.P_BAND]
    target_depth = band + tol
    c0 = q[Q.CC_GUESS]
    lr = math.log1p(q[Q.PRECISION])
    k_floor = -int(math.ceil(math.log(16384.0) / lr))  # g at or below c0 / 4^7: no damping needed
    if int(q[Q.STEPPER]) == QUASI_STATIC:  # the floor is a fraction of the flap's critical damping
        c_qs = QS_DAMPING_FLOOR * 2.0 * math.sqrt(p[m.P_KB] * p[m.P_MBAR])
        if c_qs > c0 * math.exp(k_floor * lr):
            k_floor = int(math.ceil(math.log(c_qs / c0) / lr))
    k_ceiling = int(math.ceil(30.0 * math.log(4.0) / lr))
    b = slope if slope > 0.0 else DEFAULT_SLOPE
    big = 1 << 40
    kl = -big  # the largest grid index known to fail
    kh = big  # the smallest grid index known to pass
    st_hi = _OK
    solves = 0
    prev_x = 0.0
    prev_d = 0.0
    have_prev = False
    flat_seen = False
    pass_k0, pass_d0, pass_k, pass_d = big, 0.0, big, 0.0  # the last two passing runs (index, depth)
    d_hi = 0.0  # the depth of the run at kh
    aims = 0
    last_k = big + 1  # grid index of the last run (big + 1: not a grid point)
    sv_ev = ev[:0].copy()
    sv_rng = rng[:0].copy()
    sv_ring_s = ring_s[:0].copy()
    sv_ring_y = ring_y[:0].copy()
    sv_y = y.copy()
    sv_info = info.copy()
    # warm (a neighbour's threshold): the first run is aimed one grid step below it and stops at
    # its first penetration; if it fails, the run at the guess is likely the answer
    warm = guess > 0.0
    if not warm:
        # cold: the damping that lets a resting flap creep in by the allowed depth during one
        # flapping period under the mean rotor attraction (a physical scale, often within 2x)
        guess = mean_attraction(p) * q[Q.TAU_M] / target_depth
    x = 0.0
    if warm:
        x = math.log(guess / c0) / lr + WARM_BIAS - 1.0
    elif guess > 0.0:
        x = math.log(guess / c0) / lr - 1.0
    k_next = int(math.ceil(x))
    expect_fail = warm
    # cold: the first run only aims (see PROBE_RTOL), unless the tolerance is that loose already
    # (not on a coarse grid, where a run is rarely more than a few grid points from the answer)
    probing = (int(q[Q.STEPPER]) != QUASI_STATIC and q[Q.RTOL] < PROBE_RTOL
               and PROBE_MIN_STEPS * lr <= PROBE_JUMP)
    probe = probing and not warm
    probes = 0
    probe_pass = big  # the lowest grid index where a probe passed: an upper bound to aim by, not an answer
    last_probe = False  # the last run was a probe (its run, not the chosen one, is in the buffers)
    q_probe = q.copy()
    q_probe[Q.RTOL] = PROBE_RTOL
    q_probe[Q.STEADY_TOL] = max(q[Q.STEADY_TOL], PROBE_STEADY_TOL)
    for _ in range(200):
        k = max(k_next, k_floor)
        c = c0 * math.exp(k * lr)
        # a run aimed just below the predicted threshold stops at its first penetration: if it
        # fails, only that is needed; if it passes, it runs to the end like any other
        info[Info.BUDGET] = q[Q.MAX_STEPS] - res[Rule.WORK] if q[Q.MAX_STEPS] > 0 else 0.0
        if q[Q.MAX_STEPS] > 0 and info[Info.BUDGET] <= 0:
            res[Rule.CC] = c
            res[Rule.SOLVES] = solves
            return _BUDGET
        is_probe = probe
        probe = False
        if is_probe:
            probes += 1
        st, depth = _rule_run(p, q_probe if is_probe else q, c, ev, y, info, ring_s, ring_y, rng,
                              expect_fail and q[0] == q[0], adv)
        solves += 1
        res[Rule.NFEV] += info[Info.NFEV]
        res[Rule.NSTEPS] += info[Info.NSTEPS]
        res[Rule.WORK] += info[Info.NSTEPS] + info[Info.N_EVENTS]
        last_probe = is_probe
        if is_probe and st != _OK and st != _NOT_PERIODIC and st != _PENETRATED and st != _BUDGET:
            k_next = k  # the probe itself failed: the same point at the design's own tolerance
            continue
        if st != _OK and st != _NOT_PERIODIC and st != _PENETRATED:
            res[Rule.CC] = c
            res[Rule.SOLVES] = solves
            return st  # the integration itself failed
        if is_probe:  # a probe aims (below) but shows nothing: neither bracket nor candidate
            if 0.0 < depth <= target_depth:
                probe_pass = min(probe_pass, k)
        else:
            last_k = k
            if depth != depth or depth > target_depth:  # NaN: stopped at its first penetration
                kl = max(kl, k)
                if k >= probe_pass:
                    probe_pass = big  # a probe's pass that its own run does not confirm: forgotten
            else:
                if k < kh:
                    kh = k
                    st_hi = st
                    d_hi = depth
                    # keep this run (the candidate answer) in case a failing run comes after it
                    n_ev = min(int(info[Info.N_EVENTS]), ev.shape[0])
                    n_per = int(info[Info.PERIODS])
                    sv_ev = ev[:n_ev].copy()
                    sv_rng = rng[:n_per].copy()
                    sv_ring_s = ring_s.copy()
                    sv_ring_y = ring_y.copy()
                    sv_y = y.copy()
                    sv_info = info.copy()
                if k <= k_floor:
                    break  # passes at the floor: no damping is needed
        if kh == kl + 1:
            break
        # slope of log D against log C_c from the last two runs with a depth
        flat = False
        if 0.0 < depth < np.inf:
            if have_prev and k != prev_x:
                bb = -math.log(depth / prev_d) / ((k - prev_x) * lr)
                if bb > 0.05:
                    b = bb
                else:
                    flat = True  # the depth hardly follows C_c here: no power law to go by
                    flat_seen = True
            prev_x = k
            prev_d = depth
            have_prev = True
        c_wall = 1.1 * p[m.P_MBAR] * abs(info[Info.ZDMIN_RUN]) / target_depth
        # flat: where the depth through the last two passing runs reaches the limit (linear in log
        # C_c: the static pull sets it, the damper only slows the creep); at most 3 aims in a row
        x_pass = np.nan
        if 0.0 < depth <= target_depth and k != pass_k and not is_probe:
            pass_k0, pass_d0, pass_k, pass_d = pass_k, pass_d, k, depth
        if (flat_seen and kl > -big and pass_k0 < big and pass_d0 != pass_d
                and (pass_d0 - pass_d) * (pass_k0 - pass_k) < 0.0):
            if aims < 3:
                x_pass = pass_k + (target_depth - pass_d) * (pass_k0 - pass_k) / (pass_d0 - pass_d)
                aims += 1
            else:
                aims = 0
        k_next, expect_fail = _aim(k, depth, target_depth, b, flat, flat_seen, x_pass, kl, min(kh, probe_pass),
                                   k_floor, lr, c0, c_wall, big)
        # an aim far from this run (by a power law not yet measured near the threshold) is unlikely
        # to hit the answer or its neighbour: the run there is a probe too (not inside a bracket;
        # ``probing`` holds only on grids where PROBE_JUMP spans more than PROBE_MIN_STEPS points)
        if (probing and not flat_seen and probes < MAX_PROBES and not (kl > -big and kh < big)
                and abs(k_next - k) * lr > PROBE_JUMP):
            probe = True
            expect_fail = False
        if k_next > k_ceiling and is_probe:
            k_next = k  # a probe does not decide that no damping suffices: its point again, in earnest
            probe = False
            expect_fail = False
        elif k_next > k_ceiling:
            res[Rule.CC] = c0 * math.exp(k_next * lr)
            res[Rule.SOLVES] = solves
            return _NO_DAMPING
    if kh >= big:
        res[Rule.CC] = c0 * math.exp(last_k * lr)
        res[Rule.SOLVES] = solves
        return _NO_DAMPING
    if last_k != kh or last_probe:  # a failing run or a probe came last: the chosen run back in the buffers
        # (element loops: a slice assignment compiles numba's shape-mismatch error formatting)
        _put_back(ev.reshape(ev.size), sv_ev.reshape(sv_ev.size))
        _put_back(rng.reshape(rng.size), sv_rng.reshape(sv_rng.size))
        _put_back(ring_s.reshape(ring_s.size), sv_ring_s.reshape(sv_ring_s.size))
        _put_back(ring_y.reshape(ring_y.size), sv_ring_y.reshape(sv_ring_y.size))
        _put_back(y, sv_y)
        _put_back(info, sv_info)
    c_hi = c0 * math.exp(max(kh, k_floor) * lr)
    res[Rule.CC] = c_hi
    res[Rule.SOLVES] = solves
    res[Rule.INACTIVE] = 1.0 if kh <= k_floor else 0.0
    res[Rule.SLOPE] = b
    # the threshold between the grid points: where the power law through the chosen run's depth
    # reaches the limit, inside (kh - 1, kh] (the run at kh - 1 failed)
    x_hi = float(kh)
    if kl == kh - 1 and 0.0 < d_hi < np.inf:
        x_hi = min(float(kh), max(kh - 1.0, kh + math.log(d_hi / target_depth) / (b * lr)))
    res[Rule.THRESHOLD] = c0 * math.exp(x_hi * lr)
    p[m.P_CC] = c_hi
    return st_hi


@kernel
def _robot_energy(win_t, tps, t0, T, cycle_time, f, omega, nfl):
    """Energy per revolution absorbed by the robot: flap j, at angle 2 pi j / n_flaps, sees the
    flap-0 torque delayed by j/(n_flaps f); the Heaviside of eq. (12) acts on the sum. Exact
    (n_flaps times the flap's) when every delay is a whole number of cycles."""
    if _delays_whole(cycle_time, f, nfl):
        return -1.0  # the caller uses n_flaps x the flap's energy
    nt = win_t.shape[0] - 1
    ts = np.empty(nt)
    for i in range(nt):
        ts[i] = win_t[i] - t0
    tot = np.zeros(nt)
    for j in range(nfl):
        s = j / (nfl * f)
        for i in range(nt):
            tot[i] += _interp_periodic((ts[i] - s) % T, ts, tps[:nt], T)
    dt = ts[1] - ts[0]
    e = 0.0
    for i in range(nt):
        e += max(-tot[i] * omega, 0.0)
    return e * dt / T / f


@kernel
def _delays_whole(cycle_time, f, nfl):
    """True when every flap's delay j/(n_flaps f) is a whole number of steady cycles: the flaps'
    torques are then in phase, and robot totals are n_flaps times the flap's."""
    for j in range(nfl):
        fr = (j / (nfl * f)) / cycle_time
        if abs(fr - round(fr)) > 1e-12 + 1e-5 * abs(round(fr)):
            return False
    return True


@kernel
def _robot_peak(win_t, tps, t0, T, cycle_time, f, nfl):
    """Peak resisting torque of the robot [N m]: the flap-0 torque samples ``tps`` summed over the
    flaps as in :func:`_robot_energy` (flap j delayed by j/(n_flaps f), periodic over the window),
    max(0, -min of the sum) over the window's samples; n_flaps times the flap's peak when the
    delays are whole cycles."""
    nt = win_t.shape[0] - 1
    if _delays_whole(cycle_time, f, nfl):
        tmin = np.inf
        for i in range(nt):
            tmin = min(tmin, tps[i])
        return max(0.0, -nfl * tmin)
    ts = np.empty(nt)
    for i in range(nt):
        ts[i] = win_t[i] - t0
    tmin = np.inf
    for i in range(nt):
        tot = 0.0
        for j in range(nfl):
            tot += _interp_periodic((ts[i] - j / (nfl * f)) % T, ts, tps[:nt], T)
        tmin = min(tmin, tot)
    return max(0.0, -tmin)


@kernel
def scalars(p, q, n, cycle, zmin_run, zmin_win, zmax_win, win_t, win_s, y_ends, ev, n_ev, sc, static):
    """Every scalar output (:class:`magswim.analysis.outputs.SC`) of a steady window; the
    frozen-flap values from ``static`` (:class:`Static`) where it has them, else computed and
    stored there."""
    t0 = win_t[0]
    t1 = win_t[win_t.shape[0] - 1]
    z0 = p[m.P_Z0]
    f = q[Q.FREQUENCY]
    T = t1 - t0
    per_rev = (1.0 / f) / T
    d = np.empty(m.N_STATE)
    for i in range(m.N_STATE):
        d[i] = y_ends[1, i] - y_ends[0, i]
    omega = p[m.P_OMEGA]
    ns = win_t.shape[0]
    pabs_max = -np.inf
    tp_min = np.inf
    tc_min = np.inf
    tip_max = -np.inf
    tip_min = np.inf
    tps = np.empty(ns)
    for i in range(ns):  # the outputs of model.outputs that the scalars need
        _fm, tp, tc, _u = m.magnetic(win_s[i, 0], win_t[i], p)
        tip = support_tip_displacement(win_s[i, 0] - z0, p[m.P_LAM], p[m.P_LEN], p[m.P_SUPPORT])
        pabs_max = max(pabs_max, absorbed_power(tp, omega))
        tp_min = min(tp_min, tp)
        tc_min = min(tc_min, tc)
        tip_max = max(tip_max, tip)
        tip_min = min(tip_min, tip)
        tps[i] = tp
    e_flap = d[6] * per_rev
    nfl = int(q[Q.N_FLAPS])
    e_robot = _robot_energy(win_t, tps, t0, T, cycle * q[Q.TAU_M], f, omega, nfl)
    if e_robot < 0.0:
        e_robot = nfl * e_flap
    if static[Static.E_FR] == static[Static.E_FR]:
        e_fr = static[Static.E_FR]
        peak_fr = static[Static.PEAK_FR]
        ppeak_fr = peak_fr * p[m.P_OMEGA]  # as frozen_summary forms it
    else:
        e_fr, peak_fr, ppeak_fr = frozen_summary(p)
        static[Static.E_FR] = e_fr
        static[Static.PEAK_FR] = peak_fr
    if static[Static.NFL] != nfl:
        static[Static.NFL] = nfl
        static[Static.E_FR_ROBOT] = frozen_robot_energy(p, nfl, e_fr)
        static[Static.PEAK_FR_ROBOT] = frozen_robot_peak(p, nfl, peak_fr)
    beats = count_beats(ev, n_ev, z0, q[Q.BEAT_THRESHOLD], t0, t1)
    mv = q[Q.VIRTUAL_MASS]
    sc[SC.frequency_Hz] = f
    sc[SC.thrust_per_flap_N] = mv * d[5] / T
    sc[SC.thrust_total_N] = nfl * mv * d[5] / T
    sc[SC.energy_per_revolution_per_flap_J] = e_flap
    sc[SC.energy_per_revolution_robot_J] = e_robot
    sc[SC.mean_absorbed_power_per_flap_W] = d[6] / T
    sc[SC.peak_absorbed_power_per_flap_W] = pabs_max
    sc[SC.peak_torque_moving_Nm] = max(0.0, -tp_min)
    sc[SC.mean_torque_moving_Nm] = -d[8] / (omega * T)
    sc[SC.peak_torque_complete_Nm] = max(0.0, -tc_min)
    sc[SC.motor_work_per_revolution_per_flap_J] = d[7] * per_rev
    sc[SC.motor_work_per_revolution_paper_torque_per_flap_J] = d[8] * per_rev
    sc[SC.flap_dissipation_per_revolution_J] = (d[3] + d[4]) * per_rev
    sc[SC.magnetic_work_per_revolution_J] = d[2] * per_rev
    sc[SC.contact_dissipation_per_revolution_J] = d[4] * per_rev
    sc[SC.peak_torque_frozen_Nm] = peak_fr
    sc[SC.energy_per_revolution_frozen_per_flap_J] = e_fr
    sc[SC.peak_absorbed_power_frozen_W] = ppeak_fr
    sc[SC.beats_per_minute] = 60.0 * beats / T
    sc[SC.amplitude_m] = zmax_win - zmin_win
    sc[SC.max_deflection_m] = zmax_win - z0
    sc[SC.tip_amplitude_m] = tip_max - tip_min
    sc[SC.max_penetration_m] = max(0.0, z0 - zmin_run)
    sc[SC.contact_damping_Ns_per_m] = p[m.P_CC]
    sc[SC.initial_phase_rad] = p[m.P_PHI0]
    sc[SC.periods_to_steady_state] = n
    sc[SC.cycle_periods] = cycle
    sc[SC.tau_m_s] = q[Q.TAU_M]
    sc[SC.tau_p_s] = q[Q.TAU_P]
    sc[SC.reynolds_estimate] = q[Q.REYNOLDS]
    sc[SC.energy_per_revolution_frozen_robot_J] = static[Static.E_FR_ROBOT]
    sc[SC.peak_torque_robot_Nm] = _robot_peak(win_t, tps, t0, T, cycle * q[Q.TAU_M], f, nfl)
    sc[SC.peak_torque_frozen_robot_Nm] = static[Static.PEAK_FR_ROBOT]


@kernel
def solve_design(p_in, q, ev, sc, stats, win_t, win_s, y_ends, guess, slope, static, adv):
    """One design, whole: the initial phase, C_c (the rule when q[AUTO], starting from ``guess``
    and ``slope`` when > 0), the steady state, the window and every scalar. ``static``
    (:class:`Static`): the magnetic analyses already known for these parameters (NaN where not);
    what is computed here is stored there.

    p_in: packed parameters (not modified); ev: (cap, 4) event buffer; sc (N_SC,): the scalars
    (NaN where undefined); stats (:class:`Stats`). win_t, win_s, y_ends: the window's samples
    and end states, written when win_t is long enough (Stats.N_SAMPLES says how many).
    Returns the status code."""
    p = p_in.copy()
    for i in range(sc.shape[0]):
        sc[i] = np.nan
    for i in range(stats.shape[0]):
        stats[i] = 0.0
    if q[Q.PHASE_AUTO] != 0.0:
        if static[Static.PHASE] != static[Static.PHASE]:
            static[Static.PHASE] = initial_phase(p)
        p[m.P_PHI0] = static[Static.PHASE]
    maxp = int(q[Q.MAX_PERIODS])
    maxc = int(q[Q.MAX_CYCLE])
    spp = int(q[Q.SPP])
    y = np.empty(m.N_STATE)
    info = np.empty(N_INFO)
    ring_s = np.empty((maxc, spp, 2))
    ring_y = np.empty((maxc + 1, m.N_STATE))
    rng = np.empty((maxp, 4))
    sc[SC.frequency_Hz] = q[Q.FREQUENCY]
    sc[SC.initial_phase_rad] = p[m.P_PHI0]
    st_run = _OK
    rule_nfev = 0.0
    rule_nsteps = 0.0
    work = 0.0  # steps + events of every run so far (what the budget counts)
    if q[Q.AUTO] != 0.0:
        res = np.zeros(N_RULE)
        st = contact_rule(p, q, ev, y, info, ring_s, ring_y, rng, guess, slope, res, adv)
        stats[Stats.CC_SOLVES] = res[Rule.SOLVES]
        stats[Stats.CC_LAST] = res[Rule.CC]
        # every run of the rule counts (the chosen one is counted with the run below)
        rule_nfev = res[Rule.NFEV] - info[Info.NFEV]
        rule_nsteps = res[Rule.NSTEPS] - info[Info.NSTEPS]
        work = res[Rule.WORK]
        if st != _OK and st != _NOT_PERIODIC:  # no C_c prevents penetration, or a run failed
            sc[SC.contact_damping_Ns_per_m] = np.nan
            stats[Stats.STATUS] = st
            stats[Stats.N_EVENTS] = info[Info.N_EVENTS]
            stats[Stats.NFEV] = res[Rule.NFEV]
            stats[Stats.NSTEPS] = res[Rule.NSTEPS]
            stats[Stats.PERIODS] = info[Info.PERIODS]
            stats[Stats.T_END] = info[Info.T_END]
            stats[Stats.Z_END] = y[0]
            stats[Stats.ZD_END] = y[1]
            return st
        stats[Stats.CC_SLOPE] = res[Rule.SLOPE]
        stats[Stats.CC_INACTIVE] = res[Rule.INACTIVE]
        stats[Stats.CC_THRESHOLD] = res[Rule.THRESHOLD]
        st_run = st
        p[m.P_CC] = res[Rule.CC]
    else:  # a fixed C_c: the march, with shooting (the rule leaves its chosen run in the buffers)
        info[Info.BUDGET] = q[Q.MAX_STEPS]
        st_run = steady(p, q, _off(q), q[Q.SHOOT] != 0.0, spp, ev, y, info, ring_s, ring_y, rng, adv)
        work = info[Info.NSTEPS] + info[Info.N_EVENTS]
    sc[SC.contact_damping_Ns_per_m] = p[m.P_CC]
    n = int(info[Info.PERIODS])
    cycle = int(info[Info.CYCLE])
    n_ev = int(info[Info.N_EVENTS])
    stats[Stats.PERIODS] = n
    stats[Stats.CYCLE] = cycle
    stats[Stats.PATH] = info[Info.PATH]
    stats[Stats.NFEV] = info[Info.NFEV] + rule_nfev
    stats[Stats.NSTEPS] = info[Info.NSTEPS] + rule_nsteps
    stats[Stats.N_EVENTS] = n_ev
    stats[Stats.PENETRATION] = max(0.0, p[m.P_Z0] - info[Info.ZMIN_RUN])
    stats[Stats.T_END] = info[Info.T_END]
    stats[Stats.Z_END] = y[0]
    stats[Stats.ZD_END] = y[1]
    if st_run != _OK and st_run != _NOT_PERIODIC:
        stats[Stats.STATUS] = st_run
        return st_run
    if cycle == 0:
        cycle = min(maxc, n)
    extra = cycle * (int(q[Q.AVERAGE_CYCLES]) - 1)
    ns = (cycle + extra) * spp + 1
    wt = win_t if win_t.shape[0] >= ns else np.empty(ns)
    ws = win_s if win_s.shape[0] >= ns else np.empty((ns, 2))
    ye = y_ends if y_ends.shape[0] >= 2 else np.empty((2, m.N_STATE))
    cap = ev.shape[0]
    rec = np.empty(N_REC)
    rec[Rec.BUDGET] = max(q[Q.MAX_STEPS] - work, 1.0) if q[Q.MAX_STEPS] > 0 else 0.0
    st_w, zmin_win, zmax_win = steady_window(p, q, n, cycle, int(info[Info.CONTACT]), int(info[Info.H]), y, ring_s,
                                              ring_y, rng, ev[min(n_ev, cap):], wt[:ns], ws[:ns], ye, rec, adv)
    stats[Stats.NFEV] += rec[Rec.NFEV]
    stats[Stats.NSTEPS] += rec[Rec.NSTEPS]
    n_ev += int(rec[Rec.N_EVENTS])
    stats[Stats.N_EVENTS] = n_ev
    stats[Stats.WINDOW_START] = wt[0]
    stats[Stats.WINDOW_END] = wt[ns - 1]
    if st_w != _OK:
        stats[Stats.STATUS] = st_w
        return st_w
    if n_ev > cap:
        stats[Stats.STATUS] = _TOO_MANY
        return _TOO_MANY
    if win_t.shape[0] >= ns:
        stats[Stats.N_SAMPLES] = ns
    zmin_run = info[Info.ZMIN_RUN]
    if zmin_win < zmin_run:
        zmin_run = zmin_win
    scalars(p, q, n, cycle, zmin_run, zmin_win, zmax_win, wt[:ns], ws[:ns], ye, ev, n_ev, sc, static)
    stats[Stats.STATUS] = st_run
    return st_run


def compile_for(kernel_fn, *args) -> None:
    """Compile (or load from the disk cache) ``kernel_fn`` for the types of the example
    arguments ``args``, without calling it."""
    kernel_fn.compile(tuple(numba.typeof(a) for a in args))


def solve_batch(P, Q_, ev_cap, SC_, STATS, warm, *, adv, threads=1, nblock=None):
    """:func:`solve_block` over every row of P (parameters, padded) and Q_ (settings), in
    ``nblock`` blocks (default 4 per thread) on ``threads`` threads: the compiled code releases
    the GIL, so Python threads run the blocks in parallel. Each block starts the C_c rule of its
    first design cold and warm-starts the rest from their neighbours (one event buffer per block,
    not per design: a large allocation per design serialises the threads). ``adv``: the
    integrator's handle (:func:`magswim.engine._loop.handle`)."""
    adv = check_handle(adv)
    nd = P.shape[0]
    threads = max(1, int(threads))
    nblock = max(1, min(nd, 4 * threads if nblock is None else nblock))
    bounds = [(b * nd // nblock, (b + 1) * nd // nblock) for b in range(nblock)]
    if threads == 1 or nblock == 1:
        for i0, i1 in bounds:
            solve_block(P, Q_, ev_cap, SC_, STATS, warm, i0, i1, adv)
        return
    # the blocks are dealt to the threads in a snake (0 1 1 0 0 1 ...): a sweep's cost changes
    # along it (low frequencies take more steps), and contiguous shares would leave one thread idle
    nt = min(threads, nblock)
    shares = [[] for _ in range(nt)]
    for b in range(nblock):
        r, t = divmod(b, nt)
        shares[t if r % 2 == 0 else nt - 1 - t].append(bounds[b])

    def run(share):
        for i0, i1 in share:
            solve_block(P, Q_, ev_cap, SC_, STATS, warm, i0, i1, adv)

    with ThreadPoolExecutor(max_workers=nt - 1) as pool:
        futures = [pool.submit(run, share) for share in shares[1:]]
        run(shares[0])  # this thread takes the first share
        for f in futures:
            f.result()


@kernel
def solve_block(P, Q_, ev_cap, SC_, STATS, warm, i0, i1, adv):
    """solve_design for rows i0..i1-1 of P and Q_ into SC_ and STATS; with ``warm``, each
    auto-C_c design starts the rule from its neighbours' thresholds (:data:`Stats.CC_THRESHOLD`,
    between the grid points: extrapolated in log C_c through the previous three, or two, or the
    previous one) and slope. The rule's answer is a point of each design's own grid, so the warm
    start changes the number of runs, not the answer."""
    ev = np.empty((ev_cap, 4))
    no_t = np.empty(0)
    no_s = np.empty((0, 2))
    no_y = np.empty((0, m.N_STATE))
    static = np.empty(N_STATIC)  # reset at the first design: no p_prev has its length
    p_prev = np.empty(0)
    c1 = -1.0  # the thresholds of the previous three auto designs of the block (-1: none)
    c2 = -1.0
    c3 = -1.0
    b_prev = -1.0
    for i in range(i0, i1):
        guess = -1.0
        if warm and c1 > 0.0:
            # a sweep moves smoothly: the quadratic (or line) in log C_c through the thresholds
            # before, at most a factor 2 away from the neighbour's
            if c2 <= 0.0:
                guess = c1
            elif c3 <= 0.0:
                guess = c1 * min(2.0, max(0.5, c1 / c2))
            else:
                guess = c1 * min(2.0, max(0.5, (c1 / c2) ** 2 * (c3 / c2)))
        if not _same_magnets(P[i], p_prev):
            static[:] = np.nan
            p_prev = P[i]
        st = solve_design(P[i], Q_[i], ev, SC_[i], STATS[i], no_t, no_s, no_y, guess, b_prev, static, adv)
        if Q_[i, Q.AUTO] != 0.0:
            if (st == _OK or st == _NOT_PERIODIC) and STATS[i, Stats.CC_INACTIVE] == 0.0:
                c3 = c2
                c2 = c1
                c1 = STATS[i, Stats.CC_THRESHOLD]
                b_prev = STATS[i, Stats.CC_SLOPE]
            else:
                c1 = c2 = c3 = b_prev = -1.0


#: the pipeline functions that take the integrator's handle (and so are rebound by :func:`interpreted`)
_CALLS_ADVANCE = ("steady", "steady_window", "_rule_run", "contact_rule", "solve_design")


@functools.cache
def interpreted() -> types.SimpleNamespace:
    """The pipeline's own source run by the Python interpreter, for an integrator that is a
    Python function (its handle, the last argument, is the function): each function that takes
    the handle is rebuilt from its code object over a namespace where the others are rebuilt
    too (a compiled callee cannot take a Python function). Returns a namespace with those
    functions (``solve_design``, ...)."""
    namespace = dict(globals())
    funcs = {}
    for name in _CALLS_ADVANCE:
        src = getattr(globals()[name], "py_func", globals()[name])
        funcs[name] = types.FunctionType(src.__code__, namespace, name, src.__defaults__, src.__closure__)
    namespace.update(funcs)
    return types.SimpleNamespace(**funcs)


# ------------------------------------------------------------------ one design from Python
#: rows of the event buffer of one solve (grown when a run needs more)
EVENT_ROWS = 16384
_MAX_EVENT_ROWS = 1 << 22
_MAX_WINDOW = 1 << 22  # window samples allocated up front; a second pass beyond


def support_note(design, message: str) -> str:
    """``message`` with what the thrust outputs mean for the design's ``flap.support`` appended (a
    flap clamped at both ends reports thrust 0: :data:`magswim.physics.parameters.THRUST_NOTES`)."""
    note = THRUST_NOTES[design.flap.support]
    if design.flap.support == "clamped-clamped":  # a flap too stiff to leave the contact band: say why
        from .frozen import peak_push

        d = design.derived
        push = max(0.0, peak_push(m.pack_parameters(design, 0.0, 0.0)))
        if push / d.stiffness < d.contact_band:
            note += (f"; the flap's stiffness k_b = {d.stiffness:.4g} N/m leaves a static deflection of "
                     f"{1e3 * push / d.stiffness:.3g} mm under the rotor's peak push on the flap at rest "
                     f"({1e3 * push:.3g} mN), below the contact band {1e3 * d.contact_band:.3g} mm: the flap "
                     "cannot leave the wall; " + (f"put the magnet nearer mid-span (flap.magnet_position = "
                     f"{1e3 * design.flap.length / 2:.4g} mm)" if abs(d.magnet_position / design.flap.length - 0.5)
                     > 0.05 else "make the flap softer (thinner, longer or of a lower modulus)"))
    return f"{message}; {note}" if note and message else (note or message)


def describe_stats(code: int, stats: np.ndarray, solver) -> tuple[str, str]:
    """(status, message) of a solve from its :class:`Stats` row and the design's ``solver`` table."""
    return describe(code, cycle=int(stats[Stats.CYCLE]), periods=int(stats[Stats.PERIODS]),
                    max_periods=solver.max_periods, damping=stats[Stats.CC_LAST], max_steps=solver.max_steps,
                    t=stats[Stats.T_END], z_mm=1e3 * stats[Stats.Z_END], zd=stats[Stats.ZD_END], rtol=solver.rtol)


@dataclass
class Solution:
    """What :func:`solve` returns for one design (SI)."""

    code: int  # magswim.engine.status.Status
    status: str
    message: str
    scalars: dict  # name -> value (magswim.analysis.outputs.OUTPUTS), the defined ones
    stats: np.ndarray  # Stats layout
    p: np.ndarray  # the parameters of the reported run (its C_c and initial phase)
    window_t: np.ndarray  # the window's sample times (empty when not solved)
    window_zzd: np.ndarray  # (n, 2): z, z' at those times
    y_ends: np.ndarray  # (2, N_STATE): the state at the window's start and end
    events: np.ndarray  # (n, 4): t, kind, z, z' of the whole reported run

    @property
    def steady(self) -> bool:
        return self.code == _OK

    @property
    def solved(self) -> bool:
        return self.window_t.shape[0] > 0

    def stat(self, field: Stats) -> float:
        return float(self.stats[field])


def solve(design, engine=None, *, shoot: bool = True, stepper: str | None = None, p=None) -> Solution:
    """Run the pipeline on ``design`` with ``engine`` (a name or an :class:`magswim.engine.Engine`;
    default the design's ``solver.engine``). ``shoot=False``: a plain march at fixed C_c;
    ``stepper``: override ``solver.contact_stepper``; ``p``: packed parameters to use instead
    of the design's (tests)."""
    eng = get_engine(engine or design.solver.engine) if not hasattr(engine, "advance") else engine
    fn = solve_design if eng.compiled else interpreted().solve_design
    adv = None
    p = parameters(design) if p is None else np.asarray(p, dtype=float)
    q = settings(design, stepper)
    if not shoot:
        q[Q.SHOOT] = 0.0
    sol = design.solver
    n_win = sol.max_cycle * sol.average_cycles * sol.samples_per_period + 1
    if n_win > _MAX_WINDOW:  # the usual one-period cycle first; a second pass when it is longer
        n_win = sol.average_cycles * sol.samples_per_period + 1
    rows = EVENT_ROWS
    rule = None
    while True:
        ev = np.empty((rows, 4))
        sc = np.full(N_SC, np.nan)
        stats = np.zeros(N_STATS)
        win_t = np.empty(n_win)
        win_s = np.empty((n_win, 2))
        y_ends = np.empty((2, m.N_STATE))
        args = (p, q, ev, sc, stats, win_t, win_s, y_ends, -1.0, -1.0, np.full(N_STATIC, np.nan))
        if adv is None:  # (0: an example of the integer handle)
            adv = eng.handle(lambda: compile_for(solve_design, *args, 0))
        code = int(fn(*args, adv))
        if rule is not None:  # the second pass runs the rule's choice again: keep the rule's record
            for k in (Stats.CC_SOLVES, Stats.CC_SLOPE, Stats.CC_INACTIVE, Stats.CC_LAST, Stats.CC_THRESHOLD):
                stats[k] = rule[k]
        n_ev = int(stats[Stats.N_EVENTS])
        if code == _TOO_MANY and n_ev > rows and rows < _MAX_EVENT_ROWS:
            rows = min(_MAX_EVENT_ROWS, 4 * n_ev)
            continue
        if code in (_OK, _NOT_PERIODIC) and stats[Stats.N_SAMPLES] == 0:
            cycle = int(stats[Stats.CYCLE]) or min(sol.max_cycle, int(stats[Stats.PERIODS]))
            n_win = cycle * sol.average_cycles * sol.samples_per_period + 1
            if q[Q.AUTO]:  # the rule's choice is a march at that C_c: run it again, fixed
                p = p.copy()
                p[m.P_CC] = sc[SC.contact_damping_Ns_per_m]
                q = q.copy()
                q[Q.AUTO] = 0.0
                q[Q.SHOOT] = 1.0 if q[Q.STEPPER] == QUASI_STATIC else 0.0  # as the rule ran it
                rule = stats.copy()
            continue
        break
    status, message = describe_stats(code, stats, sol)
    message = support_note(design, message)
    p_run = p.copy()
    if not math.isnan(sc[SC.contact_damping_Ns_per_m]):
        p_run[m.P_CC] = sc[SC.contact_damping_Ns_per_m]
    p_run[m.P_PHI0] = sc[SC.initial_phase_rad]
    ns = int(stats[Stats.N_SAMPLES])
    return Solution(code, status, message, scalars_from_row(sc), stats, p_run, win_t[:ns].copy(),
                    win_s[:ns].copy(), y_ends.copy(), ev[:min(n_ev, rows)].copy())
