"""Periodic steady state: integrate period by period until the flap motion repeats.

The state (z, z') and the mode are compared at multiples of the flapping period
tau_m = 1/(N_m f). The motion is steady with cycle p (in periods) when the state
after a period equals the state p periods earlier to ``steady_tolerance`` times
the range of z and z' over that cycle. p = 1 is tried first, then up to
``max_cycle`` (period doubling at high frequency). The averaging window is the
cycle just found (its periods were sampled as they were integrated), followed by
``average_cycles - 1`` more cycles when more than one is asked for.

Samples of period j (from (j-1) tau_m) are at (j-1) tau_m + i tau_m / S, i = 0..S-1
(S = ``solver.samples_per_period``); the window's last sample is its end state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..engine.base import Advance, Engine, EngineStats
from ..physics import model as m


@dataclass
class PeriodicRun:
    """Everything the steady-state driver learned about one run (SI)."""

    p: np.ndarray  # packed parameters
    status: str  # "ok" | "not_periodic" | "penetrated" | "stopped" | "failed"
    message: str
    periods: int  # periods integrated until the steady cycle was confirmed (the window's first cycle included)
    cycle: int  # periods per steady cycle
    steady: bool
    tau_m: float
    window_start: float
    window_end: float
    y_start: np.ndarray  # state at the window start
    y_end: np.ndarray  # state at the window end
    sample_t: np.ndarray
    sample_zzd: np.ndarray  # (n, 2)
    events: list  # every event of the whole run, (t, kind, z, zd)
    zmin_run: float
    zmax_run: float
    zmin_win: float
    zmax_win: float
    stats: EngineStats = field(default_factory=EngineStats)


def _steady_cycle(states, ranges, tol, max_cycle):
    """Smallest p such that the last state repeats the one p periods back; else 0."""
    n = len(states) - 1
    last_y, last_mode = states[-1]
    for p in range(1, max_cycle + 1):
        if n - p < 1:  # never compare with the initial state: it is not on the cycle
            break
        y_prev, mode_prev = states[-1 - p]
        if mode_prev != last_mode:
            continue
        rz = max(r[1] for r in ranges[-p:]) - min(r[0] for r in ranges[-p:])
        rzd = max(r[3] for r in ranges[-p:]) - min(r[2] for r in ranges[-p:])
        if rz <= 0 or rzd <= 0:
            rz = rz or 1.0
            rzd = rzd or 1.0
        err = max(abs(last_y[0] - y_prev[0]) / rz, abs(last_y[1] - y_prev[1]) / rzd)
        if err <= tol:
            return p
    return 0


def run_periodic(design, engine: Engine, p: np.ndarray, stop_on_penetration: bool = False,
                 with_window: bool = True) -> PeriodicRun:
    """Integrate ``design`` (parameters ``p``) to its periodic steady state.

    An engine with its own compiled driver (``engine.run_periodic``, the fast engine)
    runs the same algorithm there; tests check the two drivers agree."""
    if hasattr(engine, "run_periodic"):
        return engine.run_periodic(design, p, stop_on_penetration=stop_on_penetration, with_window=with_window)
    sol = design.solver
    tau = design.derived.tau_m
    spp = sol.samples_per_period if with_window else 0
    y = np.zeros(m.N_STATE)
    y[0] = p[m.P_Z0]
    contact, h = m.initial_mode(0.0, y, p)
    stats = EngineStats()
    states = [((y[0], y[1]), (contact, h))]
    full_states = [y.copy()]
    ranges = []
    period_samples = []  # (times, samples) of each period, the last max_cycle kept
    events: list = []
    zmin_run = zmax_run = y[0]
    status, message = "not_periodic", f"no periodic steady state within solver.max_periods = {sol.max_periods}"
    cycle = 0
    n = 0
    for n in range(1, sol.max_periods + 1):
        times = period_times(n, tau, spp) if spp else None
        adv = engine.advance(p, y, contact, h, (n - 1) * tau, n * tau, sample_times=times,
                             stop_on_penetration=stop_on_penetration)
        stats.add(adv)
        events.extend(adv.events)
        zmin_run, zmax_run = min(zmin_run, adv.zmin), max(zmax_run, adv.zmax)
        if adv.stopped or adv.status != "ok":
            status = "stopped" if adv.status == "ok" else adv.status
            message = adv.message or "stopped at the first penetration beyond the tolerance"
            return PeriodicRun(p, status, message, n, 0, False, tau, adv.t, adv.t, adv.y, adv.y, np.zeros(0),
                               np.zeros((0, 2)), events, zmin_run, zmax_run, adv.zmin, adv.zmax, stats)
        y, contact, h = adv.y, adv.contact, adv.h
        states.append(((y[0], y[1]), (contact, h)))
        full_states.append(y.copy())
        ranges.append((adv.zmin, adv.zmax, adv.zdmin, adv.zdmax))
        if spp:
            period_samples.append((times, adv.samples))
            del period_samples[:-sol.max_cycle]
        cycle = _steady_cycle(states, ranges, sol.steady_tolerance, sol.max_cycle)
        if cycle:
            status, message = "ok", f"periodic steady state (cycle of {cycle} period(s)) after {n} periods"
            break
    steady = cycle > 0
    if not steady:
        cycle = min(sol.max_cycle, n)
    if not with_window:
        return PeriodicRun(p, status, message, n, cycle, steady, tau, n * tau, n * tau, y, y, np.zeros(0),
                           np.zeros((0, 2)), events, zmin_run, zmax_run, zmin_run, zmax_run, stats)
    # the window: the last `cycle` periods (already sampled), then more cycles if asked for
    t0 = (n - cycle) * tau
    y_start = full_states[n - cycle]
    t_parts = [period_samples[-cycle + i][0] for i in range(cycle)]
    s_parts = [period_samples[-cycle + i][1] for i in range(cycle)]
    zmin_win = min(r[0] for r in ranges[-cycle:])
    zmax_win = max(r[1] for r in ranges[-cycle:])
    extra = cycle * (sol.average_cycles - 1)
    y_end = y
    if extra:
        times = np.concatenate([period_times(j, tau, spp) for j in range(n + 1, n + extra + 1)])
        adv = engine.advance(p, y, contact, h, n * tau, (n + extra) * tau, sample_times=times)
        stats.add(adv)
        events.extend(adv.events)
        if adv.status != "ok":
            status, message = adv.status, adv.message
        zmin_run, zmax_run = min(zmin_run, adv.zmin), max(zmax_run, adv.zmax)
        zmin_win, zmax_win = min(zmin_win, adv.zmin), max(zmax_win, adv.zmax)
        t_parts.append(times)
        s_parts.append(adv.samples)
        y_end = adv.y
    t1 = (n + extra) * tau
    sample_t = np.concatenate(t_parts + [np.array([t1])])
    sample_zzd = np.concatenate(s_parts + [y_end[None, :2]])
    return PeriodicRun(p, status, message, n, cycle, steady, tau, t0, t1, y_start.copy(), y_end.copy(), sample_t,
                       sample_zzd, events, zmin_run, zmax_run, zmin_win, zmax_win, stats)


def period_times(j: int, tau: float, spp: int) -> np.ndarray:
    """Sample times of period j (1-based): (j-1) tau + i tau/spp, i = 0..spp-1 [s]."""
    return (j - 1) * tau + np.arange(spp) * (tau / spp)


def count_beats(events, z0: float, threshold: float, t_start: float, t_end: float) -> int:
    """Wall contacts counted as the paper counts beats, in [t_start, t_end).

    A beat is a return of the flap into the contact band (contact switched on)
    after it rose more than ``threshold`` above z0 since the previous beat.
    """
    risen = False
    beats = 0
    for t, kind, z, zd in sorted(events, key=lambda e: e[0]):
        if kind == m.EV_ZMAX and z - z0 > threshold:
            risen = True
        elif kind in (m.EV_ENTER_TOP, m.EV_ENTER_ZD):
            if risen and t_start <= t < t_end:
                beats += 1
            risen = False
    return beats
